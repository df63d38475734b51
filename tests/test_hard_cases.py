"""The hard cases: one scene under scenes/hard/ per case, one test per property, each
asserting the property exactly (coverage counts, rows, texels, bytes) rather than a tolerance
where an exact answer exists. scenes/hard/make_hard_cases.py writes the scenes and knows the facts
the tests check (texel truths, the ground's geometry); the first test checks that the committed
files are what it writes.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numba
import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.compare import difference
from rastercli.mesh import compute_tangents, read_obj
from rastercli.scene import Light, Textures
from rastercli.threads import set_thread_count, thread_count
from tests.helpers import REPO, load_module, reference_of, with_mode, write_png
from tests.test_cli import render_in_subprocess

HARD = REPO / "scenes" / "hard"


def _load_generator():
    return load_module(HARD / "make_hard_cases.py", "make_hard_cases")


GEN = _load_generator()


def scene(name: str):
    return load_scene(HARD / name)


def frame(scene_or_name, t: float = 0.0):
    s = scene(scene_or_name) if isinstance(scene_or_name, str) else scene_or_name
    return Renderer(s).render_frame(t, count_coverage=True)


def float_buffers(renderer: Renderer) -> dict[str, np.ndarray]:
    """Every float array a renderer holds (clip and world positions, normals, tangents, depth)."""
    return {name: value for name, value in vars(renderer).items()
            if isinstance(value, np.ndarray) and value.dtype.kind == "f"}


def assert_no_nan_anywhere(renderer: Renderer, result) -> None:
    buffers = float_buffers(renderer)
    assert "_depth" in buffers and "_world_normals" in buffers
    for name, buffer in buffers.items():
        finite = np.isfinite(buffer) | ((buffer == np.inf) if name == "_depth" else False)
        assert finite.all(), f"{name} has NaN or inf"
    covered = result.triangle_ids >= 0
    assert np.isfinite(result.depth[covered]).all()
    assert (result.depth[~covered] == np.inf).all()
    assert (0.0 <= result.depth[covered]).all() and (result.depth[covered] <= 1.0).all()


def file_content(path: Path):
    """A file's content, PNGs as decoded pixels (their bytes depend on the zlib version)."""
    if path.suffix != ".png":
        return path.read_bytes()
    with Image.open(path) as image:
        return image.mode, image.size, image.info.get("transparency"), image.tobytes()


def test_the_committed_scenes_are_what_the_generator_writes(tmp_path):
    GEN.main(tmp_path)
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    committed = sorted(p.relative_to(HARD) for p in HARD.rglob("*")
                       if p.is_file() and p.name != "make_hard_cases.py"
                       and "__pycache__" not in p.parts)
    assert written == committed
    # qhull's choice among cocircular points may change with scipy: delaunay.obj is held to
    # being a partition (the watertight test) rather than to its bytes.
    for relative in written:
        if relative.name != "delaunay.obj":
            assert file_content(tmp_path / relative) == file_content(HARD / relative), relative


# --- Near plane -------------------------------------------------------------------------------

def ground_rows(s):
    """The ground scene's geometry: the horizon's screen row (y down, in pixels) and a function
    from view depth to the row where the ground at that depth is seen. The camera does not
    roll, so ground points at one view depth share one row."""
    camera = s.camera
    height = s.render.height
    h = camera.position[1]
    forward = np.subtract(camera.look_at, camera.position)
    theta = math.atan2(-forward[1], math.hypot(forward[0], forward[2]))  # pitch down
    t = math.tan(math.radians(camera.fov) / 2)

    def row_at_depth(w):
        # World y of a view point (x, y_v, w): h + y_v·cos θ - w·sin θ; zero on the ground.
        y_v = (w * math.sin(theta) - h) / math.cos(theta)
        return (1.0 - y_v / (w * t)) / 2.0 * height

    horizon = (1.0 - math.tan(theta) / t) / 2.0 * height
    return horizon, row_at_depth


def test_the_ground_shows_between_the_horizon_and_the_near_cut():
    s = scene("near_plane/ground.toml")
    result = frame(s)
    horizon, row_at_depth = ground_rows(s)
    near_cut = row_at_depth(s.camera.near)
    centres = np.arange(s.render.height) + 0.5
    # The scene is built so that no row centre is near either line.
    assert np.abs(centres - horizon).min() > 0.05 and np.abs(centres - near_cut).min() > 0.05
    seen = (centres > horizon) & (centres < near_cut)
    assert 10 < seen.sum() < s.render.height - 10
    expected = np.repeat(seen[:, None], s.render.width, axis=1).astype(np.int32)
    # Through the near plane and every screen edge, with both windings: every sample once.
    np.testing.assert_array_equal(result.coverage, expected)
    np.testing.assert_array_equal(result.triangle_ids >= 0, expected == 1)


def test_the_ground_depth_is_the_ray_plane_intersection_and_finite():
    s = scene("near_plane/ground.toml")
    renderer = Renderer(s)
    result = renderer.render_frame(count_coverage=True)
    assert_no_nan_anywhere(renderer, result)
    _, row_at_depth = ground_rows(s)
    near, far = s.camera.near, s.camera.far
    a, b = far / (far - near), -far * near / (far - near)
    rows, cols = np.nonzero(result.triangle_ids >= 0)
    view_depth = b / (result.depth[rows, cols] - a)  # z/w = A + B/w
    seen_at = np.array([row_at_depth(w) for w in view_depth])
    # Back from depth to the row where the ground at that depth is: the pixel's own row, to
    # within the 1/256-pixel vertex snap.
    np.testing.assert_allclose(seen_at, rows + 0.5, atol=1.0 / 128)
    assert (view_depth >= near * (1 - 1e-12)).all()


def test_nothing_behind_the_camera_reaches_the_screen():
    s = scene("near_plane/ground.toml")
    behind = read_obj(s.vehicle.mesh).triangle_count - 1  # the last triangle, at z = -6
    result = frame(s)
    assert not (result.triangle_ids == behind).any()
    # Every visible point is in front of the near plane: z/w ≥ 0 (behind it, z/w < 0; behind
    # the camera, w < 0 and z/w > 1).
    covered = result.triangle_ids >= 0
    assert (result.depth[covered] >= 0.0).all() and (result.depth[covered] <= 1.0).all()


def test_from_inside_a_closed_box_every_pixel_sees_one_wall():
    s = scene("near_plane/inside_box.toml")
    renderer = Renderer(s)
    result = renderer.render_frame(count_coverage=True)
    assert (result.coverage == 1).all()
    assert (result.triangle_ids >= 0).all()
    assert_no_nan_anywhere(renderer, result)


def test_from_inside_the_vehicle_no_float_buffer_has_nan_or_inf():
    s = scene("near_plane/inside_vehicle.toml")
    renderer = Renderer(s)
    result = renderer.render_frame(count_coverage=True)
    assert_no_nan_anywhere(renderer, result)
    assert (result.triangle_ids >= 0).mean() > 0.9
    # A NaN in shading would come out as an arbitrary byte: the image is the reference's.
    diff = difference(reference_of(s, 0.0), result.image, tolerance=2)
    assert diff.share_over_tolerance <= 0.001, diff.summary()


# --- Watertight -------------------------------------------------------------------------------

def snapped_screen(mesh_path: Path, size: int) -> np.ndarray:
    """The mesh's vertices on the sub-pixel grid, for the 90° camera of the screen scenes."""
    p = read_obj(mesh_path).positions.astype(np.float64)
    x = (p[:, 0] / p[:, 2] + 1.0) / 2.0 * size
    y = (1.0 - p[:, 1] / p[:, 2]) / 2.0 * size
    return np.rint(np.stack([x, y], axis=1) * GEN.SUBPIXEL).astype(np.int64)


def convex_coverage(hull: np.ndarray, size: int) -> np.ndarray:
    """Which pixel centres a convex polygon (integer corners, clockwise on screen) covers under
    the top-left rule: strictly inside every edge, or on an edge that is top or left. The union
    of any partition of the polygon covers exactly these, each once."""
    centres = np.arange(size, dtype=np.int64) * GEN.SUBPIXEL + GEN.SUBPIXEL // 2
    py, px = np.meshgrid(centres, centres, indexing="ij")
    inside = np.ones((size, size), bool)
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        dx, dy = b[0] - a[0], b[1] - a[1]
        e = dx * (py - a[1]) - dy * (px - a[0])
        top_left = (dy == 0 and dx > 0) or dy < 0
        inside &= (e > 0) | ((e == 0) & top_left)
    return inside.astype(np.int32)


@pytest.mark.parametrize("name", ["grid", "fan", "octagon_fan", "slivers", "delaunay"])
def test_every_sample_inside_is_covered_exactly_once(name):
    s = scene(f"watertight/{name}.toml")
    size = s.render.width
    mesh = read_obj(s.vehicle.mesh)
    points = snapped_screen(s.vehicle.mesh, size)
    # The mesh is a partition of its convex hull in snapped coordinates (both windings in the
    # file; the check wants them clockwise).
    triangles = mesh.triangles.astype(np.int64)
    p = points[triangles]
    ccw = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
           - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])) < 0
    assert 0.3 < ccw.mean() < 0.7  # both windings, about half each
    triangles[ccw] = triangles[ccw][:, [0, 2, 1]]
    GEN.check_partition(points, triangles)
    expected = convex_coverage(GEN.convex_hull(points), size)
    result = frame(s)
    np.testing.assert_array_equal(result.coverage, expected)


def test_a_fan_far_past_the_guard_band_covers_every_pixel_once():
    result = frame("watertight/guard_band.toml")
    assert (result.coverage == 1).all()


# --- Degenerate input ---------------------------------------------------------------------------

def without_zero_area(s, folder: Path):
    """The degenerate scene with its faces marked "# zero area" removed."""
    lines = Path(s.vehicle.mesh).read_text().splitlines()
    kept = [line for line in lines if not line.endswith("# zero area")]
    assert len(kept) == len(lines) - 5
    clean = folder / "clean.obj"
    clean.write_text("\n".join(kept) + "\n")
    return dataclasses.replace(s, vehicle=dataclasses.replace(s.vehicle, mesh=clean))


def zero_area_faces(path: Path) -> list[int]:
    faces = [line for line in Path(path).read_text().splitlines() if line.startswith("f ")]
    return [i for i, line in enumerate(faces) if line.endswith("# zero area")]


@pytest.mark.parametrize("mode", ["observed-area", "combined", "depth"])
def test_zero_area_triangles_draw_nothing(tmp_path, mode):
    s = scene("degenerate/degenerate.toml")
    s = dataclasses.replace(s, shading=dataclasses.replace(s.shading, mode=mode))
    result = frame(s)
    assert not np.isin(result.triangle_ids, zero_area_faces(s.vehicle.mesh)).any()
    clean = frame(without_zero_area(s, tmp_path))
    np.testing.assert_array_equal(result.coverage, clean.coverage)
    np.testing.assert_array_equal(result.image, clean.image)


def test_degenerate_normals_uvs_and_tangents_give_unit_perpendicular_tangents():
    mesh = read_obj(scene("degenerate/degenerate.toml").vehicle.mesh)
    tangents, handedness = compute_tangents(mesh)
    assert np.isfinite(tangents).all() and np.isin(handedness, (-1.0, 1.0)).all()
    np.testing.assert_allclose(np.linalg.norm(tangents, axis=1), 1.0, atol=1e-6)
    normals = mesh.normals.astype(np.float64)
    lengths = np.linalg.norm(normals, axis=1)
    unit = normals[lengths > 0] / lengths[lengths > 0, None]
    np.testing.assert_allclose(np.sum(unit * tangents[lengths > 0], axis=1), 0.0, atol=1e-6)
    # The vertices whose normal is +x and whose u runs along +x: the tangent is not +x.
    along_x = np.all(mesh.normals == (1, 0, 0), axis=1)
    assert along_x.sum() == 3 and (np.abs(tangents[along_x, 0]) < 1e-6).all()


@pytest.mark.parametrize("mode, normal_map", [("observed-area", False), ("diffuse", True),
                                              ("specular", True), ("combined", True),
                                              ("combined", False)])
def test_degenerate_input_shades_without_nan(mode, normal_map):
    s = scene("degenerate/degenerate.toml")
    s = dataclasses.replace(s, shading=dataclasses.replace(s.shading, mode=mode,
                                                           normal_map=normal_map))
    renderer = Renderer(s)
    result = renderer.render_frame(count_coverage=True)
    assert_no_nan_anywhere(renderer, result)
    # A NaN reaching the 8-bit conversion would give an arbitrary byte: every pixel is the
    # independent reference's, to the last bit of rounding.
    diff = difference(reference_of(s, 0.0), result.image, tolerance=1)
    assert diff.max_difference <= 1, diff.summary()


def test_zero_normals_fall_back_to_the_face_normal():
    s = scene("degenerate/degenerate.toml")
    # The normal map off: observed area then reads the interpolated (here the face) normal alone.
    s = dataclasses.replace(s, shading=dataclasses.replace(s.shading, mode="observed-area",
                                                           normal_map=False))
    result = frame(s)
    zero_normal_face = 5  # the 6th face line: the triangle with (0, 0, 0) on every corner
    pixels = result.image[result.triangle_ids == zero_normal_face]
    assert len(pixels) > 100
    # Its face faces the camera, normal (0, 0, -1): observed area = -L·n = L_z / |L|.
    light = np.asarray(s.light.direction) / np.linalg.norm(s.light.direction)
    assert (pixels == np.rint(255 * light[2])).all()


# --- Scale ------------------------------------------------------------------------------------

def scaled(s, factor: float):
    """The scene with every length times factor: vehicle scale and position, camera position
    and target, near and far."""
    camera, vehicle = s.camera, s.vehicle
    times = lambda v: tuple(factor * c for c in v)  # noqa: E731
    camera = dataclasses.replace(camera, position=times(camera.position),
                                 target=None if camera.target is None else times(camera.target),
                                 near=camera.near * factor, far=camera.far * factor)
    vehicle = dataclasses.replace(vehicle, position=times(vehicle.position),
                                  scale=vehicle.scale * factor)
    return dataclasses.replace(s, camera=camera, vehicle=vehicle)


def moved_camera(s):
    """The default scene seen from above and to the side, so that scaling moves the camera."""
    return dataclasses.replace(s, camera=dataclasses.replace(
        s.camera, position=(14.0, 9.0, 22.0), target=(0.0, 0.0, 50.0)))


@pytest.mark.parametrize("factor", ["1e-3", "1e3"])
def test_the_scaled_scene_files_scale_every_length(factor):
    default = load_scene()
    expected = scaled(default, float(factor))
    actual = scene(f"scale/scale_{factor}.toml")
    assert actual.vehicle.mesh.resolve() == default.vehicle.mesh.resolve()
    assert actual.vehicle.textures == default.vehicle.textures
    for got, want in ((actual.camera, expected.camera), (actual.vehicle, expected.vehicle)):
        for key in ("position", "near", "far", "scale"):
            if hasattr(want, key):
                np.testing.assert_allclose(getattr(got, key), getattr(want, key), rtol=1e-15)


@pytest.mark.parametrize("factor", [1e-6, 1e-3, 1e3, 1e6])
@pytest.mark.parametrize("view", ["default", "moved camera"])
@pytest.mark.parametrize("mode", ["combined", "depth"])
def test_scaling_every_length_keeps_the_picture(factor, view, mode):
    base = with_mode(load_scene(), mode, True)
    if view == "moved camera":
        base = moved_camera(base)
    expected = Renderer(base).render(0.7)
    actual = Renderer(scaled(base, factor)).render(0.7)
    diff = difference(expected, actual, tolerance=2)
    assert diff.share_over_tolerance <= 0.001, diff.summary()


@pytest.mark.parametrize("factor", ["1e-3", "1e3"])
def test_the_scaled_scene_files_render_the_default_picture(factor):
    expected = Renderer(load_scene()).render(0.7)
    actual = Renderer(scene(f"scale/scale_{factor}.toml")).render(0.7)
    diff = difference(expected, actual, tolerance=2)
    assert diff.share_over_tolerance <= 0.001, diff.summary()


def test_a_near_far_ratio_of_a_million_still_orders_planes_a_hundredth_apart():
    s = scene("depth_range/planes.toml")
    assert s.camera.far / s.camera.near == pytest.approx(1e6)
    result = frame(s)
    far_plane_triangles = 32  # the first 4×4 quads; the nearer plane's come after them
    assert (result.coverage == 2).all()  # both planes cover the whole screen
    assert (result.triangle_ids >= far_plane_triangles).all()


# --- Textures ---------------------------------------------------------------------------------

MAP_FLAVOURS = {  # file: (Pillow mode when opened, bits per channel in the file, truth)
    "rgb.png": ("RGB", 8, "rgb"), "rgba.png": ("RGBA", 8, "rgb"), "gray.png": ("L", 8, "gray"),
    "gray_alpha.png": ("LA", 8, "gray"), "gray16.png": ("I;16", 16, "gray"),
    "rgb16.png": ("RGB", 16, "rgb"), "rgba16.png": ("RGBA", 16, "rgb"),
    "palette.png": ("P", 4, "rgb"), "bilevel.png": ("1", 1, "bilevel"),
}


def truth(kind: str) -> np.ndarray:
    if kind == "rgb":
        return GEN.texel_truth()
    gray = GEN.gray_truth() if kind == "gray" else GEN.bilevel_truth()
    return np.repeat(gray[:, :, None], 3, axis=2)


def with_diffuse(s, path: Path):
    return dataclasses.replace(s, vehicle=dataclasses.replace(
        s.vehicle, textures=Textures(diffuse=path)))


def sweep_uv(size: int) -> tuple[np.ndarray, np.ndarray]:
    """u and v' at each pixel centre of the sweep quad (affine on screen: it faces the camera)."""
    centres = (np.arange(size) + 0.5) / size
    u = GEN.SWEEP_U[0] + (GEN.SWEEP_U[1] - GEN.SWEEP_U[0]) * centres
    v = GEN.SWEEP_V[0] + (GEN.SWEEP_V[1] - GEN.SWEEP_V[0]) * centres
    return np.meshgrid(u, v)


@pytest.mark.parametrize("name", sorted(MAP_FLAVOURS))
def test_nearest_sampling_repeats_over_negative_and_past_one_uv(name):
    path = HARD / "textures" / name
    mode, bits, kind = MAP_FLAVOURS[name]
    with Image.open(path) as image:
        assert image.mode == mode and image.size == (GEN.MAP_W, GEN.MAP_H)
    assert path.read_bytes()[24] == bits  # the IHDR bit depth
    s = with_diffuse(scene("textures/sweep.toml"), path)
    u, v = sweep_uv(s.render.width)
    # The quad is built so that no pixel centre lies within 0.05 pixel of a texel boundary.
    for coordinate, n in ((u, GEN.MAP_W), (v, GEN.MAP_H)):
        steps = coordinate * n
        assert (np.abs(steps - np.round(steps)) > 1e-3).all()
    assert u.min() < -1 and u.max() > 2 and v.min() < 0 and v.max() > 1
    expected = truth(kind)[np.floor(v * GEN.MAP_H).astype(int) % GEN.MAP_H,
                           np.floor(u * GEN.MAP_W).astype(int) % GEN.MAP_W]
    np.testing.assert_array_equal(Renderer(s).render(), expected)


def test_a_one_by_one_map_is_its_texel_everywhere():
    s = with_diffuse(scene("textures/sweep.toml"), HARD / "textures" / "one.png")
    assert (Renderer(s).render() == GEN.ONE_TEXEL).all()


def test_uv_exactly_an_integer_samples_texel_zero():
    s = scene("textures/constant.toml")
    result = frame(s)
    covered = result.triangle_ids >= 0
    assert covered.sum() == len(GEN.CONSTANT_UVS) * 18 * 26
    assert (result.image[covered] == GEN.texel_truth()[0, 0]).all()


# --- Shading ----------------------------------------------------------------------------------

AMBIENT_BYTE = round(0.025 * 255)


def plate(mode: str, direction, intensity: float = 7.0, shininess: float = 25.0,
          gloss_path: Path | None = None) -> np.ndarray:
    s = scene("shading/plate.toml")
    textures = s.vehicle.textures
    if gloss_path is not None:
        textures = dataclasses.replace(textures, gloss=gloss_path)
    s = dataclasses.replace(
        s, light=Light(direction=tuple(float(c) for c in direction), intensity=intensity),
        shading=dataclasses.replace(s.shading, mode=mode, shininess=shininess),
        vehicle=dataclasses.replace(s.vehicle, textures=textures))
    return Renderer(s).render()


def view_directions(size: int = 32, depth: float = 2.0) -> np.ndarray:
    """normalize(pixel_world - camera) on the plate."""
    centres = (np.arange(size) + 0.5) * 2.0 / size - 1.0
    x, y = np.meshgrid(centres * depth, -centres * depth)
    v = np.stack([x, y, np.full_like(x, depth)], axis=-1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_an_exponent_of_zero_makes_zero_to_the_zero_one(tmp_path):
    light = np.array([0.9, 0.0, 0.3])
    unit = light / np.linalg.norm(light)
    n = np.array([0.0, 0.0, -1.0])
    reflected = unit - 2 * np.dot(n, unit) * n
    cosine = -(view_directions() @ reflected)
    assert (cosine < 0).mean() > 0.3  # max(0, ·) makes the base exactly 0 there
    expected = np.rint(np.asarray(GEN.PLATE_KS) * unit[2])  # ks · 1 · OA, OA = -n·L
    gloss_zero = write_png(tmp_path / "gloss0.png", [[0]], "L")
    for image in (plate("specular", light, shininess=0.0),
                  plate("specular", light, gloss_path=gloss_zero)):
        assert (image == expected).all()


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-0.6, 0.8, 0.0)])
def test_a_grazing_light_leaves_nothing_but_ambient(direction):
    # n·L = 0 exactly: observed area 0, so no diffuse and no specular, even where the mirror
    # direction points at the camera and even with an exponent of 0.
    for mode in ("observed-area", "diffuse", "specular"):
        assert (plate(mode, direction) == 0).all(), mode
    assert (plate("specular", direction, shininess=0.0) == 0).all()
    assert (plate("combined", direction) == AMBIENT_BYTE).all()


@pytest.mark.parametrize("direction", [(0.0, 0.0, -1.0), (0.3, -0.2, -0.9), (-0.7, 0.1, -0.1)])
def test_a_light_behind_the_surface_leaves_nothing_but_ambient(direction):
    for mode in ("observed-area", "diffuse", "specular"):
        assert (plate(mode, direction) == 0).all(), mode
    assert (plate("specular", direction, shininess=0.0) == 0).all()
    assert (plate("combined", direction) == AMBIENT_BYTE).all()


def test_intensity_zero_leaves_specular_and_ambient():
    light = np.array([0.1, -0.1, 1.0])
    assert (plate("diffuse", light, intensity=0.0) == 0).all()
    # The specular term does not scale with the intensity (render spec, "PixelShading").
    unit = light / np.linalg.norm(light)
    n = np.array([0.0, 0.0, -1.0])
    reflected = unit - 2 * np.dot(n, unit) * n
    cosine = np.maximum(0.0, -(view_directions() @ reflected))
    color = (np.asarray(GEN.PLATE_KS) / 255.0 * (cosine[..., None] ** 25.0) * unit[2]
             + 0.025)
    top = color.max(axis=-1, keepdims=True)
    color = np.where(top > 1.0, color / top, color)
    expected = np.rint(np.clip(color, 0, 1) * 255)
    assert expected.max() > 100  # a highlight is in view
    actual = plate("combined", light, intensity=0.0)
    assert np.abs(actual.astype(int) - expected).max() <= 1


def test_max_to_one_is_continuous_at_its_edge():
    # Diffuse with albedo (255, 128, 64) lit head-on (observed area exactly 1): the red channel
    # is E/π. Around E = π it crosses 1 in steps of one ulp; above it MaxToOne keeps the hue.
    intensities = [math.pi]
    for _ in range(3):
        intensities = ([np.nextafter(intensities[0], 0.0)] + intensities
                       + [np.nextafter(intensities[-1], 10.0)])
    red = [e / math.pi for e in intensities]  # E · albedo/π with albedo 1
    assert min(red) < 1.0 < max(red) and 1.0 in red  # the edge itself is among them
    for intensity in intensities + [1.5 * math.pi, 10 * math.pi, 1e6]:
        image = plate("diffuse", (0.0, 0.0, 1.0), intensity=float(intensity))
        assert (image == GEN.PLATE_ALBEDO).all(), intensity
    below = plate("diffuse", (0.0, 0.0, 1.0), intensity=0.5 * math.pi)
    assert (below == np.rint(np.asarray(GEN.PLATE_ALBEDO) * 0.5)).all()


# --- Precision --------------------------------------------------------------------------------

@pytest.mark.parametrize("mode, normal_map", [("observed-area", True), ("diffuse", True),
                                              ("specular", True), ("combined", True),
                                              ("depth", True), ("combined", False)])
def test_precision_against_the_float64_reference(mode, normal_map):
    """A float32 pipeline belongs against a float64 run of the same code. rastercli computes in
    float64 throughout today (float32 only stores the mesh), and has no precision setting yet;
    until then this holds rastercli to the independent float64 reference
    (tests/reference_renderer.py) at a tighter bar than test_against_reference: ≥ 99.9 % of
    pixels within 1/255, at a time that test does not use. When float32 arrives, run this with
    it against the float64 setting."""
    s = with_mode(load_scene(), mode, normal_map)
    diff = difference(reference_of(s, 0.5), Renderer(s).render(0.5), tolerance=1)
    assert diff.share_over_tolerance <= 0.001, diff.summary()


# --- Determinism ------------------------------------------------------------------------------

@pytest.mark.parametrize("name, args", [
    ("determinism/ties.toml", []),
    ("near_plane/inside_vehicle.toml", ["--time", "0.3"]),
])
def test_one_and_two_threads_and_a_second_run_write_identical_files(tmp_path, name, args):
    path = str(HARD / name)
    one = render_in_subprocess(tmp_path, 1, "one.png", path, *args)
    two = render_in_subprocess(tmp_path, 2, "two.png", path, *args)
    again = render_in_subprocess(tmp_path, 2, "again.png", path, *args)
    assert one == two == again


def test_depth_ties_go_to_the_earlier_triangle_in_every_band():
    s = scene("determinism/ties.toml")
    originals = 40  # then 15 exact repeats of some of them
    previous = thread_count()
    frames = []
    try:
        for threads in range(1, numba.config.NUMBA_NUM_THREADS + 1):
            set_thread_count(threads)
            frames.append(frame(s))
    finally:
        set_thread_count(previous)
    ids = frames[0].triangle_ids
    assert (frames[0].coverage >= 2).mean() > 0.3  # overlaps over much of the screen
    repeated = read_obj(s.vehicle.mesh).triangles[originals:]
    assert len(repeated) == 15
    assert (ids < originals).all()  # no repeat ever beats its original
    # ... and the originals of the repeats are visible, so the ties are there to be lost.
    originals_of_repeats = [i for i, t in enumerate(read_obj(s.vehicle.mesh).triangles[:originals])
                            if (t == repeated).all(axis=1).any()]
    assert len(originals_of_repeats) == 15
    assert np.isin(ids, originals_of_repeats).sum() > 1000
    for other in frames[1:]:
        np.testing.assert_array_equal(other.triangle_ids, ids)
        np.testing.assert_array_equal(other.image, frames[0].image)
        np.testing.assert_array_equal(other.depth, frames[0].depth)


@pytest.mark.parametrize("name", ["determinism/ties.toml", "near_plane/ground.toml",
                                  "watertight/slivers.toml", "degenerate/degenerate.toml"])
def test_the_same_render_twice_is_byte_identical(name):
    s = scene(name)
    renderer = Renderer(s)
    first, second = renderer.render_frame(count_coverage=True), renderer.render_frame(
        count_coverage=True)
    third = Renderer(s).render_frame(count_coverage=True)
    for other in (second, third):
        for field in ("image", "depth", "triangle_ids", "coverage"):
            assert getattr(first, field).tobytes() == getattr(other, field).tobytes(), field
