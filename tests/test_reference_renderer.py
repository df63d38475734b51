"""Tests of the test oracle itself (tests/reference_renderer.py), against hand-computed expectations.

Most scenes use an 8×8 frame, fov 90°, camera at the origin looking +z and geometry on the plane
z = 4 (left-handed; OBJ z = -4), so screen x = 4 + x_world and screen y = 4 - y_world exactly.
"""

import math

import numpy as np
import pytest
from PIL import Image

from reference_renderer import (MSAA_OFFSETS, coverage_reference_screen, load_obj_reference,
                                mipmap_levels, render_reference,
                                render_reference_buffers)

FLAT = dict(width=8, height=8, fov_deg=90.0, vehicle_position=(0, 0, 0), rotate=False,
            background=(0, 0, 0), normal_map=False)
TOWARD_SCREEN = (0.0, 0.0, 1.0)  # light travelling +z: lights faces that look at the camera


def write_obj_text(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def quad_obj(x0, x1, y0, y1, z=-4.0, extra=""):
    """A counter-clockwise (front, as the OBJ sees it) quad on OBJ plane z, normal +z."""
    return (f"v {x0} {y0} {z}\nv {x1} {y0} {z}\nv {x1} {y1} {z}\nv {x0} {y1} {z}\n"
            f"vn 0 0 1\n{extra}f 1//1 2//1 3//1 4//1\n")


def covered(image):
    return np.any(image != 0, axis=2)


def test_screen_aligned_quad_covers_exactly_the_expected_pixels(tmp_path):
    # Screen x in [1.7, 5.2] → centres 2.5, 3.5, 4.5; screen y in [3.4, 5.4] → centres 3.5, 4.5.
    obj = write_obj_text(tmp_path, "quad.obj", quad_obj(-2.3, 1.2, -1.4, 0.6))
    image = render_reference(obj, mode="observed-area", light_direction=TOWARD_SCREEN, **FLAT)
    expected = np.zeros((8, 8), dtype=bool)
    expected[3:5, 2:5] = True
    assert np.array_equal(covered(image), expected)
    assert np.all(image[expected] == 255)  # n = (0, 0, -1), -L = (0, 0, -1): OA = 1
    none = render_reference(obj, mode="observed-area", light_direction=TOWARD_SCREEN, cull="none",
                            **FLAT)
    assert np.array_equal(none, image)
    front = render_reference(obj, mode="observed-area", light_direction=TOWARD_SCREEN, cull="front",
                             **FLAT)
    assert not covered(front).any()


def test_background_is_rounded_spec_default(tmp_path):
    obj = write_obj_text(tmp_path, "empty.obj", "v 0 0 0\n")
    image = render_reference(obj, width=4, height=3, background=(100 / 255, 0.392, 1.7))
    assert image.shape == (3, 4, 3) and image.dtype == np.uint8
    assert np.all(image == (100, 100, 255))


def test_triangle_crossing_the_near_plane_renders_without_nan(tmp_path):
    # A floor at y = -1 from 5 units behind the camera to 20 in front (left-handed z), facing up.
    obj = write_obj_text(tmp_path, "floor.obj",
                    "v -10 -1 5\nv 10 -1 5\nv 0 -1 -20\nvn 0 1 0\nf 1//1 2//1 3//1\n")
    width, height = 64, 48
    buffers = render_reference_buffers(obj, width=width, height=height, vehicle_position=(0, 0, 0),
                                       rotate=False, mode="observed-area", normal_map=False,
                                       light_direction=(0, -1, 0), cull="none", background=(0, 0, 0))
    cover = buffers["primitive"] >= 0
    assert not np.isnan(buffers["color"]).any()
    assert np.isfinite(buffers["depth"][cover]).all()
    assert cover[-1, width // 2] and not cover[: height // 2].any()
    assert np.all(buffers["image"][cover] == 255)
    # Depth at the bottom-centre pixel against the analytic ray–floor hit.
    j = height - 1
    ndc_y = 1.0 - 2.0 * (j + 0.5) / height
    z_view = -1.0 / (ndc_y * math.tan(math.radians(22.5)))
    near, far = 0.1, 100.0
    z_ndc = far / (far - near) - far * near / (far - near) / z_view
    assert buffers["depth"][j, width // 2] == pytest.approx(z_ndc, abs=1e-4)


def test_near_plane_cuts_at_z_view_equal_near(tmp_path):
    # A floor just below the eye (y = -0.01): rows whose floor point is nearer than 0.1 are clipped.
    obj = write_obj_text(tmp_path, "low.obj",
                    "v -10 -0.01 5\nv 10 -0.01 5\nv 0 -0.01 -20\nvn 0 1 0\nf 1//1 2//1 3//1\n")
    height = 48
    buffers = render_reference_buffers(obj, width=64, height=height, vehicle_position=(0, 0, 0),
                                       rotate=False, mode="observed-area", normal_map=False,
                                       light_direction=(0, -1, 0), cull="none")
    column = buffers["primitive"][:, 32] >= 0
    tan_half = math.tan(math.radians(22.5))
    z_view = [0.01 / (-(1.0 - 2.0 * (j + 0.5) / height) * tan_half) if j >= height // 2 else -1.0
              for j in range(height)]
    expected = np.array([0.1 <= z <= 20.0 for z in z_view])  # z = 0.1 lies between rows 29 and 30
    assert np.array_equal(column, expected) and column[24:30].all() and not column[30:].any()


def test_guard_band_clipping_keeps_huge_triangles(tmp_path):
    # Vertices far beyond the guard band (screen x ≈ ±1e9 px) still cover every pixel, exactly lit.
    obj = write_obj_text(tmp_path, "huge.obj",
                    "v -1e9 -1e9 -4\nv 1e9 -1e9 -4\nv 0 1e9 -4\nvn 0 0 1\nf 1//1 2//1 3//1\n")
    with np.errstate(all="raise"):
        image = render_reference(obj, mode="observed-area", light_direction=TOWARD_SCREEN, **FLAT)
    assert np.all(image == 255)


def test_top_left_rule_diagonal_through_pixel_centres():
    # A square with corners on pixel centres, split along its diagonal (both halves clockwise).
    upper = coverage_reference_screen([1.5, 6.5, 6.5], [1.5, 1.5, 6.5], 8, 8)
    lower = coverage_reference_screen([1.5, 6.5, 1.5], [1.5, 6.5, 6.5], 8, 8)
    assert not (upper & lower).any()
    expected = np.zeros((8, 8), dtype=bool)
    expected[1:6, 1:6] = True  # top and left sides in, right and bottom sides out
    assert np.array_equal(upper | lower, expected)
    j, i = np.mgrid[0:8, 0:8]
    # The diagonal runs 6.5→1.5 upward in the upper triangle: a left edge, so the pixels are its.
    assert np.array_equal(upper, expected & (i >= j))
    assert upper.sum() == 15 and lower.sum() == 10


def test_top_left_rule_fan_of_four_is_watertight():
    # Four triangles around the centre (4.5, 4.5), shared edges on a pixel row and column.
    c, n, e, s, w = (4.5, 4.5), (4.5, 0.5), (8.5, 4.5), (4.5, 8.5), (0.5, 4.5)
    masks = [coverage_reference_screen([a[0], b[0], d[0]], [a[1], b[1], d[1]], 10, 10)
             for a, b, d in ((c, n, e), (c, e, s), (c, s, w), (c, w, n))]
    count = sum(m.astype(int) for m in masks)
    assert count.max() == 1
    j, i = np.mgrid[0:10, 0:10]
    dx, dy = i - 4, j - 4
    # Top-left rule ≡ the sample nudged right (and then down): on the boundary only dx < 0 is in.
    l1 = np.abs(dx) + np.abs(dy)
    expected = (l1 < 4) | ((l1 == 4) & (dx < 0))
    assert np.array_equal(count == 1, expected)


def test_top_left_rule_through_the_pipeline(tmp_path):
    # The diagonal test again, from OBJ: screen (1.5, 1.5)–(6.5, 6.5) is world x, y in [-2.5, 2.5].
    # File order is the reverse of the wanted screen-clockwise order (conversion swaps winding).
    upper = "v -2.5 2.5 -4\nv 2.5 -2.5 -4\nv 2.5 2.5 -4\nvn 0 0 1\nf 1//1 2//1 3//1\n"
    lower = "v -2.5 2.5 -4\nv -2.5 -2.5 -4\nv 2.5 -2.5 -4\nvn 0 0 1\nf 1//1 2//1 3//1\n"
    options = dict(mode="observed-area", light_direction=TOWARD_SCREEN, **FLAT)
    up = covered(render_reference(write_obj_text(tmp_path, "u.obj", upper), **options))
    lo = covered(render_reference(write_obj_text(tmp_path, "l.obj", lower), **options))
    j, i = np.mgrid[0:8, 0:8]
    square = (i >= 1) & (i <= 5) & (j >= 1) & (j <= 5)
    assert np.array_equal(up, square & (i >= j))
    assert np.array_equal(lo, square & (i < j))


def uv_quad_obj(mirrored):
    u0, u1 = (1, 0) if mirrored else (0, 1)
    return ("v -4 -4 -4\nv 4 -4 -4\nv 4 4 -4\nv -4 4 -4\n"
            f"vt {u0} 0\nvt {u1} 0\nvt {u1} 1\nvt {u0} 1\nvn 0 0 1\n"
            "f 1/1/1 2/2/1 3/3/1 4/4/1\n")


def test_mirrored_uv_quad_has_negative_handedness(tmp_path):
    plain = load_obj_reference(write_obj_text(tmp_path, "plain.obj", uv_quad_obj(False)))
    mirrored = load_obj_reference(write_obj_text(tmp_path, "mirror.obj", uv_quad_obj(True)))
    assert np.all(plain["handedness"] == 1.0)
    assert np.all(mirrored["handedness"] == -1.0)
    assert np.allclose(plain["tangents"], (1, 0, 0))
    assert np.allclose(mirrored["tangents"], (-1, 0, 0))
    assert np.allclose(plain["normals"], (0, 0, -1))


def test_binormal_uses_handedness_when_normal_mapping(tmp_path):
    # A normal map pointing along the binormal (+v, i.e. down the image = world -y on both quads).
    Image.new("RGB", (2, 2), (128, 255, 128)).save(tmp_path / "n.png")
    s = 2 * np.array([128, 255, 128]) / 255 - 1
    oa = s[1] / np.linalg.norm(s)  # light from below: -L = (0, -1, 0)
    for mirrored in (False, True):
        obj = write_obj_text(tmp_path, f"q{mirrored}.obj", uv_quad_obj(mirrored))
        image = render_reference(obj, **{**FLAT, "normal_map": True}, mode="observed-area",
                                 normal=tmp_path / "n.png", light_direction=(0, 1, 0))
        assert np.all(image == round(oa * 255))


def test_observed_area_on_one_pixel(tmp_path):
    obj = write_obj_text(tmp_path, "tilt.obj",
                    "v 0.3 -0.7 -4\nv 0.7 -0.7 -4\nv 0.7 -0.3 -4\nv 0.3 -0.3 -4\n"
                    "vn 0.3 0.5 0.8\nf 1//1 2//1 3//1 4//1\n")
    image = render_reference(obj, mode="observed-area", **FLAT)  # default light (.577, -.577, .577)
    cover = covered(image)
    assert cover.sum() == 1 and cover[4, 4]  # screen [4.3, 4.7]² holds only the centre (4.5, 4.5)
    nx, ny, nz = 0.3, 0.5, -0.8  # left-handed normal
    n_len = math.sqrt(nx * nx + ny * ny + nz * nz)
    lx, ly, lz = 0.577, -0.577, 0.577
    l_len = math.sqrt(lx * lx + ly * ly + lz * lz)
    oa = max(0.0, -(nx * lx + ny * ly + nz * lz) / (n_len * l_len))
    assert np.all(image[4, 4] == round(oa * 255))


def test_nearest_texture_row_zero_is_the_top(tmp_path):
    texels = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 0]]], dtype=np.uint8)
    Image.fromarray(texels).save(tmp_path / "d.png")
    obj = write_obj_text(tmp_path, "q.obj", uv_quad_obj(False))
    image = render_reference(obj, mode="diffuse", diffuse=tmp_path / "d.png",
                             light_direction=TOWARD_SCREEN, light_intensity=math.pi, **FLAT)
    assert np.all(image[:4, :4] == texels[0, 0]) and np.all(image[:4, 4:] == texels[0, 1])
    assert np.all(image[4:, :4] == texels[1, 0]) and np.all(image[4:, 4:] == texels[1, 1])


def test_attributes_are_perspective_correct(tmp_path):
    # A floor from z = 1 to z = 21 with v' = (z - 1)/20; a 1×256 texture whose row k has gray k, so
    # a pixel's byte is the texture row it sampled. Affine interpolation would be far off.
    Image.fromarray(np.arange(256, dtype=np.uint8).reshape(256, 1)).save(tmp_path / "rows.png")
    obj = write_obj_text(tmp_path, "floor.obj",
                    "v -10 -1 -1\nv 10 -1 -1\nv 10 -1 -21\nv -10 -1 -21\n"
                    "vt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\nvn 0 1 0\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")
    height = 48
    image = render_reference(obj, width=64, height=height, vehicle_position=(0, 0, 0), rotate=False,
                             mode="diffuse", normal_map=False, cull="none", diffuse=tmp_path / "rows.png",
                             light_direction=(0, -1, 0), light_intensity=math.pi,
                             background=(0, 0, 0))
    checked = 0
    for j in range(height // 2 + 2, height):
        z_view = 1.0 / (-(1.0 - 2.0 * (j + 0.5) / height) * math.tan(math.radians(22.5)))
        row = (z_view - 1.0) / 20.0 * 256
        if row < 255 and abs(row - round(row)) > 0.05:
            assert image[j, 32, 0] == math.floor(row), j
            checked += 1
    assert checked >= 15


def test_specular_and_combined_with_max_to_one_on_one_pixel(tmp_path):
    # Light travelling +z onto a face looking -z reflects straight back: r = (0, 0, -1), so the
    # Phong base at pixel (4, 4) is the view vector's z. No maps: ks = 1, gloss = 1, albedo = 1.
    obj = write_obj_text(tmp_path, "wall.obj", quad_obj(-4, 4, -4, 4))
    tan_half = math.tan(math.radians(45.0))
    x, y = 0.125 * 4 * tan_half, -0.125 * 4 * tan_half  # the pixel centre's point on z = 4
    base = 4 / math.sqrt(x * x + y * y + 16)
    spec = base ** 25
    options = dict(FLAT, light_direction=TOWARD_SCREEN, light_intensity=0.5)
    image = render_reference(obj, mode="specular", **options)
    assert np.all(image[4, 4] == round(spec * 255))
    image = render_reference(obj, mode="combined", ambient=(0.5, 0.0, 0.0), **options)
    color = np.array([0.5 / math.pi + spec + 0.5, 0.5 / math.pi + spec, 0.5 / math.pi + spec])
    assert color[0] > 1
    assert image[4, 4].tolist() == [round(c * 255) for c in color / color[0]]


def test_equal_depth_keeps_the_earlier_triangle(tmp_path):
    # The same square twice, lit differently by its normals; the first one must win everywhere.
    text = ("v -2 -2 -4\nv 2 -2 -4\nv 2 2 -4\nv -2 2 -4\nvn 0 0 1\nvn 0.6 0 0.8\n"
            "f 1//2 2//2 3//2 4//2\nf 1//1 2//1 3//1 4//1\n")
    image = render_reference(write_obj_text(tmp_path, "twice.obj", text), mode="observed-area",
                             light_direction=TOWARD_SCREEN, **FLAT)
    assert np.all(image[covered(image)] == round(0.8 * 255))


def test_obj_forms_negative_indices_fanning_and_dedup(tmp_path):
    text = ("o thing\nmtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1 # comment\n"
            "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\ns off\ng g1\nusemtl m\n"
            "f -5/-3 -4/-2 -3/-1 -2/-1\n"  # quad, p/t, negative
            "f 1/1 2/2 5\n"  # mixed forms: corner 5 has no vt
            "f 3//1 4//1 5//1\n")
    mesh = load_obj_reference(write_obj_text(tmp_path, "forms.obj", text))
    # quad → (0,1,2), (0,2,3), each swapped to (0,2,1); then (0,1,4) swapped; then the p//n face.
    assert mesh["triangles"].tolist() == [[0, 2, 1], [0, 3, 2], [0, 4, 1], [5, 7, 6]]
    assert len(mesh["positions"]) == 8  # 1/1, 2/2 reused; 3/3 ≠ 3//1
    assert np.allclose(mesh["positions"][4], (0, 0, -1))  # z negated
    assert np.allclose(mesh["uvs"][2], (1, 0))  # v flipped
    assert np.allclose(mesh["normals"][5], (0, 0, -1))
    assert np.allclose(np.linalg.norm(mesh["normals"][:5], axis=1), 1.0)  # smooth, no vn


@pytest.mark.parametrize("line", ["f 1 2", "f 1 2 0", "f 1 2 9", "v 1 2", "f 1/ 2 3", "vn 1 x 2"])
def test_malformed_obj_names_file_and_line(tmp_path, line):
    path = write_obj_text(tmp_path, "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + line + "\n")
    with pytest.raises(ValueError, match=r"bad\.obj:4:"):
        load_obj_reference(path)


# Quality settings: mipmaps and trilinear filtering, multisampling (render spec, "Quality settings beyond the handout").

def test_mipmap_levels_are_overlap_weighted_box_averages_rounded_half_to_even():
    levels = mipmap_levels(np.array([[1, 2], [3, 4]], float)[..., None].repeat(3, axis=2))
    assert [level.shape[:2] for level in levels] == [(2, 2), (1, 1)]
    assert levels[1][0, 0, 0] == 2.0  # 2.5, ties to even
    row = np.array([[0, 10, 20, 30, 40]], float)[..., None].repeat(3, axis=2)
    levels = mipmap_levels(row)
    # Width 5 → 2: texel 0 covers [0, 2.5): (0 + 10 + 20/2) / 2.5 = 8; texel 1 (10 + 30 + 40) / 2.5.
    assert [level.shape[:2] for level in levels] == [(1, 5), (1, 2), (1, 1)]
    assert levels[1][0, :, 0].tolist() == [8.0, 32.0] and levels[2][0, 0, 0] == 20.0


def strip_obj(u1, x1=4.0):
    """A quad over world x in [-4, x1], y in [-4, 4] at z = 4 (screen x in [0, 4 + x1]), u from 0
    to u1 across it, v from 0 to 1."""
    return (f"v -4 -4 -4\nv {x1} -4 -4\nv {x1} 4 -4\nv -4 4 -4\n"
            f"vt 0 0\nvt {u1} 0\nvt {u1} 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")


def stripes_png(path, width=16):
    """A width×1 map of 1-texel stripes, 255 and 0: every level past 0 is uniformly 128."""
    Image.fromarray(np.array([[255 * (1 - x % 2)] * 3 for x in range(width)], np.uint8)[None]
                    ).save(path)
    return path


def albedo_image(tmp_path, obj_text, texture, **options):
    # Light head on and E = π: diffuse = albedo, so each byte is the filtered texel value.
    return render_reference(write_obj_text(tmp_path, "strip.obj", obj_text), mode="diffuse",
                            diffuse=texture, light_direction=TOWARD_SCREEN,
                            light_intensity=math.pi, **FLAT, **options)


def test_trilinear_blends_level_zero_with_the_next_by_the_fraction_of_lambda(tmp_path):
    # u runs 0 to 0.75 over 8 pixels on a 16-texel map: ρ = 16 · 0.75 / 8 = 1.5 (v's footprint on a
    # 1-texel-tall map is 1/8), λ = log2 1.5. Pixel i samples level 0 at texel coordinate
    # 1.5 i + 0.25; level 1 is 128 everywhere.
    texture = stripes_png(tmp_path / "stripes.png")
    image = albedo_image(tmp_path, strip_obj(0.75), texture, texture_filter="trilinear")
    lam = math.log2(1.5)
    for i in range(8):
        x = 1.5 * i + 0.25
        left = math.floor(x)
        fx = x - left
        bilinear = (1 - fx) * 255 * (1 - left % 2) + fx * 255 * (1 - (left + 1) % 2)
        assert image[3, i, 0] == round((1 - lam) * bilinear + lam * 128), i


def test_trilinear_past_level_one_is_the_average_and_below_zero_is_bilinear(tmp_path):
    texture = stripes_png(tmp_path / "stripes.png")
    # ρ = 16 · 1.5 / 8 = 3: levels 1 and 2 blend, both 128; nearest and bilinear land on texel
    # centres (1.5-texel steps from texel 1) and show the stripes.
    far = albedo_image(tmp_path, strip_obj(1.5), texture, texture_filter="trilinear")
    assert np.all(far == 128)
    stripes = albedo_image(tmp_path, strip_obj(1.5), texture, texture_filter="bilinear")
    assert set(np.unique(stripes)) == {0, 255}
    # ρ = 0.5: magnified, λ < 0: bilinear on level 0, to the byte.
    near = {f: albedo_image(tmp_path, strip_obj(0.25), texture, texture_filter=f)
            for f in ("trilinear", "bilinear")}
    assert np.array_equal(near["trilinear"], near["bilinear"])
    # Two pixels per texel, at a quarter texel either side of the boundary: 0.75·255 and 0.25·255.
    assert set(np.unique(near["bilinear"])) == {64, 191}


def test_trilinear_follows_perspective_to_the_average_far_away(tmp_path):
    # The receding floor of the perspective test with a 1-texel checker repeated 8 times: far rows
    # minify it by far more than 2, so trilinear gives the average (level ≥ 1 is uniform 128),
    # while nearest picks black or white texels.
    Image.fromarray(((np.indices((64, 64)).sum(axis=0) % 2) * 255).astype(np.uint8)
                    ).save(tmp_path / "checker.png")
    obj = write_obj_text(tmp_path, "floor.obj",
                    "v -10 -1 -1\nv 10 -1 -1\nv 10 -1 -21\nv -10 -1 -21\n"
                    "vt 0 8\nvt 8 8\nvt 8 0\nvt 0 0\nvn 0 1 0\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")
    options = dict(width=64, height=48, vehicle_position=(0, 0, 0), rotate=False, mode="diffuse",
                   normal_map=False, cull="none", diffuse=tmp_path / "checker.png",
                   light_direction=(0, -1, 0), light_intensity=math.pi, background=(0, 0, 0))
    far_rows = slice(27, 30)  # the floor's far end (z from 21 to 13), just below the horizon
    trilinear = render_reference(obj, texture_filter="trilinear", **options)[far_rows, 8:56, 0]
    nearest = render_reference(obj, **options)[far_rows, 8:56, 0]
    assert np.all(np.abs(trilinear.astype(int) - 128) <= 1)
    assert set(np.unique(nearest)) == {0, 255}


@pytest.mark.parametrize("msaa", [2, 4, 8])
def test_multisampling_changes_nothing_inside_a_triangle(tmp_path, msaa):
    texture = tmp_path / "d.png"
    Image.fromarray(np.arange(64 * 3, dtype=np.uint8).reshape(4, 16, 3)).save(texture)
    one = albedo_image(tmp_path, strip_obj(1.0), texture)
    assert np.array_equal(albedo_image(tmp_path, strip_obj(1.0), texture, msaa=msaa), one)


@pytest.mark.parametrize("msaa", [2, 4, 8])
def test_an_edge_pixel_is_the_share_of_its_samples_covered(tmp_path, msaa):
    # A white quad to screen x = 3.6: column 3 (centre 3.5) has the samples with dx < 0.1.
    image = render_reference(write_obj_text(tmp_path, "q.obj", quad_obj(-4, -0.4, -4, 4)),
                             mode="observed-area", light_direction=TOWARD_SCREEN, msaa=msaa,
                             **FLAT)
    inside = sum(1 for dx, _ in MSAA_OFFSETS[msaa] if dx < 0.1)
    assert 0 < inside < msaa
    assert np.all(image[:, :3] == 255) and np.all(image[:, 4:] == 0)
    assert np.all(image[:, 3] == round(255 * inside / msaa))


@pytest.mark.parametrize("msaa", [2, 4, 8])
def test_multisampled_shared_edges_are_watertight(tmp_path, msaa):
    # Two triangles through pixel corners and sample positions alike: each sample covered once.
    text = ("v -4 -4 -4\nv 4 -4 -4\nv 4 4 -4\nv -4 4 -4\nv 0.3 0.7 -4\nvn 0 0 1\n"
            "f 1//1 2//1 5//1\nf 2//1 3//1 5//1\nf 3//1 4//1 5//1\nf 4//1 1//1 5//1\n")
    buffers = render_reference_buffers(write_obj_text(tmp_path, "fan.obj", text),
                                       mode="observed-area", light_direction=TOWARD_SCREEN,
                                       msaa=msaa, **FLAT)
    assert np.all(buffers["samples_covered"] == msaa) and np.all(buffers["image"] == 255)


def test_a_multisampled_triangle_is_shaded_once_at_the_pixel_centre(tmp_path):
    # The quad ends at screen x = 3.4, short of column 3's centre; its u is x/8 on a 256-texel
    # ramp, extrapolated to the centre: u = 3.5/8, texel 112. Two of the four samples are
    # covered: (112 · 2 + 0 · 2) / 4 = 56. Shading at a covered sample instead would fetch ≤ 105.
    ramp = tmp_path / "ramp.png"
    Image.fromarray(np.repeat(np.arange(256, dtype=np.uint8)[None, :, None], 3, axis=2)).save(ramp)
    image = albedo_image(tmp_path, strip_obj(3.4 / 8, x1=-0.6), ramp, msaa=4)
    assert sum(1 for dx, _ in MSAA_OFFSETS[4] if dx < -0.1) == 2
    assert np.all(image[:, 3] == 56)
    assert image[0, 2, 0] == 2.5 / 8 * 256  # column 2, fully covered, texel 80


def test_sample_offsets_must_match_the_count_and_the_grid(tmp_path):
    obj = write_obj_text(tmp_path, "q.obj", quad_obj(-4, 4, -4, 4))
    with pytest.raises(ValueError, match="4 samples need 4 offsets"):
        render_reference(obj, msaa=4, msaa_offsets=[(0, 0)], **FLAT)
    with pytest.raises(ValueError, match="1/256-pixel grid"):
        render_reference(obj, msaa=2, msaa_offsets=[(0.1, 0), (-0.1, 0)], **FLAT)


def test_the_reference_ear_clips_concave_polygons_as_the_renderer_does():
    from rastercli.polygons import triangulate
    from reference_renderer import _polygon_triangles

    l_shape = np.array([(0, 0, 0), (2, 0, 0), (2, 1, 0), (1, 1, 0), (1, 2, 0), (0, 2, 0)], float)
    for start in range(6):
        rolled = np.roll(l_shape, -start, axis=0)
        ours = _polygon_triangles(rolled.tolist())
        assert ours == [tuple(t) for t in triangulate(rolled, np.array([6]))[0].tolist()]
        a, b, c = (rolled[[t[k] for t in ours]] for k in range(3))
        assert np.abs(np.cross(b - a, c - a)[:, 2]).sum() / 2 == pytest.approx(3.0)
