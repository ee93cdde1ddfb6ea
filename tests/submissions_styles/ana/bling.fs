#version 330 core
out vec4 FragColor;

in vec3 Normal;
in vec3 FragPos;

uniform vec3 lightPos;
uniform vec3 viewPos;

void main()
{
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 lightColor = vec3(1.0, 1.0, 1.0);

    vec3 ambient = vec3(0.1);

    vec3 norm = normalize(Normal);
    vec3 lightDir = normalize(lightPos - FragPos);
    float diff = max(dot(norm, lightDir), 0.0);
    vec3 diffuse = diff * lightColor * objectColor;

    // blinn: halfway vector instead of the reflected one
    float specularStrength = 0.5;
    vec3 specular = vec3(0.0);
    if (dot(norm, lightDir) > 0.0)
    {
        vec3 viewDir = normalize(viewPos - FragPos);
        vec3 halfwayDir = normalize(lightDir + viewDir);
        float spec = pow(max(dot(norm, halfwayDir), 0.0), 64);
        specular = specularStrength * spec * lightColor;
    }

    FragColor = vec4(ambient + diffuse + specular, 1.0);
}
