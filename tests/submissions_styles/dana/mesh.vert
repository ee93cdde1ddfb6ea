#version 330 core

layout(location = 0) in vec3 a_Pos;
layout(location = 1) in vec3 a_Normal;

uniform mat4 u_Model;
uniform mat4 u_ViewProj;

out vec3 v_WorldPos;
out vec3 v_Normal;

void main()
{
    vec4 worldPos = u_Model * vec4(a_Pos, 1.0);
    v_WorldPos = worldPos.xyz;
    v_Normal = transpose(inverse(mat3(u_Model))) * a_Normal;
    gl_Position = u_ViewProj * worldPos;
}
