// The lighting contract (docs/lighting.md), shared by lit.vert (per vertex) and lit.frag
// (per fragment). Everything is in world space; the loader injects, after #version:
//   LIGHTS       number of point lights (0..8)
//   ATTENUATION  0: every light has attenuation (c, 0, 0): no distance arithmetic at all
//                (the CPU uploads lightColor / c)
//   SPECULAR     0: none (lambert), 1: phong, 2: blinn, 3: chosen at run time (all-effects)
//   ALL_EFFECTS  1: the all-effects program (with LIGHTS 8, ATTENUATION 1, SPECULAR 3):
//                light count, attenuation, specular model and constant chosen at run time,
//                for measuring what the minimal variants save (bench/effects.py)

#define SPECULAR_NONE 0
#define SPECULAR_PHONG 1
#define SPECULAR_BLINN 2
#define SPECULAR_RUNTIME 3

uniform vec3 materialColor;
uniform float materialAmbient;
uniform float materialDiffuse;
#if SPECULAR != SPECULAR_NONE
uniform vec3 cameraPosition;  // only specular looks at the viewer
uniform float materialSpecular;
uniform float materialShininess;
#endif
#if SPECULAR == SPECULAR_RUNTIME
uniform int specularModel;  // 0 none, 1 phong, 2 blinn
#endif
#ifndef ALL_EFFECTS
#define ALL_EFFECTS 0
#endif
#if ALL_EFFECTS
uniform int lightCount;  // lights in use; the arrays hold LIGHTS
uniform int unlitMaterial;  // 1: constant material, the colour unlit
#endif

#if LIGHTS > 0
uniform vec3 lightPosition[LIGHTS];
uniform vec3 lightColor[LIGHTS];
#if ATTENUATION
uniform vec3 lightAttenuation[LIGHTS];  // (c, l, q): att = 1 / (c + l d + q d^2)
#endif
#endif

#if SPECULAR != SPECULAR_NONE
// s^shininess with the contract's definition for shininess 0 (GLSL leaves pow(0, 0) undefined)
float specularPower(float s) {
    return materialShininess == 0.0 ? 1.0 : pow(s, materialShininess);
}
#endif

vec3 shade(vec3 P, vec3 N) {
#if ALL_EFFECTS
    if (unlitMaterial != 0) return clamp(materialColor, 0.0, 1.0);
#endif
    vec3 color = materialAmbient * materialColor;  // ambient: once, not per light
#if LIGHTS > 0
#if SPECULAR != SPECULAR_NONE
    vec3 V = normalize(cameraPosition - P);
#endif
    for (int i = 0; i < LIGHTS; ++i) {
#if ALL_EFFECTS
        if (i >= lightCount) break;
#endif
        vec3 toLight = lightPosition[i] - P;
        float d = length(toLight);
        vec3 L = d > 1e-6 ? toLight / d : N;  // a light on the surface shines straight on
        float NdotL = dot(N, L);
#if ATTENUATION
        vec3 k = lightAttenuation[i];
        vec3 radiance = lightColor[i] / max(k.x + k.y * d + k.z * d * d, 1e-6);
#else
        vec3 radiance = lightColor[i];  // the constant c is folded into lightColor on the CPU
#endif
        color += materialDiffuse * max(NdotL, 0.0) * materialColor * radiance;
#if SPECULAR != SPECULAR_NONE
        if (NdotL >= 0.0) {  // light on the wrong side: no specular
            float s = 0.0;
            bool lit = true;
#if SPECULAR == SPECULAR_RUNTIME
            if (specularModel == SPECULAR_PHONG) {
                s = max(dot(reflect(-L, N), V), 0.0);
            } else if (specularModel == SPECULAR_BLINN) {
                vec3 h = L + V;
                lit = dot(h, h) > 1e-12;
                s = lit ? max(dot(N, normalize(h)), 0.0) : 0.0;
            } else {
                lit = false;
            }
#elif SPECULAR == SPECULAR_PHONG
            s = max(dot(reflect(-L, N), V), 0.0);  // R = reflect(-L, N)
#else
            vec3 h = L + V;  // Blinn: half vector
            lit = dot(h, h) > 1e-12;
            s = lit ? max(dot(N, normalize(h)), 0.0) : 0.0;
#endif
            if (lit) color += materialSpecular * specularPower(s) * radiance;
        }
#endif
    }
#endif
    return clamp(color, 0.0, 1.0);
}
