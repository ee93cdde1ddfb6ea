#version 330 core
// Lit materials (lambert, phong, blinn): world-space position and normal to the fragment
// shader, or, with PER_VERTEX, the whole lighting contract evaluated here (Gouraud).

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;

uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
uniform mat3 normalMatrix;  // transpose(inverse(mat3(modelMatrix))), float64 on the CPU

#if PER_VERTEX
#include "lighting.glsl"
out vec3 vertexColor;
#else
out vec3 worldPosition;
out vec3 worldNormal;
#endif

void main() {
    vec4 world = modelMatrix * vec4(position, 1.0);
    vec3 n = normalMatrix * normal;  // never modelMatrix: that skews normals under scaling
#if PER_VERTEX
    float len = length(n);
    vertexColor = shade(world.xyz, len > 0.0 ? n / len : vec3(0.0, 0.0, 1.0));
#else
    worldPosition = world.xyz;
    worldNormal = n;
#endif
    gl_Position = projectionMatrix * viewMatrix * world;
}
