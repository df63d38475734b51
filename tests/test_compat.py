"""`render.compat = "course"`: each of the course framework's four differences on its own, as
the only change against the default render, then all four from the command line."""

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from rastercli import Renderer, compat, load_scene
from rastercli.assets import load_vehicle
from rastercli.cli import main
from rastercli.errors import SceneError
from rastercli.mesh import compute_tangents
from rastercli.scene import override
from rastercli.transforms import clip_from_view, view_from_world, world_from_object

SIZE = (160, 120)


@pytest.fixture
def only(monkeypatch):
    """compat = "course" with only the given differences."""
    def use(*differences):
        monkeypatch.setitem(compat.DIFFERENCES, "course", frozenset(differences))
    return use


def course(scene):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, compat="course"))


def default_and_course(scene, t=0.0):
    default = Renderer(scene).render_frame(t, float_color=True)
    return default, Renderer(course(scene)).render_frame(t)


def test_truncation_is_floor_of_the_same_float_colour(only):
    only(compat.TRUNCATE)
    default, truncated = default_and_course(override(load_scene(), size=SIZE))
    assert np.array_equal(truncated.image, np.floor(default.color * 255).astype(np.uint8))
    assert np.array_equal(truncated.triangle_ids, default.triangle_ids)
    step = default.image.astype(int) - truncated.image
    assert set(np.unique(step)) == {0, 1} and (step == 1).mean() > 0.5


def corner_handedness(renderer, ids):
    """Per pixel: whether every corner of its triangle has handedness +1, and −1."""
    handedness = compute_tangents(renderer.mesh)[1][renderer.mesh.triangles]  # (M, 3)
    covered = ids >= 0
    right = np.zeros(ids.shape, bool)
    left = np.zeros(ids.shape, bool)
    right[covered] = (handedness[ids[covered]] > 0).all(axis=1)
    left[covered] = (handedness[ids[covered]] < 0).all(axis=1)
    return right, left


def test_the_binormal_without_handedness_changes_only_mirrored_triangles(only):
    only(compat.BINORMAL)
    scene = override(load_scene(), size=SIZE)
    default, unhanded = default_and_course(scene, t=2.5)  # the car's mirrored side in view
    right, left = corner_handedness(Renderer(scene), default.triangle_ids)
    assert right.sum() > 0 and left.sum() > 0
    differs = (default.image != unhanded.image).any(axis=-1)
    assert not differs[right].any()
    assert differs[left].mean() > 0.5


def test_per_face_tangents_are_each_triangles_own(only):
    only(compat.FACE_TANGENTS)
    scene = override(load_scene(), size=SIZE)
    default, per_face = default_and_course(scene)
    # The same triangles cover the same pixels; only the tangents, and so the shading, moved.
    assert np.array_equal(per_face.triangle_ids, default.triangle_ids)
    assert np.array_equal(per_face.depth, default.depth)
    assert (per_face.image != default.image).any(axis=-1).sum() >= 10
    mesh, materials = load_vehicle(Renderer(scene).scene, ("diffuse", "specular", "gloss",
                                                           "normal"))
    unwelded = compat.unwelded(mesh)
    renderer = Renderer(course(scene), unwelded, materials)
    assert np.array_equal(renderer.render(), per_face.image)
    # The spec's per-triangle T, made perpendicular to each corner's normal.
    tangents = compute_tangents(unwelded)[0].reshape(-1, 3, 3)
    p = mesh.positions.astype(np.float64)[mesh.triangles]
    uv = mesh.uvs.astype(np.float64)[mesh.triangles]
    e0, e1 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    dx, dy = uv[:, 1:, 0] - uv[:, :1, 0], uv[:, 1:, 1] - uv[:, :1, 1]
    det = dx[:, 0] * dy[:, 1] - dx[:, 1] * dy[:, 0]
    usable = np.flatnonzero(np.abs(det) > 1e-6)[:200]
    face_t = (e0 * dy[:, 1:2] - e1 * dy[:, 0:1]) / det[:, None]
    n = mesh.normals.astype(np.float64)[mesh.triangles]
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    expected = face_t[:, None] - n * np.einsum("tkc,tc->tk", n, face_t)[..., None]
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    assert np.abs(tangents[usable] - expected[usable]).max() < 1e-5


def test_a_triangle_past_the_near_plane_is_dropped_not_clipped(only):
    only(compat.NEAR_CULL)
    base = load_scene()  # 640×480: the near plane cuts a few hundred of its pixels
    scene = dataclasses.replace(base, camera=dataclasses.replace(base.camera, near=48.5))
    default, culled = default_and_course(scene)
    renderer = Renderer(scene)
    resolved = renderer.scene
    clip_from_object = world_from_object(resolved.vehicle, 0.0) @ view_from_world(
        resolved.camera) @ clip_from_view(resolved.camera, 640 / 480)
    z = (renderer.mesh.positions.astype(np.float64) @ clip_from_object[:3, 2]
         + clip_from_object[3, 2])
    crossing = (z[renderer.mesh.triangles] < 0).any(axis=1)
    default_ids, culled_ids = default.triangle_ids, culled.triangle_ids
    assert crossing[default_ids[default_ids >= 0]].sum() > 100  # clipped, and visible
    assert not crossing[culled_ids[culled_ids >= 0]].any()
    kept = (default_ids >= 0) & ~crossing[np.maximum(default_ids, 0)]
    assert np.array_equal(culled_ids[kept], default_ids[kept])
    assert np.array_equal(culled.image[kept], default.image[kept])
    assert (culled_ids[~kept & (default_ids >= 0)] != default_ids[~kept & (default_ids >= 0)]).all()


def test_compat_course_on_the_command_line_and_in_the_scene(tmp_path):
    out = tmp_path / "course.png"
    args = ["render", "--size", f"{SIZE[0]}x{SIZE[1]}", "--compat", "course", "-o", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    scene = course(override(load_scene(), size=SIZE))
    assert np.array_equal(np.asarray(Image.open(out)), Renderer(scene).render())
    assert not np.array_equal(np.asarray(Image.open(out)),
                              Renderer(override(load_scene(), size=SIZE)).render())
    assert load_scene().render.compat == "none"
    with pytest.raises(SceneError, match="render.compat"):
        dataclasses.replace(load_scene().render, compat="handout")
