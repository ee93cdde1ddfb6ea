"""out/index.html: the contact sheet, as HTML and in a real headless Chromium.

The page under test is built from a real gathered run: the lecture's four spheres rendered
correctly at two sizes, plus one matrix job whose projection keeps the course template's
fixed 4:3 aspect (monkeypatched), plus a scene that does not load. So the page must show a
passing row, a row with failed checks marked on the thumbnail of the wrong size, and an
error row. Then the page built from records made by hand (tests/sheet_records.py): each
thumbnail's size, each box's place and number, the captions and the summary, worked out here
from those records; and the same bytes however the records were built.
"""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from browser import chromium_or_skip, dump_dom, screenshot
from conftest import HANG_S, SCENES, minimal_scene
from sheet_records import records

import batchrender
from batchrender import batch, cli
from batchrender import transforms as tf
from batchrender.contact_sheet import THUMB_H, THUMB_W, render_index

GOOD = ["160x120", "200x200"]
WRONG = "320x180"


@pytest.fixture(scope="module")
def out(_gpu_session: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    tmp = tmp_path_factory.mktemp("sheet")
    scenes = [SCENES / "lecture_1_four_spheres.json", SCENES / "lecture_2_wrong_side.json"]
    broken = tmp / "broken.json"
    broken.write_text(json.dumps(minimal_scene(camera={"eye": [0, 0, 0], "target": [0, 0, 0]})))
    merged = tmp / "out"
    sizes = [a for z in GOOD for a in ("--size", z)]
    with pytest.MonkeyPatch.context() as mp:
        # render on the session's context (see tests/test_matrix.py: cli_gpu)
        mp.setattr(batch, "run_batch", functools.partial(batch.run_batch, gpu=_gpu_session))
        assert cli.main(["-q", "--out", str(tmp / "job1"), *sizes, *map(str, scenes),
                         str(broken)]) == 1
        real = tf.perspective
        mp.setattr(tf, "perspective", lambda fov, _a, n, f: real(fov, 4 / 3, n, f))
        cli.main(["-q", "--out", str(tmp / "job2"), "--size", WRONG, str(scenes[0])])
    for job in ("job1", "job2"):
        shutil.copytree(tmp / job, merged, dirs_exist_ok=True)
    assert cli.main(["check", "-q", str(merged)]) == 1
    yield merged


class Page(HTMLParser):
    """The elements the tests look at, with their attributes and text."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str]]] = []
        self.sections: list[dict[str, str]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        self.tags.append((tag, a))
        if tag == "section":
            self.sections.append(a)

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def parse(html: str) -> Page:
    p = Page()
    p.feed(html)
    return p


def classes(a: dict[str, str]) -> set[str]:
    return set(a.get("class", "").split())


def check_page(html: str, out: Path) -> None:
    """What the page must hold, whoever serialised it (our writer or Chromium's DOM)."""
    page = parse(html)
    assert [s["data-scene"] for s in page.sections] == [
        "broken", "lecture_1_four_spheres", "lecture_2_wrong_side"]
    status = {s["data-scene"]: s["data-status"] for s in page.sections}
    assert status == {"broken": "load-failed", "lecture_1_four_spheres": "failed",
                      "lecture_2_wrong_side": "passed"}
    imgs = [a for t, a in page.tags if t == "img"]
    assert len(imgs) == 3 + 2  # one thumbnail per size: lecture 1 at 3 sizes, lecture 2 at 2
    for a in imgs:
        src = a["src"]
        assert not re.match(r"^[a-z]+:|^/", src), src  # relative: opens from disk
        assert (out / src).is_file(), src
    figures = [a for t, a in page.tags if t == "figure"]
    failing = {f["data-size"]: int(f["data-failures"]) for f in figures
               if f["data-failures"] != "0"}
    # the wrong frame fails on its own, one position failure per sphere (and pixels the
    # spheres should not cover, or should: the spot checks); the good sizes agree with
    # each other (the wrong one is not compared: its vertices are misplaced)
    assert set(failing) == {WRONG} and failing[WRONG] >= 4
    # one numbered box per failing object, on the thumbnail of the wrong size only
    marks: list[tuple[str, dict[str, str]]] = []
    at = ""
    for t, a in page.tags:
        at = a["data-size"] if t == "figure" else at
        if t == "div" and "mark" in classes(a):
            marks.append((at, a))
    assert [z for z, _ in marks] == [WRONG] * 4
    assert {m["data-object"] for _, m in marks} == {"east", "west", "north", "south"}
    for _, m in marks:
        title = m["title"]
        assert title.startswith(f"lecture_1_four_spheres: {m['data-object']} at {WRONG}: "
                                "drawn "), title
        got = re.search(r"drawn ([\d.]+) px from where the geometry puts it \(allowed "
                        r"[\d.e-]+ px; vertex drawn at \(([-\d.]+), ([-\d.]+)\), expected at "
                        r"\(([-\d.]+), ([-\d.]+)\) px from the bottom-left corner\)$", title)
        assert got, title
        err, dx, dy, ex, ey = map(float, got.groups())
        # the 320x180 frame projected with aspect 4/3 instead of 16/9: x from the frame
        # centre stretched by (16/9) / (4/3) = 4/3, y as expected (to 0.01 px, as printed)
        half_w = int(WRONG.split("x")[0]) / 2
        assert dx - half_w == pytest.approx((ex - half_w) * 4 / 3, abs=0.02), title
        assert dy == pytest.approx(ey, abs=0.01), title
        assert err == pytest.approx(abs(dx - ex), rel=5e-3), title  # 3 digits
    numbers = [a.get("value") for t, a in page.tags if t == "li"]
    assert sorted(numbers, key=int) == [str(i) for i in range(1, len(numbers) + 1)]
    assert len(numbers) >= 4
    text = " ".join(page.text)
    assert "eye and target must differ" in text
    # nothing from a network, no script
    assert not any(t in ("script", "link", "iframe") for t, _ in page.tags)
    assert "http://" not in html and "https://" not in html and "url(" not in html


def test_index_is_self_contained_and_marks_failures(out: Path) -> None:
    check_page((out / "index.html").read_text(), out)


@pytest.mark.slow
def test_index_in_headless_chromium(out: Path, tmp_path: Path) -> None:
    chromium_or_skip()
    dom = dump_dom(out / "index.html")
    check_page(dom, out)  # the DOM after load: what a person's browser builds from the file
    png = tmp_path / "contact_sheet.png"
    screenshot(out / "index.html", png, 1280, 900)
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert img.shape == (900, 1280, 3)
    # the thumbnails were loaded and drawn: the lecture's blue spheres (0.2, 0.6, 1.0 lit)
    blue = (img[..., 2] > 150) & (img[..., 2] > img[..., 0] + 60)
    assert blue.sum() > 200
    # and the failure marks are drawn in their red (#ff2d2d)
    red = (np.abs(img - (255, 45, 45)).max(axis=2) <= 12)
    assert red.sum() > 50
    keep = Path("/tmp/batchrender-contact-sheet.png")  # for a person to look at
    shutil.copy(png, keep)


# ---- the page from records built by hand (tests/sheet_records.py) -----------------------------
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
        "track", "wbr"}


class Node:
    def __init__(self, tag: str, attrs: dict[str, str], parent: Node | None) -> None:
        self.tag, self.attrs, self.parent = tag, attrs, parent
        self.children: list[Node] = []
        self.own_text: list[str] = []
        self.content: list[str | Node] = []  #: text and children, in document order

    def text(self) -> str:
        return "".join(c if isinstance(c, str) else c.text() for c in self.content)

    def find(self, tag: str, cls: str | None = None) -> list[Node]:
        out = []
        for c in self.children:
            if c.tag == tag and (cls is None or cls in classes(c.attrs)):
                out.append(c)
            out += c.find(tag, cls)
        return out


class Tree(HTMLParser):
    """The page as a tree of elements (void elements closed at once)."""

    def __init__(self) -> None:
        super().__init__()
        self.root = self.at = Node("#document", {}, None)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        node = Node(tag, {k: v or "" for k, v in attrs}, self.at)
        self.at.children.append(node)
        self.at.content.append(node)
        if tag not in VOID:
            self.at = node

    def handle_endtag(self, tag: str) -> None:
        assert self.at.tag == tag, f"</{tag}> closes <{self.at.tag}>"
        assert self.at.parent is not None
        self.at = self.at.parent

    def handle_data(self, data: str) -> None:
        self.at.own_text.append(data)
        self.at.content.append(data)


def tree(html: str) -> Node:
    t = Tree()
    t.feed(html)
    t.close()
    assert t.at is t.root, "unclosed elements"
    return t.root


def style(node: Node) -> dict[str, str]:
    return dict(tuple(p.strip() for p in d.split(":", 1))  # type: ignore[misc]
                for d in node.attrs.get("style", "").split(";") if d.strip())


def percent(value: str) -> float:
    assert value.endswith("%"), value
    return float(value[:-1]) / 100


# thumbnail (width, height) in CSS px: the frame scaled by min(240 / W, 150 / H), at least 8
THUMBS = {
    "240x100": (240, 100),  # min(1, 1.5) = 1
    "100x300": (50, 150),  # min(2.4, 0.5) = 0.5
    "320x240": (200, 150),  # min(0.75, 0.625) = 0.625
    "1920x1080": (240, 135),  # min(0.125, 0.139) = 0.125
    "64x48": (200, 150),  # min(3.75, 3.125) = 3.125
    "4000x10": (240, 8),  # 0.06: 240 × 0.6, the height raised to 8
    "300x300": (150, 150),  # 0.5
}
# scene → its thumbnails, smallest frame (pixel count) first
FIGURES = {"alpha": ["240x100", "100x300", "320x240", "1920x1080"],
           "beta": ["64x48", "4000x10"], "gamma": ["300x300"], "broken": []}
# size → object → (left, top, width, height) of its box as fractions of the frame, from the
# extent in pixels (x from the left edge = W/2 + x·H, y from the top = H/2 − y·H), clipped
# to the frame; an object that fails at the size but lies wholly outside it has no box
MARKS = {
    # H = 100: ball x ∈ [120 − 60, 120 + 10] px, y1 = 0.2 → 50 − 20 = 30 px from the top,
    # 50 px tall; cube x ∈ [120 + 30, 120 + 50], top 50 − 10 = 40, 20 px tall
    "240x100": {"ball": (60 / 240, 30 / 100, 70 / 240, 50 / 100),
                "cube": (150 / 240, 40 / 100, 20 / 240, 20 / 100)},
    # H = 300: cube x ∈ [50 − 30, 50 + 75] px, cut at the right edge (100), and from
    # 150 − 210 = −60 px above the top down to 150 − 60 = 90 px, cut at the top (0): 80 px
    # wide, 90 px tall. The moon, x ∈ [50 + 90, 50 + 120], is wholly right of the frame
    "100x300": {"cube": (20 / 100, 0 / 300, 80 / 100, 90 / 300)},
    # H = 240: ball x ∈ [160 − 120, 160], top 120 − 60; cube x ∈ [160 + 60, 160 + 120],
    # top 120 − 30, 60 px tall
    "320x240": {"ball": (40 / 320, 60 / 240, 120 / 320, 120 / 240),
                "cube": (220 / 320, 90 / 240, 60 / 320, 60 / 240)},
}
NUMBER = {"ball": 1, "cube": 2, "moon": 3}  # in the order of the check's first failure of each
# failures at each size: the ball's two extents at 240x100 and 320x240 (its two sizes), the
# cube's position at 240x100, its extent at 100x300 and 320x240, the moon's position at 100x300
N_FAIL = {"240x100": 3, "100x300": 2, "320x240": 3}

# the failures as str(Failure) words them (a box's title, one line each), from the fields in
# tests/sheet_records.py: extents ".5g", |Δ| and the tolerance ".3g"; positions: the error
# ".3g", the allowance ".2g", then where
BALL_X1 = ("alpha: ball: extent x1 240x100 = 0.1 vs 320x240 = 0, |Δ| 0.1 > tolerance 4e-05 "
           "(units of H)")
BALL_X0 = ("alpha: ball: extent x0 240x100 = -0.6 vs 320x240 = -0.5, |Δ| 0.1 > tolerance "
           "4e-05 (units of H)")
CUBE_Y1 = ("alpha: cube: extent y1 100x300 = 0.7 vs 320x240 = 0.125, |Δ| 0.575 > tolerance "
           "1.5e-05 (units of H)")
CUBE_AT = ("alpha: cube at 240x100: drawn 2.5 px from where the geometry puts it (allowed "
           "0.0037 px; vertex drawn at (151.50, 42.00), expected at (150.00, 40.00) px from "
           "the bottom-left corner)")
TITLES = {("240x100", "ball"): [BALL_X1, BALL_X0], ("320x240", "ball"): [BALL_X1, BALL_X0],
          ("240x100", "cube"): [CUBE_AT], ("100x300", "cube"): [CUBE_Y1],
          ("320x240", "cube"): [CUBE_Y1]}
# the list under each thumbnail: (number, text) per failing object, in the order of its
# first failure; each failed measure as seen from that size: its value first, then the
# other size's and that size (the position failures have one size: where and by how much)
BALL_240 = ("extent x1 0.1 vs 0 at 320x240 (|Δ| 0.1 > 4e-05); "
            "extent x0 -0.6 vs -0.5 at 320x240 (|Δ| 0.1 > 4e-05)")
BALL_320 = ("extent x1 0 vs 0.1 at 240x100 (|Δ| 0.1 > 4e-05); "
            "extent x0 -0.5 vs -0.6 at 240x100 (|Δ| 0.1 > 4e-05)")
LISTS = {
    "240x100": [(1, "ball: " + BALL_240),
                (2, "cube: drawn 2.5 px from where the geometry puts it (allowed 0.0037 px): "
                    "vertex drawn at (151.50, 42.00), expected at (150.00, 40.00) px from the "
                    "bottom-left corner")],
    "100x300": [(2, "cube: extent y1 0.7 vs 0.125 at 320x240 (|Δ| 0.575 > 1.5e-05)"),
                (3, "moon: drawn 1 px from where the geometry puts it (allowed 0.0012 px): "
                    "vertex drawn at (140.60, 180.80), expected at (140.00, 180.00) px from the "
                    "bottom-left corner")],
    "320x240": [(1, "ball: " + BALL_320),
                (2, "cube: extent y1 0.125 vs 0.7 at 100x300 (|Δ| 0.575 > 1.5e-05)")],
}
# the notes under each checked scene, one line each
NOTES = {
    "alpha": ["checked where they are drawn in every frame: ball, cube, moon",
              "extents compared across sizes: ball, cube, moon",
              "not measured: lamp & <shade>: wholly behind the eye",
              "1920x1080: the frame failed to render"],
    "beta": ["checked where they are drawn in every frame: sun",
             "extents compared across sizes: sun"],
}


def test_sheet_from_hand_made_records() -> None:
    assert (THUMB_W, THUMB_H) == (240, 150)
    html = render_index(records())
    page = tree(html)
    sections = page.find("section")
    assert [s.attrs["data-scene"] for s in sections] == ["alpha", "beta", "gamma", "broken"]
    assert {s.attrs["data-scene"]: s.attrs["data-status"] for s in sections} == {
        "alpha": "failed", "beta": "passed", "gamma": "unchecked", "broken": "load-failed"}
    assert [s.attrs["id"] for s in sections] == [
        "scene-alpha", "scene-beta", "scene-gamma", "scene-broken"]
    # 4 scenes; frames: alpha 3 of 4 (1920x1080 failed), beta 2, gamma 1; alpha's 5 failures
    summary = " ".join(p.text() for p in page.find("p", "summary"))
    assert "4 scenes, 6/7 frames rendered, 5 failed checks" in summary

    srcs = []
    for s in sections:
        scene = s.attrs["data-scene"]
        figures = s.find("figure")
        assert [f.attrs["data-size"] for f in figures] == FIGURES[scene]
        for fig in figures:
            size = fig.attrs["data-size"]
            (thumb,) = fig.find("div", "thumb")
            tw, th = THUMBS[size]
            assert style(thumb)["width"] == f"{tw}px" and style(thumb)["height"] == f"{th}px"
            n_fail = N_FAIL.get(size, 0)
            assert int(fig.attrs["data-failures"]) == n_fail
            assert ("failed" in classes(thumb.attrs)) == (scene == "alpha"), size
            caption = " ".join(c.text() for c in fig.find("figcaption"))
            if size == "1920x1080":  # the failed render: a placeholder with the first line
                assert fig.find("img") == [] and "placeholder" in classes(thumb.attrs)
                assert thumb.text() == "GL_OUT_OF_MEMORY: framebuffer"
                assert "render failed" in caption
                assert fig.find("li") == []
                continue
            (img,) = thumb.find("img")
            (link,) = thumb.find("a")
            assert (img.attrs["width"], img.attrs["height"]) == (str(tw), str(th))
            assert link.attrs["href"] == img.attrs["src"]
            srcs.append(img.attrs["src"])
            if n_fail:
                assert f"{n_fail} failed check{'s' if n_fail > 1 else ''}" in caption
            elif scene == "gamma":
                assert "not checked" in caption
            else:
                assert "✓" in caption and "failed" not in caption
            # the numbered boxes, inside this thumbnail, where the extents are
            marks = {m.attrs["data-object"]: m for m in thumb.find("div", "mark")}
            assert set(marks) == set(MARKS.get(size, {}))
            for obj, box in MARKS.get(size, {}).items():
                st = style(marks[obj])
                got = tuple(percent(st[k]) for k in ("left", "top", "width", "height"))
                assert got == pytest.approx(box, abs=5e-5), (size, obj)
                assert marks[obj].text() == str(NUMBER[obj])
                assert marks[obj].attrs["title"].splitlines() == TITLES[size, obj]
            # the list under the thumbnail: the same numbers, each failed measure with its
            # values, the size it disagrees with and the bound
            items = fig.find("li")
            assert [(int(li.attrs["value"]), li.text()) for li in items] == LISTS.get(size, [])
            for li in items:
                (name,) = li.children  # the object's name in bold, the rest plain text
                assert name.tag == "b" and li.text().startswith(name.text() + ": ")
        notes = s.find("p", "notes")
        if scene in NOTES:
            (p,) = notes
            assert p.own_text == NOTES[scene]  # one line each, between <br>
            assert [c.tag for c in p.children] == ["br"] * (len(NOTES[scene]) - 1)
        else:
            assert notes == []
    assert srcs == ["alpha/240x100.png", "alpha/100x300.png", "alpha/320x240.png",
                    "beta/64x48.png", "beta/4000x10.png", "gamma/my%20frame.png"]
    # the texts are escaped: "<", ">" and "&" reach the page as entities
    assert "(|Δ| 0.1 &gt; 4e-05)" in html and "lamp &amp; &lt;shade&gt;" in html
    # the scene that did not load: its error as text (escaped), no thumbnails
    broken = sections[3]
    (pre,) = broken.find("pre")
    assert pre.text() == "camera: eye and target must differ <b>&</b>" and not pre.children
    assert "load failed" in broken.find("h2")[0].text()
    # self-contained: nothing from a network, no script, relative links only
    nodes = list(_walk(page))
    assert not {n.tag for n in nodes} & {"script", "link", "iframe", "object", "embed", "base"}
    refs = [v for n in nodes for k, v in n.attrs.items() if k in ("src", "href", "srcset")]
    assert len(refs) == 2 * len(srcs)
    assert all(not re.match(r"^[a-z][a-z0-9+.-]*:|^/", r) for r in refs), refs
    assert "http:" not in html and "https:" not in html and "url(" not in html
    assert "@import" not in html


def _walk(node: Node) -> Iterator[Node]:
    for c in node.children:
        yield c
        yield from _walk(c)


def test_sheet_is_the_same_however_the_records_were_built() -> None:
    html = render_index(records())
    # frames in another order, bodies reversed, dicts filled in another key order
    assert render_index(records(shuffled=True)) == html
    # and in fresh interpreters with other string-hash seeds (the order of a set of names
    # differs between them: an order taken from one would show here, most of the time)
    pkg = Path(batchrender.__file__).resolve().parent.parent
    code = ("import sys; from sheet_records import records; "
            "from batchrender.contact_sheet import render_index; "
            "sys.stdout.buffer.write(render_index(records()).encode())")
    runs = [subprocess.Popen(
        [sys.executable, "-c", code], cwd=pkg, stdout=subprocess.PIPE,
        env={**os.environ, "PYTHONHASHSEED": seed,
             "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), str(pkg)])})
        for seed in ("1", "2", "3")]  # in parallel: about one interpreter start in all
    for run in runs:
        stdout, _ = run.communicate(timeout=HANG_S)
        assert run.returncode == 0
        assert stdout == html.encode()
