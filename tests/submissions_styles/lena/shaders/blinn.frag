#version 330 core
out vec4 FragColor;

in vec3 vPos;
in vec3 vNormal;
in vec3 vLight;

uniform vec3 color;

const float specularStrength = 0.5;
const float shininess = 80.0;

void main()
{
    vec3 N = normalize(vNormal);
    vec3 L = normalize(vLight - vPos);
    vec3 V = normalize(-vPos);
    float NdotL = dot(N, L);

    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(NdotL, 0.0) * color;
    vec3 specular = vec3(0.0);
    if (NdotL > 0.0)
    {
        vec3 H = normalize(L + V);
        specular = vec3(specularStrength * pow(max(dot(N, H), 0.0), shininess));
    }
    FragColor = vec4(ambient + diffuse + specular, 1.0);
}
