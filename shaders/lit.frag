#version 330 core
// Lit materials: the lighting contract per fragment, or the interpolated PER_VERTEX colour.

#if PER_VERTEX
in vec3 vertexColor;
#else
#include "lighting.glsl"
in vec3 worldPosition;
in vec3 worldNormal;
#endif

layout(location = 0) out vec4 fragColor;
// the check's pixel spots: which body this fragment is of, beside the colour (the colour
// pass's second attachment when the frame is measured; unused otherwise)
layout(location = 1) out int fragBody;
uniform int batchrenderBody;

void main() {
    fragBody = batchrenderBody;
#if PER_VERTEX
    fragColor = vec4(vertexColor, 1.0);
#else
    float len = length(worldNormal);  // interpolated normals are shorter than 1: renormalise
    vec3 N = len > 0.0 ? worldNormal / len : vec3(0.0, 0.0, 1.0);
    fragColor = vec4(shade(worldPosition, N), 1.0);
#endif
}
