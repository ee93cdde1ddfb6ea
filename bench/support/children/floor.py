"""The floor: the leanest moderngl program that draws the benchmark's frames and writes them.

    python bench/support/children/floor.py --out DIR [--encoder zlib-ng|fpng] [--level L]
        --size WxH ... DRAWLIST.npz...

A child program of ``bench.throughput``, which starts it once per round and times the whole
process.

One program per shading mode (constant, Lambert, Phong, Blinn) and light count, compiled
with them as constants (so no per-fragment branch on the mode, a loop of known length, the
attenuation only when a light has a linear or quadratic term — a constant term is folded
into the light's colour), one vertex buffer per mesh, framebuffers and readback buffers
reused per size, an MSAA resolve of the colour alone (``glBlitNamedFramebuffer``: the
depth, which moderngl's ``copy_framebuffer`` resolves too, is never read), RGB read back
straight into a numpy buffer — top row first, because the projection flips y (so no flip
and no RGBA→RGB copy) — and zlib-ng at batchrender's default level (2; ``--level``) or fpng, written
with a plain ``open().write()``. It imports only moderngl, numpy and the encoder (not
batchrender): the draw lists come from ``bench.support.workload.export_drawlist``.

Prints one JSON line: frames, summed ms per phase, and the wall-clock time (ns) at which the
first PNG was written.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import time
from pathlib import Path
from typing import Any

import moderngl
import numpy as np

VERTEX = """
#version 330 core
layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
uniform mat4 model;
uniform mat3 normal_matrix;
uniform mat4 view_projection;
out vec3 v_world;
out vec3 v_normal;
void main() {
    vec4 world = model * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_normal = normal_matrix * in_normal;
    gl_Position = view_projection * world;
}
"""

FRAGMENT = """
#version 330 core
// MODE: 0 constant, 1 Lambert, 2 Phong, 3 Blinn; LIGHTS: how many; ATTENUATION: 0 or 1
in vec3 v_world;
in vec3 v_normal;
uniform vec3 color;
uniform float ambient, diffuse, specular, shininess;
uniform vec3 eye;
uniform vec3 light_position[LIGHTS];
uniform vec3 light_color[LIGHTS];
uniform vec3 light_attenuation[LIGHTS];
out vec4 frag;
void main() {
#if MODE == 0
    frag = vec4(color, 1.0);
#else
    vec3 n = normalize(v_normal);
    vec3 v = normalize(eye - v_world);
    vec3 c = ambient * color;
    for (int i = 0; i < LIGHTS; ++i) {
        vec3 d = light_position[i] - v_world;
        float dist = length(d);
        vec3 l = d / dist;
#if ATTENUATION
        vec3 k = light_attenuation[i];
        float att = 1.0 / (k.x + k.y * dist + k.z * dist * dist);
#else
        float att = 1.0;  // the constant term is folded into light_color
#endif
        float nl = dot(n, l);
        if (nl <= 0.0) continue;
        c += diffuse * nl * color * light_color[i] * att;
#if MODE >= 2
#if MODE == 2
        float s = max(dot(reflect(-l, n), v), 0.0);
#else
        float s = max(dot(n, normalize(l + v)), 0.0);
#endif
        c += specular * pow(s, shininess) * light_color[i] * att;
#endif
    }
    frag = vec4(clamp(c, 0.0, 1.0), 1.0);
#endif
}
"""


def variant(source: str, **defines: int) -> str:
    """``source`` with ``#define``s after its ``#version`` line."""
    head, _, rest = source.strip().partition("\n")
    return "\n".join([head, *(f"#define {k} {v}" for k, v in defines.items()), rest])


def perspective_flipped(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective with y negated: row 0 of the framebuffer is the image's top row."""
    f = 1.0 / math.tan(math.radians(fov_y) / 2)
    return np.array([[f / aspect, 0, 0, 0],
                     [0, -f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]], dtype=np.float64)


def gl_bytes(m: np.ndarray) -> bytes:
    return np.asarray(m, dtype=np.float32).T.tobytes()  # GL reads column-major


class Encoder:
    """PNG bytes from a contiguous (H, W, 3) top-first image."""

    def __init__(self, name: str, level: int) -> None:
        self.name, self.level = name, level
        self._rows: dict[tuple[int, int], np.ndarray] = {}
        if name == "fpng":
            import fpng

            self._fpng = fpng
        else:
            from zlib_ng import zlib_ng

            self._z = zlib_ng

    def __call__(self, img: np.ndarray) -> bytes:
        if self.name == "fpng":
            return bytes(self._fpng.from_ndarray(img))
        h, w, _ = img.shape
        rows = self._rows.get((h, w))
        if rows is None:  # filter byte 0 per row, set once; pixels copied in per frame
            rows = self._rows[(h, w)] = np.zeros((h, 1 + 3 * w), dtype=np.uint8)
        rows[:, 1:] = img.reshape(h, 3 * w)
        z = self._z
        def chunk(kind: bytes, data: bytes) -> bytes:
            return struct.pack(">I", len(data)) + kind + data + struct.pack(
                ">I", z.crc32(data, z.crc32(kind)))
        return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", z.compress(rows, self.level)) + chunk(b"IEND", b""))


class ColorResolve:
    """``glBlitNamedFramebuffer`` of the colour alone (GL 4.5), through EGL."""

    def __init__(self) -> None:
        import ctypes

        get = ctypes.CDLL("libEGL.so.1").eglGetProcAddress
        get.restype, get.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
        u, i = ctypes.c_uint, ctypes.c_int
        self.blit = ctypes.CFUNCTYPE(None, u, u, i, i, i, i, i, i, i, i, u, u)(
            get(b"glBlitNamedFramebuffer"))

    def __call__(self, dst: moderngl.Framebuffer, src: moderngl.Framebuffer) -> None:
        w, h = src.size
        self.blit(src.glo, dst.glo, 0, 0, w, h, 0, 0, w, h, 0x4000, 0x2600)  # colour, nearest


class Floor:
    def __init__(self, encoder: str, level: int) -> None:
        self.ctx = moderngl.create_context(standalone=True, backend="egl")
        self.programs: dict[tuple[int, int, int], moderngl.Program] = {}
        self.vbos: dict[int, moderngl.Buffer] = {}
        self.resolve = ColorResolve()
        self.encode = Encoder(encoder, level)
        self.fbos: dict[tuple[int, int, int], moderngl.Framebuffer] = {}
        self.buffers: dict[tuple[int, int], np.ndarray] = {}
        self.t = {"draw": 0.0, "readback": 0.0, "encode": 0.0, "write": 0.0}
        self.frames = 0
        self.first_png_ns: int | None = None

    def fbo(self, w: int, h: int, samples: int) -> moderngl.Framebuffer:
        key = (w, h, samples)
        if key not in self.fbos:
            self.fbos[key] = self.ctx.framebuffer(
                [self.ctx.renderbuffer((w, h), 4, samples=samples)],
                self.ctx.depth_renderbuffer((w, h), samples=samples))
        return self.fbos[key]

    def program(self, mode: int, lights: int, attenuation: int) -> moderngl.Program:
        key = (mode, lights, attenuation)
        if key not in self.programs:
            self.programs[key] = self.ctx.program(
                vertex_shader=VERTEX, fragment_shader=variant(
                    FRAGMENT, MODE=mode, LIGHTS=max(lights, 1), ATTENUATION=attenuation))
        return self.programs[key]

    def load(self, path: Path) -> dict[str, Any]:
        z = np.load(path)
        meta = json.loads(str(z["meta"]))
        lights = meta["lights"]
        attenuated = int(any(li["attenuation"][1] or li["attenuation"][2] for li in lights))
        vbos = [self.ctx.buffer(z[k].tobytes()) for k in sorted(
            (k for k in z.files if k.startswith("mesh")), key=lambda k: int(k[4:]))]
        draws = []  # (program, vertex array) per item; one VAO per (mesh, program)
        vaos: dict[tuple[int, int], moderngl.VertexArray] = {}
        for it in meta["items"]:
            prog = self.program(it["mode"], len(lights), attenuated)
            key = (it["mesh"], id(prog))
            if key not in vaos:
                names = ["in_position", "in_normal"] if "in_normal" in prog else ["in_position"]
                fmt = "3f 3f" if len(names) == 2 else "3f 12x"
                vaos[key] = self.ctx.vertex_array(prog, [(vbos[it["mesh"]], fmt, *names)])
            draws.append((prog, vaos[key]))
        colors = [np.asarray(li["color"]) / (1.0 if attenuated else li["attenuation"][0])
                  for li in lights]
        meta.update(draws=draws, world=z["world"], normal=z["normal"], view=z["view"],
                    light_colors=colors)
        return meta

    @staticmethod
    def set(p: moderngl.Program, name: str, data: bytes) -> None:
        if name in p:  # the compiler drops what a variant does not use
            p[name].write(data)

    def render(self, sc: dict[str, Any], w: int, h: int, out: Path) -> None:
        ctx, put = self.ctx, self.set
        samples = min(int(sc["msaa"]), ctx.max_samples) if sc["msaa"] > 1 else 0
        t0 = time.perf_counter()
        fbo = self.fbo(w, h, samples)
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        ctx.enable(moderngl.DEPTH_TEST)
        fbo.clear(*sc["background"], 1.0, depth=1.0)
        cam = sc["camera"]
        vp = gl_bytes(perspective_flipped(cam["fov_y"], w / h, cam["near"], cam["far"])
                      @ sc["view"])
        lights = sc["lights"]
        scene = [("view_projection", vp), ("eye", np.asarray(cam["eye"], np.float32).tobytes())]
        for name, values in (("light_position", [li["position"] for li in lights]),
                             ("light_color", sc["light_colors"]),
                             ("light_attenuation", [li["attenuation"] for li in lights])):
            scene.append((name, np.asarray(values, np.float32).tobytes()))
        for p in {id(p): p for p, _ in sc["draws"]}.values():  # once per program and frame
            for name, data in scene:
                put(p, name, data)
        for i, (it, (p, vao)) in enumerate(zip(sc["items"], sc["draws"], strict=True)):
            put(p, "model", gl_bytes(sc["world"][i]))
            put(p, "normal_matrix", gl_bytes(sc["normal"][i]))
            put(p, "color", np.asarray(it["color"], np.float32).tobytes())
            for k in ("ambient", "diffuse", "specular", "shininess"):
                put(p, k, np.float32(it[k]).tobytes())
            vao.render(moderngl.TRIANGLES)
        if samples:
            resolved = self.fbo(w, h, 0)
            self.resolve(resolved, fbo)
            fbo = resolved
        ctx.finish()
        t1 = time.perf_counter()
        buf = self.buffers.get((w, h))
        if buf is None:
            buf = self.buffers[(w, h)] = np.empty((h, w, 3), dtype=np.uint8)
        fbo.read_into(buf, components=3, alignment=1)
        t2 = time.perf_counter()
        png = self.encode(buf)
        t3 = time.perf_counter()
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(png)
        t4 = time.perf_counter()
        if self.first_png_ns is None:
            self.first_png_ns = time.time_ns()
        for k, a, b in (("draw", t0, t1), ("readback", t1, t2), ("encode", t2, t3),
                        ("write", t3, t4)):
            self.t[k] += (b - a) * 1e3
        self.frames += 1


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("drawlists", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--size", action="append", required=True)
    ap.add_argument("--encoder", default="zlib-ng", choices=("zlib-ng", "fpng"))
    ap.add_argument("--level", type=int, default=2, help="zlib-ng's level (default 2)")
    a = ap.parse_args()
    floor = Floor(a.encoder, a.level)
    sizes = [tuple(int(v) for v in s.split("x")) for s in a.size]
    for path in a.drawlists:
        sc = floor.load(path)
        for w, h in sizes:
            floor.render(sc, w, h, a.out / sc["name"] / f"{w}x{h}.png")
    print(json.dumps({"frames": floor.frames, "ms": floor.t, "first_png_ns": floor.first_png_ns,
                      "renderer": floor.ctx.info["GL_RENDERER"]}))


if __name__ == "__main__":
    main()
