"""The helpers the test modules share: tiny, exactly predictable scenes, files written for a
test, the scenes the cross-checks use and the variations of a scene they make.

The tiny scenes: the camera sits at the origin looking +z with a 90° vertical fov on a square
image, so a point (x, y) at depth d lands on screen at X = (x/d + 1)/2·N, Y = (1 - y/d)/2·N: tests
place geometry in pixel coordinates and know exactly which pixel centres it covers.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rastercli.scene import Camera, Light, RenderSettings, Scene, Shading, Textures, Vehicle
from tests.reference_renderer import render_reference

REPO = Path(__file__).resolve().parent.parent
TEXTURED = REPO / "scenes" / "textured" / "textured.toml"  # four 1024² maps
MODES = ["observed-area", "diffuse", "specular", "combined", "depth"]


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


def load_module(path: Path, name: str):
    """A generator script of the repository (not a package module) imported from its file."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def with_mode(scene: Scene, mode: str, normal_map: bool) -> Scene:
    return dataclasses.replace(scene, shading=dataclasses.replace(scene.shading, mode=mode,
                                                                  normal_map=normal_map))


def with_render(scene: Scene, **settings) -> Scene:
    """The scene with these [render] settings; one rastercli does not take is an error."""
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **settings))


def blob_scene(mesh: Path, textures: Textures, camera: Camera, size=(320, 240),
               cull: str = "back") -> Scene:
    """The blob of tests/models.py (write_blob, write_maps) 40 units ahead and yawed, in the
    default light and shading."""
    return Scene(
        render=RenderSettings(width=size[0], height=size[1], cull=cull),
        camera=camera,
        vehicle=Vehicle(mesh=mesh, position=(0.0, 0.0, 40.0), textures=textures, yaw=0.3),
        light=Light(),
        shading=Shading(),
    )


def reference_of(scene: Scene, t: float, texture_filter: str | None = None) -> np.ndarray:
    """The reference's frame of a rastercli scene; texture_filter overrides the scene's."""
    s = scene
    return render_reference(
        s.vehicle.mesh, width=s.render.width, height=s.render.height, t=t,
        camera_position=s.camera.position, camera_target=s.camera.look_at, fov_deg=s.camera.fov,
        near=s.camera.near, far=s.camera.far, vehicle_position=s.vehicle.position,
        yaw=s.vehicle.yaw, scale=s.vehicle.scale, rotation_speed=s.vehicle.rotation_speed,
        rotate=s.vehicle.rotate, light_direction=s.light.direction,
        light_intensity=s.light.intensity, mode=s.shading.mode,
        normal_map=s.shading.normal_map,
        shininess=s.shading.shininess, ambient=s.shading.ambient,
        background=s.render.background, cull=s.render.cull,
        texture_filter=texture_filter or s.render.filter, msaa=s.render.msaa,
        centroid=s.render.centroid,
        max_anisotropy=s.render.max_anisotropy, specular_aa=s.render.specular_aa,
        lod_bias=s.render.lod_bias,
        **{kind: getattr(s.vehicle.textures, kind) for kind in ("diffuse", "normal", "specular", "gloss")},
    )


def require_gl(what: str) -> None:
    """Skip, saying why, when no OpenGL context can be made (no EGL, no Mesa drivers); under CI
    (CI set: .ci/run installs Mesa's EGL packages) fail instead, naming what needs it."""
    from tests import gl_oracle

    context, reason = gl_oracle.gl_context_or_reason()
    if context is None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run {what}, but: {reason}")
        pytest.skip(f"no OpenGL: {reason}")
