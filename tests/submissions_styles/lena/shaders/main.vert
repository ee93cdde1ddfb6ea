#version 330 core
layout (location = 0) in vec3 aPos;
layout (location = 1) in vec3 aNormal;

uniform mat4 model;
uniform mat4 view;
uniform vec3 lightPos;

// glm::perspective(glm::radians(60.0f), 800.0f / 600.0f, 0.1f, 100.0f), column by column
const mat4 projection = mat4(
    1.2990381, 0.0,       0.0,        0.0,
    0.0,       1.7320508, 0.0,        0.0,
    0.0,       0.0,      -1.0020020, -1.0,
    0.0,       0.0,      -0.2002002,  0.0);

// lighting in view space: the camera is at the origin
out vec3 vPos;
out vec3 vNormal;
out vec3 vLight;

void main()
{
    mat4 modelView = view * model;
    vec4 p = modelView * vec4(aPos, 1.0);
    vPos = p.xyz;
    vNormal = mat3(transpose(inverse(modelView))) * aNormal;
    vLight = vec3(view * vec4(lightPos, 1.0));
    gl_Position = projection * p;
}
