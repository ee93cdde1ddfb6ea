#version 330 core
// Lambert: ambient + diffuse.

in vec3 worldPosition;
in vec3 worldNormal;

uniform vec3 lightPosition;
uniform vec3 lightColor;
uniform vec3 materialColor;
uniform float materialAmbient;
uniform float materialDiffuse;

out vec4 fragColor;

void main() {
    vec3 N = normalize(worldNormal);
    vec3 L = normalize(lightPosition - worldPosition);
    vec3 color = materialAmbient * materialColor
               + materialDiffuse * max(dot(N, L), 0.0) * materialColor * lightColor;
    fragColor = vec4(color, 1.0);
}
