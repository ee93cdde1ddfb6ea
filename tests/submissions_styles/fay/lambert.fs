#version 330 core
out vec4 FragColor;

in VS_OUT {
    vec3 FragPos;
    vec3 Normal;
    vec3 CameraPos;
} fs_in;

uniform vec4 objectColor;
uniform vec4 lightColor;
uniform vec3 lightPos;
uniform float ambientStrength;
uniform float diffuseStrength;

void main()
{
    vec3 N = normalize(fs_in.Normal);
    vec3 L = normalize(lightPos - fs_in.FragPos);
    vec4 ambient = ambientStrength * objectColor;
    vec4 diffuse = diffuseStrength * max(dot(N, L), 0.0) * objectColor * lightColor;
    FragColor = vec4(ambient.rgb + diffuse.rgb, 1.0);
}
