#version 330 core
// The analytic sphere: the eye ray through this fragment of the bound intersected with the
// unit sphere in object space (any affine transform: non-uniform and mirrored scales too);
// a miss is discarded; the nearest hit between the near and far planes is kept (the eye
// inside the sphere: the far hit); the exact normal is normalMatrix · hit; gl_FragDepth is
// the hit's depth in either depth mode; shaded per fragment by lighting.glsl.
// Defines: those of lit.frag's per-fragment variants (LIGHTS, ATTENUATION, SPECULAR, or
// ALL_EFFECTS), or CONSTANT 1 (the colour, unlit), or EXACT_ID 1 (the id pass: objectId).

#ifndef CONSTANT
#define CONSTANT 0
#endif
#ifndef EXACT_ID
#define EXACT_ID 0
#endif

#if EXACT_ID
uniform uint objectId;
out uint fragId;
#elif CONSTANT
uniform vec3 materialColor;
out vec4 fragColor;
#else
#include "lighting.glsl"
out vec4 fragColor;
#endif

uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
uniform mat3 normalMatrix;

in vec3 objectPosition;
flat in vec3 objectEye;

// Within the clip volume's depth: [-w, w] for the standard projection, [0, w] for reversed
// Z with clip control [0, 1] (its projection maps near -> 1, so its [2][2] entry is > 0).
bool inDepth(vec4 clip, bool zeroToOne) {
    return clip.w > 0.0 && clip.z <= clip.w && clip.z >= (zeroToOne ? 0.0 : -clip.w);
}

void main() {
    vec3 o = objectEye;
    vec3 d = objectPosition - o;  // the ray o + t d; t = 1 at the bound
    float a = dot(d, d);
    float b = dot(o, d);  // half the usual b
    vec3 perp = o - (b / a) * d;  // the ray's point closest to the centre
    float r2 = dot(perp, perp);
    if (r2 > 1.0) discard;
    // roots without cancellation (as tests/reference.py): disc / a = (1 - r)(1 + r)
    float r = sqrt(r2);
    float sq = sqrt(a * max((1.0 - r) * (1.0 + r), 0.0));
    float q = -(b + (b >= 0.0 ? sq : -sq));
    float ol = length(o);
    float c = (ol - 1.0) * (ol + 1.0);
    float t0 = q != 0.0 ? q / a : 0.0;
    float t1 = q != 0.0 ? c / q : 0.0;
    bool zeroToOne = projectionMatrix[2][2] > 0.0;
    vec3 hit = o + min(t0, t1) * d;
    vec4 world = modelMatrix * vec4(hit, 1.0);
    vec4 clip = projectionMatrix * (viewMatrix * world);
    if (!inDepth(clip, zeroToOne)) {  // the near hit is cut off: the far one (eye inside)
        hit = o + max(t0, t1) * d;
        world = modelMatrix * vec4(hit, 1.0);
        clip = projectionMatrix * (viewMatrix * world);
        if (!inDepth(clip, zeroToOne)) discard;
    }
    float z = clip.z / clip.w;
    gl_FragDepth = zeroToOne ? z : 0.5 * z + 0.5;
#if EXACT_ID
    fragId = objectId;
#elif CONSTANT
    fragColor = vec4(materialColor, 1.0);
#else
    vec3 n = normalMatrix * hit;
    float len = length(n);
    fragColor = vec4(shade(world.xyz, len > 0.0 ? n / len : vec3(0.0, 0.0, 1.0)), 1.0);
#endif
}
