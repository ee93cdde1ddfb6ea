#version 330 core

in vec3 fragPosition;
in vec3 fragNormal;

uniform vec3 uColor;
uniform vec3 uLightPos;

out vec4 outColor;

void main() {
    vec3 N = normalize(fragNormal);
    vec3 L = normalize(uLightPos - fragPosition);
    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(dot(N, L), 0.0) * uColor;
    outColor = vec4(ambient + diffuse, 1.0);
}
