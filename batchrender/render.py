"""Frames: one resolved scene drawn at one size on a :class:`~batchrender.gl.resources.Gpu`.

Per scene, a :class:`Camera` holds the float64 view; per size it computes the projection
from that frame's aspect and notifies its subscribers — one :class:`_Binding` per program
the scene uses — which re-upload their camera uniforms once, not per draw. Per draw only the
object's matrices and material change.

Precision (``render.precision``): ``float64`` composes everything relative to the eye on
the CPU (the world shifted so the eye is the origin: rotation-free, so lighting in "world"
space is unchanged, and a body 1e5 units out keeps its float32 precision); ``float32``
uploads model and view as a naive GL program would.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import moderngl
import numpy as np
from numpy.typing import NDArray

from . import transforms as tf
from .capture import Capture, CapturedDraw
from .errors import LimitExceeded
from .gl.binding import MV, MVP, VP
from .gl.programs import Program
from .gl.resources import Gpu, f32, i32
from .glsl import ProgramSpec
from .resolve import SPECULAR, DrawItem, ResolvedScene
from .sizes import frame_bytes_too_big, side_too_big, size_text, supersampled_too_big


@dataclass
class Frame:
    """A rendered frame. ``image : (H, W, 4 | 3) uint8``, top row first — RGBA, or RGB when
    rendered with ``rgb=True``; :attr:`rgba` and :attr:`rgb` view it. It is a view of the
    context's readback buffer, which every renderer on that Gpu shares: copy it before the
    next render on it if you keep it. ``ids : (H, W) int32`` node index per pixel, -1 for
    the background (its own array), or None when not asked for.

    ``capture``: the colour pass's own clip positions and viewports, when asked for (what
    :class:`batchrender.frame_check.FrameChecker` measures)."""

    width: int
    height: int
    image: NDArray[np.uint8]
    ids: NDArray[np.int32] | None
    draw_ms: float
    readback_ms: float
    samples: int  #: MSAA samples actually used
    supersample: int
    notes: list[str] = field(default_factory=list)
    capture: Capture | None = None

    @property
    def rgba(self) -> NDArray[np.uint8]:
        """``(H, W, 4)``: the frame with its alpha (not there when rendered ``rgb=True``)."""
        if self.image.shape[2] != 4:
            raise ValueError("this frame was read back as RGB (render(..., rgb=True))")
        return self.image

    @rgba.setter
    def rgba(self, value: NDArray[np.uint8]) -> None:
        self.image = value

    @property
    def rgb(self) -> NDArray[np.uint8]:
        """``(H, W, 3)``, a view."""
        return self.image[..., :3]


class Camera:
    """The scene's camera at the current frame size; notifies subscribers on every resize.

    Matrices: ``view : (4, 4) float64`` world → view (rotation only in float64 mode, whose
    world is eye-relative), ``projection : (4, 4) float64`` from ``fov_y`` and the frame's
    aspect — never from the scene; with ``reversed_z`` its depth row maps near → 1 and
    far → 0 (:func:`~batchrender.transforms.perspective_reversed_z`, same x and y).
    """

    def __init__(self, scene: ResolvedScene, reversed_z: bool = False) -> None:
        cam = scene.scene.camera
        self.fov_y, self.near, self.far = cam.fov_y, cam.near, cam.far
        self._perspective = tf.perspective_reversed_z if reversed_z else tf.perspective
        self.relative = scene.scene.render.precision == "float64"
        self.eye = tf.vec3(cam.eye)
        #: world-space origin of the uploaded coordinates: the eye, or 0 in float32 mode
        self.origin = self.eye if self.relative else np.zeros(3)
        view = scene.view.copy()
        if self.relative:
            view = view @ tf.translate(self.eye)  # = R: the eye-relative world's view
            view[:3, 3] = 0.0  # exactly zero (no rounding residue)
        self.view = view
        self.projection = tf.identity()
        self.aspect = 0.0
        self._subscribers: list[Callable[[Camera], None]] = []

    def subscribe(self, callback: Callable[[Camera], None]) -> None:
        self._subscribers.append(callback)
        if self.aspect:
            callback(self)

    def set_frame(self, width: int, height: int) -> None:
        """glViewport follows the frame; so does the perspective's aspect."""
        aspect = width / height
        if aspect == self.aspect:
            return
        self.aspect = aspect
        self.projection = self._perspective(self.fov_y, aspect, self.near, self.far)
        for cb in self._subscribers:
            cb(self)


class _Binding:
    """A program as one scene uses it: the scene's lights, and the camera on every
    notification. Programs are shared by every scene that needs the same variant, so the
    uniforms a program holds may be another scene's: :meth:`claim`, before each draw,
    re-uploads this scene's when the program's last uploader (``Program.owner``) was not
    this binding — once per switch, not per draw."""

    def __init__(self, program: Program, scene: ResolvedScene, camera: Camera) -> None:
        self.program = program
        self.camera = camera
        self._vp = tf.identity()  #: projection · view, float64 (for a shader's combined matrix)
        p = program
        origin = camera.origin
        lights = scene.scene.lights
        self._lights: list[tuple[str, bytes]] = [("lightCount", i32(len(lights)))]
        if lights:
            # a program without attenuation arithmetic (ATTENUATION 0, or a shader that does
            # not read lightAttenuation) in a scene whose lights all have (c, 0, 0): fold
            # att = 1/c into the colour
            fold = not p.has("lightAttenuation") and not any(li.attenuated for li in lights)
            colors = [np.asarray(li.color) / (li.attenuation[0] if fold else 1.0)
                      for li in lights]
            self._lights += [
                ("lightPosition", f32([np.asarray(li.position) - origin for li in lights])),
                ("lightColor", f32(colors)),
                ("lightAttenuation", f32([li.attenuation for li in lights])),
            ]
        self._upload_lights()
        camera.subscribe(self.on_camera)

    def _upload_lights(self) -> None:
        for name, data in self._lights:
            self.program.set(name, data)
        self.program.owner = self

    def on_camera(self, camera: Camera) -> None:
        if self.program.owner is not self:
            self._upload_lights()
        p = self.program
        p.set("viewMatrix", tf.to_gl(camera.view))
        p.set("projectionMatrix", tf.to_gl(camera.projection))
        p.set("cameraPosition", f32(camera.eye - camera.origin))
        if p.per_camera or p.per_draw:  # a combined matrix: the same float64 matrices' product
            self._vp = camera.projection @ camera.view
            p.set(VP, _product_to_gl(self._vp))

    def draw(self, d: _Draw) -> Program:
        """The program, holding this scene's lights and camera and ``d``'s model (and the
        products of a shader that takes them combined), ready to draw."""
        p = self.claim()
        p.set("modelMatrix", d.model)
        p.set("normalMatrix", d.normal)
        if p.per_draw:
            p.set(MVP, _product_to_gl(self._vp @ d.world))
            p.set(MV, _product_to_gl(self.camera.view @ d.world))
        return p

    def claim(self) -> Program:
        """The program, holding this scene's lights and camera (re-uploaded if needed)."""
        if self.program.owner is not self:
            self.on_camera(self.camera)
        return self.program


@dataclass(frozen=True)
class _Draw:
    item: DrawItem
    model: bytes  #: modelMatrix as uploaded (eye-relative in float64 mode)
    normal: bytes  #: normalMatrix (float64 or float32 inverse, per precision)
    material: tuple[tuple[str, bytes], ...]
    world: tf.Mat4  #: the float64 model matrix ``model`` is made of (for MVP and MV)
    #: an analytic sphere whose bound lies wholly beyond the near plane: its back faces are
    #: culled (every ray meets a front face first; llvmpipe shades discarded fragments too)
    cull_back: bool = False
    exact: bool = False  #: an analytic sphere (its clip distances are enabled for it)


def _product_to_gl(m: tf.Mat4) -> bytes:
    """A combined matrix → float32 column-major bytes; its entries clipped to float32's
    range (each factor fits, their product may not)."""
    return tf.to_gl(np.clip(m, -tf.FLOAT32_MAX, tf.FLOAT32_MAX))


def _draws(scene: ResolvedScene, camera: Camera) -> list[_Draw]:
    out = []
    relative = camera.relative
    for it in scene.items:
        if relative:
            model = tf.translate(-camera.origin) @ it.world  # float64: eye-relative world
            normal = it.normal
        else:  # what a float32 GL program computes: float32 model, float32 inverse
            model = it.world
            normal = _float32_normal(it.world)
        m = it.material
        mat = (
            ("materialColor", f32(m.color)),
            ("materialAmbient", f32(m.ambient)),
            ("materialDiffuse", f32(m.diffuse)),
            ("materialSpecular", f32(m.specular)),
            ("materialShininess", f32(m.shininess)),
            # the all-effects program chooses these at run time (minimal ones compile them in)
            ("specularModel", i32(SPECULAR.get(str(m.shader), 0))),
            ("unlitMaterial", i32(int(m.shader == "constant"))),
        )
        exact = it.program.exact_sphere
        cull = exact and _beyond_near(it.world, scene.view, camera.near)
        out.append(_Draw(it, tf.to_gl(model), tf.to_gl(tf.normal_for_gl(normal)), mat, model,
                         cull, exact))
    return out


def _beyond_near(world: tf.Mat4, view: tf.Mat4, near: float) -> bool:
    """Whether all 8 corners of the unit cube under ``world`` lie beyond the near plane
    (float64, in the world's own coordinates), with a relative margin of 1e-6."""
    corners = np.array([[x, y, z, 1.0] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    depth = -(view @ world @ corners.T)[2]
    return bool((depth > near * (1.0 + 1e-6)).all())


def _float32_normal(world: tf.Mat4) -> tf.Mat3:
    """inverse(mat3(model)) transposed, in float32 as a naive program computes it; where
    float32 cannot represent it (a tiny scale rounds to a singular float32 matrix), the
    float64 one — the naive mode emulates float32 rounding, not failures."""
    m3 = world[:3, :3].astype(np.float32)
    with np.errstate(all="ignore"):
        try:
            inv = np.linalg.inv(m3).T.astype(np.float64)
        except np.linalg.LinAlgError:
            inv = np.full((3, 3), np.nan)
    return inv if np.isfinite(inv).all() else tf.normal_matrix(world)


class SceneRenderer:
    """Draws one resolved scene at any number of sizes on one :class:`Gpu`."""

    def __init__(self, gpu: Gpu, scene: ResolvedScene) -> None:
        self.gpu = gpu
        self.scene = scene
        self.camera = Camera(scene, gpu.reversed_z)
        self._draws = _draws(scene, self.camera)
        self._bindings: dict[tuple[ProgramSpec, str], _Binding] = {}
        r = scene.scene.render
        self.background = (*r.background, 1.0)
        self.samples = min(r.msaa, gpu.info.max_samples) if r.msaa > 1 else 0
        self.supersample = r.supersample
        if len(scene.node_names) >= 1 << 16:  # the id pass writes node + 1 into 16 bits
            raise LimitExceeded(f"{len(scene.node_names)} nodes; the id pass holds at most "
                                f"{(1 << 16) - 1}")
        gpu.register(self)  # what it uses stays on the context (Gpu.trim) until close()

    def programs(self) -> None:
        """Compile (or fetch) every program this scene needs; raises the first ShaderError."""
        self.gpu.activate()
        for d in self._draws:
            self._binding(d.item.program, "")

    @property
    def bound_programs(self) -> list[Program]:
        """The programs set up for this scene so far (colour and id passes), for checks."""
        return [b.program for b in self._bindings.values()]

    @property
    def mesh_keys(self) -> set[str]:
        """The meshes this scene draws (keys of the context's vertex buffers)."""
        return {d.item.mesh.key for d in self._draws}

    def close(self) -> None:
        """Done with this scene: the shared programs forget it (their ``owner``), so nothing
        on the context keeps the scene alive. The renderer must not be used afterwards."""
        for b in self._bindings.values():
            if b.program.owner is b:
                b.program.owner = None
        self._bindings.clear()
        self._draws = []
        self.gpu.unregister(self)

    def _binding(self, spec: ProgramSpec, override: str) -> _Binding:
        key = (spec, override)
        b = self._bindings.get(key)
        if b is None:
            b = self._bindings[key] = _Binding(self.gpu.program(spec, override or None),
                                               self.scene, self.camera)
        return b

    def check_size(self, width: int, height: int) -> None:
        """Refuse (:class:`LimitExceeded`) a frame larger than the context allows (a side
        above ``GL_MAX_RENDERBUFFER_SIZE`` / ``GL_MAX_VIEWPORT_DIMS``) or, after
        supersampling, more than ``MAX_PIXELS`` pixels."""
        k = self.supersample
        why = (side_too_big(width, height, k, self.gpu.info.max_size)
               or supersampled_too_big(width, height, k)
               or frame_bytes_too_big(width, height, k, self.samples))
        if why:  # named by the scene's size it is, else the size came from --size
            sizes = self.scene.scene.render.sizes
            size = size_text(width, height)
            at = f"render.sizes[{sizes.index(size)}]" if size in sizes else "--size"
            raise LimitExceeded(f"{self.scene.file}: {at}: {why}")

    def render(self, width: int, height: int, *, ids: bool = False, rgb: bool = False,
               capture: bool = False, spots: bool = True) -> Frame:
        """Draw and read back. The colour comes from an RGBA8 target (MSAA resolved and
        supersampling box-filtered as the scene asks), read back as RGBA, or as RGB with
        ``rgb`` (what a PNG needs: llvmpipe's RGB readback plus packing its rows costs less
        than packing RGB out of RGBA, docs/performance.md); ``ids`` adds the object-id pass
        as ``Frame.ids``; ``capture``: the colour pass's own ``gl_Position`` of every vertex
        and the viewport of every draw, as ``Frame.capture`` (None where the context has no
        transform feedback), with each pixel's body id from those same draws unless
        ``spots`` is False (``Capture.ids``: the pixel spot checks)."""
        self.check_size(width, height)
        self.gpu.activate()
        k = self.supersample
        t0 = time.perf_counter()
        rgba_gl, cap = self._color_pass(width * k, height * k, capture=capture, spots=spots)
        t1 = time.perf_counter()
        rgba = self._readback_color(rgba_gl, width * k, height * k, 3 if rgb else 4)
        if k > 1:
            rgba = _box_down(rgba, k)
        t2 = time.perf_counter()
        id_map = None
        if ids:  # top row first, -1 for the background: its own array
            id_map = self._id_pass(width, height)[::-1].astype(np.int32)
            id_map -= 1
        return Frame(width, height, rgba, id_map, (t1 - t0) * 1e3, (t2 - t1) * 1e3,
                     self.samples, k, capture=cap)

    def render_float(self, width: int, height: int) -> NDArray[np.float32]:
        """The colour pass into an RGBA float32 target, without 8-bit rounding, MSAA or
        supersampling: ``(H, W, 4) float32``, top row first — what the shaders wrote, so a
        NaN or infinity an 8-bit store would hide shows (tests, benchmarks)."""
        self.check_size(width, height)
        samples, self.samples = self.samples, 0
        try:
            fbo, _ = self._color_pass(width, height, "float")
        finally:
            self.samples = samples
        buf = np.empty((height, width, 4), dtype=np.float32)
        fbo.read_into(buf, components=4, dtype="f4", alignment=1)
        out: NDArray[np.float32] = buf[::-1].copy()
        return out

    def _color_pass(self, w: int, h: int, kind: str = "color", *, capture: bool = False,
                    spots: bool = True) -> tuple[moderngl.Framebuffer, Capture | None]:
        gpu, ctx = self.gpu, self.gpu.ctx
        feedback = gpu.feedback if capture else None
        # measured: each fragment's body id beside its colour, in the same draws (the
        # check's pixel spots); where a sample lies (asked before the pass binds its target)
        bodies = (feedback is not None and spots and kind == "color"
                  and gpu.can_resolve_bodies)
        positions = gpu.sample_positions_cached(self.samples) if bodies and self.samples else ()
        fbo = gpu.framebuffer("checked" if bodies else kind, w, h, self.samples)
        self.camera.set_frame(w, h)
        gpu.begin_pass(fbo, self.background)
        if bodies:
            gpu.clear_bodies(fbo)
        ctx.viewport = (0, 0, w, h)
        ctx.disable(moderngl.CULL_FACE)
        budget = gpu.MAX_CAPTURE_BYTES // 16  # vertices
        total = sum(len(d.item.mesh.vertices) for d in self._draws)
        buf = gpu.capture_buffer(16 * min(total, budget)) if feedback is not None else None
        draws: list[CapturedDraw] = []
        skipped: list[int] = []
        first = 0
        for d in self._draws:
            p = self._binding(d.item.program, "").draw(d)
            for name, data in d.material:
                p.set(name, data)
            if bodies:
                p.set("batchrenderBody", i32(d.item.index))
            p.flush()
            vao = gpu.vertex_array(d.item.mesh, p)
            n = len(d.item.mesh.vertices)
            _cull(ctx, d)
            if feedback is None or buf is None or first + n > budget:
                vao.render(moderngl.TRIANGLES)
                if feedback is not None:
                    skipped.append(d.item.index)
            else:
                viewport = feedback.draw(p.glo, vao, n, buf, 16 * first)
                draws.append(CapturedDraw(d.item.index, first, n, viewport))
                first += n
            _uncull(ctx, d)
        cap = None
        if buf is not None:
            # nothing captured (no body, or all beyond the budget): mapping 0 bytes fails
            data = buf.read(16 * first) if first else b""
            clip = np.frombuffer(data, np.float32).reshape(-1, 4)
            ids = None
            if bodies:
                src = gpu.resolve_bodies(fbo) if self.samples else fbo
                ids = gpu.scratch("bodies", (h, w), np.int32)
                src.read_into(ids, components=1, attachment=0 if self.samples else 1,
                              dtype="i4", alignment=1)
            cap = Capture(clip, tuple(draws), w, h, tuple(skipped), ids, positions,
                          gpu.reversed_z)
        if self.samples:
            resolved = gpu.framebuffer(kind, w, h, 0)
            gpu.resolve(resolved, fbo)
            fbo = resolved
        ctx.finish()
        return fbo, cap

    def _readback_color(self, fbo: moderngl.Framebuffer, w: int, h: int,
                        channels: int = 4) -> NDArray[np.uint8]:
        # llvmpipe reads RGBA8 straight out, RGB through a conversion; the buffer is the
        # context's, reused per size
        buf = self.gpu.scratch("rgba" if channels == 4 else "rgb", (h, w, channels), np.uint8)
        fbo.read_into(buf, components=channels, alignment=1)
        out: NDArray[np.uint8] = buf[::-1]
        return out  # GL reads bottom row first; the image is top row first (a view)

    def _id_pass(self, w: int, h: int) -> NDArray[np.uint16]:
        """The id pass into a 16-bit unsigned integer target (node + 1, 0 for none), read
        back as it is — bottom row first, half the bytes of a float target, and no
        float → int conversion."""
        gpu, ctx = self.gpu, self.gpu.ctx
        fbo = gpu.framebuffer("id", w, h)
        self.camera.set_frame(w, h)
        gpu.begin_pass(fbo, (0.0, 0.0, 0.0, 0.0))
        ctx.viewport = (0, 0, w, h)
        for d in self._draws:
            p = self._binding(d.item.program, "id.frag").draw(d)
            p.set("objectId", i32(d.item.index + 1))
            p.flush()
            _cull(ctx, d)
            gpu.vertex_array(d.item.mesh, p).render(moderngl.TRIANGLES)
            _uncull(ctx, d)
        buf: NDArray[np.uint16] = gpu.scratch("id", (h, w), np.uint16)
        fbo.read_into(buf, components=1, dtype="u2", alignment=1)
        return buf


#: GL_CLIP_DISTANCE0..7: the analytic sphere's vertex shader cuts its bound to the octagon
#: around its outline (sphere_exact.vert); only its draws enable them
_CLIP_DISTANCES = tuple(0x3000 + i for i in range(8))


def _cull(ctx: moderngl.Context, d: _Draw) -> None:
    """An analytic sphere's draw state: its clip distances on, and back faces culled when
    it asks (a mirroring world flips the winding)."""
    if d.exact:
        for e in _CLIP_DISTANCES:
            ctx.enable_direct(e)
    if d.cull_back:
        ctx.front_face = "cw" if d.item.mirrored else "ccw"
        ctx.enable(moderngl.CULL_FACE)


def _uncull(ctx: moderngl.Context, d: _Draw) -> None:
    """Back to every draw's state: no clip distances, no culling, counter-clockwise."""
    if d.exact:
        for e in _CLIP_DISTANCES:
            ctx.disable_direct(e)
    if d.cull_back:
        ctx.disable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"


def _box_down(img: NDArray[np.uint8], k: int) -> NDArray[np.uint8]:
    """(k·H, k·W, C) → (H, W, C): the mean of each k × k block, rounded to nearest."""
    h, w, c = img.shape[0] // k, img.shape[1] // k, img.shape[2]
    acc = np.zeros((h, w, c), np.uint16)  # k ≤ 4: at most 16 · 255, fits
    for dy in range(k):  # k² strided adds: faster than a reshape-and-sum over 2 axes
        for dx in range(k):
            acc += img[dy::k, dx::k]
    acc += (k * k) // 2  # round half up
    acc //= k * k
    out: NDArray[np.uint8] = acc.astype(np.uint8)
    return out
