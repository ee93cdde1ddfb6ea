"""A sample of bench.fit_trust's generated class, graded by the real grader: students with
random coefficients written into their shaders (bench/support/fit_students.py) must get
every item, and the fit must find what they wrote.

The expectations are the generator's own coefficients (what each shader was written with),
never the grader's output: the ambient per channel, the diffuse colour reaching the image
(strength × the colour the shader uses) and the specular within 0.02, the shininess within
5 %; a highlight whose normal is normalised in the vertex shader as well, within 0.15 and
10 % (docs/grading.md, "How far the fit can be trusted"). The full measurement, with buggy
students too, is ``python -m bench.fit_trust``.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from bench.fit_trust import TOL_COEF, TOL_H, errors, failed_items, model_rubric, probe_colour
from bench.support import fit_students as gen

#: a fixed sample: seed 0, cases 0–11 (the first twelve of bench.fit_trust's class) cover the
#: three models, the four styles and the three places a normal is normalised
SEED, N = 0, 12
#: the highlight's tolerance when the normal is normalised in the vertex shader too: its
#: interpolation between vertices is not the reference's (docs/grading.md)
TOL_SPECULAR_BOTH, TOL_H_BOTH = 0.15, 0.10
#: and the three correct students of that class the grader failed before its fit left out
#: the unlit pixels and told the normals' interpolation from mat3(modelMatrix)
REGRESSIONS = (35, 82, 122)
CASES = gen.cases(SEED, N) + [gen.make_case(SEED, i) for i in REGRESSIONS]


def test_the_sample_covers_every_model_and_style() -> None:
    assert {c.model for c in CASES} == set(gen.MODELS)
    assert {c.style for c in CASES} == set(gen.STYLES)
    assert any(c.colour is None for c in CASES) and any(c.colour for c in CASES)
    assert {c.ambient_kind for c in CASES} == {"grey", "colour"}
    assert {c.normalise for c in CASES} == {"fragment", "both", "varyings"}
    assert any(c.ambient == 0.1 for c in CASES)  # the lecture's 0.1: 25.5 levels, a tie


def test_a_generated_case_is_what_it_says() -> None:
    # the oracle is read off the source, not off the grader: the coefficients appear as
    # written, and the style's construct is there
    marks = {"const": "const float", "define": "#define", "vec4": "vec4 ambient",
             "inline": "vec3 ambient = "}
    for c in CASES:
        src = gen.fragment_source(c)
        assert marks[c.style] in src, (c.name, src)
        for v in (c.ambient, c.diffuse) + ((c.specular,) if c.model != "lambert" else ()):
            assert gen.glsl_float(v) in src, (c.name, v)
        if c.model != "lambert":
            h = str(int(c.shininess)) if c.int_shininess else gen.glsl_float(c.shininess)
            assert h in src, (c.name, c.shininess)
    assert gen.make_case(SEED, 3) == CASES[3]  # a case depends on (seed, index) alone


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory,
           _gpu_session: Any) -> dict[str, dict[str, Any]]:
    from batchrender.grade.runner import discover, grade_class

    tmp = tmp_path_factory.mktemp("fit_trust")
    reports: dict[str, dict[str, Any]] = {}
    for model in gen.MODELS:
        group = [c for c in CASES if c.model == model]
        for c in group:
            gen.write(c, tmp / model)
        grade_class(discover(tmp / model), model_rubric(model), tmp / f"out-{model}",
                    workers=2, rubric_name=f"{model}.json")
        for c in group:
            reports[c.name] = json.loads((tmp / f"out-{model}" / c.name / "report.json")
                                         .read_text())
    return reports


@pytest.mark.gl
def test_no_correct_generated_student_is_marked_wrong(graded: dict[str, dict[str, Any]]
                                                      ) -> None:
    wrong = {c.name: failed_items(graded[c.name]) for c in CASES if failed_items(graded[c.name])}
    assert not wrong, wrong


@pytest.mark.gl
def test_the_fit_finds_the_written_coefficients(graded: dict[str, dict[str, Any]]) -> None:
    colour = probe_colour()
    for c in CASES:
        e = errors(c, graded[c.name], colour)
        assert e is not None, c.name
        assert e["ambient"] <= TOL_COEF and e["diffuse"] <= TOL_COEF, (c.name, e)
        if c.model != "lambert":
            both = c.normalise == "both"
            assert e["specular"] <= (TOL_SPECULAR_BOTH if both else TOL_COEF), (c.name, e)
            assert e["h"] <= (TOL_H_BOTH if both else TOL_H), (c.name, e)
