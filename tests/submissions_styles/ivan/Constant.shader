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

void main()
{
    o_Color = vec4(0.385, 0.647, 0.812, 1.0);
}
