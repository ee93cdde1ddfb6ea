#version 330 core
// The course's vertex shader: world-space position and normal to the fragment shader.

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;

uniform mat4 modelMatrix;
uniform mat4 viewMatrix;

// the template's projection: glm::perspective(radians(60), 4 / 3, 0.1, 100)
mat4 perspective(float fovy, float aspect, float near, float far) {
    float f = 1.0 / tan(fovy / 2.0);
    return mat4(f / aspect, 0.0, 0.0, 0.0,
                0.0, f, 0.0, 0.0,
                0.0, 0.0, (far + near) / (near - far), -1.0,
                0.0, 0.0, 2.0 * far * near / (near - far), 0.0);
}

out vec3 worldPosition;
out vec3 worldNormal;

void main() {
    vec4 world = modelMatrix * vec4(position, 1.0);
    worldPosition = world.xyz;
    // the normal matrix, computed here as in the lecture
    worldNormal = transpose(inverse(mat3(modelMatrix))) * normal;
    gl_Position = perspective(radians(60.0), 4.0 / 3.0, 0.1, 100.0) * viewMatrix * world;
}
