#version 330 core
// konstante Farbe, keine Beleuchtung
out vec4 color;

void main() {
    color = vec4(0.385, 0.647, 0.812, 1.0);
}
