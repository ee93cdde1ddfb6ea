"""Regenerate the small models shipped with the example scenes (our own, not the course's).

    python tools/make_models.py

- scenes/models/torus.obj: a torus (R = 1, r = 0.35, 48 × 24), smooth normals, via trimesh.
- scenes/models/icosahedron.h: an icosahedron with flat normals, written in the course's C
  header layout (position + normal, 6 floats a vertex, GL_TRIANGLES), to exercise the parser.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

OUT = Path(__file__).resolve().parent.parent / "scenes" / "models"


def torus() -> None:
    m = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35, major_sections=48,
                               minor_sections=24)
    (OUT / "torus.obj").write_text(trimesh.exchange.obj.export_obj(m, include_normals=True))


def icosahedron_header() -> None:
    m = trimesh.creation.icosahedron()
    tri = m.vertices[m.faces]  # (20, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    rows = [(*p, *nn) for t, nn in zip(tri, n, strict=True) for p in t]
    body = ",\n".join(" , ".join(f"{v:.6f}f" for v in r) for r in rows)
    text = (
        "/**\n * @file icosahedron.h\n *\n * @brief Icosahedron (flat), batchrender's own model\n"
        f" *\n * @details  Command for rendering\n *           glDrawArrays(GL_TRIANGLES, 0, "
        f"{len(rows)});\n **/\n\n\nconst float icosahedron[{len(rows) * 6}] = {{\n{body}\n}};\n"
    )
    (OUT / "icosahedron.h").write_text(text)


if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    torus()
    icosahedron_header()
