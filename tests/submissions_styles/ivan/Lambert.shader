#type vertex
#version 330 core
layout(location = 0) in vec3 a_Pos;
layout(location = 1) in vec3 a_Normal;

uniform mat4 u_Model;
uniform mat4 u_ViewProj;

out vec3 v_Position;
out vec3 v_Normal;

void main()
{
    v_Position = vec3(u_Model * vec4(a_Pos, 1.0));
    v_Normal = mat3(transpose(inverse(u_Model))) * a_Normal;
    gl_Position = u_ViewProj * vec4(v_Position, 1.0);
}

#type fragment
#version 330 core
layout(location = 0) out vec4 o_Color;

struct PointLight
{
    vec3 Pos;
    vec3 Color;
};

in vec3 v_Position;
in vec3 v_Normal;

uniform PointLight u_Lights[8];
uniform int u_LightCount;

void main()
{
    vec4 albedo = vec4(0.385, 0.647, 0.812, 1.0);
    vec3 normal = normalize(v_Normal);

    vec4 color = vec4(0.1, 0.1, 0.1, 1.0);  // ambient
    for (int i = 0; i < u_LightCount; i++)
    {
        vec3 lightDir = normalize(u_Lights[i].Pos - v_Position);
        float diff = max(dot(normal, lightDir), 0.0);
        color += diff * albedo * vec4(u_Lights[i].Color, 1.0);
    }
    o_Color = vec4(color.rgb, 1.0);
}
