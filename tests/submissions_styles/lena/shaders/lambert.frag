#version 330 core
out vec4 FragColor;

in vec3 vPos;
in vec3 vNormal;
in vec3 vLight;

uniform vec3 color;

void main()
{
    vec3 N = normalize(vNormal);
    vec3 L = normalize(vLight - vPos);
    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(dot(N, L), 0.0) * color;
    FragColor = vec4(ambient + diffuse, 1.0);
}
