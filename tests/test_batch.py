"""Batch planning: meshes load once per batch, scenes fail alone, output names are safe."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import SCENES, minimal_scene

from batchrender.meshes import MeshLibrary
from batchrender.plan import plan, scene_names


def test_a_mesh_used_by_many_objects_and_scenes_loads_once(tmp_path: Path) -> None:
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "ico.h").write_text((SCENES / "models" / "icosahedron.h").read_text())
    objects = [{"name": f"o{i}", "mesh": "ico", "material": "m",
                "transform": [{"translate": [i, 0, 0]}]} for i in range(5)]
    files = []
    for n in range(3):
        d = minimal_scene(meshes={"ico": {"file": "models/ico.h"}, "ball": {"builtin": "sphere"}},
                          objects=[*objects, {"name": "b", "mesh": "ball", "material": "m"}])
        f = tmp_path / f"s{n}.json"
        f.write_text(json.dumps(d))
        files.append(f)
    lib = MeshLibrary()
    p = plan(files, None, lib)
    assert lib.loads == 2  # the header once and the built-in sphere once, for 18 objects
    meshes = {id(i.mesh) for r in p.resolved.values() for i in r.items}
    assert len(meshes) == 2


def test_a_bad_scene_fails_in_planning_and_the_rest_are_planned(tmp_path: Path) -> None:
    good = tmp_path / "good.json"
    good.write_text(json.dumps(minimal_scene(render={"sizes": ["8x8", "16x8"]})))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(minimal_scene(objects=[{"mesh": "nope", "material": "m"}])))
    p = plan([bad, good], None, MeshLibrary())
    assert [s.status for s in p.scenes] == ["failed", "ok"]
    assert "objects[0].mesh: unknown mesh 'nope'" in (p.scenes[0].error or "")
    assert [(t.scene, t.size) for t in p.tasks] == [("good", "8x8"), ("good", "16x8")]
    p2 = plan([good], ["4x4"], MeshLibrary())  # --size replaces the scene's sizes
    assert [t.size for t in p2.tasks] == ["4x4"]


def test_scene_names_are_filesystem_safe_and_unique() -> None:
    names = scene_names([Path("a/x.json"), Path("b/x.json"), Path("c/../weird name!.json"),
                         Path("..json")])
    assert names[0] != names[1] and names[0].endswith("x") and names[1].endswith("x")
    assert all("/" not in n and ".." not in n and " " not in n for n in names)
    assert len(set(names)) == len(names)
