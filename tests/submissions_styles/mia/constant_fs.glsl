#version 330 core
out vec4 FragColor;

void main()
{
    FragColor = vec4(0.385, 0.647, 0.812, 1.0);
}
