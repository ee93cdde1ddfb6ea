#version 330 core
// Beleuchtung im Kameraraum (View-Space) – Position, Normale und Licht für den Fragment-Shader
layout(location = 0) in vec3 vertexPosition;
layout(location = 1) in vec3 vertexNormal;

uniform mat4 MVP;
uniform mat4 model;
uniform mat4 view;
uniform vec3 lightPos;  // in Weltkoordinaten

out vec3 posView;
out vec3 normalView;
out vec3 lightView;

void main() {
    mat4 modelView = view * model;
    posView = vec3(modelView * vec4(vertexPosition, 1.0));
    // Normalenmatrix: transponierte Inverse, sonst verzerrt eine ungleichmäßige Skalierung die Normalen
    normalView = mat3(transpose(inverse(modelView))) * vertexNormal;
    lightView = vec3(view * vec4(lightPos, 1.0));
    gl_Position = MVP * vec4(vertexPosition, 1.0);
}
