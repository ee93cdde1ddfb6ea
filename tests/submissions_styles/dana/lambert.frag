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
uniform vec3 u_Color;

out vec4 o_Color;

const float AMBIENT = 0.1;

void main()
{
    vec3 N = normalize(v_Normal);
    vec3 result = AMBIENT * u_Color;  // once, not per light
    for (int i = 0; i < u_LightCount; ++i)
    {
        vec3 L = normalize(u_Lights[i].Pos - v_WorldPos);
        result += max(dot(N, L), 0.0) * u_Color * u_Lights[i].Color;
    }
    o_Color = vec4(result, 1.0);
}
