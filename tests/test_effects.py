"""Only the effects a scene asks for: each material's program carries exactly the effects
its scene uses (checked on the defines, the expanded source and the driver's active
uniforms), a batch compiles each program it needs once and nothing else, the report lists
effects and programs per scene, and the all-effects program (bench/effects.py's baseline)
draws the same image as the minimal variants.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import SCENES, minimal_scene, scene_dict
from reference import render_reference

from batchrender import api
from batchrender.batch import run_batch
from batchrender.gl.resources import Gpu
from batchrender.meshes import MeshLibrary
from batchrender.render import SceneRenderer
from batchrender.resolve import ResolvedScene, resolve
from batchrender.scene import parse_scene

pytestmark = pytest.mark.gl

LIGHTING = {"lightPosition", "lightColor", "lightAttenuation", "normalMatrix",
            "cameraPosition", "materialAmbient", "materialDiffuse", "materialSpecular",
            "materialShininess"}
SPECULAR_INPUTS = {"materialSpecular", "materialShininess", "cameraPosition"}
RUNTIME_INPUTS = {"specularModel", "lightCount", "unlitMaterial"}


def mixed_scene(attenuation: list[float], shading: str = "fragment") -> dict[str, Any]:
    """One object per built-in shader, two lights with the given attenuation."""
    # colour channels away from 8-bit ties (0.5 · 255 = 127.5 would round either way)
    mats = {name: {"shader": name, "color": [0.8, 0.55, 0.35], "shininess": 16,
                   "shading": shading} for name in ("constant", "lambert", "phong", "blinn")}
    objects = [{"name": name, "mesh": "ball", "material": name,
                "transform": [{"translate": [2.2 * i - 3.3, 0, 0]}]}
               for i, name in enumerate(mats)]
    return minimal_scene(
        camera={"eye": [0, 1.5, 7], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60,
                "near": 0.1, "far": 100},
        lights=[{"position": [2, 3, 4], "attenuation": attenuation},
                {"position": [-3, 1, 2], "color": [0.4, 0.4, 0.6], "attenuation": attenuation}],
        materials=mats, objects=objects, render={"sizes": ["96x48"]},
    )


def programs_by_material(gpu: Any, scene: dict[str, Any],
                         all_effects: bool = False) -> dict[str, Any]:
    r = resolve(parse_scene(json.dumps(scene)), Path("scene.json"), MeshLibrary(),
                all_effects=all_effects)
    renderer = SceneRenderer(gpu, r)
    renderer.programs()
    return {it.material_name: gpu.program(it.program) for it in r.items}


# ---- each program carries only its scene's effects -----------------------------------------
@pytest.mark.parametrize("attenuated", [False, True], ids=["no-attenuation", "attenuation"])
def test_each_material_gets_only_the_effects_it_uses(gpu: Any, attenuated: bool) -> None:
    progs = programs_by_material(gpu, mixed_scene([1, 0.1, 0.02] if attenuated else [1, 0, 0]))
    const, lambert, phong, blinn = (progs[k] for k in ("constant", "lambert", "phong", "blinn"))
    # constant: its own shaders, no lighting code in the source, no lighting inputs
    assert const.spec.vertex.name == "constant.vert" and const.spec.defines == ()
    for src in const.sources:
        code = "\n".join(line.split("//")[0] for line in src.text.splitlines())
        assert "shade(" not in code and "light" not in code.lower() and "normal" not in code
        assert [f.name for f in src.files] in (["constant.vert"], ["constant.frag"])
    assert not set(const.uniforms) & LIGHTING and const.attributes[1] is None
    # lambert: lights and diffuse, no specular (and no viewer)
    assert dict(lambert.spec.defines)["SPECULAR"] == 0
    assert not set(lambert.uniforms) & SPECULAR_INPUTS
    assert {"lightPosition", "lightColor", "materialDiffuse"} <= set(lambert.uniforms)
    # phong, blinn: their own model compiled in, nothing chosen at run time
    assert dict(phong.spec.defines)["SPECULAR"] == 1 and dict(blinn.spec.defines)["SPECULAR"] == 2
    for p in (lambert, phong, blinn):
        assert dict(p.spec.defines)["LIGHTS"] == 2
        assert dict(p.spec.defines)["ATTENUATION"] == int(attenuated)
        assert ("lightAttenuation" in p.uniforms) == attenuated  # no attenuation arithmetic
        assert not set(p.uniforms) & RUNTIME_INPUTS and "ALL_EFFECTS" not in dict(
            p.spec.defines)
        assert p.uniforms["lightPosition"].array_length == 2
    for p in (phong, blinn):
        assert set(p.uniforms) >= SPECULAR_INPUTS


def test_defines_are_the_first_lines_after_version(gpu: Any) -> None:
    progs = programs_by_material(gpu, mixed_scene([1, 0, 0], shading="vertex"))
    vs, fs = progs["phong"].sources
    for src in (vs, fs):
        lines = src.text.splitlines()
        assert lines[0] == "#version 330 core"
        assert lines[1:5] == ["#define LIGHTS 2", "#define ATTENUATION 0", "#define SPECULAR 1",
                              "#define PER_VERTEX 1"]
    # per vertex: the lighting inputs are the vertex stage's; the fragment stage only
    # receives the colour
    assert "in vec3 vertexColor;" in fs.text


def test_no_lights_means_no_light_inputs(gpu: Any) -> None:
    scene = mixed_scene([1, 0, 0])
    scene["lights"] = []
    for name, p in programs_by_material(gpu, scene).items():
        assert not {"lightPosition", "lightColor", "lightAttenuation"} & set(p.uniforms), name
        if name != "constant":
            assert dict(p.spec.defines)["LIGHTS"] == 0


# ---- compiled once, only what is needed -----------------------------------------------------
def test_a_batch_compiles_each_program_it_needs_once(gpu: Any, tmp_path: Path) -> None:
    """Five scenes: three use the same phong variant (one light, no attenuation), one adds
    attenuation, one is constant-only; a material that no object uses has a broken custom
    shader, which is never compiled. A fresh Gpu on the session's context counts."""
    (tmp_path / "broken.frag").write_text("#version 330 core\nvoid main() { oops }\n")
    (tmp_path / "plain.vert").write_text(
        "#version 330 core\nlayout(location = 0) in vec3 position;\n"
        "void main() { gl_Position = vec4(position, 1.0); }\n")
    scenes = {}
    for i in range(3):  # the same variant three times, with repeated materials
        s = minimal_scene()
        s["materials"]["m2"] = dict(s["materials"]["m"], color=[1, 0, 0])
        s["objects"].append({"name": "twin", "mesh": "ball", "material": "m2",
                             "transform": [{"translate": [1.5 + i, 0, 0]}]})
        scenes[f"same{i}"] = s
    s = minimal_scene()
    s["lights"][0]["attenuation"] = [1, 0.2, 0]
    s["materials"]["unused"] = {"shader": {"vertex": "plain.vert", "fragment": "broken.frag"}}
    scenes["attenuated"] = s
    s = minimal_scene()
    s["materials"]["m"] = {"shader": "constant", "color": [0, 1, 0]}
    scenes["flat"] = s
    files = []
    for name, s in scenes.items():
        s["render"]["sizes"] = ["32x24", "24x32"]
        files.append(tmp_path / f"{name}.json")
        files[-1].write_text(json.dumps(s))
    fresh = Gpu(ctx=gpu.ctx)
    try:
        result = run_batch(files, tmp_path / "out", gpu=fresh)
        assert result.ok, [s.error for s in result.scenes]
        compiled = [c for c in fresh.compiled if "(id.frag)" not in c]  # colour passes
        assert len(compiled) == len(set(compiled)), compiled  # each once
        assert sorted(compiled) == sorted([
            "constant.vert+constant.frag",
            "lit.vert+lit.frag [LIGHTS=1 ATTENUATION=0 SPECULAR=1 PER_VERTEX=0]",
            "lit.vert+lit.frag [LIGHTS=1 ATTENUATION=1 SPECULAR=1 PER_VERTEX=0]",
        ])
        id_passes = [c for c in fresh.compiled if "(id.frag)" in c]
        assert len(id_passes) == len(set(id_passes)) <= 3  # the id pass too, once per variant
        # the report: per scene, the effects it enabled and the programs it built
        for name in scenes:
            rec = json.loads((tmp_path / "out" / name / "scene.json").read_text())
            assert set(rec["programs"]) <= set(compiled) and rec["programs"]
        flat = json.loads((tmp_path / "out" / "flat" / "scene.json").read_text())
        assert flat["programs"] == ["constant.vert+constant.frag"]
        assert flat["effects"]["shaders"] == ["constant"] and flat["effects"]["specular"] == []
        att = json.loads((tmp_path / "out" / "attenuated" / "scene.json").read_text())
        assert att["effects"]["attenuation"] is True and att["effects"]["lights"] == 1
        assert att["effects"]["specular"] == ["phong"] and att["effects"]["all_effects"] is False
        assert att["programs"] == ["lit.vert+lit.frag [LIGHTS=1 ATTENUATION=1 SPECULAR=1 "
                                   "PER_VERTEX=0]"]  # not the unused broken material's
    finally:
        fresh.release_resources()


def test_the_lecture_scenes_report_their_effects() -> None:
    r = api.load(SCENES / "lecture_3_models_and_shaders.json")
    assert r.effects.as_dict() == {
        "lights": 1, "attenuation": False, "specular": ["blinn", "phong"],
        "per_vertex": False, "custom_shaders": False,
        "shaders": ["blinn", "constant", "lambert", "phong"], "all_effects": False}
    assert [p.label for p in r.programs] == [
        "constant.vert+constant.frag",
        "lit.vert+lit.frag [LIGHTS=1 ATTENUATION=0 SPECULAR=0 PER_VERTEX=0]",
        "lit.vert+lit.frag [LIGHTS=1 ATTENUATION=0 SPECULAR=1 PER_VERTEX=0]",
        "lit.vert+lit.frag [LIGHTS=1 ATTENUATION=0 SPECULAR=2 PER_VERTEX=0]",
    ]


def test_scenes_sharing_a_program_keep_their_own_lights_and_camera(gpu: Any) -> None:
    """Two scenes need the same variant, so they share one compiled program — and its
    uniforms. Drawing A, then B, then A again must give A's image both times (A re-uploads
    its lights and camera when B was the last to use the program)."""
    a = minimal_scene()
    b = minimal_scene()
    b["camera"]["eye"] = [1.5, 0.5, 4]
    b["lights"][0]["position"] = [-3, -1, 2]
    ra, rb = (SceneRenderer(gpu, api.load(s)) for s in (a, b))
    assert ra.scene.programs == rb.scene.programs  # the same variant
    first = ra.render(64, 48, ids=True)
    first_rgb, first_ids = first.rgb.copy(), first.ids
    other = rb.render(64, 48, ids=True).rgb.copy()
    again = ra.render(64, 48, ids=True)
    assert np.abs(first_rgb.astype(int) - other.astype(int)).max() > 50  # B differs
    np.testing.assert_array_equal(again.rgb, first_rgb)
    np.testing.assert_array_equal(again.ids, first_ids)


# ---- attenuation folded on the CPU when the shader has none ---------------------------------
def test_constant_attenuation_is_folded_into_the_light_colour(gpu: Any) -> None:
    # attenuation (2, 0, 0) is att = 1/2 everywhere: the minimal program has no attenuation
    # arithmetic, so the CPU uploads lightColor / 2; a program that reads lightAttenuation
    # (the all-effects one) gets the colour as given. Both match the reference.
    scene = minimal_scene()
    scene["lights"][0].update(attenuation=[2, 0, 0], color=[1, 0.8, 0.6])
    scene["meshes"]["ball"] = {"builtin": "sphere", "bands": 64, "segments": 128}
    ref = render_reference(scene, 64, 48).to_8bit().astype(int)
    for all_effects in (False, True):
        p = programs_by_material(gpu, scene, all_effects)["m"]
        r = resolve(parse_scene(json.dumps(scene)), Path("s.json"), MeshLibrary(),
                    all_effects=all_effects)
        renderer = SceneRenderer(gpu, r)
        f = renderer.render(64, 48, ids=True)
        assert f.ids is not None
        (prog,) = [b for b in renderer.bound_programs if not b.has("objectId")]
        color = np.asarray(prog.uniforms["lightColor"].value, float).ravel()[:3]
        np.testing.assert_allclose(color, [1, 0.8, 0.6] if all_effects else [0.5, 0.4, 0.3])
        assert ("lightAttenuation" in p.uniforms) == all_effects
        on = f.ids == 0
        assert np.abs(f.rgb.astype(int)[on] - ref[on]).mean() < 0.5


# ---- the all-effects program ----------------------------------------------------------------
def render_both(gpu: Any, r_min: ResolvedScene, r_all: ResolvedScene,
                size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    a = SceneRenderer(gpu, r_min).render(*size).rgb.astype(int)
    b = SceneRenderer(gpu, r_all).render(*size).rgb.astype(int)
    return a, b


@pytest.mark.parametrize("scene", ["lecture_1_four_spheres.json", "lecture_2_wrong_side.json",
                                   "lecture_3_models_and_shaders.json", "demo_orrery.json",
                                   "mixed-attenuated", "mixed-vertex", "no-lights"])
def test_the_all_effects_program_draws_the_same_image(gpu: Any, scene: str) -> None:
    if scene.endswith(".json"):
        file = SCENES / scene
        data = parse_scene(file.read_bytes(), str(file))
    else:
        d = mixed_scene([1, 0.1, 0.02] if scene == "mixed-attenuated" else [1, 0, 0],
                        "vertex" if scene == "mixed-vertex" else "fragment")
        if scene == "no-lights":
            d["lights"] = []
        file, data = Path("mixed.json"), parse_scene(json.dumps(d))
    lib = MeshLibrary()
    r_min = resolve(data, file, lib)
    r_all = resolve(data, file, lib, all_effects=True)
    assert r_all.effects.all_effects and not r_min.effects.all_effects
    # one program for every built-in material (per shading frequency)
    frequencies = {i.material.shading for i in r_all.items}
    assert len(r_all.programs) == len(frequencies)
    for spec in r_all.programs:
        assert dict(spec.defines)["ALL_EFFECTS"] == 1 and dict(spec.defines)["LIGHTS"] == 8
        assert RUNTIME_INPUTS | {"lightAttenuation"} <= set(gpu.program(spec).uniforms)
    a, b = render_both(gpu, r_min, r_all, (128, 96))
    # the same contract evaluated by a different program: equal but for float32 ordering
    assert np.abs(a - b).max() <= 1 and (a != b).any(axis=2).mean() < 0.001


def test_shipped_scenes_use_custom_shaders_unchanged_under_all_effects(tmp_path: Path) -> None:
    # a custom shader is never replaced by the all-effects program
    d = scene_dict("lecture_1_four_spheres.json")
    (tmp_path / "a.vert").write_text("#version 330 core\nvoid main() {}\n")
    (tmp_path / "a.frag").write_text("#version 330 core\nvoid main() {}\n")
    d["materials"]["own"] = {"shader": {"vertex": "a.vert", "fragment": "a.frag"}}
    d["objects"][0]["material"] = "own"
    r = resolve(parse_scene(json.dumps(d)), tmp_path / "s.json", MeshLibrary(), all_effects=True)
    labels = [p.label for p in r.programs]
    assert labels[0] == "a.vert+a.frag" and "ALL_EFFECTS=1" in labels[1]
