"""Coverage, clipping, depth and interpolation on tiny scenes with exact expectations."""

import dataclasses
import math
import os

import numpy as np
import pytest

from rastercli import Renderer
from rastercli.scene import Light, Textures
from tests.helpers import screen_to_view, tiny_scene, write_obj, write_png


def grid_mesh(tmp_path, xs, ys, depth_of=lambda x, y: 1.0, size=16, flip=()):
    """A grid of quads in pixel coordinates, two triangles each with alternating diagonals;
    the triangles listed in `flip` get the opposite winding."""
    points = [(x, y) for y in ys for x in xs]
    positions = np.concatenate([screen_to_view([p], size, depth_of(*p)) for p in points])
    n = len(xs)
    triangles = []
    for j in range(len(ys) - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
            if (i + j) % 2:
                triangles += [[a, b, c], [a, c, d]]
            else:
                triangles += [[a, b, d], [b, c, d]]
    for t in flip:
        triangles[t] = triangles[t][::-1]
    normals = np.tile([0.0, 0.0, -1.0], (len(points), 1))
    return write_obj(tmp_path / "grid.obj", positions, triangles, normals=normals)


def coverage(scene):
    return Renderer(scene).render_frame(count_coverage=True).coverage


def test_a_grid_covers_every_sample_exactly_once(tmp_path):
    # Vertices on pixel centres (x.5), on pixel edges (x.0) and in between, on a tilted plane,
    # with both windings and culling off.
    xs = [1.5, 4.0, 6.5, 7.25, 9.5, 12.0, 14.5]
    ys = [1.5, 3.0, 5.5, 8.5, 10.75, 14.5]
    mesh = grid_mesh(tmp_path, xs, ys, depth_of=lambda x, y: 1.0 + 0.1 * x + 0.05 * y,
                     flip=(0, 3, 7, 10, 21))
    counts = coverage(tiny_scene(mesh, cull="none"))
    expected = np.zeros((16, 16), np.int32)
    # The outer left and top edges own their samples (top-left rule); right and bottom do not.
    expected[1:14, 1:14] = 1
    np.testing.assert_array_equal(counts, expected)


def test_a_fan_around_a_vertex_on_a_pixel_centre(tmp_path):
    size = 16
    centre = (8.5, 8.5)
    ring = [(8.5 + 6 * math.cos(a), 8.5 + 6 * math.sin(a))
            for a in np.linspace(0, 2 * math.pi, 13)[:-1]]
    points = [centre] + ring
    positions = screen_to_view(points, size, 2.0)
    triangles = [[0, 1 + k, 1 + (k + 1) % 12] for k in range(12)]  # clockwise on screen (y down)
    mesh = write_obj(tmp_path / "fan.obj", positions, triangles,
                     normals=np.tile([0, 0, -1.0], (13, 1)))
    counts = coverage(tiny_scene(mesh, size=size, cull="back"))
    assert counts.max() == 1
    assert counts[8, 8] == 1  # the shared vertex's own pixel has exactly one owner
    # Every sample strictly inside the ring polygon is covered.
    yy, xx = np.mgrid[0:size, 0:size] + 0.5
    inside = np.hypot(xx - 8.5, yy - 8.5) < 6 * math.cos(math.pi / 12) - 0.01
    assert (counts[inside] == 1).all()


def test_back_faces_are_culled_and_front_faces_kept(tmp_path):
    positions = screen_to_view([(2, 2), (14, 2), (2, 14)], 16, 1.0)
    clockwise = write_obj(tmp_path / "cw.obj", positions, [[0, 1, 2]])
    counter = write_obj(tmp_path / "ccw.obj", positions, [[0, 2, 1]])
    assert coverage(tiny_scene(clockwise, cull="back")).sum() > 0
    assert coverage(tiny_scene(counter, cull="back")).sum() == 0
    assert coverage(tiny_scene(counter, cull="front")).sum() > 0
    assert coverage(tiny_scene(clockwise, cull="front")).sum() == 0
    np.testing.assert_array_equal(coverage(tiny_scene(counter, cull="none")),
                                  coverage(tiny_scene(clockwise, cull="none")))


def test_zero_area_and_collinear_triangles_draw_nothing(tmp_path):
    positions = screen_to_view([(2, 2), (8, 8), (14, 14), (2, 2)], 16, 1.0)
    mesh = write_obj(tmp_path / "flat.obj", positions, [[0, 1, 2], [0, 3, 1], [1, 1, 2]])
    frame = Renderer(tiny_scene(mesh, cull="none")).render_frame(count_coverage=True)
    assert frame.coverage.sum() == 0 and (frame.image == 0).all()


def test_a_ground_plane_through_the_near_plane_has_its_horizon_where_geometry_says(tmp_path):
    # The plane y = -1 from 10 units behind the camera to 90 in front: it crosses the near
    # plane and every screen edge. The ray through row j hits it at z = 1/(2(j + 0.5)/N - 1).
    size = 32
    positions = [[-50, -1, -10], [50, -1, -10], [50, -1, 90], [-50, -1, 90]]
    mesh = write_obj(tmp_path / "ground.obj", positions, [[0, 3, 2], [0, 2, 1]],
                     normals=[[0, 1, 0]] * 4)
    scene = tiny_scene(mesh, size=size, cull="back", light=(0, -1, 0))
    frame = Renderer(scene).render_frame()
    rows_covered = (frame.triangle_ids >= 0).all(axis=1)
    rows_empty = (frame.triangle_ids < 0).all(axis=1)
    assert rows_empty[:16].all() and rows_covered[16:].all()
    covered = frame.triangle_ids >= 0
    assert np.isfinite(frame.depth[covered]).all() and (frame.depth[~covered] == np.inf).all()
    # Depth is z/w = A·(1 - near/w), A = far/(far - near). Back from depth to view depth w, the
    # plane y = -1 at depth w is seen at row Y = N/2·(1 + 1/w): the pixel centre's row, to
    # within the 1/256-pixel vertex snap (near the horizon depth is very sensitive to it).
    far, near = 100.0, 0.1
    a = far / (far - near)
    w = near * a / (a - frame.depth[16:, 5])
    seen_at_row = size / 2 * (1.0 + 1.0 / w)
    np.testing.assert_allclose(seen_at_row, np.arange(16, size) + 0.5, atol=1.0 / 256)
    assert (frame.image[16:] == 255).all()  # lit head-on: observed area 1


def test_geometry_behind_the_camera_never_reaches_the_screen(tmp_path):
    # A triangle wholly behind the camera, whose naive projection would land on screen.
    positions = [[-1, -1, -2], [1, -1, -2], [0, 1, -2]]
    mesh = write_obj(tmp_path / "behind.obj", positions, [[0, 1, 2], [0, 2, 1]])
    assert coverage(tiny_scene(mesh, cull="none")).sum() == 0


def test_pixels_beyond_far_are_rejected(tmp_path):
    positions = screen_to_view([(0, 0), (16, 0), (0, 16)], 16, 1.0)
    positions[:, 2] = [50.0, 150.0, 50.0]
    positions[:, :2] *= positions[:, 2:3]
    mesh = write_obj(tmp_path / "far.obj", positions, [[0, 1, 2]])
    frame = Renderer(tiny_scene(mesh, cull="none", far=100.0)).render_frame(count_coverage=True)
    covered = frame.triangle_ids >= 0
    assert covered.sum() < frame.coverage.sum()
    assert (frame.depth[covered] <= 1.0).all()


def test_equal_depths_keep_the_earlier_triangle(tmp_path):
    positions = screen_to_view([(1, 1), (15, 1), (1, 15)], 16, 3.0)
    mesh = write_obj(tmp_path / "twice.obj", np.concatenate([positions, positions]),
                     [[0, 1, 2], [3, 4, 5]])
    frame = Renderer(tiny_scene(mesh, cull="none")).render_frame()
    ids = frame.triangle_ids[frame.triangle_ids >= 0]
    assert ids.size > 0 and (ids == 0).all()


def test_nearer_triangles_win(tmp_path):
    near_tri = screen_to_view([(0, 0), (16, 0), (0, 16)], 16, 2.0)
    far_tri = screen_to_view([(0, 0), (16, 0), (0, 16)], 16, 5.0)
    mesh = write_obj(tmp_path / "two.obj", np.concatenate([far_tri, near_tri]),
                     [[0, 1, 2], [3, 4, 5]])
    frame = Renderer(tiny_scene(mesh, cull="none")).render_frame()
    ids = frame.triangle_ids[frame.triangle_ids >= 0]
    assert ids.size > 0 and (ids == 1).all()


def test_perspective_correct_uv_matches_the_ray_plane_intersection(tmp_path):
    # A quad from x = -1 at depth 1 to x = 3 at depth 4, with u = (x + 1)/4. Its texture's red
    # channel is the column index, so the red byte of a pixel is floor(u · 256) exactly.
    size = 64
    positions = [[-1, -1, 1], [-1, 1, 1], [3, 1, 4], [3, -1, 4]]
    uvs = [[0, 0], [0, 0], [1, 0], [1, 0]]
    normals = [[0, 0, -1]] * 4
    mesh = write_obj(tmp_path / "tilt.obj", positions, [[0, 1, 2], [0, 2, 3]], uvs, normals)
    ramp = np.zeros((1, 256, 3), np.uint8)
    ramp[0, :, 0] = np.arange(256)
    texture = write_png(tmp_path / "ramp.png", ramp)
    scene = tiny_scene(mesh, size=size, mode="diffuse", textures=Textures(diffuse=texture),
                       light=(0, 0, 1))
    scene = dataclasses.replace(scene, light=Light(direction=(0, 0, 1), intensity=math.pi))
    frame = Renderer(scene).render_frame()
    covered = frame.triangle_ids >= 0
    dx = 2.0 * (np.arange(size) + 0.5) / size - 1.0
    t = 1.75 / (1.0 - 0.75 * dx)
    u = (dx * t + 1.0) / 4.0
    expected = np.floor(u * 256.0)
    clean = np.abs(u * 256.0 - np.round(u * 256.0)) > 1e-4
    check = covered & clean[None, :]
    assert check.sum() > 1000
    expected_image = np.broadcast_to(expected, (size, size))
    np.testing.assert_array_equal(frame.image[..., 0][check], expected_image[check])


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_thread_shares_partition_every_band_and_every_vertex(threads):
    from rastercli.threads import contiguous, interleaved

    shares = interleaved(31, threads)
    assert len(shares) == threads
    assert sorted(np.concatenate(shares).tolist()) == list(range(31))
    assert shares[0].tolist()[:2] == [0, threads]  # round-robin: balanced bands
    ranges = contiguous(31, threads)
    assert [i for start, stop in ranges for i in range(start, stop)] == list(range(31))
    assert contiguous(0, threads) == [(0, 0)] and interleaved(1, threads)[0].tolist() == [0]


@pytest.mark.parametrize("chunks_per_thread", [1, 13])
def test_the_setup_chunking_changes_no_pixel(monkeypatch, tmp_path, chunks_per_thread):
    from rastercli import pipeline
    from rastercli.scene import Camera, RenderSettings, Scene, Vehicle
    from tests.models import write_blob

    mesh = write_blob(tmp_path / "blob.obj", rings=24, segments=32)
    # The camera inside the blob: clipped triangles, and triangles in many bands.
    scene = Scene(render=RenderSettings(width=96, height=72, cull="none"),
                  camera=Camera(position=(2.0, 1.0, 46.0), target=(-3.0, 0.0, 50.0), fov=70.0),
                  vehicle=Vehicle(mesh=mesh, textures=Textures()))
    scene = dataclasses.replace(scene, shading=dataclasses.replace(scene.shading, mode="depth"))
    reference = Renderer(scene).render_frame(count_coverage=True)
    monkeypatch.setattr(pipeline, "SETUP_CHUNKS_PER_THREAD", chunks_per_thread)
    frame = Renderer(scene).render_frame(count_coverage=True)
    np.testing.assert_array_equal(frame.image, reference.image)
    np.testing.assert_array_equal(frame.triangle_ids, reference.triangle_ids)
    np.testing.assert_array_equal(frame.coverage, reference.coverage)
    assert (reference.triangle_ids >= 0).mean() > 0.5


def test_a_mesh_rewritten_in_place_is_read_again(tmp_path):
    # Rewritten at once with the same size, within the file system's timestamp resolution: a
    # cache keyed by path, mtime and size would serve the old mesh.
    path = tmp_path / "m.obj"
    path.write_text("v -0.8 0.8 -1\nv -0.2 0.8 -1\nv -0.8 0.2 -1\nf 1 2 3\n")  # left half
    first = Renderer(tiny_scene(path))
    stamp = path.stat()
    path.write_text("v +0.2 0.8 -1\nv +0.8 0.8 -1\nv +0.2 0.2 -1\nf 1 2 3\n")  # right half
    os.utime(path, ns=(stamp.st_atime_ns, stamp.st_mtime_ns))  # as a rewrite in the same tick
    assert (path.stat().st_size, path.stat().st_mtime_ns) == (stamp.st_size, stamp.st_mtime_ns)
    second = Renderer(tiny_scene(path))
    left = first.render_frame(count_coverage=True).coverage
    right = second.render_frame(count_coverage=True).coverage
    assert left[:, :8].sum() > 0 and left[:, 8:].sum() == 0
    assert right[:, 8:].sum() > 0 and right[:, :8].sum() == 0


@pytest.mark.parametrize("settings", [{}, {"msaa": 4}, {"samples": 4}])
def test_a_frame_after_another_is_the_frame_a_fresh_renderer_draws(default_scene, settings):
    # The raster stage clears only the columns the last frame drew, and the per-triangle arrays
    # (screen triangles, attribute planes, the accumulator) are kept from frame to frame: a
    # model that turns, moves off some bands and leaves the screen must leave nothing behind.
    from rastercli.scene import override

    scene = override(default_scene, size=(96, 64), **settings)
    renderer = Renderer(scene)
    frames = [renderer.render_frame(t) for t in (0.0, 1.3, 2.9)]
    kept = {name: array.ctypes.data for name, array in renderer._kept._arrays.items()}
    assert ("screen", "opaque", "edges") in kept and ("attributes", "opaque", "normal") in kept
    for t in (0.4, 2.0):
        again, fresh = renderer.render_frame(t), Renderer(scene).render_frame(t)
        np.testing.assert_array_equal(again.image, fresh.image)
        np.testing.assert_array_equal(again.triangle_ids, fresh.triangle_ids)
        np.testing.assert_array_equal(again.depth, fresh.depth)
    # The same memory each frame (a quarter more than the first frame asked for is room
    # enough here), and nothing a caller holds is in it.
    assert {name: array.ctypes.data for name, array in renderer._kept._arrays.items()} == kept
    first = Renderer(scene).render_frame(0.0)
    for name in ("image", "triangle_ids", "depth"):
        np.testing.assert_array_equal(getattr(frames[0], name), getattr(first, name))
    away = dataclasses.replace(scene, vehicle=dataclasses.replace(scene.vehicle,
                                                                  position=(200.0, 0.0, 50.0)))
    off_screen = Renderer(away)
    off_screen._band_spans[:] = renderer._band_spans  # as if the model had just left
    off_screen._depth[:], off_screen._triangle_ids[:] = renderer._depth, renderer._triangle_ids
    frame = off_screen.render_frame(0.0)
    assert (frame.triangle_ids == -1).all() and np.isinf(frame.depth).all()


@pytest.mark.parametrize("bad", [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -1.0)])
def test_a_corner_no_projection_places_is_never_set_up(bad):
    """The vertex stage marks a vertex whose clip position has w <= 0 or a coordinate that is
    not finite (kernels.UNPLACEABLE); setup checks such a triangle's corners one by one even
    when no plane clips it (NaN passes every outcode test) and draws nothing of it."""
    from rastercli import kernels
    from rastercli.fixedpoint import guard_band_ndc
    from rastercli.kernels.setup import plan_setup, screen_triangles, setup_chunks
    from rastercli.kernels.vertex import transform_vertices

    positions = np.array([[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.0, 0.5, 0.0], bad], np.float32)
    normals = np.tile(np.float32([0.0, 0.0, 1.0]), (4, 1))
    # clip = (x, y, 0.5, 1 + z): w is 1 but for the last vertex, where z = -1 makes it 0; its
    # z = 0.5 > w sets FAR alone, which is no clip plane, so setup does not clip it either. (NaN
    # and inf corners come out rejected even unchecked; w = 0 would be set up.)
    clip_from_object = np.zeros((4, 4))
    clip_from_object[0, 0] = clip_from_object[1, 1] = clip_from_object[2, 3] = 1.0
    clip_from_object[3, 2], clip_from_object[3, 3] = 0.5, 1.0
    guard = guard_band_ndc(64)
    clip, outcodes = np.empty((4, 4)), np.empty(4, np.int32)
    transform_vertices(positions, normals, np.zeros((0, 3), np.float32), clip_from_object,
                       np.eye(4), guard, guard, clip, np.empty((4, 3)), np.empty((4, 3)),
                       np.empty((0, 3)), outcodes)
    assert outcodes[:3].tolist() == [0, 0, 0] and outcodes[3] & kernels.UNPLACEABLE
    assert not outcodes[3] & kernels.CLIP_PLANES
    triangles = np.array([[0, 1, 2], [0, 3, 2], [3, 1, 2]], np.int32)
    bounds, slots, clip_slots = plan_setup(triangles, outcodes, 1)
    screen = screen_triangles(int(slots[-1]), int(clip_slots[-1]),
                              lambda name, shape, dtype: np.empty(shape, dtype))
    used = np.zeros(len(bounds) - 1, np.int64)
    setup_chunks(np.zeros(1, np.int64), bounds, slots, clip_slots, triangles, clip, outcodes,
                 64, 64, 0.0, 0.0, 1, 0, guard, guard, kernels.CULL_NONE,
                 np.zeros(3, np.bool_), screen, used)
    assert used.tolist() == [1] and screen.mesh_triangle[0] == 0
