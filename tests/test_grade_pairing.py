"""Pairing from the student's C++ (batchrender.grade.pairing) and the program per role
(batchrender.grade.trees.choose_programs): each style students pair shaders in, written
here as a short C++ file with the pair a teacher reads in it. No GL, no git."""

from __future__ import annotations

import pytest

from batchrender.grade import files, pairing, trees
from batchrender.grade.rubric import Rubric, default_rubric_path, load_rubric

LAYOUT = {  # tree path → stage
    "App/res/shaders/lit.vert": "vertex", "App/res/shaders/sky.vert": "vertex",
    "App/res/shaders/constant.frag": "fragment", "App/res/shaders/lambert.frag": "fragment",
    "App/res/shaders/phong.frag": "fragment", "App/res/shaders/blinn.frag": "fragment",
    "App/res/shaders/sky.frag": "fragment", "App/res/shaders/old_phong.frag": "fragment",
}


@pytest.fixture(scope="module")
def rubric() -> Rubric:
    return load_rubric(default_rubric_path())


def _pairs(cpp: dict[str, str], stages: dict[str, str] = LAYOUT) -> list[tuple[str, str, str]]:
    found = pairing.find_pairs(cpp, stages)
    return [(p.vertex.rsplit("/", 1)[-1], p.fragment.rsplit("/", 1)[-1], p.where)
            for p in found.pairs]


# the styles, each with the pairs (vertex, fragment, where) a teacher reads in it
STYLES: dict[str, tuple[str, list[tuple[str, str, str]]]] = {
    "constructor, paths from the build folder": (
        '#include "Scene.h"\n'
        "void Scene::init() {\n"
        '    phong = new ShaderProgram("../res/shaders/lit.vert", "../res/shaders/phong.frag");\n'
        '    lambert = new ShaderProgram("../res/shaders/lit.vert",\n'
        '                                "../res/shaders/lambert.frag");\n'
        "}\n",
        [("lit.vert", "phong.frag", "App/Scene.cpp:3"),
         ("lit.vert", "lambert.frag", "App/Scene.cpp:4")]),
    "make_shared with Windows separators, fragment first": (
        'auto a = std::make_shared<ShaderProgram>(cam, "res\\\\shaders\\\\blinn.frag",\n'
        '                                         "res\\\\shaders\\\\lit.vert");\n',
        [("lit.vert", "blinn.frag", "App/Scene.cpp:2")]),
    "stage by stage on one object": (
        "Shader* s = new Shader();\n"
        's->createShaderFromFile(GL_VERTEX_SHADER, "res/shaders/lit.vert");\n'
        "Shader* f = new Shader();\n"
        's->createShaderFromFile(GL_FRAGMENT_SHADER, "res/shaders/constant.frag");\n'
        "s->link();\n",
        [("lit.vert", "constant.frag", "App/Scene.cpp:2")]),
    "one vertex shader then two fragment shaders alone: no guess": (
        'load(GL_VERTEX_SHADER, "res/shaders/lit.vert");\n'
        'load(GL_FRAGMENT_SHADER, "res/shaders/phong.frag");\n'
        'load(GL_FRAGMENT_SHADER, "res/shaders/blinn.frag");\n',
        []),
    "names bound to paths, in a header and used elsewhere": (
        'const char* LIT = "res/shaders/lit.vert";\n'
        'const char* PHONG = "res/shaders/phong.frag";\n'
        "void f() {\n"
        "    programs.push_back(new ShaderProgram(LIT, PHONG, camera));\n"
        "}\n",
        [("lit.vert", "phong.frag", "App/Scene.cpp:4")]),
    "a table of pairs in an initialiser": (
        "static const std::map<Kind, std::pair<const char*, const char*>> FILES = {\n"
        '    { Kind::Phong, { "lit.vert", "phong.frag" } },\n'
        '    { Kind::Sky, { "sky.vert", "sky.frag" } },\n'
        "};\n",
        [("lit.vert", "phong.frag", "App/Scene.cpp:2"),
         ("sky.vert", "sky.frag", "App/Scene.cpp:3")]),
    "a builder's chain": (
        "auto p = ShaderBuilder()\n"
        '    .setVertexShader("lit.vert")\n'
        '    ->setFragmentShader("lambert.frag")\n'
        "    ->build();\n",
        [("lit.vert", "lambert.frag", "App/Scene.cpp:2")]),
    "commented out, and a path inside a comment: ignored": (
        '// auto old = new Shader("lit.vert", "old_phong.frag");\n'
        '/* new Shader("lit.vert",\n   "old_phong.frag"); */\n'
        'auto p = new Shader("lit.vert", /* was old_phong */ "phong.frag");\n',
        [("lit.vert", "phong.frag", "App/Scene.cpp:4")]),
    "a path built from a folder variable": (
        'std::string dir = "../res/shaders/";\n'
        'std::string vs = dir + "lit.vert";\n'
        'm["phong"] = std::make_unique<ShaderProgram>(vs, dir + "phong.frag");\n',
        [("lit.vert", "phong.frag", "App/Scene.cpp:3")]),
}


@pytest.mark.parametrize("style", sorted(STYLES))
def test_each_style_gives_the_pairs_a_teacher_reads(style: str) -> None:
    text, expected = STYLES[style]
    assert _pairs({"App/Scene.cpp": text}) == expected


def test_names_from_a_header_used_in_a_file_without_any_path() -> None:
    cpp = {"App/Shaders.h": 'constexpr const char* LIT_VS = "res/shaders/lit.vert";\n'
                            'constexpr const char* PHONG_FS = "res/shaders/phong.frag";\n',
           "App/Scene.cpp": '#include "Shaders.h"\n'
                            "void Scene::init() {\n"
                            "    Shader* v = new Shader(); v->load(GL_VERTEX_SHADER, LIT_VS);\n"
                            "    programs.add(new ShaderProgram(LIT_VS, PHONG_FS));\n}\n"}
    assert _pairs(cpp) == [("lit.vert", "phong.frag", "App/Scene.cpp:4")]


def test_same_names_in_two_folders_are_told_apart_by_the_stage() -> None:
    stages = {"Shaders/Vertex/Phong.glsl": "vertex", "Shaders/Fragment/Phong.glsl": "fragment"}
    cpp = ('p = loadShader(Assets::Vertex + "Phong.glsl", Assets::Fragment + "Phong.glsl");\n'
           'builder->Add(GL_VERTEX_SHADER, V + "Phong.glsl")->Add(GL_FRAGMENT_SHADER, '
           'F + "Phong.glsl");\n')
    found = pairing.find_pairs({"Engine.cpp": cpp}, stages)
    assert [(p.vertex, p.fragment) for p in found.pairs] == [
        ("Shaders/Vertex/Phong.glsl", "Shaders/Fragment/Phong.glsl")]
    # and by the C++ file's folder: the project's own copy, not the older lab's
    stages = {"Lab5/phong.vert": "vertex", "Lab5/phong.frag": "fragment",
              "App/phong.vert": "vertex", "App/phong.frag": "fragment"}
    found = pairing.find_pairs({"App/main.cpp": 'new Shader("phong.vert", "phong.frag");'},
                               stages)
    assert [(p.vertex, p.fragment) for p in found.pairs] == [("App/phong.vert",
                                                              "App/phong.frag")]


def test_named_unused_and_shader_source_in_the_cpp() -> None:
    cpp = {"App/Scene.cpp": 'auto p = new Shader("lit.vert", "phong.frag");\n',
           "App/Inline.cpp": 'const char* vs = "#version 330\\n"\n  "void main() {}";\n'
                             'const char* raw = R"(\n#version 330\nout vec4 c;\n)";\n'}
    found = pairing.find_pairs(cpp, LAYOUT)
    assert found.named == {"App/res/shaders/lit.vert", "App/res/shaders/phong.frag"}
    assert found.inline == ["App/Inline.cpp:1", "App/Inline.cpp:3"]


def test_the_program_per_role(rubric: Rubric) -> None:
    """model.vert + model.frag is the Phong because the C++ calls it so; a role the C++
    does not pair falls back to the names, among the files the C++ names, without the
    skybox's own vertex shader; a stale copy the C++ never names is not graded."""
    stages = {"res/model.vert": "vertex", "res/model.frag": "fragment",
              "res/sky.vert": "vertex", "res/sky.frag": "fragment",
              "res/lambert.frag": "fragment", "res/old_phong.frag": "fragment",
              "res/constant.frag": "fragment"}
    shaders = {rel: files.ShaderFile(rel, stage, files.role_of(
        [rel.rsplit("/", 1)[-1].split(".")[0]], rubric)) for rel, stage in stages.items()}
    cpp = {"src/Scene.cpp": (
        'auto phongShader = new ShaderProgram("res/model.vert", "res/model.frag");\n'
        'auto sky = new ShaderProgram("res/sky.vert", "res/sky.frag");\n'
        'auto l = loadFragment("res/lambert.frag");\n'
        'auto basicTexture = new ShaderProgram("res/model.vert", "res/constant.frag");\n')}
    found = pairing.find_pairs(cpp, stages)
    chosen, described = trees.choose_programs(shaders, found, rubric)
    got = {c.role: (c.vertex, c.fragment, c.source) for c in chosen}
    assert got == {
        "phong": ("res/model.vert", "res/model.frag", "src/Scene.cpp:1"),
        "constant": ("res/model.vert", "res/constant.frag", "src/Scene.cpp:4"),
        "lambert": ("res/model.vert", "res/lambert.frag", "file names"),
    }
    assert "src/Scene.cpp:2: sky.vert + sky.frag (no role)" in described
    assert sorted(set(stages) - found.named) == ["res/old_phong.frag"]


def test_a_pair_whose_fragment_names_the_role_wins(rubric: Rubric) -> None:
    """A sun drawn with the Phong vertex shader is not the Phong program; the one whose
    fragment file says phong is, wherever it comes."""
    stages = {"phong_vertex.glsl": "vertex", "sun_fragment.glsl": "fragment",
              "lights_vertex.glsl": "vertex", "phong_multi_fragment.glsl": "fragment"}
    shaders = {rel: files.ShaderFile(rel, st, None) for rel, st in stages.items()}
    cpp = {"App.cpp": 'm["sun"] = new Shader("phong_vertex.glsl", "sun_fragment.glsl");\n'
                      'm["lit"] = new Shader("lights_vertex.glsl", "phong_multi_fragment.glsl");\n'}
    chosen, _ = trees.choose_programs(shaders, pairing.find_pairs(cpp, stages), rubric)
    assert [(c.role, c.fragment) for c in chosen] == [("phong", "phong_multi_fragment.glsl")]


def test_a_large_header_without_shader_names_is_not_parsed() -> None:
    big = "int table[] = {" + ", ".join(["1"] * 200_000) + "};\n"
    found = pairing.find_pairs({"lib/model.h": big, "main.cpp":
                                'new Shader("lit.vert", "phong.frag");'}, LAYOUT)
    assert len(found.pairs) == 1 and found.cpp_files == 2
