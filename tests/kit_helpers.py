"""What the tests of handouts and of the student kit share: a tiny assignment the kit's example tracers can
render, its goldens and handout, the kit's Python module, and the C++ programs compiled once a session.

Import the fixtures into a test module (``from kit_helpers import tiny, ...``). pytest makes a fixture
imported into several modules once per module, so the expensive ones (goldens, C++ builds) keep what they
made in :data:`_MADE` and are made once a session.
"""

from __future__ import annotations

import importlib.util
import re
import shlex
import subprocess
import textwrap

import pytest

from conftest import ROOT, require_tool

KIT = ROOT / "kit"

BALL_SCENE = '''\
#usda 1.0
(
    doc = "A mirror ball over a floor, one point light: what the kit's example tracers handle."
    defaultPrim = "World"
    metersPerUnit = 1
    upAxis = "Y"
    renderSettingsPrimPath = "/Render/Settings"
)

def Xform "World"
{
    def Camera "Camera"
    {
        float focalLength = 35
        float horizontalAperture = 36
        float verticalAperture = 27
        double3 xformOp:translate = (0, 1.5, 6)
        float xformOp:rotateX = -10
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]
    }

    def Scope "Looks"
    {
        def Material "Mirror" (prepend apiSchemas = ["WhittedMaterialAPI"])
        {
            color3f whitted:diffuseColor = (0.8, 0.3, 0.2)
            float whitted:kd = 0.5
            float whitted:ks = 0.4
            float whitted:specularExponent = 40
            float whitted:kr = 0.4
        }

        def Material "Floor" (prepend apiSchemas = ["WhittedMaterialAPI"])
        {
            color3f whitted:diffuseColor = (0.7, 0.7, 0.75)
            float whitted:kd = 0.8
        }
    }

    def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        double radius = 1
        double3 xformOp:translate = (0, 1, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
        rel material:binding = </World/Looks/Mirror>
    }

    def Plane "Floor" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        uniform token axis = "Y"
        double width = 8
        double length = 8
        rel material:binding = </World/Looks/Floor>
    }

    def SphereLight "Lamp"
    {
        float inputs:intensity = 0.9
        double3 xformOp:translate = (2, 5, 3)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}

def Scope "Render"
{
    def RenderSettings "Settings" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])
    {
        uniform int2 resolution = (64, 48)
        rel camera = </World/Camera>
        int whitted:maxDepth = 2
        color3f whitted:backgroundColor = (0.2, 0.3, 0.5)
    }
}
'''

BALL_ASSIGNMENT = '''\
title = "A mirror ball (the kit's test)"

[[cases]]
name = "ball"
scene = "scenes/ball.usda"
probes = [[26, 22], [26, 26]]   # the ball, lit and reflecting the sky; the floor in the ball's shadow, then the ball in it
points = 10
'''

BALL_PROBES = ((26, 22), (26, 26))
_MADE: dict = {}  # what the session fixtures made, by fixture name


def _once(name, make):
    if name not in _MADE:
        _MADE[name] = make()
    return _MADE[name]


def write_tiny_assignment(folder):
    """The mirror-ball assignment (one case, ``ball``, two probes) in ``folder``."""
    (folder / "scenes").mkdir(parents=True)
    (folder / "scenes" / "ball.usda").write_text(BALL_SCENE)
    (folder / "assignment.toml").write_text(BALL_ASSIGNMENT)
    return folder


A3_CASES = ("one-level", "depth-2", "textured-floor")  # what the examples trace, and a case with textures


@pytest.fixture(scope="session")
def a3_golden(tmp_path_factory):
    """Goldens of a few cases of Assignment 3 (:data:`A3_CASES`), with their probes and settings."""
    from conftest import a3_subset
    from whitted.cli import main

    def make():
        base = tmp_path_factory.mktemp("a3-golden")
        assignment = a3_subset(base / "a3", list(A3_CASES))
        golden = base / "golden"
        assert main(["golden", str(assignment), "-o", str(golden), "--workers", "1", "--quiet"]) == 0
        return golden

    return _once("a3_golden", make)


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """``(assignment, golden, handout)`` folders of the mirror-ball assignment."""
    from whitted.cli import main

    def make():
        base = tmp_path_factory.mktemp("tiny")
        assignment = write_tiny_assignment(base / "assignment")
        golden, handout = base / "golden", base / "handout"
        assert main(["golden", str(assignment), "-o", str(golden), "--workers", "1", "--quiet"]) == 0
        assert main(["handout", str(assignment), "-o", str(handout)]) == 0
        return assignment, golden, handout

    return _once("tiny", make)


def load_kit():
    """The kit's Python module, imported from its file (as a student imports the handout's copy)."""
    spec = importlib.util.spec_from_file_location("whitted_kit", KIT / "whitted_kit.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def tutorial_compile_command() -> list[str]:
    """The g++ command of docs/submitting.md that builds the C++ example (as the tutorial writes it)."""
    text = (ROOT / "docs" / "submitting.md").read_text()
    line = next(line for line in re.findall(r"^(g\+\+ .*?)(?:\s+#.*)?$", text, re.M) if "example.cpp" in line)
    return shlex.split(line)


CPP_CHECKS = textwrap.dedent(r'''
    // The C++ kit's promises, each printed as one JSON line for the test to read.
    #include "whitted_kit.hpp"
    #include <cmath>
    #include <iostream>
    #include <limits>
    namespace kit = whitted_kit;

    static void refused(const char* what, void (*f)()) {
        try { f(); std::cout << "{\"" << what << "\": null}\n"; }
        catch (const kit::Error& e) { std::cout << "{\"" << what << "\": " << kit::json_string(e.what()) << "}\n"; }
    }

    int main(int argc, char** argv) {
        // Numbers that read back as the same doubles, and strings JSON-escaped, in a snapshot whitted validates.
        kit::Snapshot snap("checks \"quoted\" \\ \x01");
        kit::Probe& probe = snap.probe(3, 4);
        int r = probe.ray("primary", {0.1, 1e-300, -2.5e17}, {0.0, 0.6, 0.8});
        probe.hit(r, 1e-16, "/World/Odd \"name\"\n\u00e9", {1.0 / 3, 2.0 / 3, 0.1 + 0.2}, {0, 0, 1}, true);
        probe.shadow(r, "/World/Sun", {0, 0, 1}, 0.25, std::nullopt, "/World/Glass", 0.5);
        probe.local(r, {0.1, 0.2, 0.3});
        int c = probe.ray("reflected", {1.0 / 3, 2.0 / 3, 0.3}, {0, 0, 1}, 0.5, r);
        probe.color(c, {0.01, 0.02, 0.03});
        probe.color(r, {0.105, 0.21, 0.315});
        snap.write(argv[1]);
        refused("nan", [] { kit::Snapshot s; kit::Probe& p = s.probe(0, 0);
                            p.ray("primary", {0, 0, std::nan("")}, {0, 0, 1}); });
        refused("unit", [] { kit::Snapshot s; kit::Probe& p = s.probe(0, 0); p.ray("primary", {0, 0, 0}, {0, 0, 2}); });
        refused("no_colour", [] { kit::Snapshot s; kit::Probe& p = s.probe(0, 0); p.ray("primary", {0, 0, 0}, {0, 0, 1});
                                  s.dumps(); });
        refused("infinite_t", [] { kit::Snapshot s; kit::Probe& p = s.probe(0, 0); int q = p.ray("primary", {0, 0, 0}, {0, 0, 1});
                                   p.hit(q, std::numeric_limits<double>::infinity(), "/A", {0, 0, 0}, {0, 0, 1}, true); });
        // A PNG of more than one stored deflate block (200 x 150 x 3 + 150 bytes > 65535): a gradient.
        std::vector<double> pixels;
        for (int y = 0; y < 150; ++y)
            for (int x = 0; x < 200; ++x) pixels.insert(pixels.end(), {x / 199.0, y / 149.0, 0.25});
        kit::write_png(std::string(argv[1]) + ".png", 200, 150, pixels);
        // The JSON scene read back, and a texture's exact texels.
        if (argc > 2) {
            kit::Scene scene = kit::load_scene(argv[2]);
            std::cout << "{\"width\": " << scene.settings.width << ", \"eye\": [" << kit::format_double(scene.camera.eye[0]) << ", "
                      << kit::format_double(scene.camera.eye[1]) << ", " << kit::format_double(scene.camera.eye[2])
                      << "], \"materials\": " << scene.materials.size() << ", \"ellipsoids\": " << scene.ellipsoids.size()
                      << ", \"csg_nodes\": " << (scene.csg.empty() ? 0 : scene.csg[0].nodes.size()) << "}\n";
            for (const kit::Texture& t : scene.textures)
                if (t.kind == "image") {
                    kit::Image image = kit::read_pfm(t.pfm);
                    const float* p = image.texel(image.width - 1, 0);
                    std::cout << "{\"texel\": [" << kit::format_double(p[0]) << ", " << kit::format_double(p[1]) << ", "
                              << kit::format_double(p[2]) << "], \"size\": [" << image.width << ", " << image.height << "]}\n";
                    break;
                }
        }
        return 0;
    }
''')


@pytest.fixture(scope="session")
def cpp_programs(tmp_path_factory):
    """``(example, checks)``: the C++ example built by the tutorial's own g++ command, and a program of the kit's checks.

    Both compile at once (two g++ processes), once a session.
    """
    require_tool("g++", "g++")
    return _once("cpp_programs", lambda: _build(tmp_path_factory.mktemp("cpp")))


def _build(folder):
    command = tutorial_compile_command()
    output = command[command.index("-o") + 1]
    example = [*command[: command.index("-o")], "-o", str(folder / output), *command[command.index("-o") + 2 :]]
    example = [str(KIT / "example.cpp") if part.endswith("example.cpp") else part for part in example]
    (folder / "checks.cpp").write_text(CPP_CHECKS)
    checks = ["g++", "-std=c++17", "-O0", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-I", str(KIT), "-o", str(folder / "checks"), str(folder / "checks.cpp")]
    processes = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for c in (example, checks)]
    for process, command in zip(processes, (example, checks)):
        out, _ = process.communicate(timeout=300)
        assert process.returncode == 0, f"{' '.join(command)}:\n{out}"
        assert "warning" not in out, out
    return folder / output, folder / "checks"
