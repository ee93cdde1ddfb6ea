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
uniform float ambientStrength;
uniform float diffuseStrength;

void main()
{
    vec3 norm = normalize(Normal);
    vec3 lightDir = normalize(lightPos - FragPos);
    vec3 ambient = ambientStrength * objectColor;
    vec3 diffuse = diffuseStrength * max(dot(norm, lightDir), 0.0) * objectColor * lightColor;
    FragColor = vec4(ambient + diffuse, 1.0);
}
