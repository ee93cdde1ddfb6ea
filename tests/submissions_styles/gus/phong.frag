#version 330 core

in vec3 fragPosition;
in vec3 fragNormal;

uniform vec3 uColor;
uniform vec3 uLightPos;
uniform vec3 uCameraPos;

out vec4 outColor;

const float kSpecular = 1.0;
const float kShininess = 40.0;

void main() {
    vec3 N = normalize(fragNormal);
    vec3 L = normalize(uLightPos - fragPosition);
    vec3 V = normalize(uCameraPos - fragPosition);
    float NdotL = dot(N, L);

    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(NdotL, 0.0) * uColor;
    vec3 specular = vec3(0.0);
    if (NdotL > 0.0) {
        vec3 R = reflect(-L, N);
        specular = vec3(kSpecular * pow(max(dot(R, V), 0.0), kShininess));
    }
    outColor = vec4(ambient + diffuse + specular, 1.0);
}
