#version 330 core
#define MAX_LIGHTS 4

struct Light
{
    vec3 Pos;
    vec3 Color;
};

in vec3 v_WorldPos;
in vec3 v_Normal;

uniform Light u_Lights[MAX_LIGHTS];
uniform int u_LightCount;
uniform vec3 u_CameraPos;
uniform vec3 u_Color;

out vec4 o_Color;

const float AMBIENT = 0.1;
const float SPECULAR = 0.5;
const float SHININESS = 80.0;

void main()
{
    vec3 N = normalize(v_Normal);
    vec3 V = normalize(u_CameraPos - v_WorldPos);
    vec3 result = AMBIENT * u_Color;
    for (int i = 0; i < u_LightCount; ++i)
    {
        vec3 L = normalize(u_Lights[i].Pos - v_WorldPos);
        float NdotL = dot(N, L);
        result += max(NdotL, 0.0) * u_Color * u_Lights[i].Color;
        if (NdotL > 0.0)
        {
            vec3 H = normalize(L + V);
            result += SPECULAR * pow(max(dot(N, H), 0.0), SHININESS) * u_Lights[i].Color;
        }
    }
    o_Color = vec4(result, 1.0);
}
