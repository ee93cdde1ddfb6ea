#version 330 core
out vec4 FragColor;

in vec3 worldPos;
in vec3 worldNormal;

uniform vec3 lightPos;

void main()
{
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 N = normalize(worldNormal);
    vec3 L = normalize(lightPos - worldPos);
    vec3 diffuse = max(dot(N, L), 0.0) * objectColor;
    FragColor = vec4(diffuse, 1.0);
}
