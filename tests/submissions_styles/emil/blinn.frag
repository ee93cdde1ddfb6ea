#version 330 core
// Blinn-Phong im View-Space: Halbvektor H = normalize(L + V)
in vec3 posView;
in vec3 normalView;
in vec3 lightView;
out vec4 color;

void main() {
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 N = normalize(normalView);
    vec3 L = normalize(lightView - posView);
    vec3 V = normalize(-posView);
    float NdotL = dot(N, L);

    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(NdotL, 0.0) * objectColor;
    vec3 specular = vec3(0.0);
    if (NdotL > 0.0) {
        vec3 H = normalize(L + V);
        specular = vec3(1.0) * pow(max(dot(N, H), 0.0), 64.0);
    }
    color = vec4(ambient + diffuse + specular, 1.0);
}
