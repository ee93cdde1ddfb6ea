#version 330 core
out vec4 FragColor;

in vec3 worldPos;
in vec3 worldNormal;

uniform mat4 view;
uniform vec3 lightPos;

void main()
{
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 cameraPos = inverse(view)[3].xyz;

    vec3 N = normalize(worldNormal);
    vec3 L = normalize(lightPos - worldPos);
    vec3 V = normalize(cameraPos - worldPos);
    float NdotL = dot(N, L);

    vec3 diffuse = max(NdotL, 0.0) * objectColor;
    vec3 specular = vec3(0.0);
    if (NdotL > 0.0)
    {
        vec3 R = reflect(-L, N);
        specular = vec3(0.5 * pow(max(dot(R, V), 0.0), 32.0));
    }
    FragColor = vec4(diffuse + specular, 1.0);
}
