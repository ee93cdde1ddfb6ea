#version 330 core
// Constant: the colour, unlit.

uniform vec3 materialColor;

out vec4 fragColor;

void main() {
    fragColor = vec4(materialColor, 1.0);
}
