#version 330 core
// Phong: ambient + diffuse + specular (R·V)^h, no specular when the light is behind.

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
    vec3 ambient = materialAmbient * materialColor;
    vec3 diffuse = materialDiffuse * max(NdotL, 0.0) * materialColor * lightColor;
    vec3 specular = vec3(0.0);
    if (NdotL >= 0.0) {  // light source on the wrong side?
        vec3 R = reflect(-L, N);
        specular = materialSpecular * pow(max(dot(R, V), 0.0), materialShininess) * lightColor;
    }
    fragColor = vec4(ambient + diffuse + specular, 1.0);
}
