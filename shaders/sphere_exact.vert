#version 330 core
// The analytic sphere (meshes: {"builtin": "sphere", "exact": true}): the bound — the unit
// cube's 12 triangles around the unit sphere — drawn as lit.vert draws a mesh; the fragment
// shader (sphere_exact.frag) intersects the eye ray with the unit sphere in object space.
// What is the same for every fragment of the draw is computed here, once per vertex.

layout(location = 0) in vec3 position;

uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
uniform vec3 cameraPosition;  // the eye in the uploaded coordinates (0 in float64 mode)

// the bound's point in object space, homogeneous: interpolateAtSample on llvmpipe (Mesa
// 22.3) does not normalise its perspective weights, so the fragment shader divides by w
out vec4 objectPosition;
flat out vec3 objectEye;  // the eye in object space: the ray's origin
flat out float eyeC;  // |objectEye|² - 1, as (|o| - 1)(|o| + 1): the quadratic's c
flat out vec4 clipZ;  // rows z and w of projection · view · model: a hit's clip depth
flat out vec4 clipW;
// The rasterised bound cut to the octagon around the sphere's outline on screen (its
// tangents in 4 directions, widened by a margin): fragments outside it could not hit
out float gl_ClipDistance[8];

const float MARGIN = 0.01;  // in NDC units, plus 1e-3 of the outline's extent

void main() {
    objectPosition = vec4(position, 1.0);
    // A^-1 (eye - t), the subtraction first; the same for every vertex of the draw
    objectEye = inverse(mat3(modelMatrix)) * (cameraPosition - modelMatrix[3].xyz);
    float ol = length(objectEye);
    eyeC = (ol - 1.0) * (ol + 1.0);
    mat4 mvp = projectionMatrix * viewMatrix * modelMatrix;
    clipZ = vec4(mvp[0][2], mvp[1][2], mvp[2][2], mvp[3][2]);
    clipW = vec4(mvp[0][3], mvp[1][3], mvp[2][3], mvp[3][3]);
    gl_Position = projectionMatrix * viewMatrix * (modelMatrix * vec4(position, 1.0));  // as lit.vert

    // The outline is an ellipse when the whole bound lies beyond the near plane (so the eye
    // is outside): its dual conic is the unit sphere's dual quadric diag(1, 1, 1, -1) carried
    // to clip space (mvp Q* mvpᵀ), rows and columns x, y, w. Elsewhere nothing is cut.
    bool zeroToOne = projectionMatrix[2][2] > 0.0;  // reversed Z: near -> 1 (see the .frag)
    bool beyondNear = true;
    for (int i = 0; i < 8; ++i) {
        vec4 c = vec4((i & 1) != 0 ? 1.0 : -1.0, (i & 2) != 0 ? 1.0 : -1.0,
                      (i & 4) != 0 ? 1.0 : -1.0, 1.0);
        float z = dot(clipZ, c), w = dot(clipW, c);
        beyondNear = beyondNear && w > 0.0 && (zeroToOne ? z < w : z > -w);
    }
    vec4 rx = vec4(mvp[0][0], mvp[1][0], mvp[2][0], mvp[3][0]);
    vec4 ry = vec4(mvp[0][1], mvp[1][1], mvp[2][1], mvp[3][1]);
    vec4 rw = clipW;
    float cxx = dot(rx.xyz, rx.xyz) - rx.w * rx.w, cyy = dot(ry.xyz, ry.xyz) - ry.w * ry.w;
    float cxy = dot(rx.xyz, ry.xyz) - rx.w * ry.w, cww = dot(rw.xyz, rw.xyz) - rw.w * rw.w;
    float cxw = dot(rx.xyz, rw.xyz) - rx.w * rw.w, cyw = dot(ry.xyz, rw.xyz) - ry.w * rw.w;
    const float h = 0.70710678;
    vec2 dirs[4] = vec2[4](vec2(1.0, 0.0), vec2(0.0, 1.0), vec2(h, h), vec2(h, -h));
    for (int k = 0; k < 4; ++k) {
        // the outline's extent along u = a x + b y (NDC): the roots of
        // cww u² - 2 (a cxw + b cyw) u + (a² cxx + 2 a b cxy + b² cyy) = 0
        vec2 ab = dirs[k];
        float A = cww, B = ab.x * cxw + ab.y * cyw;
        float C = ab.x * ab.x * cxx + 2.0 * ab.x * ab.y * cxy + ab.y * ab.y * cyy;
        float disc = B * B - A * C;
        float lo = -1e30, hi = 1e30;  // nothing cut
        if (beyondNear && A < 0.0 && disc > 0.0) {
            float r = sqrt(disc);
            float u0 = (B + r) / A, u1 = (B - r) / A;
            float m = MARGIN + 1e-3 * abs(u1 - u0);
            lo = min(u0, u1) - m;
            hi = max(u0, u1) + m;
        }
        float u = dot(ab, gl_Position.xy);  // u · w
        gl_ClipDistance[2 * k] = lo > -1e30 ? u - lo * gl_Position.w : 1.0;
        gl_ClipDistance[2 * k + 1] = hi < 1e30 ? hi * gl_Position.w - u : 1.0;
    }
}
