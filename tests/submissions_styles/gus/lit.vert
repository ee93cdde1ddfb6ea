#version 330 core

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;

uniform mat4 uModelMatrix;
uniform mat4 uViewMatrix;
uniform mat4 uProjectionMatrix;

out vec3 fragPosition;
out vec3 fragNormal;

void main() {
    vec4 worldPosition = uModelMatrix * vec4(inPosition, 1.0);
    fragPosition = worldPosition.xyz;
    fragNormal = transpose(inverse(mat3(uModelMatrix))) * inNormal;
    gl_Position = uProjectionMatrix * uViewMatrix * worldPosition;
}
