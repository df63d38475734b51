"""PixelShading in every mode against the formulas of render spec "PixelShading"."""

import dataclasses
import math

import numpy as np
import pytest

from rastercli import Renderer, SceneError
from rastercli.scene import Light, Textures
from rastercli.textures import load_texture
from tests.helpers import screen_to_view, tiny_scene, write_obj, write_png

SIZE = 4
DEPTH = 2.0
N0 = np.array([0.3, 0.2, -1.0]) / np.linalg.norm([0.3, 0.2, -1.0])
ALBEDO, NORMAL_TEXEL, KS, GLOSS = (200, 100, 50), (150, 100, 230), (255, 230, 180), 128


def unit(v):
    return np.asarray(v, dtype=float) / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.fixture
def plate(tmp_path):
    """One triangle over the whole 4×4 screen at depth 2, normal N0, uv = screen position / N,
    and 1×1 maps."""
    corners_px = [(-4.0, -4.0), (12.0, -4.0), (-4.0, 12.0)]
    positions = screen_to_view(corners_px, SIZE, DEPTH)
    uvs = np.asarray(corners_px) / SIZE
    mesh = write_obj(tmp_path / "plate.obj", positions, [[0, 1, 2]], uvs, [N0] * 3)
    textures = Textures(
        diffuse=write_png(tmp_path / "d.png", [[ALBEDO]]),
        normal=write_png(tmp_path / "n.png", [[NORMAL_TEXEL]]),
        specular=write_png(tmp_path / "s.png", [[KS]]),
        gloss=write_png(tmp_path / "g.png", [[GLOSS]], "L"),
    )
    return mesh, textures


def expected_image(mode, light, intensity=7.0, shininess=25.0, ambient=(0.025,) * 3,
                   normal_map=True, gloss=GLOSS / 255):
    """The spec's formulas, in float64, for every pixel of the plate."""
    L = unit(light)
    n = np.broadcast_to(N0, (SIZE, SIZE, 3))
    if normal_map:  # observed area included: it is the OA inside diffuse
        tangent = unit(np.array([1.0, 0, 0]) - N0 * N0[0])  # Reject(+x, n): u runs along +x
        h = 1.0 if np.dot(np.cross(N0, tangent), [0, -1, 0]) >= 0 else -1.0  # v' runs along -y
        binormal = h * np.cross(N0, tangent)
        s = 2.0 * np.asarray(NORMAL_TEXEL) / 255.0 - 1.0
        n = np.broadcast_to(unit(s[0] * tangent + s[1] * binormal + s[2] * N0), (SIZE, SIZE, 3))
    oa = np.maximum(0.0, np.sum(n * -L, axis=-1))[..., None]
    centre = (np.arange(SIZE) + 0.5) * 2.0 / SIZE - 1.0
    dx, dy = np.meshgrid(centre, -centre)
    view = unit(np.stack([dx, dy, np.ones_like(dx)], axis=-1))  # pixel_world - camera
    reflected = L - 2.0 * np.sum(n * L, axis=-1, keepdims=True) * n
    cosine = np.maximum(0.0, np.sum(reflected * -view, axis=-1, keepdims=True))
    specular = np.asarray(KS) / 255.0 * cosine ** (gloss * shininess) * oa
    diffuse = intensity * np.asarray(ALBEDO) / 255.0 / math.pi * oa
    color = {"observed-area": np.repeat(oa, 3, axis=-1), "diffuse": diffuse,
             "specular": specular, "combined": diffuse + specular + np.asarray(ambient)}[mode]
    top = color.max(axis=-1, keepdims=True)
    color = np.where(top > 1.0, color / np.maximum(top, 1e-300), color)
    return np.rint(np.clip(color, 0.0, 1.0) * 255.0).astype(np.uint8)


def render(plate, mode, light, normal_map=True, **light_and_shading):
    mesh, textures = plate
    intensity = light_and_shading.pop("intensity", 7.0)
    scene = tiny_scene(mesh, size=SIZE, mode=mode, cull="back", textures=textures,
                       normal_map=normal_map, **light_and_shading)
    scene = dataclasses.replace(scene, light=Light(direction=light, intensity=intensity))
    return Renderer(scene).render()


@pytest.mark.parametrize("mode", ["observed-area", "diffuse", "specular", "combined"])
@pytest.mark.parametrize("normal_map", [True, False])
def test_each_mode_is_its_formula(plate, mode, normal_map):
    light = (0.1, -0.1, 1.0)  # from behind the camera: a highlight, and MaxToOne in combined
    image = render(plate, mode, light, normal_map=normal_map)
    np.testing.assert_array_equal(image, expected_image(mode, light, normal_map=normal_map))


def test_the_handout_light_in_combined_mode(plate):
    light = (0.577, -0.577, 0.577)
    np.testing.assert_array_equal(render(plate, "combined", light),
                                  expected_image("combined", light))


def test_max_to_one_keeps_the_hue(plate):
    image = render(plate, "diffuse", (0.1, -0.1, 1.0), normal_map=False)
    # 7/π · albedo · OA exceeds 1 in red: divided by red, red is 255 and the ratios stay.
    assert (image[..., 0] == 255).all()
    ratio = image[..., 1].astype(float) / image[..., 0]
    np.testing.assert_allclose(ratio, 100 / 200, atol=1 / 255)


def test_gloss_zero_makes_the_exponent_zero_and_zero_to_the_zero_is_one(tmp_path, plate):
    mesh, textures = plate
    textures = dataclasses.replace(textures, gloss=write_png(tmp_path / "g0.png", [[0]], "L"))
    light = (0.9, 0.0, 0.3)  # the reflection points away from the camera: the base is 0
    image = render((mesh, textures), "specular", light, normal_map=False)
    np.testing.assert_array_equal(image, expected_image("specular", light, normal_map=False,
                                                        gloss=0.0))
    assert image.min() > 0  # ks · 0^0 · OA


def test_a_light_behind_the_surface_leaves_only_ambient(plate):
    image = render(plate, "combined", (0.0, 0.0, -1.0))
    np.testing.assert_array_equal(image, np.rint(0.025 * 255))


def test_intensity_zero_is_black_in_diffuse(plate):
    assert (render(plate, "diffuse", (0.1, -0.1, 1.0), intensity=0.0) == 0).all()


def test_depth_mode_spans_near_dark_to_far_white(tmp_path):
    positions = screen_to_view([(0, 0), (16, 0), (0, 16)], 16, 1.0)
    positions[:, 2] = [1.0, 3.0, 1.0]
    positions[:, :2] *= positions[:, 2:3]
    mesh = write_obj(tmp_path / "ramp.obj", positions, [[0, 1, 2]])
    frame = Renderer(tiny_scene(mesh, mode="depth", cull="none")).render_frame()
    covered = frame.triangle_ids >= 0
    gray = frame.image[..., 0]
    assert gray[covered].min() == 0 and gray[covered].max() == 255
    assert (frame.image[~covered] == 0).all()  # the background (black in tiny scenes)
    z = frame.depth[covered]
    expected = np.rint((z - z.min()) / (z.max() - z.min()) * 255)
    np.testing.assert_array_equal(gray[covered], expected)
    # Nearer is darker along every row.
    row = gray[8][covered[8]]
    assert (np.diff(row.astype(int)) >= 0).all()


def test_a_map_the_mode_needs_but_the_scene_lacks_takes_its_default(plate):
    mesh, textures = plate
    lacking = tiny_scene(mesh, mode="combined", textures=dataclasses.replace(textures, gloss=None))
    default = tiny_scene(mesh, mode="combined", textures=dataclasses.replace(textures,
                                                                             gloss=(1.0, 1.0, 1.0)))
    image = Renderer(lacking).render()
    assert (image != 0).any()
    np.testing.assert_array_equal(image, Renderer(default).render())


def test_maps_the_mode_does_not_use_are_not_read(tmp_path, plate):
    mesh, textures = plate
    broken = tmp_path / "broken.png"
    broken.write_text("not an image")
    all_broken = Textures(diffuse=broken, normal=broken, specular=broken, gloss=broken)
    Renderer(tiny_scene(mesh, mode="observed-area", textures=all_broken, normal_map=False))
    Renderer(tiny_scene(mesh, mode="depth", textures=all_broken, normal_map=True))
    # Observed area with the normal map on reads the normal map, and only it.
    only_normal = dataclasses.replace(all_broken, normal=textures.normal)
    Renderer(tiny_scene(mesh, mode="observed-area", textures=only_normal, normal_map=True))
    with pytest.raises(SceneError, match="vehicle.textures.normal: cannot read .*broken.png"):
        Renderer(tiny_scene(mesh, mode="observed-area", textures=all_broken, normal_map=True))
    with pytest.raises(SceneError, match="vehicle.textures.diffuse: cannot read .*broken.png"):
        Renderer(tiny_scene(mesh, mode="diffuse", textures=all_broken, normal_map=False))


@pytest.mark.parametrize("mode, pixels, expected", [
    ("L", [[7, 200]], [[7, 7, 7], [200, 200, 200]]),
    ("RGBA", [[[1, 2, 3, 0], [4, 5, 6, 255]]], [[1, 2, 3], [4, 5, 6]]),
    ("I;16", [[65535, 257 * 100]], [[255, 255, 255], [100, 100, 100]]),
])
def test_textures_of_any_mode_become_rgb_bytes(tmp_path, mode, pixels, expected):
    from PIL import Image

    path = tmp_path / f"t_{mode.replace(';', '')}.png"
    array = np.asarray(pixels, dtype=np.uint16 if mode == "I;16" else np.uint8)
    image = Image.fromarray(array) if mode == "I;16" else Image.fromarray(array, mode)
    assert image.mode == mode
    image.save(path)
    texture = load_texture(path)
    assert texture.dtype == np.uint8 and texture.flags.c_contiguous
    np.testing.assert_array_equal(texture[0], expected)


@pytest.mark.parametrize("mode, fmt", [("I;16", "PNG"), ("I", "TIFF")])
def test_a_wide_map_is_scaled_by_its_mode_not_its_values(tmp_path, mode, fmt):
    # A 16-bit map whose values all lie in 0…255 is a very dark 16-bit map, not an 8-bit one.
    from PIL import Image

    path = tmp_path / f"dark.{fmt.lower()}"
    values = np.array([[0, 128, 255]], dtype=np.uint16 if mode == "I;16" else np.int32)
    Image.fromarray(values).save(path, fmt)
    with Image.open(path) as reread:
        assert reread.mode == mode
    texture = load_texture(path)
    np.testing.assert_array_equal(texture[0, :, 0], [0, 0, 1])  # round(v / 257)
    np.testing.assert_array_equal(texture[0], np.repeat(texture[0, :, :1], 3, axis=1))


def test_palette_textures_become_rgb(tmp_path):
    from PIL import Image

    image = Image.new("P", (2, 1))
    image.putpalette([10, 20, 30, 40, 50, 60] + [0] * 762)
    image.putpixel((1, 0), 1)
    image.save(tmp_path / "p.png")
    np.testing.assert_array_equal(load_texture(tmp_path / "p.png")[0], [[10, 20, 30], [40, 50, 60]])


def test_nearest_sampling_repeats_and_row_zero_is_the_top(tmp_path):
    # uv spans (0, 0) at the top-left to (2, 2) at the bottom-right: the 2×2 map tiles twice.
    size = 8
    corners_px = [(0.0, 0.0), (16.0, 0.0), (0.0, 16.0)]
    positions = screen_to_view(corners_px, size, 1.0)
    uvs = np.asarray(corners_px) / 4.0
    mesh = write_obj(tmp_path / "tile.obj", positions, [[0, 1, 2]], uvs, [[0, 0, -1]] * 3)
    texels = [[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 0]]]
    texture = write_png(tmp_path / "tile.png", texels)
    scene = tiny_scene(mesh, size=size, mode="diffuse", textures=Textures(diffuse=texture))
    scene = dataclasses.replace(scene, light=Light(direction=(0, 0, 1), intensity=math.pi))
    image = Renderer(scene).render()
    # Pixel (x, y) has uv ((x + 0.5)/4, (y + 0.5)/4): texel (floor(u·2) mod 2, floor(v·2) mod 2).
    for y in range(size):
        for x in range(size):
            col, row = int((x + 0.5) / 2) % 2, int((y + 0.5) / 2) % 2
            assert image[y, x].tolist() == texels[row][col], (x, y)


def test_a_scene_without_a_normal_map_shades_the_unmapped_normal(plate):
    mesh, textures = plate
    light = (0.1, -0.1, 1.0)
    without = (mesh, dataclasses.replace(textures, normal=None))
    for mode in ("observed-area", "combined"):
        np.testing.assert_array_equal(render(without, mode, light, normal_map=True),
                                      expected_image(mode, light, normal_map=False))


@pytest.mark.parametrize("msaa", [1, 4])
@pytest.mark.parametrize("transparent", [False, True])
def test_depth_mode_is_each_pixels_mean_of_its_samples_grays(msaa, transparent):
    """Depth mode's bytes from the frame's own depth buffer: a covered sample is gray by
    (z - z_min)/(z_max - z_min) over every covered sample's z/w, an uncovered one the
    background (transparent: the mean of the covered ones, alpha their share)."""
    from rastercli import load_scene
    from rastercli.scene import override

    scene = override(load_scene(), mode="depth", msaa=msaa, size=(160, 120),
                     background="transparent" if transparent else (0.2, 0.5, 0.8))
    renderer = Renderer(scene)
    image = renderer.render(0.3)
    ids, depth = renderer._triangle_ids, renderer._depth
    covered = ids >= 0
    low, high = depth[covered].min(), depth[covered].max()
    gray = np.where(covered, np.clip((depth - low) * (1.0 / (high - low)), 0.0, 1.0), 0.0)
    total = gray.sum(axis=2)  # in sample order, as the kernel adds them
    count = covered.sum(axis=2)

    def byte(value):
        return np.rint(np.clip(value, 0.0, 1.0) * 255.0).astype(np.uint8)

    if transparent:
        mean = total / np.maximum(count, 1)
        alpha = np.where(count == msaa, 255, byte(count / msaa))
        expected = np.where(count[..., None] > 0,
                            np.dstack([byte(mean)] * 3 + [alpha]), 0).astype(np.uint8)
    else:
        background = np.asarray(scene.render.background)
        mixed = (total[..., None] + (msaa - count)[..., None] * background) * (1.0 / msaa)
        expected = np.where(count[..., None] > 0, byte(mixed), byte(background))
    assert 0 < covered.any(axis=2).mean() < 0.5
    np.testing.assert_array_equal(image, expected)
