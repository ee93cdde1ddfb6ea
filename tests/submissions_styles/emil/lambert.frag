#version 330 core
// Lambert im View-Space: ambient + diffus
in vec3 posView;
in vec3 normalView;
in vec3 lightView;
out vec4 color;

void main() {
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 N = normalize(normalView);
    vec3 L = normalize(lightView - posView);
    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(dot(N, L), 0.0) * objectColor;
    color = vec4(ambient + diffuse, 1.0);
}
