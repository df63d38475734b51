"""Write the hard-case scenes of scenes/hard/, each a TOML scene with the assets it needs.

Usage: python scenes/hard/make_hard_cases.py [OUTDIR]      (default: scenes/hard)

The output is a pure function of this file (fixed seeds, no clock), so a second run writes
byte-identical files; tests/test_hard_cases.py checks that the committed files are what it writes,
and reads the few facts a test needs (texel truths, horizon geometry) from here.

Most scenes use the 90° camera of tests/helpers.py at the origin looking +z on a square image, so
a vertex is placed in screen pixels: every such vertex lies on the 1/256-pixel grid (many exactly on
pixel centres or pixel edges) at a dyadic depth, where its float32 position projects to exactly
that sub-pixel point. The watertight meshes are checked here to be partitions of a convex region
in snapped integer coordinates (consistent orientation, manifold edges, areas adding up), so any
double or missed coverage a test sees is the rasterizer's.
"""

from __future__ import annotations

import math
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.helpers import screen_to_view, write_obj  # noqa: E402

SUBPIXEL = 256  # the renderer's sub-pixel grid (rastercli.fixedpoint); here only to place vertices
SIZE = 64  # the square image of the screen-placed scenes
EMBEDDED_MESH = "../../../rastercli/data/vehicle.obj"  # from a scene folder: the default vehicle

# Near plane: the ground scene's camera (world units, y up). The camera stands HEIGHT above the
# ground y = 0, pitched down by atan(PITCH_TAN); its near plane cuts the ground inside the view.
GROUND = dict(width=64, height=48, fov=60.0, height_above=1.0, pitch_tan=0.25, near=2.0, far=1e7)

# Textures: the truth of every texel of the 3×5 maps (and the 1×1 one), as 8-bit RGB.
MAP_W, MAP_H = 3, 5
SWEEP_U = (-1.5, 2.5)  # u at the left and right screen edges
SWEEP_V = (-0.75, 1.75)  # v' (row direction) at the top and bottom screen edges
CONSTANT_UVS = [(0.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (2.0, 0.0), (0.0, 2.0), (3.0, -2.0)]
ONE_TEXEL = (201, 87, 33)

# Depth range: near/far = 1e6, two parallel planes 0.01 apart about 1000 units away.
PLANES = dict(near=0.01, far=1e4, distance=1000.0, gap=0.01, slope=(0.1, 0.05), half_extent=3000.0)

# Shading: the plate's 1×1 maps.
PLATE_ALBEDO = (255, 128, 64)
PLATE_KS = (255, 200, 100)


def texel_truth() -> np.ndarray:
    """(MAP_H, MAP_W, 3) uint8: a distinct colour per texel."""
    rows, cols = np.mgrid[0:MAP_H, 0:MAP_W]
    return np.stack([20 + 70 * cols, 15 + 50 * rows, 200 - 30 * rows - 40 * cols],
                    axis=-1).astype(np.uint8)


def gray_truth() -> np.ndarray:
    """(MAP_H, MAP_W) uint8: a distinct gray level per texel."""
    return (10 + 16 * np.arange(MAP_H * MAP_W).reshape(MAP_H, MAP_W)).astype(np.uint8)


def bilevel_truth() -> np.ndarray:
    rows, cols = np.mgrid[0:MAP_H, 0:MAP_W]
    return np.where((rows + 2 * cols) % 3 == 0, 255, 0).astype(np.uint8)


# --- small writers ----------------------------------------------------------------------------

def _write_png_raw(path: Path, array: np.ndarray, color_type: int, bit_depth: int) -> None:
    """A PNG Pillow cannot write (16-bit RGB, RGBA): signature, IHDR, one IDAT, IEND."""
    height, width = array.shape[:2]
    dtype = ">u2" if bit_depth == 16 else "u1"
    raw = b"".join(b"\x00" + np.ascontiguousarray(array[r]).astype(dtype).tobytes()
                   for r in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
                     + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def _save(image: Image.Image, path: Path, **options) -> None:
    image.save(path, optimize=False, **options)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    return repr(float(value)) if isinstance(value, float) else str(value)


def write_scene(path: Path, comment: str, tables: dict[str, dict]) -> None:
    lines = [f"# {line}".rstrip() for line in comment.strip().splitlines()] + ["version = 1"]
    for name, table in tables.items():
        lines += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    path.write_text("\n".join(lines) + "\n")


def screen_scene(mesh: str, mode: str = "observed-area", cull: str = "none", **extra) -> dict:
    """The tables of a scene around a mesh placed in screen pixels (the 90° camera)."""
    tables = {
        "render": {"width": SIZE, "height": SIZE, "cull": cull, "background": [0.0, 0.0, 0.0]},
        "camera": {"fov": 90.0, "near": 0.1, "far": 100.0},
        "vehicle": {"mesh": mesh, "position": [0.0, 0.0, 0.0], "rotate": False},
        "light": {"direction": [0.0, 0.0, 1.0]},
        "shading": {"mode": mode, "normal_map": False},
    }
    for name, values in extra.items():
        tables.setdefault(name, {}).update(values)
    return tables


# --- watertight meshes, in sub-pixel integer coordinates --------------------------------------

def _orient2(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Twice the signed area of each triangle, exact (int64); > 0 is clockwise on screen."""
    p = points.astype(np.int64)
    a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The corners of the convex hull of integer points, clockwise on screen (y down), without
    collinear ones (Andrew's monotone chain, exact)."""
    pts = sorted(set(map(tuple, points.astype(np.int64).tolist())))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]  # counter-clockwise in y-up terms: clockwise on screen
    return np.array(hull, dtype=np.int64)


def check_partition(points: np.ndarray, triangles: np.ndarray) -> None:
    """Raise unless the triangles (clockwise) partition the convex hull of their vertices."""
    area = _orient2(points, triangles)
    if (area < 0).any():
        raise ValueError("a triangle is counter-clockwise after placement")
    directed = {}
    for t, tri in enumerate(triangles[area > 0].tolist()):
        for k in range(3):
            edge = (tri[k], tri[(k + 1) % 3])
            if edge in directed:
                raise ValueError(f"edge {edge} is used twice in one direction")
            directed[edge] = t
    hull = convex_hull(points[np.unique(triangles)])
    hull_area = int(_orient2(hull, np.array([[0, i, i + 1] for i in range(1, len(hull) - 1)])).sum())
    if int(area.sum()) != hull_area:
        raise ValueError(f"the triangles' area {area.sum()} is not the hull's {hull_area}")


def _lattice_on_segment(a, b, count: int, rng) -> list[tuple[int, int]]:
    """`count` distinct integer points strictly between a and b on the segment, in order a → b."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    steps = math.gcd(abs(dx), abs(dy))
    picks = np.sort(rng.choice(np.arange(1, steps), size=min(count, steps - 1), replace=False))
    return [(a[0] + k * dx // steps, a[1] + k * dy // steps) for k in picks.tolist()]


def _ring(corners, per_edge: int, rng, extra=()) -> np.ndarray:
    """Points along a closed polygon (corners clockwise on screen), with `extra` points forced."""
    ring = []
    for i, a in enumerate(corners):
        b = corners[(i + 1) % len(corners)]
        on_edge = set(_lattice_on_segment(a, b, per_edge, rng))
        for p in extra:  # forced points that lie on this edge
            cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
            if cross == 0 and min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) \
                    and min(a[1], b[1]) <= p[1] <= max(a[1], b[1]) and p not in (a, b):
                on_edge.add(p)
        ordered = sorted(on_edge, key=lambda p: abs(p[0] - a[0]) + abs(p[1] - a[1]))
        ring += [a] + ordered
    return np.array(ring, dtype=np.int64)


def _px(value: float) -> int:
    return int(round(value * SUBPIXEL))


def _dyadic_depths(count: int, rng) -> np.ndarray:
    """Depths in {1, 1.25, …, 4}: a vertex at one still projects exactly onto its grid point."""
    return rng.integers(4, 17, count) / 4.0


def _both_windings(triangles: np.ndarray, rng) -> np.ndarray:
    flip = rng.random(len(triangles)) < 0.5
    out = triangles.copy()
    out[flip] = out[flip][:, [0, 2, 1]]
    return out


def _write_screen_mesh(path: Path, points: np.ndarray, triangles: np.ndarray, depths) -> None:
    check_partition(points, triangles)
    rng = np.random.default_rng(len(triangles))
    positions = screen_to_view(points / SUBPIXEL, SIZE, np.asarray(depths, dtype=float))
    write_obj(path, positions, _both_windings(triangles, rng))


def grid_case(rng) -> tuple[np.ndarray, np.ndarray]:
    """A 13×12 grid over a rectangle, vertices jittered (a third onto pixel centres, a third onto
    pixel corners), diagonals at random: the rectangle's sides run along pixel-centre lines
    (left, bottom) and between them (top, right)."""
    xs = np.linspace(_px(2.5), _px(61.75), 13).round().astype(np.int64)
    ys = np.linspace(_px(3.0), _px(60.5), 12).round().astype(np.int64)
    points = []
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            px_, py_ = int(x), int(y)
            if 0 < i < len(xs) - 1:
                px_ = _jitter(px_, rng)
            if 0 < j < len(ys) - 1:
                py_ = _jitter(py_, rng)
            points.append((px_, py_))
    points = np.array(points, dtype=np.int64)
    n = len(xs)
    triangles = []
    for j in range(len(ys) - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
            triangles += [[a, b, c], [a, c, d]] if rng.random() < 0.5 else [[a, b, d], [b, c, d]]
    return points, np.array(triangles, dtype=np.int64)


def _jitter(value: int, rng) -> int:
    moved = value + int(rng.integers(-SUBPIXEL, SUBPIXEL + 1))
    kind = rng.integers(3)
    if kind == 0:  # onto a pixel centre
        return (moved // SUBPIXEL) * SUBPIXEL + SUBPIXEL // 2
    if kind == 1:  # onto a pixel edge
        return int(round(moved / SUBPIXEL)) * SUBPIXEL
    return moved


def fan_case(rng) -> tuple[np.ndarray, np.ndarray]:
    """About a thousand slivers around one vertex on a pixel centre; the ring runs along a rectangle whose
    sides are pixel-centre lines, and spokes run horizontally, vertically and diagonally through
    rows of pixel centres."""
    lo, hi, mid = _px(1.5), _px(62.5), _px(32.5)
    corners = [(lo, lo), (hi, lo), (hi, hi), (lo, hi)]
    forced = [(mid, lo), (hi, mid), (mid, hi), (lo, mid), (_px(20.5), lo), (hi, _px(50.5))]
    ring = _ring(corners, 253, rng, forced)
    centre = np.array([[mid, mid]])
    points = np.concatenate([centre, ring])
    k = np.arange(len(ring))
    triangles = np.stack([np.zeros_like(k), 1 + k, 1 + (k + 1) % len(ring)], axis=1)
    return points, triangles


def octagon_fan_case(rng) -> tuple[np.ndarray, np.ndarray]:
    """1208 slivers around one vertex on a pixel corner, inside a convex octagon whose slanted
    sides pass through pixel centres."""
    corners = [(12, 4), (44, 4), (60, 20), (60, 44), (48, 60), (16, 60), (4, 48), (4, 16)]
    corners = [(_px(x), _px(y)) for x, y in corners]
    ring = _ring(corners, 150, rng)
    points = np.concatenate([np.array([[_px(30.0), _px(34.0)]]), ring])
    k = np.arange(len(ring))
    triangles = np.stack([np.zeros_like(k), 1 + k, 1 + (k + 1) % len(ring)], axis=1)
    return points, triangles


def _zipper(upper: list[int], lower: list[int], points: np.ndarray) -> list[list[int]]:
    """Triangulate the strip between two x-monotone chains (upper above lower) by merging."""
    triangles, i, j = [], 0, 0
    while i < len(upper) - 1 or j < len(lower) - 1:
        advance_upper = j == len(lower) - 1 or (
            i < len(upper) - 1 and points[upper[i + 1], 0] <= points[lower[j + 1], 0])
        if advance_upper:
            triangles.append([upper[i], upper[i + 1], lower[j]])
            i += 1
        else:
            triangles.append([upper[i], lower[j + 1], lower[j]])
            j += 1
    return triangles


def sliver_case(rng) -> tuple[np.ndarray, np.ndarray]:
    """A rectangle of slivers: a dense top chain (700 points) and a dense bottom chain (500),
    each zipped to a sparse, slightly bent middle chain — triangles 0.1 px wide and 20 px long,
    and fans of hundreds around the middle chain's points."""
    left, right = _px(2.0), _px(62.0)
    top, bottom = _px(8.25), _px(56.5)

    def chain(y, count):
        xs = np.sort(rng.choice(np.arange(left + 1, right), size=count, replace=False))
        return [(left, y)] + [(int(x), y) for x in xs] + [(right, y)]

    middle = [(left, _px(30.5)), (_px(13.25), _px(29.75)), (_px(22.5), _px(31.25)),
              (_px(33.0), _px(30.5)), (_px(41.75), _px(29.5)), (_px(52.5), _px(31.5)),
              (right, _px(30.5))]
    chains = [chain(top, 700), middle, chain(bottom, 500)]
    points, index = [], []
    for c in chains:
        index.append(list(range(len(points), len(points) + len(c))))
        points += c
    points = np.array(points, dtype=np.int64)
    triangles = _zipper(index[0], index[1], points) + _zipper(index[1], index[2], points)
    return points, np.array(triangles, dtype=np.int64)


def delaunay_case(rng) -> tuple[np.ndarray, np.ndarray]:
    """A Delaunay triangulation (scipy) of random grid points: on the rectangle's sides, exactly
    on pixel centres and pixel corners, and three near-collinear rows (one sub-pixel step off a
    line), whose triangles are slivers."""
    from scipy.spatial import Delaunay

    left, right, top, bottom = _px(2.5), _px(61.75), _px(3.0), _px(60.5)
    corners = [(left, top), (right, top), (right, bottom), (left, bottom)]
    pts = set(map(tuple, _ring(corners, 30, rng).tolist()))
    for _ in range(250):
        pts.add((int(rng.integers(left + 1, right)), int(rng.integers(top + 1, bottom))))
    for _ in range(40):
        pts.add((_px(int(rng.integers(3, 61)) + 0.5), _px(int(rng.integers(4, 60)) + 0.5)))
        pts.add((_px(int(rng.integers(3, 61))), _px(int(rng.integers(4, 60)))))
    for start, step in (((_px(4.0), _px(10.0)), (520, 130)), ((_px(6.5), _px(50.5)), (512, -256)),
                        ((_px(30.0), _px(5.0)), (3, 480))):
        for k in range(28):
            jitter = int(rng.integers(-1, 2))
            x, y = start[0] + k * step[0] + jitter, start[1] + k * step[1]
            if left < x < right and top < y < bottom:
                pts.add((x, y))
    points = np.array(sorted(pts), dtype=np.int64)
    triangles = Delaunay(points.astype(np.float64)).simplices.astype(np.int64)
    area = _orient2(points, triangles)
    triangles[area < 0] = triangles[area < 0][:, [0, 2, 1]]
    return points, triangles


def guard_band_case() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A fan whose ring lies 5·10^6 pixels out, far past the guard band (2^20): every triangle is
    clipped in homogeneous space; the screen must still be covered exactly once."""
    angles = np.arange(12) * (2 * math.pi / 12) + 0.1
    radius = 5e6
    ring = np.stack([32.5 + radius * np.cos(angles), 32.5 + radius * np.sin(angles)], axis=1)
    screen = np.concatenate([[[32.5, 32.5]], ring])
    depths = np.array([1.0] + [0.5, 2.0, 8.0] * 4)
    k = np.arange(12)
    triangles = np.stack([np.zeros_like(k), 1 + k, 1 + (k + 1) % 12], axis=1)
    return screen, triangles, depths


# --- the scenes -------------------------------------------------------------------------------

def write_near_plane(out: Path) -> None:
    folder = out / "near_plane"
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(11)
    g = GROUND
    # The ground y = 0 from 30 units behind the camera to 10^6 ahead and ±10^6 to the sides:
    # it runs under and behind the camera, through the near plane and past every screen edge.
    xs = [-1e6, -1e4, -100.0, -10.0, -3.0, -1.0, -0.375, 0.0, 0.3125, 1.125, 4.0, 12.0, 150.0,
          1e4, 1e6]
    zs = [-30.0, -10.0, -2.0, -0.5, 0.0, 0.5, 1.25, 2.25, 3.0, 5.0, 8.0, 13.0, 30.0, 100.0,
          1e3, 1e4, 1e5, 1e6]
    positions = [[x, 0.0, z] for z in zs for x in xs]
    n = len(xs)
    triangles = []
    for j in range(len(zs) - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
            triangles += [[a, d, c], [a, c, b]] if (i + j) % 2 else [[a, d, b], [b, d, c]]
    triangles = _both_windings(np.array(triangles), rng).tolist()
    # A large upright triangle behind the camera: divided by its negative w it would land on
    # screen. It is the last triangle.
    base = len(positions)
    positions += [[-40.0, -20.0, -6.0], [40.0, -20.0, -6.0], [0.0, 40.0, -6.0]]
    triangles.append([base, base + 1, base + 2])
    normals = [[0.0, 1.0, 0.0]] * (len(positions) - 3) + [[0.0, 0.0, 1.0]] * 3
    write_obj(folder / "ground.obj", positions, triangles, normals=normals)
    write_scene(folder / "ground.toml", """
Near plane: a ground plane under and behind a camera pitched down; the near plane (2 units) cuts
it inside the view, the horizon is at a known row, and a triangle behind the camera must not show.
""", {
        "render": {"width": g["width"], "height": g["height"], "cull": "none"},
        "camera": {"position": [0.0, g["height_above"], 0.0],
                   "target": [0.0, g["height_above"] - g["pitch_tan"], 1.0],
                   "fov": g["fov"], "near": g["near"], "far": g["far"]},
        "vehicle": {"mesh": "ground.obj", "position": [0.0, 0.0, 0.0], "rotate": False},
        "light": {"direction": [0.0, -1.0, 0.0]},
        "shading": {"mode": "observed-area"},
    })

    # A closed box around the camera, faces 3×3 quads with random windings.
    positions, index, triangles = [], {}, []

    def vertex(p):
        key = tuple(p)
        if key not in index:
            index[key] = len(positions)
            positions.append(list(p))
        return index[key]

    steps = [-5.0, -1.75, 2.0, 5.0]
    for axis in range(3):
        for side in (-5.0, 5.0):
            for i in range(3):
                for j in range(3):
                    quad = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = [0.0, 0.0, 0.0]
                        p[axis] = side
                        p[(axis + 1) % 3] = steps[i + di]
                        p[(axis + 2) % 3] = steps[j + dj]
                        quad.append(vertex(p))
                    a, b, c, d = quad
                    triangles += [[a, b, c], [a, c, d]]
    write_obj(folder / "box.obj", positions, _both_windings(np.array(triangles), rng))
    write_scene(folder / "inside_box.toml", """
Near plane: the camera inside a closed box (turned, both windings, culling off); every wall
near the camera crosses the near plane. Every pixel sees exactly one wall.
""", {
        "render": {"width": 80, "height": 60, "cull": "none"},
        "camera": {"position": [1.3, -0.7, 2.1], "target": [4.5, 0.4, -2.0], "fov": 100.0,
                   "near": 0.1, "far": 100.0},
        "vehicle": {"mesh": "box.obj", "position": [0.0, 0.0, 0.0], "yaw": 0.4, "rotate": False},
        "shading": {"mode": "observed-area"},
    })
    write_scene(folder / "inside_vehicle.toml", """
Near plane: the camera inside the default vehicle, culling off, every map and the normal map on:
triangles cross the near plane and every screen edge.
""", {
        "render": {"width": 96, "height": 72, "cull": "none"},
        "camera": {"position": [1.0, 0.3, 49.5], "target": [6.0, -0.5, 51.2], "fov": 80.0,
                   "near": 0.1, "far": 100.0},
        "vehicle": {"mesh": EMBEDDED_MESH, "position": [0.0, 0.0, 50.0], "yaw": 0.3,
                    "rotate": False},
    })


def write_watertight(out: Path) -> None:
    folder = out / "watertight"
    folder.mkdir(parents=True, exist_ok=True)
    cases = {
        "grid": (grid_case, "a jittered grid on a bumpy surface"),
        "fan": (fan_case, "a thousand slivers around a vertex on a pixel centre"),
        "octagon_fan": (octagon_fan_case, "1208 slivers around a vertex on a pixel corner"),
        "slivers": (sliver_case, "a rectangle of 0.1-pixel-wide slivers"),
        "delaunay": (delaunay_case, "a Delaunay triangulation with near-collinear points"),
    }
    for seed, (name, (make, what)) in enumerate(cases.items()):
        rng = np.random.default_rng(100 + seed)
        points, triangles = make(rng)
        _write_screen_mesh(folder / f"{name}.obj", points, triangles,
                           _dyadic_depths(len(points), rng))
        write_scene(folder / f"{name}.toml", f"""
Watertight: {what}, both windings, culling off. Every sample inside the convex outline is
covered exactly once, every sample outside not at all.
""", screen_scene(f"{name}.obj"))
    screen, triangles, depths = guard_band_case()
    write_obj(folder / "guard_band.obj", screen_to_view(screen, SIZE, depths),
              _both_windings(triangles, np.random.default_rng(7)))
    write_scene(folder / "guard_band.toml", """
Watertight: a fan reaching 5e6 pixels off screen, clipped against the guard band in homogeneous
space. Every pixel is covered exactly once.
""", screen_scene("guard_band.obj"))


def write_degenerate(out: Path) -> None:
    """One good quad and, around it, every kind of degenerate input. The zero-area faces end in
    "# zero area", so a test can drop them and compare."""
    folder = out / "degenerate"
    folder.mkdir(parents=True, exist_ok=True)
    depth = 2.0

    def at(x, y, d=depth):
        return screen_to_view([(x, y)], SIZE, d)[0].tolist()

    v, vt, vn, faces = [], [], [], []

    def add(position, uv, normal):
        v.append(position)
        vt.append(uv)
        vn.append(normal)
        return len(v)  # 1-based, OBJ

    front = (0.0, 0.0, -1.0)
    # A good quad, uv over [0, 1]², two triangles (clockwise on screen).
    q = [add(at(4, 4), (0, 0), front), add(at(28, 4), (1, 0), front),
         add(at(28, 28), (1, 1), front), add(at(4, 28), (0, 1), front)]
    faces += [((q[0], q[1], q[2]), ""), ((q[0], q[2], q[3]), "")]
    # Zero area in the mesh: a repeated index, a corner on the opposite edge, duplicate vertices.
    middle = add(at(16, 4), (0.5, 0), front)
    twin = add(at(28, 4), (1, 0), front)  # the same position as q[1], another vertex
    faces += [((q[0], q[0], q[1]), " # zero area"), ((q[0], middle, q[1]), " # zero area"),
              ((q[1], twin, twin), " # zero area")]
    # Zero normals on every corner: shaded with the face normal.
    z = [add(at(36, 4), (0, 0), (0, 0, 0)), add(at(60, 4), (1, 0), (0, 0, 0)),
         add(at(48, 28), (0.5, 1), (0, 0, 0))]
    faces.append(((z[0], z[1], z[2]), ""))
    # Degenerate UVs: all corners the same uv (det = 0), and collinear uvs (det = 0).
    u = [add(at(4, 36), (0.25, 0.25), front), add(at(28, 36), (0.25, 0.25), front),
         add(at(4, 60), (0.25, 0.25), front)]
    w = [add(at(6, 62), (0.1, 0.1), front), add(at(28, 62), (0.3, 0.3), front),
         add(at(28, 38), (0.9, 0.9), front)]
    faces += [((u[0], u[1], u[2]), ""), ((w[0], w[2], w[1]), "")]
    # A tangent parallel to the normal: u grows along +x and the normal is +x.
    side = (1.0, 0.0, 0.0)
    t = [add(at(36, 36), (0, 0), side), add(at(60, 36), (1, 0), side),
         add(at(60, 60), (1, 1), side)]
    faces.append(((t[0], t[1], t[2]), ""))
    # Zero area on screen only: a triangle edge-on to the camera (in the plane x = 0).
    e = [add([0.0, 0.2, 1.0], (0, 0), front), add([0.0, 0.8, 4.0], (1, 0), front),
         add([0.0, -0.4, 3.0], (0, 1), front)]
    faces.append(((e[0], e[1], e[2]), " # zero area"))
    # Smaller than the sub-pixel grid: all three corners snap to one point.
    s = [add(at(48.5, 48.5), (0, 0), front), add(at(48.5 + 1 / 2048, 48.5), (1, 0), front),
         add(at(48.5, 48.5 + 1 / 2048), (0, 1), front)]
    faces.append(((s[0], s[1], s[2]), " # zero area"))

    lines = ["# Degenerate input: see scenes/hard/make_hard_cases.py, write_degenerate."]
    lines += [f"v {x!r} {y!r} {-zz!r}" for x, y, zz in v]
    lines += [f"vt {a!r} {1.0 - b!r}" for a, b in ((float(a), float(b)) for a, b in vt)]
    lines += [f"vn {float(x)!r} {float(y)!r} {-float(zz)!r}" for x, y, zz in vn]
    for (a, b, c), tag in faces:  # clockwise on screen here: OBJ wants them swapped back
        lines.append(f"f {a}/{a}/{a} {c}/{c}/{c} {b}/{b}/{b}{tag}")
    (folder / "degenerate.obj").write_text("\n".join(lines) + "\n")
    maps = {"diffuse": [[[200, 120, 40], [90, 180, 220]], [[30, 60, 90], [250, 250, 250]]],
            "normal": [[[128, 128, 255], [180, 100, 220]], [[90, 150, 230], [128, 200, 200]]],
            "specular": [[[255, 255, 255], [100, 100, 100]], [[200, 150, 100], [50, 50, 50]]],
            "gloss": [[[255, 255, 255], [128, 128, 128]], [[0, 0, 0], [64, 64, 64]]]}
    for kind, pixels in maps.items():
        _save(Image.fromarray(np.array(pixels, dtype=np.uint8)), folder / f"{kind}.png")
    write_scene(folder / "degenerate.toml", """
Degenerate input: zero-area and collinear triangles, duplicate vertices, zero normals, degenerate
UVs, a tangent parallel to the normal, a triangle edge-on to the camera and one smaller than the
sub-pixel grid, rendered with every map and the normal map. No NaN; zero area draws nothing.
""", screen_scene("degenerate.obj", mode="combined", vehicle={
        "textures": {kind: f"{kind}.png" for kind in maps}},
        shading={"normal_map": True}, light={"direction": [0.3, -0.4, 0.87]}))


def write_scale(out: Path) -> None:
    folder = out / "scale"
    folder.mkdir(parents=True, exist_ok=True)
    for label, factor in (("1e-3", 1e-3), ("1e3", 1e3)):
        write_scene(folder / f"scale_{label}.toml", f"""
Scale: the default scene with every length multiplied by {label} (vehicle scale and position,
camera position, near and far). It renders the same picture as the default scene.
""", {
            "camera": {"position": [0.0, 0.0, 0.0], "near": 0.1 * factor, "far": 100.0 * factor},
            "vehicle": {"mesh": EMBEDDED_MESH, "position": [0.0, 0.0, 50.0 * factor],
                        "scale": factor},
        })


def write_depth_range(out: Path) -> None:
    """Two parallel, tilted planes 0.01 apart, about 1000 units away, near/far = 10^6. The farther
    plane comes first in index order (so a lost depth difference shows as the far plane winning
    a tie) and is triangulated differently, so no edges coincide."""
    folder = out / "depth_range"
    folder.mkdir(parents=True, exist_ok=True)
    p = PLANES
    sx, sy = p["slope"]
    positions, triangles = [], []
    for offset, cells, shift in ((0.0, 4, 0.0), (-p["gap"], 5, 0.37)):
        base = len(positions)
        ticks = np.linspace(-p["half_extent"], p["half_extent"], cells + 1) + shift * 100.0
        ticks[0], ticks[-1] = -p["half_extent"], p["half_extent"]
        for y in ticks:
            for x in ticks:
                positions.append([x, y, sx * x + sy * y + offset])
        n = cells + 1
        for j in range(cells):
            for i in range(cells):
                a, b, c, d = (base + j * n + i, base + j * n + i + 1, base + (j + 1) * n + i + 1,
                              base + (j + 1) * n + i)
                if offset == 0.0:
                    triangles += [[a, d, c], [a, c, b]]
                else:
                    triangles += [[a, d, b], [b, d, c]]
    write_obj(folder / "planes.obj", positions, triangles)
    write_scene(folder / "planes.toml", """
Depth range: near/far = 1e6; two parallel tilted planes 0.01 apart about 1000 units away, the
nearer one last in index order. The nearer plane must win at every pixel.
""", {
        "render": {"width": 80, "height": 60, "cull": "none"},
        "camera": {"near": p["near"], "far": p["far"]},
        "vehicle": {"mesh": "planes.obj", "position": [0.0, 0.0, p["distance"]], "rotate": False},
        "shading": {"mode": "depth"},
    })


def write_textures(out: Path) -> None:
    folder = out / "textures"
    folder.mkdir(parents=True, exist_ok=True)
    front = [(0.0, 0.0, -1.0)] * 4
    # A quad over the whole screen at depth 2 (uv affine on screen), u and v' past 0 and 1.
    corners = [(0.0, 0.0), (64.0, 0.0), (64.0, 64.0), (0.0, 64.0)]
    uvs = [(SWEEP_U[int(x > 0)], SWEEP_V[int(y > 0)]) for x, y in corners]
    write_obj(folder / "sweep.obj", screen_to_view(corners, SIZE, 2.0), [[0, 1, 2], [0, 2, 3]],
              uvs=uvs, normals=front)
    # Six tiles, each with one constant uv (exact integers): every pixel is texel (0, 0).
    positions, tex, triangles = [], [], []
    for k, uv in enumerate(CONSTANT_UVS):
        x0, y0 = 2.0 + 21.0 * (k % 3), 4.0 + 30.0 * (k // 3)
        quad = [(x0, y0), (x0 + 18.0, y0), (x0 + 18.0, y0 + 26.0), (x0, y0 + 26.0)]
        base = len(positions)
        positions += screen_to_view(quad, SIZE, 1.0 + k * 0.5).tolist()
        tex += [uv] * 4
        triangles += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    write_obj(folder / "constant.obj", positions, triangles, uvs=tex,
              normals=[(0.0, 0.0, -1.0)] * len(positions))

    rgb = texel_truth()
    gray = gray_truth()
    alpha = np.linspace(0, 255, MAP_W * MAP_H).reshape(MAP_H, MAP_W).astype(np.uint8)
    _save(Image.fromarray(rgb, "RGB"), folder / "rgb.png")
    _save(Image.fromarray(np.dstack([rgb, alpha]), "RGBA"), folder / "rgba.png")
    _save(Image.fromarray(gray, "L"), folder / "gray.png")
    _save(Image.fromarray(np.dstack([gray, alpha]), "LA"), folder / "gray_alpha.png")
    _save(Image.fromarray(gray.astype(np.uint16) * 257), folder / "gray16.png")
    _write_png_raw(folder / "rgb16.png", rgb.astype(np.uint16) * 257, color_type=2, bit_depth=16)
    _write_png_raw(folder / "rgba16.png", np.dstack([rgb, alpha]).astype(np.uint16) * 257,
                   color_type=6, bit_depth=16)
    palette = Image.fromarray(np.arange(MAP_W * MAP_H, dtype=np.uint8).reshape(MAP_H, MAP_W), "P")
    palette.putpalette(rgb.reshape(-1).tolist())
    _save(palette, folder / "palette.png", transparency=3, bits=4)
    _save(Image.fromarray(bilevel_truth(), "L").convert("1"), folder / "bilevel.png")
    _save(Image.fromarray(np.array([[ONE_TEXEL]], dtype=np.uint8), "RGB"), folder / "one.png")
    for name, mesh in (("sweep", "sweep.obj"), ("constant", "constant.obj")):
        write_scene(folder / f"{name}.toml", """
Textures: nearest sampling with repeat; uv exactly 0 and 1, negative, beyond 1; 1×1 and 3×5 maps
in every PNG flavour (tests swap the diffuse map). Lit head-on with intensity π, a pixel's colour
is its texel's.
""", screen_scene(mesh, mode="diffuse", cull="back",
                  vehicle={"textures": {"diffuse": "rgb.png"}},
                  light={"intensity": math.pi}))


def write_shading(out: Path) -> None:
    folder = out / "shading"
    folder.mkdir(parents=True, exist_ok=True)
    corners = [(0.0, 0.0), (32.0, 0.0), (32.0, 32.0), (0.0, 32.0)]
    positions = screen_to_view(corners, 32, 2.0)
    write_obj(folder / "plate.obj", positions, [[0, 1, 2], [0, 2, 3]], uvs=[(0.5, 0.5)] * 4,
              normals=[(0.0, 0.0, -1.0)] * 4)
    maps = {"diffuse": PLATE_ALBEDO, "specular": PLATE_KS, "gloss": (255, 255, 255),
            "normal": (128, 128, 255)}
    for kind, texel in maps.items():
        _save(Image.fromarray(np.array([[texel]], dtype=np.uint8), "RGB"), folder / f"{kind}.png")
    tables = screen_scene("plate.obj", mode="combined", cull="back",
                          vehicle={"textures": {kind: f"{kind}.png" for kind in maps}})
    tables["render"].update(width=32, height=32)
    write_scene(folder / "plate.toml", """
Shading: a plate facing the camera, normal exactly (0, 0, -1), 1×1 maps; tests set the light,
intensity, gloss and shininess to the edge cases (0^0, grazing, behind, zero, MaxToOne's edge).
""", tables)


def write_determinism(out: Path) -> None:
    """Large overlapping triangles at one depth across every band, some repeated exactly later
    in index order: depth ties everywhere, which index order (not thread timing) must settle."""
    folder = out / "determinism"
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(5)
    size = 96
    screen = rng.uniform(-10.0, size + 10.0, (40, 3, 2))
    positions = screen_to_view(screen.reshape(-1, 2), size, 2.0)
    normals = rng.normal(size=(40, 3))
    normals[:, 2] = -np.abs(normals[:, 2]) - 0.5
    normals = np.repeat(normals / np.linalg.norm(normals, axis=1, keepdims=True), 3, axis=0)
    triangles = np.arange(120).reshape(40, 3)
    repeats = triangles[rng.choice(40, 15, replace=False)]
    write_obj(folder / "ties.obj", positions, np.concatenate([triangles, repeats]),
              normals=normals)
    tables = screen_scene("ties.obj", light={"direction": [0.3, -0.4, 0.87]})
    tables["render"].update(width=size, height=size)
    write_scene(folder / "ties.toml", """
Determinism: 40 overlapping triangles at one depth over every band of rows, 15 of them repeated
later in index order. Ties go to the earlier triangle, whatever the thread count.
""", tables)


def main(out: Path) -> None:
    for write in (write_near_plane, write_watertight, write_degenerate, write_scale,
                  write_depth_range, write_textures, write_shading, write_determinism):
        write(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
