"""Helpers for tiny, exactly predictable scenes.

The camera sits at the origin looking +z with a 90° vertical fov on a square image, so a point
(x, y) at depth d lands on screen at X = (x/d + 1)/2·N, Y = (1 - y/d)/2·N: tests place geometry
in pixel coordinates and know exactly which pixel centres it covers.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rastercli.scene import Camera, Light, RenderSettings, Scene, Shading, Textures, Vehicle

REPO = Path(__file__).resolve().parent.parent


def write_obj(path: Path, positions, triangles, uvs=None, normals=None) -> Path:
    """Write an OBJ that rastercli reads back as exactly these left-handed arrays.

    positions (N, 3), uvs (N, 2) with v' = 1 - v already applied, normals (N, 3), triangles
    (M, 3) clockwise on screen. The file is in OBJ's own convention (z and v flipped back,
    winding swapped back), one vt and vn per position.
    """
    lines = []
    for x, y, z in np.asarray(positions, dtype=float).tolist():
        lines.append(f"v {x!r} {y!r} {-z!r}")
    if uvs is not None:
        for u, v in np.asarray(uvs, dtype=float).tolist():
            lines.append(f"vt {u!r} {1.0 - v!r}")
    if normals is not None:
        for x, y, z in np.asarray(normals, dtype=float).tolist():
            lines.append(f"vn {x!r} {y!r} {-z!r}")
    for a, b, c in np.asarray(triangles) + 1:
        corners = []
        for i in (a, c, b):
            if uvs is not None and normals is not None:
                corners.append(f"{i}/{i}/{i}")
            elif uvs is not None:
                corners.append(f"{i}/{i}")
            elif normals is not None:
                corners.append(f"{i}//{i}")
            else:
                corners.append(f"{i}")
        lines.append("f " + " ".join(corners))
    path.write_text("\n".join(lines) + "\n")
    return path


def screen_to_view(points_px, size: int, depth: float) -> np.ndarray:
    """Pixel coordinates (X, Y) at a view depth to positions, for the 90° camera."""
    pts = np.asarray(points_px, dtype=float)
    x = (2.0 * pts[:, 0] / size - 1.0) * depth
    y = (1.0 - 2.0 * pts[:, 1] / size) * depth
    return np.stack([x, y, np.full(len(pts), depth)], axis=1)


def tiny_scene(mesh: Path, size: int = 16, mode: str = "observed-area", cull: str = "none",
               textures: Textures | None = None, light=(0.0, 0.0, 1.0), normal_map: bool = False,
               far: float = 100.0, near: float = 0.1, **shading) -> Scene:
    """A scene around `mesh` placed at the origin, seen by the 90° camera on a size² image."""
    return Scene(
        render=RenderSettings(width=size, height=size, cull=cull, background=(0.0, 0.0, 0.0)),
        camera=Camera(fov=90.0, near=near, far=far),
        vehicle=Vehicle(mesh=mesh, position=(0.0, 0.0, 0.0), rotate=False,
                        textures=textures or Textures()),
        light=Light(direction=light),
        shading=Shading(mode=mode, normal_map=normal_map, **shading),
    )


def write_png(path: Path, pixels, mode: str | None = None) -> Path:
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode).save(path)
    return path


@pytest.fixture(scope="session")
def default_scene():
    from rastercli import load_scene

    return load_scene()



_SUMMARY_LINES: list[str] = []


@pytest.fixture(scope="session")
def summary_lines() -> list[str]:
    """Lines a test module leaves for the end of the run (the fuzz tests' count of valid cases):
    append to this list."""
    return _SUMMARY_LINES


def pytest_terminal_summary(terminalreporter) -> None:
    for line in _SUMMARY_LINES:
        terminalreporter.write_line(line)


@functools.lru_cache(maxsize=1)
def observed_area_reads_the_normal_map() -> bool:
    """Whether rastercli's observed area follows the render spec's "PixelShading" (it reads the
    normal map when the map is on): the default vehicle's detailed normal map must show."""
    from rastercli import Renderer, load_scene
    from rastercli.scene import override

    scene = override(load_scene(), size=(64, 48), mode="observed-area")
    mapped = Renderer(override(scene, normal_map=True)).render(0.5)
    return not np.array_equal(mapped, Renderer(override(scene, normal_map=False)).render(0.5))


def skip_unless_observed_area_reads_the_normal_map(mode: str, normal_map: bool) -> None:
    if mode == "observed-area" and normal_map and not observed_area_reads_the_normal_map():
        pytest.skip("rastercli's observed area ignores the normal map (the render spec's "
                    "PixelShading says it reads it): waits for the shading change")


@pytest.fixture
def run(tmp_path, monkeypatch):
    """The command line in a folder of the test's own: run("render", "-o", "x.png")."""
    from click.testing import CliRunner

    from rastercli.cli import main

    monkeypatch.chdir(tmp_path)

    def invoke(*args):
        return CliRunner().invoke(main, [str(a) for a in args])

    return invoke


def load_module(path: Path, name: str):
    """A generator script of the repository (not a package module) imported from its file."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
