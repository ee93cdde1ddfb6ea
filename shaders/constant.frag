#version 330 core
// Constant material: the colour, unlit.

uniform vec3 materialColor;

layout(location = 0) out vec4 fragColor;
// the check's pixel spots: which body this fragment is of, beside the colour (the colour
// pass's second attachment when the frame is measured; unused otherwise)
layout(location = 1) out int fragBody;
uniform int batchrenderBody;

void main() {
    fragColor = vec4(materialColor, 1.0);
    fragBody = batchrenderBody;
}
