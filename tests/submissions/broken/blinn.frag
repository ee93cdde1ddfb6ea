#version 330 core
// Blinn: the half vector H = normalize(L + V), specular (N·H)^h.

in vec3 worldPosition;
in vec3 worldNormal;

uniform vec3 cameraPosition;
uniform vec3 lightPosition;
uniform vec3 lightColor;
uniform vec3 materialColor;
uniform float materialAmbient;
uniform float materialDiffuse;
uniform float materialSpecular;
uniform float materialShininess;

out vec4 fragColor;

void main() {
    vec3 N = normalize(worldNormal);
    vec3 L = normalize(lightPosition - worldPosition);
    vec3 V = normalize(cameraPosition - worldPosition);
    float NdotL = dot(N, L);
    vec3 color = materialAmbient * materialColor
               + materialDiffuse * max(NdotL, 0.0) * materialColor * lightColor;
    if (NdotL >= 0.0) {
        vec3 H = normalize(L + V);
        color += materialSpecular * pow(max(dot(N, H), 0.0), materialShininess) * lightColor;
    }
    fragColor = vec4(color, 1.0);
}
