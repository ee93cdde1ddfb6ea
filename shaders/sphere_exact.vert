#version 330 core
// The analytic sphere (meshes: {"builtin": "sphere", "exact": true}): the bound — the unit
// cube's 12 triangles around the unit sphere — drawn as lit.vert draws a mesh; the fragment
// shader (sphere_exact.frag) intersects the eye ray with the unit sphere in object space.

layout(location = 0) in vec3 position;

uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
uniform vec3 cameraPosition;  // the eye in the uploaded coordinates (0 in float64 mode)

out vec3 objectPosition;  // the bound's point in object space (affine: interpolates exactly)
flat out vec3 objectEye;  // the eye in object space: the ray's origin

void main() {
    objectPosition = position;
    // A^-1 (eye - t), the subtraction first; the same for every vertex of the draw
    objectEye = inverse(mat3(modelMatrix)) * (cameraPosition - modelMatrix[3].xyz);
    gl_Position = projectionMatrix * viewMatrix * (modelMatrix * vec4(position, 1.0));
}
