"""Shaders with their coefficients written in, as the course template and students have
them: graded by fitting their probe images (batchrender.grade.fit), not failed for lacking
term uniforms. Expectations are the coefficients written into each shader."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import GRADE_SECONDS, ROOT

from batchrender.grade.fit import fit
from batchrender.grade.rubric import default_rubric_path, load_rubric, with_limits

CLASS = ROOT / "tests" / "submissions"

#: the course template's style: grey ambient vec3(0.1) (not times the colour), the object's
#: colour written in, specular strength 0.5, shininess 32 as a literal
TEMPLATE = """#version 330 core
in vec3 worldPosition;
in vec3 worldNormal;
uniform vec3 cameraPosition;
uniform vec3 lightPosition;
out vec4 fragColor;
void main() {
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    vec3 N = normalize(worldNormal);
    vec3 L = normalize(lightPosition - worldPosition);
    vec3 V = normalize(cameraPosition - worldPosition);
    float NdotL = dot(N, L);
    vec3 ambient = vec3(0.1);
    vec3 diffuse = max(NdotL, 0.0) * objectColor;
    vec3 specular = vec3(0.0);
    GUARD {
        vec3 R = reflect(-L, N);
        specular = 0.5 * pow(max(dot(R, V), 0.0), 32.0) * vec3(1.0);
    }
    fragColor = vec4(ambient + diffuse + specular, 1.0);
}
"""
GUARDS = {"guarded": "if (NdotL > 0.0)", "unguarded": "if (true)",
          "commented": "// if (NdotL > 0.0)\n    "}


def _student(dst: Path, name: str, guard: str) -> None:
    d = dst / name
    shutil.copytree(CLASS / "correct", d)
    (d / "phong.frag").write_text(TEMPLATE.replace("GUARD", guard))


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> Path:
    from batchrender.grade.runner import discover, grade_class

    tmp = tmp_path_factory.mktemp("fit")
    subs = tmp / "class"
    subs.mkdir()
    for name, guard in GUARDS.items():
        _student(subs, name, guard)
    out = tmp / "out"
    rubric = with_limits(load_rubric(default_rubric_path()), seconds=GRADE_SECONDS)
    grade_class(discover(subs), rubric, out, workers=2, rubric_name="lecture6.json")
    return out


def _items(out: Path, student: str) -> dict[str, Any]:
    rep = json.loads((out / student / "report.json").read_text())
    return {i["id"]: i for i in rep["items"]}


@pytest.mark.gl
def test_a_correct_template_shader_gets_full_marks_with_its_own_coefficients(
        graded: Path) -> None:
    by = _items(graded, "guarded")
    assert all(i["status"] == "pass" and not i["findings"] for i in by.values()), by
    model = by["phong_specular"]["measures"]["fitted"]
    # the coefficients written into the shader, found within 0.02; h within 5 %
    assert model["ambient_kind"] == "grey" and abs(model["ambient_value"] - 0.1) <= 0.02
    colour = np.array([0.2, 0.6, 1.0])  # the probe's material colour the bases carry
    assert np.allclose(np.array(model["diffuse"]) * colour, [0.385, 0.647, 0.812], atol=0.02)
    assert np.allclose(model["specular"], 0.5, atol=0.02)
    assert abs(model["shininess"] - 32) <= 0.05 * 32
    assert "h ≈ 32" in model["model"] and "grey" in model["model"]


@pytest.mark.gl
@pytest.mark.parametrize("student", ["unguarded", "commented"])
def test_a_missing_guard_leaks_above_the_shaders_own_ambient(graded: Path,
                                                               student: str) -> None:
    by = _items(graded, student)
    leak = by["wrong_side"]
    assert leak["status"] == "fail"
    (f,) = leak["findings"]
    assert f["code"] == "leak" and "N·L < 0" in f["message"]
    # the unlit side shows the shader's own grey ambient, 0.1 · 255 ≈ 26 levels: that is not
    # the leak, only what is brighter than it
    assert leak["measures"]["own_ambient"] == [26, 26, 26]
    assert by["phong_ambient"]["status"] == by["phong_diffuse"]["status"] == "pass"


def test_the_fit_recovers_coefficients_from_synthetic_bases() -> None:
    # bases made by hand: a diffuse ramp and a specular base over a 40 x 30 patch
    rng = np.random.default_rng(3)
    h, w = 30, 40
    dif = rng.uniform(0, 0.8, (h, w, 1)).astype(np.float32) * np.array([0.2, 0.6, 1.0],
                                                                         np.float32)
    base = rng.uniform(0, 1, (h, w)).astype(np.float32)
    covered = np.ones((h, w), bool)
    covered[:3] = False
    truth = 0.07 + 0.9 * dif + 0.4 * (base**24.0)[..., None]
    student = np.clip(np.rint(truth * 255), 0, 255).astype(np.uint8)
    f = fit(student, covered, dif.astype(np.float32), base)
    assert np.allclose(f.ambient, 0.07, atol=0.01)
    assert np.allclose(f.diffuse, 0.9, atol=0.02)
    assert np.allclose(f.specular, 0.4, atol=0.02)
    assert abs(f.shininess - 24) <= 1.2
    assert f.max_abs <= 1.0 and f.ambient_kind(np.array([0.2, 0.6, 1.0]))[0] == "grey"


@pytest.mark.gl
def test_a_rubric_can_make_a_written_in_coefficient_cost_points(tmp_path: Path,
                                                                _gpu_session: Any) -> None:
    from batchrender.grade.rubric import Fitted
    from batchrender.grade.runner import discover, grade_class

    subs = tmp_path / "class"
    subs.mkdir()
    _student(subs, "guarded", GUARDS["guarded"])
    rubric = with_limits(load_rubric(default_rubric_path()), seconds=GRADE_SECONDS)
    strict = Fitted(ambient="colour", shininess=(38.0, 42.0), highlight="white")
    items = tuple(i.model_copy(update={"fitted": strict}) if i.check == "match" else i
                  for i in rubric.items)
    grade_class(discover(subs), rubric.model_copy(update={"items": items}), tmp_path / "out",
                workers=1, rubric_name="strict.json")
    by = _items(tmp_path / "out", "guarded")
    # grey ambient and h = 32 are refused; the highlight is white (0.5 in every channel)
    (amb,) = by["phong_ambient"]["findings"]
    assert amb["code"] == "deviation" and "grey" in amb["message"]
    (spec,) = by["phong_specular"]["findings"]
    assert spec["code"] == "deviation"
    # the template writes h = 32: the message gives the fitted h, within the fit's 5 %
    h = float(re.search(r"shininess is ([0-9.]+)", spec["message"])[1])  # type: ignore[index]
    assert abs(h - 32) <= 0.05 * 32, spec["message"]
    assert by["phong_diffuse"]["status"] == "pass"
