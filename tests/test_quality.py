"""Quality settings: supersampling and bilinear filtering, with exact expectations."""

import dataclasses
import math

import numpy as np
import pytest

from rastercli import Renderer, SceneError, load_scene
from rastercli.scene import Light, RenderSettings, Textures
from tests.helpers import REPO, TEXTURED, screen_to_view, tiny_scene, with_render, write_obj, \
    write_png


def half_plane(tmp_path, edge_x):
    """A white (observed area 1) quad from x = 0 to edge_x over the whole 16×16 screen."""
    positions = screen_to_view([(0, 0), (edge_x, 0), (edge_x, 16), (0, 16)], 16, 1.0)
    return write_obj(tmp_path / "half.obj", positions, [[0, 1, 2], [0, 2, 3]],
                     normals=[[0, 0, -1]] * 4)


@pytest.mark.parametrize("grid", ["regular", "rotated"])
def test_four_samples_average_an_edge_through_a_pixel_centre(tmp_path, grid):
    scene = tiny_scene(half_plane(tmp_path, 7.5), cull="none")
    single = Renderer(scene).render()
    # Column 7's centre lies on the quad's right edge, which does not own it (top-left rule).
    assert (single[:, :7] == 255).all() and (single[:, 7:] == 0).all()
    image = Renderer(with_render(scene, samples=4, sample_grid=grid)).render()
    # Two of the four samples of column 7 lie left of x = 7.5: half white, rounded to even.
    assert (image[:, :7] == 255).all() and (image[:, 8:] == 0).all()
    assert (image[:, 7] == 128).all()


def test_sixteen_samples_measure_coverage_in_sixteenths(tmp_path):
    scene = with_render(tiny_scene(half_plane(tmp_path, 7.3), cull="none"), samples=16)
    image = Renderer(scene).render()
    # A 4×4 grid at x offsets 0.125, 0.375, ...: one column of samples (x = 7.125) is covered.
    assert (image[:, 7] == round(255 * 4 / 16)).all()


def test_sample_positions():
    regular = RenderSettings(samples=4).sample_offsets()
    assert sorted(regular) == [(-0.25, -0.25), (-0.25, 0.25), (0.25, -0.25), (0.25, 0.25)]
    rotated = RenderSettings(samples=16, sample_grid="rotated").sample_offsets()
    xs, ys = zip(*rotated)
    assert len(set(xs)) == 16 and len(set(ys)) == 16  # every sample has its own row and column
    assert all(-0.5 < v < 0.5 for v in xs + ys)
    assert RenderSettings().sample_offsets() == [(0.0, 0.0)]


def _one_pass_per_sample(monkeypatch, scene):
    """A Renderer that supersamples in a pass per sample position, as the rotated grid does."""
    from rastercli import pipeline

    with monkeypatch.context() as patch:
        patch.setattr(pipeline, "SAMPLE_GRID_BYTES", 0)
        renderer = Renderer(scene)
    assert renderer._grid == 1
    return renderer


@pytest.mark.parametrize("changes", [
    {"samples": 4, "filter": "bilinear"},
    {"samples": 4, "filter": "trilinear"},
    {"samples": 4, "filter": "anisotropic", "max_anisotropy": 8},
    {"samples": 16},
    {"samples": 4, "mode": "depth"},
    {"samples": 4, "background": "transparent"},
    {"samples": 4, "mode": "observed-area", "normal_map": True},
], ids=["4-bilinear", "4-trilinear", "4-anisotropic", "16", "4-depth", "4-transparent", "4-observed-area"])
def test_the_regular_grid_in_one_pass_is_a_pass_per_sample(monkeypatch, default_scene, changes):
    from rastercli.scene import override

    changes = dict(changes)
    normal_map = changes.pop("normal_map", None)
    mode = changes.pop("mode", None)
    scene = with_render(override(default_scene, size=(320, 240), mode=mode), **changes)
    if normal_map is not None:
        scene = dataclasses.replace(
            scene, shading=dataclasses.replace(scene.shading, normal_map=normal_map))
    grid = Renderer(scene)
    assert grid._grid == math.isqrt(scene.render.samples)  # one screen of m × m samples a pixel
    passes = _one_pass_per_sample(monkeypatch, scene)
    for t in (0.0, 0.7, 2.9):
        expected = passes.render_frame(t, count_coverage=True)
        frame = grid.render_frame(t, count_coverage=True)
        np.testing.assert_array_equal(frame.image, expected.image)
        # The buffers of the last sample, as the last pass leaves them.
        np.testing.assert_array_equal(frame.triangle_ids, expected.triangle_ids)
        np.testing.assert_array_equal(frame.depth, expected.depth)
        np.testing.assert_array_equal(frame.coverage, expected.coverage)
        assert (frame.triangle_ids >= 0).sum() > 5000


HARD_SCENES = sorted((REPO / "scenes" / "hard").glob("*/*.toml"))


@pytest.mark.parametrize("path", HARD_SCENES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_the_grid_is_a_pass_per_sample_on_every_hard_case(monkeypatch, path):
    # Near-plane and guard-band clipping (the grid's guard band is m times narrower in pixels),
    # slivers, ties, extreme scales: the same pixels.
    scene = load_scene(path)
    scene = with_render(scene, samples=4)
    grid = Renderer(scene)
    assert grid._grid == 2
    passes = _one_pass_per_sample(monkeypatch, scene)
    for t in (0.0, 0.9):
        np.testing.assert_array_equal(grid.render(t), passes.render(t))


@pytest.mark.parametrize("changes", [{"sample_grid": "rotated"}, {"width": 4096, "height": 4096},
                                     {"width": 8192, "height": 16}])
def test_the_grid_falls_back_to_a_pass_per_sample(changes):
    from rastercli.pipeline import sample_grid_side

    assert sample_grid_side(RenderSettings(samples=16)) == 4
    assert sample_grid_side(RenderSettings(samples=16, **changes)) == 1


def test_only_square_sample_counts():
    with pytest.raises(SceneError, match="render.samples: must be 1, 4, 16 or 64, got 2"):
        RenderSettings(samples=2)


def test_bilinear_filtering_blends_the_neighbouring_texels(tmp_path):
    # u runs 0 → 1 across the 8-pixel-wide screen over a 2×1 map of black and white: nearest
    # shows two halves, bilinear a ramp that wraps at the edges (repeat).
    size = 8
    corners = [(0.0, 0.0), (16.0, 0.0), (0.0, 16.0)]
    positions = screen_to_view(corners, size, 1.0)
    uvs = np.asarray(corners) / size
    mesh = write_obj(tmp_path / "ramp.obj", positions, [[0, 1, 2]], uvs, [[0, 0, -1]] * 3)
    texture = write_png(tmp_path / "bw.png", [[[0, 0, 0], [255, 255, 255]]])
    scene = tiny_scene(mesh, size=size, mode="diffuse", textures=Textures(diffuse=texture))
    scene = dataclasses.replace(scene, light=Light(direction=(0, 0, 1), intensity=math.pi))
    nearest = Renderer(scene).render()[0, :, 0]
    assert nearest.tolist() == [0, 0, 0, 0, 255, 255, 255, 255]
    bilinear = Renderer(with_render(scene, filter="bilinear")).render()[0, :, 0]
    # Pixel x samples u = (x + 0.5)/8, i.e. texel coordinate 2u - 0.5.
    t = 2 * (np.arange(size) + 0.5) / size - 0.5
    frac = t - np.floor(t)
    left = np.where(np.floor(t).astype(int) % 2 == 0, 0.0, 255.0)
    expected = np.rint(left + (255.0 - 2 * left) * frac)
    np.testing.assert_array_equal(bilinear, expected)


def test_supersampled_depth_shares_one_z_range_over_all_samples(tmp_path):
    # A far plane over the right half (z/w the frame's maximum) and, nearer, a sliver at pixel
    # (2, 2) that only the upper-left sample of a 2×2 grid sees: the frame's minimum. With one
    # range per frame the plane is white in every sample; a range per sample pass would make it
    # 0 in the three passes that see only the plane.
    plane = screen_to_view([(8, 0), (16, 0), (16, 16), (8, 16)], 16, 3.0)
    sliver = screen_to_view([(2.1, 2.1), (2.5, 2.1), (2.1, 2.5)], 16, 1.0)
    mesh = write_obj(tmp_path / "depths.obj", np.concatenate([plane, sliver]),
                     [[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    image = Renderer(with_render(tiny_scene(mesh, mode="depth"), samples=4)).render()
    assert (image[:, 8:] == 255).all()
    assert (image[2, 2] == 0).all()  # one near sample (gray 0), three of the black background


def test_a_transparent_background_gives_straight_alpha(tmp_path):
    scene = tiny_scene(half_plane(tmp_path, 7.5), cull="none")
    opaque = Renderer(scene).render()
    see_through = dataclasses.replace(scene, render=RenderSettings(
        width=16, height=16, cull="none", background="transparent"))
    assert see_through.render.transparent
    assert see_through.render.background == RenderSettings().background  # for opaque formats
    image = Renderer(see_through).render()
    assert image.shape == (16, 16, 4)
    np.testing.assert_array_equal(image[:, :7, :3], opaque[:, :7])
    assert (image[:, :7, 3] == 255).all() and (image[:, 7:] == 0).all()
    # Four samples: two of column 7's are covered, so alpha is half and the colour is the
    # covered samples' white, not a mix with the background.
    image = Renderer(with_render(see_through, samples=4)).render()
    assert (image[:, 7, 3] == 128).all() and (image[:, 7, :3] == 255).all()
    assert (image[:, 8:] == 0).all() and (image[:, :7] == 255).all()
    # The PNG writer keeps the alpha.
    from PIL import Image

    from rastercli.output import write_png

    write_png(tmp_path / "alpha.png", image)
    with Image.open(tmp_path / "alpha.png") as read_back:
        assert read_back.mode == "RGBA"
        np.testing.assert_array_equal(np.asarray(read_back), image)


# --- Multisampling -------------------------------------------------------------------------


def msaa_points(k):
    from rastercli.fixedpoint import MSAA_POSITIONS_16TH

    return np.asarray(MSAA_POSITIONS_16TH[k], dtype=float) / 16.0


def test_msaa_positions_are_the_standard_patterns_on_the_sub_pixel_grid():
    for k in (2, 4, 8):
        points = msaa_points(k)
        assert len(points) == k and (np.abs(points) < 0.5).all()
        # A rotated grid: no two samples share a column or a row.
        assert len(set(points[:, 0])) == k and len(set(points[:, 1])) == k
    assert msaa_points(4).tolist() == [[-0.125, -0.375], [0.375, -0.125], [-0.375, 0.125],
                                       [0.125, 0.375]]


@pytest.mark.parametrize("k", [2, 4, 8])
def test_msaa_grid_covers_each_sample_once(tmp_path, k):
    from tests.test_raster import grid_mesh

    xs = [1.5, 4.0, 6.5, 7.25, 9.5, 12.0, 14.5]
    ys = [1.5, 3.0, 5.5, 8.5, 10.75, 14.5]
    mesh = grid_mesh(tmp_path, xs, ys, depth_of=lambda x, y: 1.0 + 0.1 * x + 0.05 * y,
                     flip=(0, 3, 7, 10, 21))
    scene = with_render(tiny_scene(mesh, cull="none"), msaa=k)
    counts = Renderer(scene).render_frame(count_coverage=True).coverage
    # Shared edges are watertight: each sample inside the grid's outline is covered exactly
    # once (the outline's left and top edges own their samples, right and bottom do not).
    centres = np.arange(16) + 0.5
    sx = centres[None, :, None] + msaa_points(k)[None, None, :, 0]
    sy = centres[:, None, None] + msaa_points(k)[None, None, :, 1]
    inside = (sx >= 1.5) & (sx < 14.5) & (sy >= 1.5) & (sy < 14.5)
    np.testing.assert_array_equal(counts, inside.sum(axis=2))
    assert counts.max() == k


def test_msaa_edge_pixels_are_the_exact_coverage_weighted_mix(tmp_path):
    background = (0.2, 0.4, 0.6)
    scene = tiny_scene(half_plane(tmp_path, 7.3), cull="none")
    scene = with_render(scene, background=background, msaa=4)
    image = Renderer(scene).render()
    # Column 7's samples lie at x = 7.125, 7.375, 7.625, 7.875 (in some order): one of them
    # left of the edge at 7.3; the triangle there is white (lit head-on).
    expected = np.rint((1.0 + 3 * np.asarray(background)) / 4 * 255)
    assert (image[:, 7] == expected).all()
    assert (image[:, :7] == 255).all()
    assert (image[:, 8:] == np.rint(np.asarray(background) * 255)).all()
    # Transparent: the covered samples' colour, alpha a quarter.
    image = Renderer(with_render(scene, transparent=True)).render()
    assert (image[:, 7, :3] == 255).all() and (image[:, 7, 3] == 64).all()


def test_msaa_interior_pixels_are_the_single_sample_pixels(default_scene):
    from rastercli.scene import override

    scene = override(default_scene, size=(320, 240))
    single = Renderer(scene).render_frame(0.7)
    multi = Renderer(with_render(scene, msaa=4)).render_frame(0.7)
    ids = multi.triangle_ids
    # Every sample on the triangle the pixel centre sees: shaded once at the centre, as is.
    interior = (ids == ids[..., :1]).all(axis=2) & (ids[..., 0] == single.triangle_ids)
    interior &= ids[..., 0] >= 0
    assert interior.sum() > 500
    np.testing.assert_array_equal(multi.image[interior], single.image[interior])
    edges = ~interior & (ids >= 0).any(axis=2)
    assert (multi.image[edges] != single.image[edges]).any()


def test_msaa_is_the_same_with_one_and_two_threads(default_scene):
    import numba

    from rastercli.scene import override
    from rastercli.threads import set_thread_count, thread_count

    scene = with_render(override(default_scene, size=(96, 72)), msaa=8)
    previous = thread_count()
    try:
        images = []
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            set_thread_count(threads)
            images.append(Renderer(scene).render(1.1))
    finally:
        set_thread_count(previous)
    np.testing.assert_array_equal(images[0], images[1])


def test_msaa_and_supersampling_do_not_combine():
    with pytest.raises(SceneError, match="render.msaa: cannot be combined with render.samples"):
        RenderSettings(samples=4, msaa=4)
    with pytest.raises(SceneError, match="render.msaa: must be 1, 2, 4 or 8, got 3"):
        RenderSettings(msaa=3)


def test_msaa_on_the_command_line(tmp_path, default_scene):
    from click.testing import CliRunner

    from rastercli.cli import main
    from rastercli.scene import override

    out = tmp_path / "m.png"
    result = CliRunner().invoke(main, ["render", "--msaa", "2", "--size", "48x32", "-o", str(out)])
    assert result.exit_code == 0, result.output
    from PIL import Image

    expected = Renderer(override(default_scene, size=(48, 32), msaa=2)).render()
    np.testing.assert_array_equal(np.asarray(Image.open(out)), expected)
    result = CliRunner().invoke(main, ["render", "--msaa", "4", "--samples", "4", "-o", str(out)])
    assert result.exit_code == 1 and "cannot be combined with render.samples" in result.output


def test_every_sample_count_on_the_command_line(tmp_path, default_scene):
    from click.testing import CliRunner
    from PIL import Image

    from rastercli.cli import main
    from rastercli.scene import override

    out = tmp_path / "s.png"
    for samples in (4, 64):  # the README's 1|4|16|64, the scene file's values
        result = CliRunner().invoke(main, ["render", "--samples", str(samples), "--size", "48x32",
                                           "-o", str(out)])
        assert result.exit_code == 0, result.output
        expected = Renderer(override(default_scene, size=(48, 32), samples=samples)).render()
        np.testing.assert_array_equal(np.asarray(Image.open(out)), expected)
    result = CliRunner().invoke(main, ["render", "--samples", "8", "-o", str(out)])
    assert result.exit_code == 2 and "'8' is not one of '1', '4', '16', '64'" in result.output


def test_anisotropic_on_the_command_line_is_the_scene_keys(tmp_path):
    from click.testing import CliRunner
    from PIL import Image

    from rastercli.cli import main
    from rastercli.scene import override

    out = tmp_path / "a.png"
    scene = override(load_scene(TEXTURED), size=(96, 72))
    images = {}
    for probes in (2, 16):
        result = CliRunner().invoke(main, ["render", str(TEXTURED), "--size", "96x72", "--filter",
                                           "anisotropic", "--max-anisotropy", str(probes),
                                           "-o", str(out)])
        assert result.exit_code == 0, result.output
        images[probes] = np.asarray(Image.open(out))
        expected = Renderer(with_render(scene, filter="anisotropic",
                                        max_anisotropy=probes)).render()
        np.testing.assert_array_equal(images[probes], expected)
    assert (images[2] != images[16]).any()


def test_specular_aa_on_the_command_line_is_the_scene_key(tmp_path):
    from click.testing import CliRunner
    from PIL import Image

    from rastercli.cli import main
    from rastercli.scene import override

    out = tmp_path / "t.png"
    result = CliRunner().invoke(main, ["render", str(TEXTURED), "--size", "96x72", "--filter",
                                       "trilinear", "--specular-aa", "toksvig", "-o", str(out)])
    assert result.exit_code == 0, result.output
    scene = with_render(override(load_scene(TEXTURED), size=(96, 72)), filter="trilinear")
    expected = Renderer(with_render(scene, specular_aa="toksvig")).render()
    np.testing.assert_array_equal(np.asarray(Image.open(out)), expected)
    assert (expected != Renderer(scene).render()).any()


def test_centroid_on_the_command_line_is_the_scene_key(tmp_path):
    from click.testing import CliRunner
    from PIL import Image

    from rastercli.cli import main
    from rastercli.scene import override

    out = tmp_path / "c.png"
    result = CliRunner().invoke(main, ["render", str(TEXTURED), "--size", "96x72", "--msaa", "4",
                                       "--centroid", "-o", str(out)])
    assert result.exit_code == 0, result.output
    scene = with_render(override(load_scene(TEXTURED), size=(96, 72)), msaa=4)
    expected = Renderer(with_render(scene, centroid=True)).render()
    np.testing.assert_array_equal(np.asarray(Image.open(out)), expected)
    assert (expected != Renderer(scene).render()).any()


# --- Trilinear ------------------------------------------------------------------------------


def textured_plate(tmp_path, texels, screen=4):
    """A camera-facing triangle over the whole screen² at depth 2, uv = screen position /
    screen (so ∂u/∂x = ∂v/∂y = 1/screen), normal to the camera, its diffuse map `texels`."""
    corners = [(-screen, -screen), (3 * screen, -screen), (-screen, 3 * screen)]
    mesh = write_obj(tmp_path / "plate.obj", screen_to_view(corners, screen, 2.0), [[0, 1, 2]],
                     uvs=np.asarray(corners, float) / screen, normals=[[0, 0, -1]] * 3)
    scene = tiny_scene(mesh, size=screen, mode="diffuse", cull="none",
                       textures=Textures(diffuse=write_png(tmp_path / "d.png", texels)))
    return dataclasses.replace(scene, light=Light(direction=(0, 0, 1), intensity=math.pi))


def test_trilinear_picks_the_level_of_the_analytic_footprint(tmp_path):
    from rastercli.mipmaps import mipmap_levels

    texels = np.random.default_rng(5).integers(0, 256, (16, 16, 3), dtype=np.uint8)
    scene = with_render(textured_plate(tmp_path, texels), filter="trilinear")
    # ρ = 16 texels / 4 pixels = 4: λ = 2 exactly, so level 2 (4×4) alone, each pixel centre on
    # one of its texel centres.
    level = mipmap_levels(texels)[2]
    image = Renderer(scene).render()
    np.testing.assert_allclose(image.astype(int), level.astype(int), atol=1)
    assert np.abs(image.astype(int) - texels[::4, ::4]).max() > 8  # not level 0
    # Twice the pixels: λ = 1, level 1 (8×8).
    image = Renderer(with_render(textured_plate(tmp_path, texels, screen=8),
                                 filter="trilinear")).render()
    np.testing.assert_allclose(image.astype(int), mipmap_levels(texels)[1].astype(int), atol=1)
