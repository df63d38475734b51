"""rastercli against OpenGL (Mesa's llvmpipe, tests/gl_oracle.py): an oracle nobody here wrote.

The bars are tests/bars.py's GL_DEFAULT (≥ 99.99 % of pixels within 2/255, as the README claims,
PSNR ≥ 50 dB, no bias) on the default scene in every mode with the normal map on and off, and
GL_BLOB (≥ 99.9 %, 54 dB, no bias) on a procedural blob from outside and with the camera inside it
(near-plane clipping); tests/bars.py gives today's numbers they were set from. Trilinear is held
to GL's own mipmaps (glGenerateMipmap, GL_LINEAR_MIPMAP_LINEAR) within GL_TRILINEAR_*, a bar the
two oracles meet against each other (the reference follows the spec's analytic LOD, llvmpipe its
per-quad one) and bilinear does not; observed area with the normal map is checked oracle against
oracle as well, so both rules are held by two oracles written apart. Anisotropic is held to
llvmpipe's own (GL_TEXTURE_MAX_ANISOTROPY 16) within GL_ANISOTROPIC, per scene and size: llvmpipe's
filter is an elliptical weighted average, not the spec's probes, so that bar is loose and set from
measurements (tests/bars.py); the reference holds the spec's definition.

What is left between the two, and why (each measured; see gl_oracle.py's docstring for the
conventions): llvmpipe interpolates attributes and depth over the triangle as given, while
rastercli interpolates over the triangle snapped to the 1/256-pixel grid. That moves a texel
boundary by up to ~1/512 pixel times the texture's gradient, so a few pixels sitting right on one
fetch the neighbouring texel (0.002-0.08 % of pixels, up to ~180/255 each). Snapping in GL's vertex
shader as well (`presnap`) takes the default scene down to ≤ 1/255 everywhere, which the last
tests pin down; the rest is float32 (GL) against float64 (rastercli): a vertex within float32
error of a snap boundary lands one sub-pixel step away, and a sample within ~0.001 pixel of that
shared edge goes to the neighbouring triangle.

Skips, with the reason, where no EGL context can be made; under CI (CI set) that is a failure,
because .ci/run installs Mesa's EGL packages.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rastercli import Renderer, load_scene
from rastercli.compare import difference
from rastercli.scene import Camera, Light, Scene, Textures, override
from tests.bars import GL_ANISOTROPIC, GL_BLOB, GL_DEFAULT, GL_TRILINEAR_DEFAULT, \
    GL_TRILINEAR_TEXTURED
from tests.helpers import (MODES, TEXTURED, blob_scene, reference_of, require_gl,
                           screen_to_view, tiny_scene, with_mode, with_render, write_obj,
                           write_png)
from tests.models import write_blob, write_maps


@pytest.fixture(scope="module")
def gl():
    from tests import gl_oracle

    require_gl("the OpenGL cross-check")
    renderers: list = []

    def make(scene, **options):
        renderer = gl_oracle.GLRenderer(scene, **options)
        renderers.append(renderer)
        return renderer

    yield make
    for renderer in renderers:
        renderer.release()


@pytest.mark.parametrize("t", [0.0, 1.0])
@pytest.mark.parametrize("normal_map", [True, False], ids=["normal-map", "no-normal-map"])
@pytest.mark.parametrize("mode", MODES)
def test_the_default_scene_agrees_with_gl(gl, default_scene, mode, normal_map, t):
    scene = with_mode(default_scene, mode, normal_map)
    GL_DEFAULT.check(gl(scene).render(t), Renderer(scene).render(t))


# The two oracles against each other on the rules rastercli is held to: each was written apart
# (the reference in numpy from the spec, GL's shading in GLSL, GL's own rasterizer and filtering).

@pytest.mark.parametrize("t", [0.0, 1.0])
def test_the_oracles_agree_on_observed_area_with_the_normal_map(gl, default_scene, t):
    scene = with_mode(default_scene, "observed-area", True)
    GL_DEFAULT.check(gl(scene).render(t), reference_of(scene, t))


TRILINEAR_BARS = {"default": GL_TRILINEAR_DEFAULT, "textured": GL_TRILINEAR_TEXTURED}


def trilinear_scene(name: str) -> Scene:
    scene = load_scene() if name == "default" else override(load_scene(TEXTURED), size=(640, 360))
    return with_mode(scene, "combined", True)


@pytest.mark.parametrize("name", sorted(TRILINEAR_BARS))
def test_the_oracles_agree_on_trilinear_and_the_bar_tells_it_from_bilinear(gl, name):
    scene = trilinear_scene(name)
    expected = gl(scene, texture_filter="trilinear").render(0.5)
    bar = TRILINEAR_BARS[name]
    bar.check(expected, reference_of(scene, 0.5, texture_filter="trilinear"))
    assert bar.failures(expected, reference_of(scene, 0.5, texture_filter="bilinear"))


@pytest.mark.parametrize("name", sorted(TRILINEAR_BARS))
def test_trilinear_agrees_with_gl_mipmaps(gl, name):
    scene = with_render(trilinear_scene(name), filter="trilinear")
    TRILINEAR_BARS[name].check(gl(scene).render(0.5), Renderer(scene).render(0.5))


def anisotropic_scene(name: str, size: tuple[int, int]) -> Scene:
    scene = override(load_scene() if name == "default" else load_scene(TEXTURED), size=size)
    return with_render(with_mode(scene, "combined", True), filter="anisotropic")


@pytest.mark.parametrize("name, size", sorted(GL_ANISOTROPIC))
def test_anisotropic_agrees_with_gl_anisotropic_filtering(gl, name, size):
    scene = anisotropic_scene(name, size)
    expected = gl(scene).render(0.5)  # GL_TEXTURE_MAX_ANISOTROPY = max_anisotropy = 16
    bar = GL_ANISOTROPIC[(name, size)]
    bar.check(expected, Renderer(scene).render(0.5))
    assert bar.failures(expected, Renderer(with_render(scene, filter="bilinear")).render(0.5))


@pytest.mark.parametrize("name", ["default", "textured"])
def test_the_oracles_agree_on_anisotropic(gl, name):
    scene = anisotropic_scene(name, (640, 480))
    GL_ANISOTROPIC[(name, (640, 480))].check(gl(scene).render(0.5), reference_of(scene, 0.5))


# The blob of tests/models.py: mirrored UVs, n-gon poles, faces without vn, repeating uv.
@pytest.fixture(scope="module")
def blob(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gl-blob")
    mesh = write_blob(folder / "blob.obj")
    return mesh, Textures(**write_maps(folder, "blob", 512, seed=11, suffix=".png"))


BLOB_CASES = [(m, True) for m in MODES] + [(m, False) for m in MODES if m != "depth"]


@pytest.mark.parametrize("mode, normal_map", BLOB_CASES)
def test_the_camera_inside_a_mesh_agrees_with_gl(gl, blob, mode, normal_map):
    # Close to the wall and looking along it, with a near plane that cuts through the wall: the
    # cut triangles cover a tenth of the frame and the background shows through the cut. From
    # inside only back faces face the camera, so culling is off.
    camera = Camera(position=(0.0, 0.0, 31.5), target=(10.0, -2.0, 31.0), fov=70.0, near=2.0)
    scene = with_mode(blob_scene(*blob, camera, cull="none"), mode, normal_map)
    t = 0.4
    renderer = Renderer(scene)
    frame = renderer.render_frame(t)
    cut = np.isin(frame.triangle_ids, _triangles_crossing_the_near_plane(renderer, t))
    assert cut.sum() > 0.05 * cut.size and (frame.triangle_ids < 0).sum() > 0.05 * cut.size
    oracle = gl(scene, with_ids=True)
    covered = oracle.render_buffers(t)["covered"]
    assert (covered != (frame.triangle_ids >= 0)).sum() <= 1e-4 * covered.size  # the same cut
    GL_BLOB.check(oracle.render(t), frame.image)


@pytest.mark.parametrize("mode, normal_map", BLOB_CASES)
def test_a_mesh_from_outside_agrees_with_gl(gl, blob, mode, normal_map):
    camera = Camera(position=(4.0, 6.0, 0.0), target=(0.0, 0.0, 40.0))
    scene = with_mode(blob_scene(*blob, camera, cull="back"), mode, normal_map)
    GL_BLOB.check(gl(scene).render(0.7), Renderer(scene).render(0.7))


def _triangles_crossing_the_near_plane(renderer: Renderer, t: float) -> np.ndarray:
    from rastercli.transforms import clip_from_view, view_from_world, world_from_object

    scene = renderer.scene
    m = (world_from_object(scene.vehicle, t) @ view_from_world(scene.camera)
         @ clip_from_view(scene.camera, scene.render.width / scene.render.height))
    positions = np.concatenate([renderer.mesh.positions, np.ones((renderer.mesh.vertex_count, 1))],
                               axis=1) @ m
    behind = positions[:, 2] < 0.0
    corners = behind[renderer.mesh.triangles]
    return np.flatnonzero(corners.any(axis=1) & ~corners.all(axis=1))


# What GL sees, pixel for pixel: which triangle is visible where, and its z/w.

@pytest.mark.parametrize("t", [0.0, 2.0, 3.0])
def test_visibility_agrees_with_gl(gl, default_scene, t):
    scene = with_mode(default_scene, "depth", False)
    frame = Renderer(scene).render_frame(t)
    buffers = gl(scene, with_ids=True).render_buffers(t)
    covered = frame.triangle_ids >= 0
    # Coverage and the visible triangle differ only on samples within float32 error of an edge
    # (3 pixels at t = 2, none at t = 0).
    assert (covered != buffers["covered"]).sum() <= 1e-4 * covered.size
    assert (frame.triangle_ids != buffers["triangle_ids"]).sum() <= 1e-4 * covered.size


@pytest.mark.parametrize("t", [0.0, 2.0, 3.0])
def test_gl_depth_is_the_spec_z_over_w(gl, default_scene, t):
    # GL's window depth is the spec's z/w (clip control ZERO_TO_ONE, reversed-Z undone), not
    # GL's default (z/w + 1)/2, which would be 5e-4 off here. Snapped in GL too (presnap), the
    # depth planes are the same and only float32 is left: ≤ 3e-7 measured; unsnapped, steep
    # triangles reach 1.3e-5 on a few pixels.
    scene = with_mode(default_scene, "depth", False)
    frame = Renderer(scene).render_frame(t)
    buffers = gl(scene, with_ids=True, presnap=True).render_buffers(t)
    both = (frame.triangle_ids == buffers["triangle_ids"]) & (frame.triangle_ids >= 0)
    dz = np.abs(frame.depth[both] - buffers["depth"][both])
    assert dz.max() < 1e-6, f"z/w differs by up to {dz.max():.3g}"


@pytest.mark.parametrize("mode", MODES)
def test_with_snapped_attributes_gl_agrees_to_one_step(gl, default_scene, mode):
    # The one systematic difference, removed: GL then interpolates over the snapped triangle too.
    scene = with_mode(default_scene, mode, True)
    result = difference(gl(scene, presnap=True).render(0.0), Renderer(scene).render(0.0),
                        tolerance=1)
    assert result.share_over_tolerance <= 1e-4, result.summary()


# The conventions of gl_oracle.py, checked on tiny scenes where the answer is exact.

def _grid(tmp_path, size=16):
    """Quads in pixel coordinates with vertices on pixel centres, pixel edges and in between, on
    a tilted plane; alternate diagonals; some triangles wound the other way."""
    xs = [1.5, 4.0, 6.5, 7.25, 9.5, 12.0, 14.5]
    ys = [1.5, 3.0, 5.5, 8.5, 10.75, 14.5]
    points = [(x, y) for y in ys for x in xs]
    positions = np.concatenate([screen_to_view([p], size, 1.0 + 0.1 * p[0] + 0.05 * p[1])
                                for p in points])
    n = len(xs)
    triangles = []
    for j in range(len(ys) - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
            triangles += [[a, b, c], [a, c, d]] if (i + j) % 2 else [[a, b, d], [b, c, d]]
    for k in (0, 3, 7, 10, 21):
        triangles[k] = triangles[k][::-1]
    return write_obj(tmp_path / "grid.obj", positions, triangles,
                     normals=np.tile([0.0, 0.0, -1.0], (len(points), 1)))


@pytest.mark.parametrize("cull", ["none", "back", "front"])
def test_gl_covers_exactly_the_samples_rastercli_covers(gl, tmp_path, cull):
    # The top-left rule on edges through pixel centres, the y flip and the front-face winding.
    scene = tiny_scene(_grid(tmp_path), cull=cull)
    frame = Renderer(scene).render_frame(count_coverage=True)
    buffers = gl(scene, with_ids=True).render_buffers(0.0)
    np.testing.assert_array_equal(buffers["covered"], frame.coverage > 0)
    np.testing.assert_array_equal(buffers["triangle_ids"], frame.triangle_ids)


def test_gl_puts_a_clockwise_triangle_where_the_spec_says(gl, tmp_path):
    # Screen (2, 2), (12, 2), (2, 6) is clockwise with y down: a front face, in the top-left.
    positions = screen_to_view([(2, 2), (12, 2), (2, 6)], 16, 1.0)
    front = write_obj(tmp_path / "front.obj", positions, [[0, 1, 2]])
    back = write_obj(tmp_path / "back.obj", positions, [[0, 2, 1]])
    covered = gl(tiny_scene(front, cull="back")).render_buffers(0.0)["covered"]
    rows, cols = np.nonzero(covered)
    assert covered.sum() > 0 and rows.min() == 2 and rows.max() <= 5 and cols.min() == 2
    assert covered[2, 9] and not covered[5, 9]  # the long edge is at the top
    assert not gl(tiny_scene(back, cull="back")).render_buffers(0.0)["covered"].any()
    np.testing.assert_array_equal(gl(tiny_scene(back, cull="front")).render_buffers(0.0)["covered"],
                                  covered)


def test_gl_clips_at_the_spec_near_plane(gl, tmp_path):
    # A wall facing the camera just in front of near and one just behind it: only the first shows.
    # GL's default clip volume (-w ≤ z ≤ w) would keep both.
    near = 1.0
    quad = [(0, 0), (16, 0), (16, 16), (0, 16)]
    triangles = [[0, 1, 2], [0, 2, 3]]
    shows = write_obj(tmp_path / "in.obj", screen_to_view(quad, 16, near * 1.001), triangles)
    hidden = write_obj(tmp_path / "out.obj", screen_to_view(quad, 16, near * 0.999), triangles)
    assert gl(tiny_scene(shows, near=near)).render_buffers(0.0)["covered"].all()
    assert not gl(tiny_scene(hidden, near=near)).render_buffers(0.0)["covered"].any()


def test_gl_rejects_what_lies_beyond_far(gl, tmp_path):
    far = 10.0
    quad = [(0, 0), (16, 0), (16, 16), (0, 16)]
    triangles = [[0, 1, 2], [0, 2, 3]]
    shows = write_obj(tmp_path / "in.obj", screen_to_view(quad, 16, far * 0.999), triangles)
    hidden = write_obj(tmp_path / "out.obj", screen_to_view(quad, 16, far * 1.001), triangles)
    assert gl(tiny_scene(shows, far=far)).render_buffers(0.0)["covered"].all()
    assert not gl(tiny_scene(hidden, far=far)).render_buffers(0.0)["covered"].any()


def test_gl_samples_textures_as_the_spec_says(gl, tmp_path):
    # A 4×2 texture across a square with u in [-1, 1] and v in [0, 2]: repeat, row 0 at the top.
    texels = np.arange(4 * 2 * 3, dtype=np.uint8).reshape(2, 4, 3) * 10
    diffuse = write_png(tmp_path / "d.png", texels)
    positions = screen_to_view([(0, 0), (16, 0), (16, 16), (0, 16)], 16, 1.0)
    uvs = [(-1.0, 0.0), (1.0, 0.0), (1.0, 2.0), (-1.0, 2.0)]
    mesh = write_obj(tmp_path / "q.obj", positions, [[0, 1, 2], [0, 2, 3]], uvs=uvs,
                     normals=np.tile([0.0, 0.0, -1.0], (4, 1)))
    scene = tiny_scene(mesh, mode="diffuse", textures=Textures(diffuse=diffuse))
    scene = dataclasses.replace(scene, light=Light(direction=(0.0, 0.0, 1.0), intensity=math.pi))
    # n = (0, 0, -1) faces the light head on: OA = 1, and E/π = 1, so diffuse = albedo.
    image = gl(scene).render(0.0)
    y, x = np.mgrid[0:16, 0:16]
    u, v = (x + 0.5) / 16 * 2 - 1, (y + 0.5) / 16 * 2
    col, row = np.floor(u * 4).astype(int) % 4, np.floor(v * 2).astype(int) % 2
    np.testing.assert_array_equal(image, texels[row, col])
