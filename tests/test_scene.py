"""Scene format v1: what loads, and the exact message (file, JSON path, expectation) for
what does not. Nothing here needs GL or mesh files."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import SCENES, minimal_scene, scene_dict
from pydantic import ValidationError

from batchrender.errors import SceneError
from batchrender.scene import (
    MAX_DEPTH,
    MAX_LIGHTS,
    MAX_NODES,
    MAX_SIZES,
    SHADER_NAMES,
    Scene,
    json_schema,
    load_scene,
    parse_scene,
    validate_scene,
)

SHIPPED = sorted(SCENES.glob("*.json"))
Mutate = Callable[[dict[str, Any]], None]


def obj(**kw: Any) -> dict[str, Any]:
    """The minimal scene's object with some keys replaced (``None`` deletes a key)."""
    o: dict[str, Any] = {"name": "ball", "mesh": "ball", "material": "m"}
    o.update(kw)
    return {k: v for k, v in o.items() if v is not None}


def nested(levels: int) -> dict[str, Any]:
    """A chain of ``levels`` objects, each the only child of the one before."""
    node: dict[str, Any] = {"name": f"n{levels - 1}"}
    for i in reversed(range(levels - 1)):
        node = {"name": f"n{i}", "children": [node]}
    return node


def error_of(data: dict[str, Any]) -> str:
    with pytest.raises(SceneError) as e:
        validate_scene(data, "x.json")
    assert e.value.file == "x.json"
    return str(e.value)


# ---- what loads -----------------------------------------------------------------------------
def test_shipped_lecture_scene_loads() -> None:
    scene = load_scene(SCENES / "lecture_1_four_spheres.json")
    assert [o.name for o in scene.objects] == ["east", "west", "north", "south"]
    assert scene.camera.eye == (0.0, 11.5, 0.0) and scene.camera.up == (0.0, 0.0, -1.0)
    assert scene.render.size_tuples == [(640, 480), (1920, 1080), (1080, 1920), (800, 800)]
    assert scene.materials["phong40"].shininess == 40.0
    assert scene.schema_ == "../docs/scene.schema.json"


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_scene_loads(path: Path) -> None:
    scene = load_scene(path)
    assert len(list(scene.walk())) >= len(scene.objects) >= 1


def test_minimal_scene_defaults() -> None:
    scene = validate_scene(minimal_scene())
    m = scene.materials["m"]
    assert (m.ambient, m.diffuse, m.specular, m.shading) == (0.1, 1.0, 1.0, "fragment")
    assert scene.lights[0].attenuation == (1.0, 0.0, 0.0) and not scene.lights[0].attenuated
    assert scene.render.msaa == 0 and scene.render.supersample == 1
    assert scene.render.precision == "float64"


def test_schema_key_is_accepted() -> None:
    scene = validate_scene(minimal_scene(**{"$schema": "https://example.org/scene.json"}))
    assert scene.schema_ == "https://example.org/scene.json"
    assert error_of(minimal_scene(**{"$schema": 5})) == "x.json: $schema: expected a string, got 5"


def test_walk_gives_json_paths_and_depths() -> None:
    d = minimal_scene(objects=[obj(children=[{"name": "a", "children": [{"name": "b"}]}]),
                               {"name": "c"}])
    walked = [(p, n.name, depth) for p, n, depth in validate_scene(d).walk()]
    assert walked == [("objects[0]", "ball", 0), ("objects[0].children[0]", "a", 1),
                      ("objects[0].children[0].children[0]", "b", 2), ("objects[1]", "c", 0)]


def test_limits_are_inclusive() -> None:
    """Exactly at each limit still loads (the refusals below are one past it)."""
    lights = [{"position": [0, 0, i]} for i in range(MAX_LIGHTS)]
    sizes = [f"{i + 1}x1" for i in range(MAX_SIZES)] + ["16384x16"]
    sizes.pop(0)
    d = minimal_scene(lights=lights, render={"sizes": sizes},
                      objects=[nested(MAX_DEPTH)] + [{"name": f"o{i}"}
                                                      for i in range(MAX_NODES - MAX_DEPTH)])
    scene = validate_scene(d)
    assert len(list(scene.walk())) == MAX_NODES
    assert len(scene.render.sizes) == MAX_SIZES


def test_models_are_frozen() -> None:
    scene = validate_scene(minimal_scene())
    with pytest.raises(ValidationError, match="frozen"):
        scene.camera.fov_y = 10.0  # type: ignore[misc]
    with pytest.raises(ValidationError, match="frozen"):
        scene.version = 1  # type: ignore[misc]
    with pytest.raises(ValidationError, match="frozen"):
        scene.objects[0].name = "other"  # type: ignore[misc]
    assert scene.camera.fov_y == 60.0


# ---- every refusal: its exact message -------------------------------------------------------
def _set(*path: str | int, value: Any) -> Mutate:
    def mutate(d: dict[str, Any]) -> None:
        node: Any = d
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = value
    return mutate


def _objects(*objs: dict[str, Any]) -> Mutate:
    return _set("objects", value=list(objs))


def _step(step: Any) -> Mutate:
    return _objects(obj(transform=[{"translate": [1, 0, 0]}, step]))


def _material(**m: Any) -> Mutate:
    return _set("materials", "m", value=m)


def _mesh(spec: Any) -> Mutate:
    return _set("meshes", "ball", value=spec)


def _camera(**kw: Any) -> Mutate:
    def mutate(d: dict[str, Any]) -> None:
        d["camera"].update(kw)
    return mutate


CASES: list[tuple[str, Mutate, str]] = [
    # transforms
    ("zero-scale", _step({"scale": 0}),
     "objects[0].transform[1].scale: must be non-zero (a zero scale is singular)"),
    ("zero-scale-axis", _step({"scale": [1, 0.0, 2]}),
     "objects[0].transform[1].scale: must be non-zero (a zero scale is singular)"),
    ("scale-not-number", _step({"scale": "big"}),
     "objects[0].transform[1].scale: expected a number or [sx, sy, sz]"),
    ("scale-item-not-number", _step({"scale": [1, "a", 1]}),
     'objects[0].transform[1].scale[1]: expected a number, got "a"'),
    ("scale-huge", _step({"scale": 1e7}),
     "objects[0].transform[1].scale: must be ≤ 1000000.0, got 10000000.0"),
    ("step-two-keys", _step({"translate": [1, 0, 0], "scale": 2}),
     'objects[0].transform[1]: expected an object with exactly one key: '
     '"translate", "rotate", "scale" or "matrix"'),
    ("step-typo", _step({"translat": [1, 0, 0]}),
     'objects[0].transform[1]: expected an object with exactly one key: '
     '"translate", "rotate", "scale" or "matrix"'),
    ("rotate-zero-axis", _step({"rotate": {"angle": 30, "axis": [0, 0, 0]}}),
     "objects[0].transform[1].rotate.axis: rotation axis must be a non-zero vector"),
    ("rotate-key-typo", _step({"rotate": {"angel": 30, "axis": [0, 0, 1]}}),
     "objects[0].transform[1].rotate: unknown key 'angel' (did you mean 'angle'?); "
     "expected keys: angle, axis"),
    ("rotate-angle-string", _step({"rotate": {"angle": "x", "axis": [0, 0, 1]}}),
     'objects[0].transform[1].rotate.angle: expected a number, got "x"'),
    ("matrix-not-affine",
     _step({"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}),
     "objects[0].transform[1].matrix: the last row must be [0, 0, 0, 1] (an affine matrix)"),
    ("matrix-three-rows", _step({"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}),
     "objects[0].transform[1].matrix: expected 4 rows, got 3"),
    ("translate-1e308", _step({"translate": [0, 1e308, 0]}),
     "objects[0].transform[1].translate[1]: must be ≤ 1000000000.0, got 1e+308"),
    ("translate-too-long", _step({"translate": [0, 1, 0, 1]}),
     "objects[0].transform[1].translate: expected at most 3 item(s), got 4"),
    ("nested-child-zero-scale",
     _objects(obj(children=[{"name": "moon", "transform": [{"scale": [1, 1, 0]}]}])),
     "objects[0].children[0].transform[0].scale: must be non-zero (a zero scale is singular)"),
    # objects and references
    ("unknown-mesh", _objects(obj(mesh="bal")),
     "objects[0].mesh: unknown mesh 'bal' (did you mean 'ball'?); defined: ball"),
    ("unknown-material", _objects(obj(material="metal")),
     "objects[0].material: unknown material 'metal'; defined: m"),
    ("unknown-material-no-materials", lambda d: (d.update(materials={}), None)[1],
     "objects[0].material: unknown material 'm'; defined: none"),
    ("duplicate-name", _objects(obj(), obj(mesh=None, material=None)),
     "objects[1].name: duplicate name 'ball' (also objects[0])"),
    ("duplicate-name-nested", _objects(obj(children=[{"name": "ball"}])),
     "objects[0].children[0].name: duplicate name 'ball' (also objects[0])"),
    ("mesh-without-material", _objects(obj(material=None)),
     "objects[0]: an object with a mesh needs a material"),
    ("material-without-mesh", _objects(obj(mesh=None)),
     "objects[0]: a material without a mesh draws nothing"),
    ("object-key-typo", _objects(obj(childern=[])),
     "objects[0]: unknown key 'childern' (did you mean 'children'?); "
     "expected keys: children, material, mesh, name, transform"),
    ("object-key-unknown", _objects(obj(colour=[1, 0, 0])),
     "objects[0]: unknown key 'colour'; expected keys: children, material, mesh, name, "
     "transform"),
    ("top-key-typo", lambda d: d.update(camara={}),
     "unknown key 'camara' (did you mean 'camera'?); expected keys: $schema, camera, lights, "
     "materials, meshes, objects, render, version"),
    ("no-objects", _set("objects", value=[]), "objects: expected at least 1 item(s), got 0"),
    ("version-2", _set("version", value=2), "version: expected 1, got 2"),
    ("version-missing", lambda d: d.pop("version"), "version: missing (required)"),
    # absurd counts
    ("9-lights", _set("lights", value=[{"position": [0, 0, i]} for i in range(9)]),
     "lights: expected at most 8 item(s), got 9"),
    ("10001-objects", _set("objects", value=[{"name": f"o{i}"} for i in range(10001)]),
     "objects: expected at most 10000 item(s), got 10001"),
    ("10001-objects-in-tree",
     _objects(*[{"name": f"k{i}", "children": [{"name": f"g{i}.{j}"} for j in range(999)]}
                for i in range(10)], {"name": "last"}),
     "objects: at most 10000 objects in the whole tree"),
    ("nesting-33", _objects(nested(MAX_DEPTH + 1)),
     "objects[0]" + ".children[0]" * MAX_DEPTH + ": objects nest at most 32 deep"),
    ("33-sizes", _set("render", value={"sizes": [f"{i + 1}x1" for i in range(33)]}),
     "render.sizes: expected at most 32 item(s), got 33"),
    ("size-16385", _set("render", value={"sizes": ["640x480", "16385x10"]}),
     "render.sizes[1]: 16385x10: each side must be at most 16384"),
    ("size-too-many-pixels", _set("render", value={"sizes": ["16384x16384"]}),
     "render.sizes[0]: 16384x16384: at most 67108864 pixels a frame"),
    ("size-syntax", _set("render", value={"sizes": ["640*480"]}),
     "render.sizes[0]: expected WIDTHxHEIGHT such as 640x480, got '640*480'"),
    ("size-zero", _set("render", value={"sizes": ["0x480"]}),
     "render.sizes[0]: expected WIDTHxHEIGHT such as 640x480, got '0x480'"),
    ("size-number", _set("render", value={"sizes": [640]}),
     'render.sizes[0]: expected a string such as "640x480"'),
    ("size-twice", _set("render", value={"sizes": ["64x48", "64x48"]}),
     "render.sizes: each size may appear once"),
    ("no-sizes", _set("render", value={"sizes": []}),
     "render.sizes: expected at least 1 item(s), got 0"),
    ("supersample-8", _set("render", value={"supersample": 8}),
     "render.supersample: must be ≤ 4, got 8"),
    # camera
    ("eye-equals-target", _camera(target=[0, 0, 5]),
     "camera: eye and target must differ (there is no view direction)"),
    ("far-equals-near", _camera(near=1, far=1),
     "camera: far (1.0) must be greater than near (1.0)"),
    ("far-below-near", _camera(near=1, far=0.5),
     "camera: far (0.5) must be greater than near (1.0)"),
    ("near-zero", _camera(near=0), "camera.near: must be > 0.0, got 0"),
    ("fov-0", _camera(fov_y=0), "camera.fov_y: must be ≥ 0.001, got 0"),
    ("fov-180", _camera(fov_y=180), "camera.fov_y: must be < 180.0, got 180"),
    ("fov-string", _camera(fov_y="wide"), 'camera.fov_y: expected a number, got "wide"'),
    ("up-zero", _camera(up=[0, 0, 0]), "camera: up must be a non-zero vector"),
    ("eye-too-short", _camera(eye=[0, 0]), "camera.eye: expected 3 numbers, got 2"),
    ("camera-missing", lambda d: d.pop("camera"), "camera: missing (required)"),
    # lights
    ("light-spot", _set("lights", value=[{"type": "spot", "position": [0, 0, 0]}]),
     "lights[0].type: expected 'point', got \"spot\""),
    ("attenuation-zero",
     _set("lights", value=[{"position": [0, 0, 0], "attenuation": [0, 0, 0]}]),
     "lights[0].attenuation: at least one of (c, l, q) must be > 0"),
    ("light-color-negative", _set("lights", value=[{"position": [0, 0, 0], "color": [1, -1, 1]}]),
     "lights[0].color[1]: must be ≥ 0.0, got -1"),
    # materials and shaders
    ("shader-typo", _material(shader="phogn"),
     "materials.m.shader: expected 'constant', 'lambert', 'phong' or 'blinn', got \"phogn\""),
    ("shader-number", _material(shader=5),
     'materials.m.shader: expected "constant", "lambert", "phong", "blinn" or '
     '{"vertex": "x.vert", "fragment": "x.frag"}'),
    ("shader-list", _material(shader=["a.vert", "a.frag"]),
     'materials.m.shader: expected "constant", "lambert", "phong", "blinn" or '
     '{"vertex": "x.vert", "fragment": "x.frag"}'),
    ("shader-missing", _material(color=[1, 1, 1]), "materials.m.shader: missing (required)"),
    ("custom-shader-no-fragment", _material(shader={"vertex": "a.vert"}),
     "materials.m.shader.fragment: missing (required)"),
    ("custom-shader-extra-key",
     _material(shader={"vertex": "a.vert", "fragment": "a.frag", "geometry": "a.geom"}),
     "materials.m.shader: unknown key 'geometry'; expected keys: fragment, vertex"),
    ("custom-shader-key-named-like-tag",
     _material(shader={"vertex": "a.vert", "fragment": "a.frag", "custom": 1}),
     "materials.m.shader: unknown key 'custom'; expected keys: fragment, vertex"),
    ("custom-shader-absolute", _material(shader={"vertex": "/etc/a.vert", "fragment": "a.frag"}),
     "materials.m.shader.vertex: must be relative to the scene's folder, not absolute"),
    ("custom-shader-dotdot",
     _material(shader={"vertex": "a.vert", "fragment": "shaders/../../a.frag"}),
     "materials.m.shader.fragment: must stay inside the scene's folder (no '..')"),
    ("custom-shader-backslash",
     _material(shader={"vertex": "sub\\a.vert", "fragment": "a.frag"}),
     "materials.m.shader.vertex: use forward slashes"),
    ("color-above-1", _material(shader="phong", color=[2, 0, 0]),
     "materials.m.color[0]: must be ≤ 1.0, got 2"),
    ("shininess-negative", _material(shader="phong", shininess=-1),
     "materials.m.shininess: must be ≥ 0.0, got -1"),
    ("shading-unknown", _material(shader="phong", shading="pixel"),
     "materials.m.shading: expected 'fragment' or 'vertex', got \"pixel\""),
    ("material-key-typo", _material(shader="phong", shinyness=3),
     "materials.m: unknown key 'shinyness' (did you mean 'shininess'?); expected keys: "
     "ambient, color, diffuse, shader, shading, shininess, specular"),
    ("material-bad-name", lambda d: d["materials"].update({"m a": {"shader": "phong"}}),
     "materials.m a: expected a name of letters, digits, '_', '.', '-' (at most 64), "
     'got "m a"'),
    # mesh specs
    ("mesh-builtin-and-file", _mesh({"builtin": "sphere", "file": "a.obj"}),
     'meshes.ball: expected {"builtin": "sphere" | "plane" | "cube"} or {"file": "..."}'),
    ("mesh-neither", _mesh({"bands": 8}),
     'meshes.ball: expected {"builtin": "sphere" | "plane" | "cube"} or {"file": "..."}'),
    ("mesh-string", _mesh("sphere"),
     'meshes.ball: expected {"builtin": "sphere" | "plane" | "cube"} or {"file": "..."}'),
    ("mesh-builtin-torus", _mesh({"builtin": "torus"}),
     "meshes.ball.builtin: expected 'sphere', 'plane' or 'cube', got \"torus\""),
    ("mesh-bands-1", _mesh({"builtin": "sphere", "bands": 1}),
     "meshes.ball.bands: must be ≥ 2, got 1"),
    ("mesh-segments-float", _mesh({"builtin": "sphere", "segments": 3.5}),
     "meshes.ball.segments: expected an integer, got 3.5"),
    ("mesh-builtin-key-typo", _mesh({"builtin": "sphere", "segmets": 8}),
     "meshes.ball: unknown key 'segmets' (did you mean 'segments'?); "
     "expected keys: bands, builtin, decimals, exact, segments"),
    ("mesh-file-decimals-0", _mesh({"file": "a.obj", "decimals": 0}),
     "meshes.ball.decimals: must be ≥ 1, got 0"),
    ("mesh-file-key-typo", _mesh({"file": "a.obj", "decimal": 3}),
     "meshes.ball: unknown key 'decimal' (did you mean 'decimals'?); "
     "expected keys: decimals, file"),
    ("mesh-file-number", _mesh({"file": 3}), "meshes.ball.file: expected a string, got 3"),
    ("mesh-file-absolute", _mesh({"file": "/home/me/a.obj"}),
     "meshes.ball.file: must be relative to the scene's folder, not absolute"),
    ("mesh-file-drive", _mesh({"file": "C:/models/a.obj"}),
     "meshes.ball.file: must be relative to the scene's folder, not absolute"),
    ("mesh-file-dotdot", _mesh({"file": "../shared/models/sphere.h"}),
     "meshes.ball.file: must stay inside the scene's folder (no '..')"),
    ("mesh-file-empty", _mesh({"file": ""}),
     "meshes.ball.file: must be a non-empty relative path"),
    ("mesh-file-lone-surrogate", _mesh({"file": "a\ud800b.obj"}),  # JSON can say "\ud800"
     "meshes.ball.file: must be valid Unicode (it holds a lone surrogate, such as \\ud800, "
     "which names no file)"),
    ("shader-file-lone-surrogate", _material(shader={"vertex": "a.vert", "fragment": "\udfff"}),
     "materials.m.shader.fragment: must be valid Unicode (it holds a lone surrogate, such as "
     "\\ud800, which names no file)"),
    ("mesh-named-like-tag", lambda d: d["meshes"].update(builtin={"builtin": "cube", "bands": 0}),
     "meshes.builtin.bands: must be ≥ 2, got 0"),
]


@pytest.mark.parametrize(("mutate", "expected"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_refused_with_path_and_message(mutate: Mutate, expected: str) -> None:
    d = minimal_scene()
    mutate(d)
    assert error_of(d) == f"x.json: {expected}"


def test_case_ids_are_unique() -> None:
    ids = [c[0] for c in CASES]
    assert len(ids) == len(set(ids))


def test_every_problem_is_listed() -> None:
    d = minimal_scene()
    d["camera"]["fov_y"] = 0
    d["objects"][0]["transform"] = [{"scale": 0}]
    with pytest.raises(SceneError) as e:
        validate_scene(d, "x.json")
    assert [str(i) for i in e.value.issues] == [
        "camera.fov_y: must be ≥ 0.001, got 0",
        "objects[0].transform[0].scale: must be non-zero (a zero scale is singular)",
    ]
    assert str(e.value).splitlines() == [f"x.json: {i}" for i in e.value.issues]


def test_an_unknown_key_does_not_hide_the_other_problems() -> None:
    # a typo in one key used to stop that object's validation: the wrong shader went unsaid
    d = minimal_scene()
    m = next(iter(d["materials"].values()))
    m["shader"], m["shinyness"] = "phongg", 3
    d["camera"]["fov_y"] = 0
    mat = next(iter(d["materials"]))
    with pytest.raises(SceneError) as e:
        validate_scene(d, "x.json")
    assert [str(i) for i in e.value.issues] == [
        "camera.fov_y: must be ≥ 0.001, got 0",
        f"materials.{mat}.shader: expected 'constant', 'lambert', 'phong' or 'blinn', "
        'got "phongg"',
        f"materials.{mat}: unknown key 'shinyness' (did you mean 'shininess'?); expected "
        "keys: ambient, color, diffuse, shader, shading, shininess, specular",
    ]
    # a typo of a required key is one problem, not two ("angel" unknown, "angle" missing)
    d = minimal_scene()
    d["objects"][0]["transform"] = [{"rotate": {"angel": 30, "axis": [0, 1, 0]}}]
    with pytest.raises(SceneError) as e:
        validate_scene(d, "x.json")
    assert [str(i) for i in e.value.issues] == [
        "objects[0].transform[0].rotate: unknown key 'angel' (did you mean 'angle'?); "
        "expected keys: angle, axis"]


def _chain_text(levels: int) -> str:
    """A scene whose one object is a chain ``levels`` deep, as text (json.dumps would recurse)."""
    chain = "".join(f'{{"name": "n{i}", "children": [' for i in range(levels - 1))
    chain += '{"name": "leaf"}' + "]}" * (levels - 1)
    return json.dumps(minimal_scene(objects=["@"])).replace('"@"', chain)


def test_deep_nesting_is_refused_at_the_first_node_too_deep() -> None:
    with pytest.raises(SceneError) as e:
        parse_scene(_chain_text(200), "x.json")
    assert str(e.value) == (
        "x.json: objects[0]" + ".children[0]" * MAX_DEPTH + ": objects nest at most 32 deep")


@pytest.mark.parametrize("levels", [400, 3000, 30000])
def test_absurd_nesting_is_a_scene_error_not_a_crash(levels: int) -> None:
    """Far past MAX_DEPTH pydantic's or json's own recursion limit stops first: still a
    SceneError naming the file (never a RecursionError)."""
    with pytest.raises(SceneError) as e:
        parse_scene(_chain_text(levels), "x.json")
    assert str(e.value).startswith("x.json: ")
    assert "depth" in str(e.value) or "deep" in str(e.value)


# ---- JSON text: what Python's json module would accept but a scene may not -------------------
TEXT_CASES = [
    ("nan", '{"version": NaN}', "version: NaN is not valid JSON (numbers must be finite)"),
    ("infinity", '{"version": Infinity}',
     "version: Infinity is not valid JSON (numbers must be finite)"),
    ("minus-infinity", '{"version": -Infinity}',
     "version: -Infinity is not valid JSON (numbers must be finite)"),
    ("1e400", '{"version": 1e400}',
     "version: number 1e400 is out of range (not a finite double)"),
    ("minus-1e400", '{"version": -1e400}',
     "version: number -1e400 is out of range (not a finite double)"),
    ("duplicate-key", '{"version": 1, "camera": {}, "version": 1}',
     "duplicate key 'version' in the top-level object (each key may appear once in an object)"),
    ("duplicate-nested-key", '{"camera": {"eye": [0, 0, 1], "eye": [0, 0, 2]}}',
     "camera: duplicate key 'eye' (each key may appear once in an object)"),
    ("missing-value", '{\n  "version": 1,\n  "camera": }',
     "line 3, column 13: invalid JSON: Expecting value"),
    ("unquoted-key", '{\n version: 1}',
     "line 2, column 2: invalid JSON: Expecting property name enclosed in double quotes"),
    ("empty-file", "", "line 1, column 1: invalid JSON: Expecting value"),
    ("top-level-array", "[1, 2]", "expected a JSON object at the top level"),
]


@pytest.mark.parametrize(("text", "expected"), [c[1:] for c in TEXT_CASES],
                         ids=[c[0] for c in TEXT_CASES])
def test_bad_json_text(text: str, expected: str) -> None:
    with pytest.raises(SceneError) as e:
        parse_scene(text, "x.json")
    assert str(e.value) == f"x.json: {expected}"


def test_1e308_coordinate_in_text_is_refused_with_its_path() -> None:
    text = json.dumps(minimal_scene()).replace('"eye": [0, 0, 5]', '"eye": [0, 0, 1e308]')
    assert "1e308" in text
    with pytest.raises(SceneError) as e:
        parse_scene(text, "x.json")
    assert str(e.value) == "x.json: camera.eye[2]: must be ≤ 1000000000.0, got 1e+308"


def test_parse_scene_accepts_bytes_and_names_the_file(tmp_path: Path) -> None:
    assert parse_scene(json.dumps(minimal_scene()).encode()).objects[0].name == "ball"
    f = tmp_path / "broken.json"
    d = minimal_scene()
    d["objects"][0]["transform"] = [{"scale": 0}]
    f.write_text(json.dumps(d))
    with pytest.raises(SceneError) as e:
        load_scene(f)
    assert str(e.value) == (
        f"{f}: objects[0].transform[0].scale: must be non-zero (a zero scale is singular)")
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "absent.json")


# ---- the JSON Schema ------------------------------------------------------------------------
def test_json_schema_structure() -> None:
    schema = json_schema()
    assert json.loads(json.dumps(schema)) == schema  # plain JSON
    assert schema["type"] == "object" and schema["additionalProperties"] is False
    assert set(schema["properties"]) == {"$schema", "version", "camera", "lights", "meshes",
                                         "materials", "objects", "render"}
    assert {"Camera", "Material", "Node", "BuiltinMesh", "FileMesh", "CustomShader",
            "Render", "PointLight"} <= set(schema["$defs"])
    shader = json.dumps(schema["$defs"]["Material"]["properties"]["shader"])
    for name in SHADER_NAMES:
        assert f'"{name}"' in shader
    refs = {v for v in _walk_values(schema) if isinstance(v, str) and v.startswith("#/")}
    for ref in refs:  # every $ref resolves inside the document
        assert ref.removeprefix("#/$defs/") in schema["$defs"], ref


def _walk_values(x: Any) -> Any:
    if isinstance(x, dict):
        for v in x.values():
            yield from _walk_values(v)
    elif isinstance(x, list):
        for v in x:
            yield from _walk_values(v)
    else:
        yield x


@pytest.fixture(scope="module")
def validator() -> Any:
    jsonschema = pytest.importorskip("jsonschema")
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_scenes_validate_against_the_json_schema(validator: Any, path: Path) -> None:
    errors = [e.message for e in validator.iter_errors(scene_dict(path.name))]
    assert errors == []


def test_json_schema_agrees_on_simple_cases(validator: Any) -> None:
    d = minimal_scene()
    d["objects"][0]["transform"] = [
        {"translate": [1, 2, 3]}, {"rotate": {"angle": 30, "axis": [0, 1, 0]}},
        {"scale": 2}, {"scale": [1, -1, 1]},
        {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
    ]
    d["materials"]["c"] = {"shader": {"vertex": "a.vert", "fragment": "a.frag"}}
    validate_scene(d)
    assert list(validator.iter_errors(d)) == []
    for bad in (minimal_scene(camara={}), minimal_scene(version=2),
                minimal_scene(lights=[{"position": [0, 0, 0]}] * 9)):
        assert list(validator.iter_errors(bad)), bad


def test_scene_model_round_trips_through_its_own_dump() -> None:
    scene = load_scene(SCENES / "lecture_1_four_spheres.json")
    again = Scene.model_validate(scene.model_dump(by_alias=True))
    assert again == scene
