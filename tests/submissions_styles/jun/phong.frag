#version 330 core
out vec4 FragColor;

in vec3 FragPos;
in vec3 Normal;

uniform vec3 objectColor;
uniform vec3 lightPos;
uniform vec3 viewPos;

void main()
{
    vec3 ambient = vec3(0.1);

    vec3 norm = normalize(Normal);
    vec3 lightDir = normalize(lightPos - FragPos);
    float NdotL = dot(norm, lightDir);
    vec3 diffuse = max(NdotL, 0.0) * objectColor;

    vec3 specular = vec3(0.0);
    if (NdotL > 0.0)
    {
        vec3 viewDir = normalize(viewPos - FragPos);
        vec3 reflectDir = reflect(-lightDir, norm);
        specular = vec3(pow(max(dot(viewDir, reflectDir), 0.0), 32.0));
    }

    FragColor = vec4(ambient + diffuse + specular, 1.0);
}
