#type vertex
#version 330 core
layout (location = 0) in vec3 aPos;
layout (location = 1) in vec3 aNormal;

uniform mat4 transform;
uniform mat4 view;
uniform mat4 projection;

out vec3 FragPos;
out vec3 Normal;

void main()
{
    FragPos = vec3(transform * vec4(aPos, 1.0));
    Normal = transpose(inverse(mat3(transform))) * aNormal;
    gl_Position = projection * view * transform * vec4(aPos, 1.0);
}

#type fragment
#version 330 core
out vec4 FragColor;

in vec3 FragPos;
in vec3 Normal;

uniform vec3 objectColor;
uniform vec3 lightColor;
uniform vec3 lightPos;
uniform vec3 viewPos;
uniform float ambientStrength;
uniform float diffuseStrength;
uniform float specularStrength;
uniform int shininess;

void main()
{
    vec3 norm = normalize(Normal);
    vec3 lightDir = normalize(lightPos - FragPos);
    float NdotL = dot(norm, lightDir);

    vec3 ambient = ambientStrength * objectColor;
    vec3 diffuse = diffuseStrength * max(NdotL, 0.0) * objectColor * lightColor;

    vec3 specular = vec3(0.0);
    if (NdotL > 0.0)  // the light is in front of the surface
    {
        vec3 viewDir = normalize(viewPos - FragPos);
        vec3 reflectDir = reflect(-lightDir, norm);
        float spec = pow(max(dot(viewDir, reflectDir), 0.0), float(shininess));
        specular = specularStrength * spec * lightColor;
    }

    FragColor = vec4(ambient + diffuse + specular, 1.0);
}
