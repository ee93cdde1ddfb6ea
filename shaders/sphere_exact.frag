#version 330 core
// The analytic sphere: the eye ray through this fragment of the bound intersected with the
// unit sphere in object space (any affine transform: non-uniform and mirrored scales too);
// a miss is discarded; the nearest hit between the near and far planes is kept (the eye
// inside the sphere: the far hit); the exact normal is normalMatrix · hit; gl_FragDepth is
// the hit's depth in either depth mode; shaded per fragment by lighting.glsl.
// MSAA 1 (with MSAA on): the outline is anti-aliased per sample: each covered sample's own
// ray is tested (interpolateAtSample) and gl_SampleMask keeps the samples whose ray hits;
// the fragment is shaded once, at the pixel centre's hit, else at the first hit sample's.
// Defines: those of lit.frag's per-fragment variants (LIGHTS, ATTENUATION, SPECULAR, or
// ALL_EFFECTS), or CONSTANT 1 (the colour, unlit), or EXACT_ID 1 (the id pass: objectId).
#extension GL_ARB_gpu_shader5 : enable
#extension GL_ARB_sample_shading : enable

#ifndef CONSTANT
#define CONSTANT 0
#endif
#ifndef EXACT_ID
#define EXACT_ID 0
#endif
#ifndef MSAA
#define MSAA 0
#endif
#if MSAA && !EXACT_ID && defined(GL_ARB_gpu_shader5) && defined(GL_ARB_sample_shading)
#define PER_SAMPLE 1
#else
#define PER_SAMPLE 0
#endif

#if EXACT_ID
uniform uint objectId;
out uint fragId;
#elif CONSTANT
uniform vec3 materialColor;
layout(location = 0) out vec4 fragColor;
#else
#include "lighting.glsl"
layout(location = 0) out vec4 fragColor;
#endif
#if !EXACT_ID
// the check's pixel spots: which body this fragment is of, beside the colour (the colour
// pass's second attachment when the frame is measured; unused otherwise)
layout(location = 1) out int fragBody;
uniform int batchrenderBody;
#endif

uniform mat4 modelMatrix;
uniform mat4 projectionMatrix;
uniform mat3 normalMatrix;

in vec4 objectPosition;  // homogeneous (see sphere_exact.vert): p = xyz / w
flat in vec3 objectEye;
flat in float eyeC;
flat in vec4 clipZ;
flat in vec4 clipW;

// Within the clip volume's depth: [-w, w] for the standard projection, [0, w] for reversed
// Z with clip control [0, 1] (its projection maps near -> 1, so its [2][2] entry is > 0).
bool inDepth(vec2 zw, bool zeroToOne) {
    return zw.y > 0.0 && zw.x <= zw.y && zw.x >= (zeroToOne ? 0.0 : -zw.y);
}

// The ray from objectEye through the bound's point p: its visible hit in object space and
// that hit's clip (z, w), or false (a miss, or both hits outside the depth range).
bool intersect(vec3 p, out vec3 hit, out vec2 zw) {
    vec3 o = objectEye;
    vec3 d = p - o;  // the ray o + t d
    float a = dot(d, d);
    float b = dot(o, d);  // half the usual b
    vec3 perp = o - (b / a) * d;  // the ray's point closest to the centre
    float r2 = dot(perp, perp);
    hit = vec3(0.0);
    zw = vec2(0.0);
    if (r2 > 1.0) return false;
    // roots without cancellation (as tests/reference.py): disc / a = 1 - |perp|², exact in
    // float for |perp|² in [0.5, 1]; q = -(b + sign(b) sqrt(disc)), t0 = q / a, t1 = c / q
    float sq = sqrt(a * max(1.0 - r2, 0.0));
    float q = -(b + (b >= 0.0 ? sq : -sq));
    float t0 = q != 0.0 ? q / a : 0.0;
    float t1 = q != 0.0 ? eyeC / q : 0.0;
    bool zeroToOne = projectionMatrix[2][2] > 0.0;
    hit = o + min(t0, t1) * d;
    zw = vec2(dot(clipZ, vec4(hit, 1.0)), dot(clipW, vec4(hit, 1.0)));
    if (inDepth(zw, zeroToOne)) return true;
    hit = o + max(t0, t1) * d;  // the near hit is cut off: the far one (eye inside)
    zw = vec2(dot(clipZ, vec4(hit, 1.0)), dot(clipW, vec4(hit, 1.0)));
    return inDepth(zw, zeroToOne);
}

void main() {
    vec3 hit;
    vec2 zw;
    bool found = intersect(objectPosition.xyz / objectPosition.w, hit, zw);
#if PER_SAMPLE
    if (gl_NumSamples > 1) {  // 1 when the context gave no MSAA
        int mask = 0;
        for (int i = 0; i < gl_NumSamples; ++i) {
            if ((gl_SampleMaskIn[0] & (1 << i)) == 0) continue;  // not this triangle's
            vec4 s = interpolateAtSample(objectPosition, i);
            vec3 h;
            vec2 c;
            if (intersect(s.xyz / s.w, h, c)) {
                mask |= 1 << i;
                if (!found) {  // the centre misses: shade at this sample's hit
                    found = true;
                    hit = h;
                    zw = c;
                }
            }
        }
        if (mask == 0) discard;
        gl_SampleMask[0] = mask;
    }
#endif
    if (!found) discard;
    float z = zw.x / zw.y;
    gl_FragDepth = projectionMatrix[2][2] > 0.0 ? z : 0.5 * z + 0.5;
#if EXACT_ID
    fragId = objectId;
#else
    fragBody = batchrenderBody;
#endif
#if EXACT_ID
#elif CONSTANT
    fragColor = vec4(materialColor, 1.0);
#else
    vec3 n = normalMatrix * hit;
    float len = length(n);
    vec3 world = (modelMatrix * vec4(hit, 1.0)).xyz;
    fragColor = vec4(shade(world, len > 0.0 ? n / len : vec3(0.0, 0.0, 1.0)), 1.0);
#endif
}
