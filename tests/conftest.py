"""Shared fixtures: one GL context for the whole session, the course's models, scene dicts.

GL tests skip (with the reason) when no EGL context can be made, except under ``CI=true``,
where a context must exist and its absence fails the run. Every test that uses the context
checks ``ctx.error`` before and after.

Property tests (hypothesis) explore new examples on every local run; under ``CI=true`` they
are derandomized, so a CI run is reproducible and a red build is the code's, not the dice's
(a counterexample found locally is pinned with ``@example``).
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI", "").lower() == "true":
    settings.load_profile("ci")

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
SHARED_MODELS = ROOT.parent / "shared" / "models"
#: the grading tests' wall-clock limit per submission: one no correct submission reaches on a
#: loaded machine (one needs 1–4 s on a quiet one, 10 s at a load of 8 on 2 cores). A test of
#: the limit itself grades a submission that never finishes, against a limit of its own
GRADE_SECONDS = 900.0
#: a child process or thread not done after this is hung: far beyond any correct run's time on
#: a loaded machine (the longest here takes seconds), so only a hang reaches it
HANG_S = 600.0


@pytest.fixture(scope="session")
def _gpu_session() -> Iterator[Any]:
    from batchrender.errors import ContextUnavailable
    from batchrender.gl.resources import Gpu

    try:
        gpu = Gpu()
    except ContextUnavailable as e:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true but no OpenGL context: {e}")
        pytest.skip(f"no OpenGL context: {e}")
    yield gpu
    gpu.release()


@pytest.fixture
def gpu(_gpu_session: Any) -> Iterator[Any]:
    """The session's Gpu; fails the test if it leaves a GL error behind."""
    ctx = _gpu_session.ctx
    assert ctx.error == "GL_NO_ERROR", f"GL error before the test: {ctx.error}"
    yield _gpu_session
    assert ctx.error == "GL_NO_ERROR", f"GL error after the test: {ctx.error}"


@pytest.fixture
def shared_models() -> Path:
    """The course's model headers, next to the repository; skipped when absent."""
    if not (SHARED_MODELS / "sphere.h").is_file():
        pytest.skip(f"the course's models are not at {SHARED_MODELS}")
    return SHARED_MODELS


def scene_dict(name: str) -> dict[str, Any]:
    """A shipped scene as a fresh, mutable dict."""
    return copy.deepcopy(json.loads((SCENES / name).read_text()))


def minimal_scene(**overrides: Any) -> dict[str, Any]:
    """A valid one-sphere scene; keyword arguments replace top-level keys."""
    d: dict[str, Any] = {
        "version": 1,
        "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60,
                   "near": 0.1, "far": 100},
        "lights": [{"type": "point", "position": [2, 2, 5]}],
        "meshes": {"ball": {"builtin": "sphere"}},
        "materials": {"m": {"shader": "phong", "color": [0.2, 0.6, 1.0], "shininess": 40}},
        "objects": [{"name": "ball", "mesh": "ball", "material": "m"}],
        "render": {"sizes": ["64x48"]},
    }
    d.update(overrides)
    return d
