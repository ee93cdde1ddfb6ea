#version 330 core

layout(location = 0) in vec3 a_Pos;
layout(location = 1) in vec3 a_Normal;

uniform mat4 model_matrix;
uniform mat4 view_matrix;
uniform mat4 projection_matrix;

out vec3 v_position;
out vec3 v_normal;

void main() {
    vec4 world = model_matrix * vec4(a_Pos, 1.0);
    v_position = world.xyz;
    v_normal = transpose(inverse(mat3(model_matrix))) * a_Normal;
    gl_Position = projection_matrix * view_matrix * world;
}
