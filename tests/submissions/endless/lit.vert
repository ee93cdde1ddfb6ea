#version 330 core
// The course's vertex shader: world-space position and normal to the fragment shader.

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;

uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectMatrix;

out vec3 worldPosition;
out vec3 worldNormal;

void main() {
    vec4 world = modelMatrix * vec4(position, 1.0);
    worldPosition = world.xyz;
    // the normal matrix, computed here as in the lecture
    worldNormal = transpose(inverse(mat3(modelMatrix))) * normal;
    gl_Position = projectMatrix * viewMatrix * world;
}
