#version 330 core
out vec4 FragColor;

in vec3 FragPos;
in vec3 Normal;

uniform vec3 uLightPos;

void main()
{
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 ambient = vec3(0.1);
    vec3 norm = normalize(Normal);
    vec3 lightDir = normalize(uLightPos - FragPos);
    float diff = max(dot(norm, lightDir), 0.0);
    FragColor = vec4(ambient + diff * objectColor, 1.0);
}
