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
uniform float specularStrength;
uniform float shininess;

void main()
{
    vec3 N = normalize(fs_in.Normal);
    vec3 L = normalize(lightPos - fs_in.FragPos);
    vec3 V = normalize(fs_in.CameraPos - fs_in.FragPos);
    float NdotL = dot(N, L);

    vec4 ambient = ambientStrength * objectColor;
    vec4 diffuse = diffuseStrength * max(NdotL, 0.0) * objectColor * lightColor;

    // Halbvektor statt Reflexion; N·L > 0 wie bei Phong
    vec4 specular = vec4(0.0);
    if (NdotL > 0.0)
    {
        vec3 H = normalize(L + V);
        specular = specularStrength * pow(max(dot(N, H), 0.0), shininess) * lightColor;
    }

    FragColor = vec4(ambient.rgb + diffuse.rgb + specular.rgb, 1.0);
}
