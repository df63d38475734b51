"""Generate rastercli's default vehicle: a blue racing coupé, its OBJ mesh and its four textures.

Usage: python tools/make_vehicle.py [OUTDIR]      (default: rastercli/data)

Writes vehicle.obj and vehicle_{diffuse,normal,specular,gloss}.png. The output is a pure function of
this file: fixed seeds, no clock, no unordered iteration, so two runs give byte-identical files.

Conventions (docs/render-spec.md, "OBJ, as read" and "PixelShading"):

- The OBJ is standard: right-handed, y up, counter-clockwise front faces seen from outside, every
  face outward. Each corner is `p/t/n`. The renderer turns it left-handed itself.
- The vehicle points along +x, is about 28 units long, centred on the origin in x and z, with the
  ground at y = -4 and the roof at y = +4. Seen from the handout's camera at yaw 0 it shows its
  right-hand side (+z).
- `vt` has v = 0 at the bottom of the image: texel row = floor((1 - v) * 1024), row 0 at the top of
  the PNG. The atlas is a table of islands (`ISLANDS`), each a pixel rectangle with a linear map
  from two surface coordinates (a, b): a grows with the column, b grows upwards (decreasing row).
- The left (-z) half of every symmetric part reuses the UVs of the right half, so those islands are
  mirrored: the body and cabin sides, the wheels, the lights, the mirrors and the exhaust.
- The normal map is tangent-space: the renderer's T points along increasing u (column), its signed
  binormal along increasing v' = 1 - v (row, downwards in the file). The textures are painted as a
  height field per island, in world units; a slope dH/dcol, dH/drow becomes
  s = normalize(-dH/dcol, -dH/drow, 1), rgb = round((s + 1) / 2 * 255). Flat is (128, 128, 255).
  This holds for mirrored islands too, because T and the binormal follow the UVs.
- Specular map: the RGB colour ks. Gloss map (grayscale): the exponent scale in [0, 1], which the
  renderer multiplies by the shininess (25).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
from PIL import Image

TEX = 1024  # texture width and height in pixels

# --- Dimensions (OBJ units) -------------------------------------------------------------------
HALF_LENGTH = 14.0
HALF_WIDTH = 5.75  # plus the fender bulges and side_bulge()
SILL_Y = -3.0
ROUND_FRONT = (1.6, 0.9, 0.4)  # nose rounding: plan radius, drop of the top, rise of the bottom
ROUND_REAR = (1.2, 0.6, 0.3)
TOP_RADIUS, BOTTOM_RADIUS = 0.6, 0.15  # body cross-section corners
AXLES_X = (8.5, -8.5)
WHEEL_Y = -1.9
WHEEL_R = 2.1
WHEEL_Z = 4.95  # centre plane of the right-hand tyres
ARCH_R = 2.35
CABIN_X = (-10.0, 5.0)
CABIN_BOTTOM = 1.3
CABIN_WIDTH = 4.85  # half-width at the bottom
TUMBLEHOME = 0.32  # inward slope of the cabin sides (dz/dy)
BELT_Y = 1.95  # lower edge of the side windows
B_PILLAR = (-3.35, -2.85)


def smooth_polyline(xs, ys, sigma):
    """A smooth function through a polyline: the polyline blurred by a Gaussian of width sigma."""
    grid = np.linspace(xs[0], xs[-1], 2801)
    values = np.interp(grid, xs, ys)
    step = grid[1] - grid[0]
    half = int(3 * sigma / step)
    kernel = np.exp(-0.5 * (np.arange(-half, half + 1) * step / sigma) ** 2)
    smoothed = np.convolve(np.pad(values, half, mode="edge"), kernel / kernel.sum(), mode="valid")
    return lambda x: np.interp(x, grid, smoothed)


BODY_TOP = smooth_polyline([-14.0, -12.8, -10.0, -6.0, 0.0, 4.5, 8.5, 12.4, 14.0],
                           [1.85, 1.9, 1.9, 1.75, 1.62, 1.5, 1.3, 0.9, 0.75], 0.6)
CABIN_TOP = smooth_polyline([-10.0, -9.5, -7.5, -5.5, -4.5, -2.0, 0.3, 1.0, 2.8, 4.2, 5.0],
                            [1.75, 2.0, 2.7, 3.6, 3.9, 4.0, 3.95, 3.75, 2.7, 1.75, 1.35], 0.3)


def side_bulge(y):
    """How far the body sides swell beyond the plan half-width at height y (a function of y alone,
    so that the sides' normals do not depend on how the section's points are spread)."""
    return 0.25 - 0.07 * (y + 0.9) ** 2


def fender_bulge(x):
    """How far the body swells over the wheels, seen from above."""
    return 0.2 * sum(np.exp(-(((x - axle) / 2.5) ** 2)) for axle in AXLES_X)


def body_section(x):
    """Top, bottom and plan half-width of the body at station x, before the wheel arches."""
    top, bottom, width = float(BODY_TOP(x)), SILL_Y, HALF_WIDTH + fender_bulge(x)
    for start, (plan, drop, rise), sign in ((HALF_LENGTH - ROUND_FRONT[0], ROUND_FRONT, 1.0),
                                           (-HALF_LENGTH + ROUND_REAR[0], ROUND_REAR, -1.0)):
        t = (x - start) * sign / plan
        if t > 0.0:
            lack = 1.0 - np.sqrt(max(0.0, 1.0 - t * t))
            width -= plan * lack
            top -= drop * lack
            bottom += rise * lack
    return top, bottom, width


def arch_bottom(x, bottom):
    """The body's lower edge at x: the sill, lifted into a round arch over each wheel."""
    for axle in AXLES_X:
        dx = x - axle
        if abs(dx) < ARCH_R:
            bottom = max(bottom, WHEEL_Y + np.sqrt(ARCH_R ** 2 - dx * dx))
    return bottom


def cabin_section(x):
    """Cabin section at x: bottom, top, bottom half-width, top-corner radius and centre z."""
    top = float(CABIN_TOP(x))
    radius = min(0.9, 0.4 * (top - CABIN_BOTTOM))
    alpha = np.arctan(TUMBLEHOME)
    # The corner circle touches the slanted side: n . p = n . (CABIN_WIDTH, CABIN_BOTTOM).
    k = np.cos(alpha) * CABIN_WIDTH + np.sin(alpha) * CABIN_BOTTOM
    centre_z = (k - radius - np.sin(alpha) * (top - radius)) / np.cos(alpha)
    return CABIN_BOTTOM, top, CABIN_WIDTH, radius, centre_z


# --- Texture atlas ----------------------------------------------------------------------------
class Island(NamedTuple):
    """A rectangle of the atlas (pixels, row 0 at the top) and the (a, b) ranges it maps."""

    col: int
    row: int
    width: int
    height: int
    a_range: tuple[float, float]
    b_range: tuple[float, float]

    def uv(self, a, b):
        (a0, a1), (b0, b1) = self.a_range, self.b_range
        col = self.col + (a - a0) / (a1 - a0) * self.width
        row = self.row + (b1 - b) / (b1 - b0) * self.height
        return col / TEX, 1.0 - row / TEX

    def texel_size(self):
        """World units per column and per row."""
        (a0, a1), (b0, b1) = self.a_range, self.b_range
        return (a1 - a0) / self.width, (b1 - b0) / self.height

    def texel_centres(self):
        """(a, b) at every texel centre of the island, each of shape (height, width)."""
        (a0, a1), (b0, b1) = self.a_range, self.b_range
        a = a0 + (np.arange(self.width) + 0.5) / self.width * (a1 - a0)
        b = b1 - (np.arange(self.height) + 0.5) / self.height * (b1 - b0)
        return np.meshgrid(a, b)


# The wheel's half cross-section (r, h), h along the axle outwards from the tyre's centre plane.
# It runs from the inner hub round the tyre to the outer hub cap, so that d/dangle x d/dprofile
# points outward. Points TIRE[0] .. TIRE[1] are rubber, TREAD[0] .. TREAD[1] the flat tread.
WHEEL_PROFILE = np.array([
    (0.60, -0.70), (1.45, -0.78), (1.58, -0.90), (1.80, -0.94), (1.96, -0.98), (2.06, -0.90),
    *[(WHEEL_R, h) for h in np.linspace(-0.75, 0.75, 7)],
    (2.06, 0.90), (1.96, 0.98), (1.80, 0.94), (1.60, 0.88), (1.55, 0.80), (1.46, 0.68),
    (1.38, 0.56), (1.00, 0.50), (0.60, 0.55), (0.50, 0.66), (0.42, 0.72)])
WHEEL_CREASES = (1, 2, 16, 17, 19, 21)
TIRE, TREAD = (2, 16), (6, 12)
PROFILE_LENGTH = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(WHEEL_PROFILE, axis=0).T))])
STRIP = PROFILE_LENGTH - PROFILE_LENGTH[TIRE[0]]  # length along the tyre strip, 0 at the inner bead
STRIP_LENGTH = STRIP[TIRE[1]]

UNIT = (-0.04, 1.04)  # patches take normalized coordinates in [0, 1], with a margin
ISLANDS = {
    # World-mapped islands: side views a = x, b = y; front a = -z; rear a = z; tops a = x, b = -z.
    "body_side": Island(0, 0, 1024, 204, (-14.3, 14.3), (-3.5, 2.2)),
    "cabin_side": Island(0, 204, 560, 116, (-10.3, 5.3), (1.1, 4.3)),
    "front": Island(0, 320, 452, 204, (-6.3, 6.3), (-3.5, 2.2)),
    "rear": Island(452, 320, 452, 204, (-6.3, 6.3), (-3.5, 2.2)),
    "cabin_top": Island(0, 524, 374, 254, (-10.3, 5.3), (-5.3, 5.3)),
    "body_top": Island(374, 524, 458, 202, (-14.3, 14.3), (-6.3, 6.3)),
    "bottom": Island(374, 726, 458, 52, (-14.3, 14.3), (-6.3, 6.3)),
    # Wheels: the rim disc in the wheel's own (x, y); the tyre strip a = angle * WHEEL_R (length
    # round the tread), b = STRIP (length across the tyre's profile).
    "rim": Island(832, 524, 192, 192, (-1.7, 1.7), (-1.7, 1.7)),
    "tire": Island(0, 780, 1024, 120, (0.0, 2 * np.pi * WHEEL_R), (-0.1, STRIP_LENGTH + 0.1)),
    # Small parts: normalized coordinates.
    "head_lens": Island(564, 208, 160, 52, UNIT, UNIT),
    "tail_lens": Island(564, 264, 160, 52, UNIT, UNIT),
    "chrome": Island(736, 208, 56, 48, UNIT, UNIT),
    "trim": Island(800, 208, 56, 48, UNIT, UNIT),
    "paint": Island(864, 208, 56, 48, UNIT, UNIT),
    "mirror_glass": Island(928, 208, 56, 48, UNIT, UNIT),
    "exhaust_tip": Island(736, 264, 56, 52, UNIT, UNIT),
    "dark": Island(800, 264, 56, 52, UNIT, UNIT),
}


# --- Mesh container ---------------------------------------------------------------------------
def _number(x, decimals):
    text = f"{x:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


class Mesh:
    """Objects of polygons with shared, deduplicated v / vt / vn records, written as OBJ.

    Parts are built for the right-hand side (z >= 0); `begin(name, mirrored=True)` writes the
    following faces reflected to z <= 0 with the same UVs. Every polygon is wound so that its
    geometric normal agrees with its vertex normals, which the builders make point outward.
    """

    def __init__(self):
        self._records = ({}, {}, {})  # text -> 1-based index, for v, vt, vn
        self._objects = []
        self._flip = np.ones(3)

    def begin(self, name, mirrored=False):
        self._objects.append((name, []))
        self._flip = np.array([1.0, 1.0, -1.0 if mirrored else 1.0])

    def _index(self, kind, text):
        table = self._records[kind]
        return table.setdefault(text, len(table) + 1)

    def face(self, points, uvs, normals):
        points = np.asarray(points, dtype=float) * self._flip
        normals = np.asarray(normals, dtype=float) * self._flip
        newell = np.cross(points, np.roll(points, -1, axis=0)).sum(axis=0)
        order = range(len(points))
        if np.dot(newell, normals.sum(axis=0)) < 0.0:
            order = reversed(order)
        corners = []
        for k in order:
            p = self._index(0, " ".join(_number(c, 4) for c in points[k]))
            t = self._index(1, " ".join(_number(c, 6) for c in uvs[k]))
            n = normals[k] / np.linalg.norm(normals[k])
            n = self._index(2, " ".join(_number(c, 4) for c in n))
            corners.append(f"{p}/{t}/{n}")
        self._objects[-1][1].append(" ".join(corners))

    def write(self, path):
        lines = ["# rastercli default vehicle, written by tools/make_vehicle.py"]
        for prefix, table in zip(("v", "vt", "vn"), self._records):
            lines += [f"{prefix} {text}" for text in table]
        for name, faces in self._objects:
            lines.append(f"o {name}")
            lines += [f"f {face}" for face in faces]
        Path(path).write_text("\n".join(lines) + "\n", encoding="ascii")


# --- Geometry helpers -------------------------------------------------------------------------
def grid_surface(mesh, grid, face_uvs, wrap_i=False, wrap_j=False, creases=(), d_i=None):
    """Quads of a (N, M, 3) point grid; vertex normals along d/di x d/dj.

    face_uvs(i, j, corners, normal) gives the four UVs of the quad with corners (i, j), (i+1, j),
    (i+1, j+1), (i, j+1). Loop index j has hard edges at the `creases`, where each side of the
    edge gets its own normal. d_i, the tangents along i, defaults to differences of the grid.
    """
    n, m = grid.shape[:2]
    if d_i is None and wrap_i:
        d_i = np.roll(grid, -1, axis=0) - np.roll(grid, 1, axis=0)
    elif d_i is None:
        d_i = np.gradient(grid, axis=0)
    if wrap_j:
        d_j = np.roll(grid, -1, axis=1) - np.roll(grid, 1, axis=1)
    else:
        d_j = np.gradient(grid, axis=1)
    ahead, behind = d_j.copy(), d_j.copy()
    for j in creases:
        ahead[:, j] = grid[:, (j + 1) % m] - grid[:, j]
        behind[:, j] = grid[:, j] - grid[:, j - 1]
    normal_ahead = np.cross(d_i, ahead)  # used by the quad that starts at column j
    normal_behind = np.cross(d_i, behind)  # used by the quad that ends at column j
    for i in range(n if wrap_i else n - 1):
        i1 = (i + 1) % n
        for j in range(m if wrap_j else m - 1):
            j1 = (j + 1) % m
            corners = grid[[i, i1, i1, i], [j, j, j1, j1]]
            normals = [normal_ahead[i, j], normal_ahead[i1, j],
                       normal_behind[i1, j1], normal_behind[i, j1]]
            flat = np.cross(corners[2] - corners[0], corners[3] - corners[1])
            mesh.face(corners, face_uvs(i, j, corners, flat), normals)


def polygon(mesh, points, normal, uvs):
    """One flat convex polygon (an n-gon when it has five or more corners)."""
    mesh.face(points, uvs, [normal] * len(points))


def normalized(points):
    """2D points scaled into [0, 1] by their bounding box, for the normalized patch islands."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return (points - lo) / (hi - lo)


def prism(mesh, outline, frame, front, back, islands, smooth=True):
    """A convex outline (K, 2, counter-clockwise in (p, q)) extruded between two planes.

    frame = (origin, p, q); the front face lies at n = front along n = p x q and faces +n, the back
    face at n = back < front faces -n. islands = (front face, sides, back face). Smooth sides share
    a normal per outline corner (round things); otherwise each side is flat.
    """
    origin, p_axis, q_axis = (np.asarray(v, dtype=float) for v in frame)
    n_axis = np.cross(p_axis, q_axis)
    k = len(outline)

    def at(point, depth):
        return origin + point[0] * p_axis + point[1] * q_axis + depth * n_axis

    front_island, side_island, back_island = (ISLANDS[name] for name in islands)
    square = normalized(outline)
    polygon(mesh, [at(pt, front) for pt in outline], n_axis,
            [front_island.uv(*s) for s in square])
    polygon(mesh, [at(pt, back) for pt in outline], -n_axis,
            [back_island.uv(*s) for s in square])
    edges = np.roll(outline, -1, axis=0) - outline
    edge_normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    edge_normals /= np.linalg.norm(edge_normals, axis=1, keepdims=True)
    corner_normals = edge_normals + np.roll(edge_normals, 1, axis=0)
    perimeter = np.concatenate([[0.0], np.cumsum(np.linalg.norm(edges, axis=1))])
    t = perimeter / perimeter[-1]
    for c in range(k):
        c1 = (c + 1) % k
        if smooth:
            n0, n1 = corner_normals[c], corner_normals[c1]
        else:
            n0 = n1 = edge_normals[c]
        n0 = n0[0] * p_axis + n0[1] * q_axis
        n1 = n1[0] * p_axis + n1[1] * q_axis
        mesh.face([at(outline[c], back), at(outline[c1], back), at(outline[c1], front),
                   at(outline[c], front)],
                  [side_island.uv(t[c], 0.0), side_island.uv(t[c + 1], 0.0),
                   side_island.uv(t[c + 1], 1.0), side_island.uv(t[c], 1.0)],
                  [n0, n1, n1, n0])


def arc(centre, radius, start, stop, count):
    """count points on a circular arc from angle start to stop (radians), both ends included."""
    angles = np.linspace(start, stop, count)
    return np.stack([centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles)], 1)


def rounded_rect(half_p, half_q, radius, per_corner=4):
    """Counter-clockwise rounded rectangle centred on (0, 0)."""
    corners = [(half_p - radius, half_q - radius), (-half_p + radius, half_q - radius),
               (-half_p + radius, -half_q + radius), (half_p - radius, -half_q + radius)]
    parts = [arc(c, radius, np.pi / 2 * k, np.pi / 2 * (k + 1), per_corner)
             for k, c in enumerate(corners)]
    return np.concatenate(parts)


def circle(radius, count):
    """Counter-clockwise regular count-gon."""
    return arc((0.0, 0.0), radius, 0.0, 2 * np.pi, count + 1)[:-1]


def loop_at(half_section, x):
    """A loft's closed cross-section at station x as (M, 3) points, and its edge labels.

    half_section(x) gives the right half in (z, y) and its labels (see mirrored_loop).
    """
    loop, labels = mirrored_loop(*half_section(x))
    return np.stack([np.full(len(loop), x), loop[:, 1], loop[:, 0]], axis=1), labels


def mirrored_loop(right_half, labels):
    """Close a half cross-section into a counter-clockwise loop in (z, y).

    right_half runs from the bottom centre (z = 0) round the +z side to the top centre; labels
    name the island of each of its edges. The -z half is its mirror image.
    """
    left = right_half[-2:0:-1] * np.array([-1.0, 1.0])
    loop = np.concatenate([right_half, left])
    return loop, list(labels) + list(reversed(labels))


def segment(start, stop, count):
    """count evenly spaced points on a straight line, both ends included."""
    return np.linspace(start, stop, count)


def join(*pieces):
    """Concatenate point runs that share their end points."""
    return np.concatenate([pieces[0]] + [p[1:] for p in pieces[1:]])


# --- Box mapping for the body and cabin -------------------------------------------------------
def box_uvs(label, corners, normal, islands, end_x=np.inf):
    """UVs of a quad from its label (bottom / side / top) and its normal's main axis.

    islands maps 'side', 'top', 'bottom' to island names; faces beyond |x| = end_x that look
    mostly along x use the front or rear island. Sides project onto (x, y), tops onto (x, -z),
    bottoms onto (x, z).
    """
    nx, ny, nz = np.abs(normal)
    end = abs(corners[:, 0].mean()) > end_x
    if label == "bottom":
        island, ab = ISLANDS[islands["bottom"]], corners[:, [0, 2]]
    elif end and ((label == "side" and nx > nz) or (label == "top" and nx > ny)):
        front = normal[0] > 0.0
        island = ISLANDS["front" if front else "rear"]
        ab = np.stack([-corners[:, 2] if front else corners[:, 2], corners[:, 1]], axis=1)
    elif label == "side":
        island, ab = ISLANDS[islands["side"]], corners[:, [0, 1]]
    else:
        island, ab = ISLANDS[islands["top"]], np.stack([corners[:, 0], -corners[:, 2]], axis=1)
    return [island.uv(a, b) for a, b in ab]


def cap(mesh, loop_points, normal, island, start):
    """Close a loft end with one n-gon, projected like a front or rear face.

    It starts at loop point `start`, mid-corner, so that no fan triangle is degenerate.
    """
    points = np.roll(loop_points, -start, axis=0)
    front = normal[0] > 0.0
    ab = np.stack([-points[:, 2] if front else points[:, 2], points[:, 1]], axis=1)
    polygon(mesh, points, normal, [ISLANDS[island].uv(a, b) for a, b in ab])


# --- Parts ------------------------------------------------------------------------------------
def body_stations():
    """Stations along x: dense where the ends round off and over the arches, a step at each arch."""
    runs = []
    for plan, sign in ((ROUND_REAR[0], -1.0), (ROUND_FRONT[0], 1.0)):
        angles = np.linspace(0.0, np.pi / 2, 9)
        runs.append(sign * (HALF_LENGTH - plan + plan * np.sin(angles)))
    edges = [-HALF_LENGTH + ROUND_REAR[0]]
    for axle in sorted(AXLES_X):
        runs.append(axle - ARCH_R * np.cos(np.linspace(0.02, np.pi - 0.02, 31)))
        runs.append(np.array([axle - ARCH_R - 0.02, axle + ARCH_R + 0.02]))
        edges += [axle - ARCH_R - 0.02, axle + ARCH_R + 0.02]
    edges.append(HALF_LENGTH - ROUND_FRONT[0])
    for start, stop in zip(edges[::2], edges[1::2]):
        runs.append(np.linspace(start, stop, max(2, int(np.ceil((stop - start) / 0.45))) + 1))
    return np.unique(np.round(np.concatenate(runs), 6))


def body_half_section(x):
    """Right half of the body's cross-section at x, (K, 2) in (z, y), and its edge labels."""
    top, bottom, width = body_section(x)
    bottom = arch_bottom(x, bottom)
    rt, rb = TOP_RADIUS, BOTTOM_RADIUS
    half = join(segment((0.0, bottom), (width - rb, bottom), 4),
                arc((width - rb, bottom + rb), rb, -np.pi / 2, -np.pi / 4, 3),
                arc((width - rb, bottom + rb), rb, -np.pi / 4, 0.0, 3),
                segment((width, bottom + rb), (width, top - rt), 8),
                arc((width - rt, top - rt), rt, 0.0, np.pi / 4, 3),
                arc((width - rt, top - rt), rt, np.pi / 4, np.pi / 2, 3),
                segment((width - rt, top), (0.0, top), 6))
    labels = ["bottom"] * 5 + ["side"] * 11 + ["top"] * 7
    half[:, 0] *= 1.0 + side_bulge(half[:, 1]) / width
    return half, labels


def body(mesh):
    """The lower body: a loft along x with rounded ends, wheel arches and flat n-gon end caps.

    Its tangents along x are derivatives of the section at a fixed loop point, not differences
    between stations: at an arch's edge the stations are 0.02 apart but their points are not.
    """
    mesh.begin("body")
    xs = body_stations()
    grid = np.array([loop_at(body_half_section, x)[0] for x in xs])
    labels = loop_at(body_half_section, xs[0])[1]
    step = 1e-4
    along_x = np.array([loop_at(body_half_section, x + step)[0]
                        - loop_at(body_half_section, x - step)[0] for x in xs])
    islands = {"side": "body_side", "top": "body_top", "bottom": "bottom"}
    assert all(body_section(x)[0] - arch_bottom(x, body_section(x)[1]) > TOP_RADIUS + BOTTOM_RADIUS
               for x in xs)
    end_x = max(AXLES_X) + ARCH_R + 0.5  # the nose and the tail, beyond the arches
    grid_surface(mesh, grid, lambda i, j, c, n: box_uvs(labels[j], c, n, islands, end_x),
                 wrap_j=True, d_i=along_x)
    cap(mesh, grid[-1], (1.0, 0.0, 0.0), "front", 5)
    cap(mesh, grid[0], (-1.0, 0.0, 0.0), "rear", 5)


def cabin_half_section(x):
    """Right half of the cabin's cross-section at x: slanted sides, a round top corner."""
    bottom, top, width, radius, centre_z = cabin_section(x)
    alpha = np.arctan(TUMBLEHOME)
    corner = arc((centre_z, top - radius), radius, alpha, np.pi / 2, 7)
    half = join(segment((0.0, bottom), (width, bottom), 4),
                segment((width, bottom), corner[0], 2),
                corner,
                segment(corner[-1], (0.0, top), 6))
    labels = ["bottom"] * 3 + ["side"] * 4 + ["top"] * 8
    return half, labels


def cabin(mesh):
    """The greenhouse: windscreen, roof and fastback rear window on one loft, sunk into the body."""
    mesh.begin("cabin")
    xs = np.linspace(CABIN_X[0], CABIN_X[1], 51)
    grid = np.array([loop_at(cabin_half_section, x)[0] for x in xs])
    labels = loop_at(cabin_half_section, xs[0])[1]
    islands = {"side": "cabin_side", "top": "cabin_top", "bottom": "bottom"}
    m = grid.shape[1]
    grid_surface(mesh, grid, lambda i, j, c, n: box_uvs(labels[j], c, n, islands),
                 wrap_j=True, creases=(3, m - 3))
    cap(mesh, grid[-1], (1.0, 0.0, 0.0), "bottom", 7)  # both ends are inside the body
    cap(mesh, grid[0], (-1.0, 0.0, 0.0), "bottom", 7)


def wheel(mesh, name, axle_x, mirrored):
    """A tyre with its rim and hub: a surface of revolution about z, closed by two 48-gons."""
    mesh.begin(name, mirrored)
    profile, (t0, t1) = WHEEL_PROFILE, TIRE
    count = 48
    angles = 2 * np.pi * np.arange(count + 1) / count
    centre = np.array([axle_x, WHEEL_Y, WHEEL_Z])
    radius, height = profile[None, :, 0], profile[None, :, 1]
    cos, sin = np.cos(angles[:-1, None]), np.sin(angles[:-1, None])
    grid = centre + np.stack(np.broadcast_arrays(radius * cos, radius * sin, height), axis=2)
    rim, tire = ISLANDS["rim"], ISLANDS["tire"]

    def face_uvs(i, j, corners, normal):
        if t0 <= j < t1:
            a0, a1 = angles[i] * WHEEL_R, angles[i + 1] * WHEEL_R
            return [tire.uv(a0, STRIP[j]), tire.uv(a1, STRIP[j]),
                    tire.uv(a1, STRIP[j + 1]), tire.uv(a0, STRIP[j + 1])]
        return [rim.uv(c[0] - axle_x, c[1] - WHEEL_Y) for c in corners]

    grid_surface(mesh, grid, face_uvs, wrap_i=True, creases=WHEEL_CREASES)
    for j, normal in ((0, (0.0, 0.0, -1.0)), (-1, (0.0, 0.0, 1.0))):
        ring = grid[:, j]
        polygon(mesh, ring, normal, [rim.uv(p[0] - axle_x, p[1] - WHEEL_Y) for p in ring])


def headlight(mesh, mirrored):
    """A lens box standing 0.08 proud of the flat nose, upper outer corner."""
    mesh.begin("headlight_left" if mirrored else "headlight_right", mirrored)
    prism(mesh, rounded_rect(0.75, 0.32, 0.22), ((HALF_LENGTH, -0.9, 3.05), (0, 0, -1), (0, 1, 0)),
          0.08, -0.2, ("head_lens", "chrome", "dark"))


def tail_light(mesh, mirrored):
    """A red lens on the flat tail, upper outer corner."""
    mesh.begin("tail_light_left" if mirrored else "tail_light_right", mirrored)
    prism(mesh, rounded_rect(0.85, 0.36, 0.15), ((-HALF_LENGTH, 0.45, 3.45), (0, 0, 1), (0, 1, 0)),
          0.06, -0.2, ("tail_lens", "trim", "dark"))


def bumpers(mesh):
    """Chrome bars across the nose and the tail, with n-gon ends."""
    for name, x, y in (("bumper_front", HALF_LENGTH + 0.15, -2.2),
                       ("bumper_rear", -HALF_LENGTH - 0.15, -2.0)):
        mesh.begin(name)
        prism(mesh, rounded_rect(0.32, 0.25, 0.15), ((x, y, 0.0), (1, 0, 0), (0, 1, 0)),
              4.6, -4.6, ("chrome", "chrome", "chrome"))


def mirror(mesh, mirrored):
    """A door mirror: rounded housing with its glass facing backwards, on a short stalk."""
    mesh.begin("mirror_left" if mirrored else "mirror_right", mirrored)
    prism(mesh, rounded_rect(0.48, 0.3, 0.2), ((2.2, 2.2, 6.2), (0, 0, 1), (0, 1, 0)),
          0.0, -0.75, ("mirror_glass", "paint", "paint"))
    prism(mesh, rounded_rect(0.2, 0.09, 0.04, 2), ((2.6, 2.1, 5.2), (1, 0, 0), (0, 1, 0)),
          0.6, -0.7, ("trim", "trim", "trim"), smooth=False)


def exhaust(mesh, mirrored):
    """A chrome tail pipe under the rear bumper; its open end is a dark 16-gon."""
    mesh.begin("exhaust_left" if mirrored else "exhaust_right", mirrored)
    prism(mesh, circle(0.22, 16), ((-HALF_LENGTH, -2.55, 2.2), (0, 0, 1), (0, 1, 0)),
          0.55, -0.3, ("exhaust_tip", "chrome", "dark"))


def spoiler(mesh):
    """Rear wing: an airfoil extruded across the car, two struts and two end plates."""
    mesh.begin("spoiler_wing")
    chord = np.linspace(0.0, 1.0, 10)
    thickness = 0.14 * (np.sqrt(chord) - chord ** 2 * 0.9) + 0.01
    upper = np.stack([-2.2 * chord, 0.12 * chord + thickness], axis=1)
    lower = np.stack([-2.2 * chord, 0.12 * chord - thickness * 0.6], axis=1)
    airfoil = np.concatenate([lower, upper[-2:0:-1]])[::-1]  # counter-clockwise
    prism(mesh, airfoil, ((-11.6, 3.05, 0.0), (1, 0, 0), (0, 1, 0)), 4.75, -4.75,
          ("trim", "trim", "trim"))
    for mirrored in (False, True):
        mesh.begin("spoiler_strut_left" if mirrored else "spoiler_strut_right", mirrored)
        prism(mesh, rounded_rect(0.06, 0.3, 0.02, 2), ((-12.7, 1.5, 3.0), (0, 0, 1), (1, 0, 0)),
              1.6, 0.0, ("trim", "trim", "trim"), smooth=False)
        mesh.begin("spoiler_plate_left" if mirrored else "spoiler_plate_right", mirrored)
        plate = np.array([(-14.0, 2.85), (-11.45, 2.9), (-11.45, 3.3), (-14.0, 3.55)])
        prism(mesh, plate, ((0.0, 0.0, 4.75), (1, 0, 0), (0, 1, 0)), 0.1, 0.0,
              ("paint", "paint", "paint"), smooth=False)


def diffuser(mesh, mirrored):
    """Two triangular strakes under the tail, either side of the exhaust."""
    mesh.begin("diffuser_left" if mirrored else "diffuser_right", mirrored)
    fin = np.array([(-14.35, -2.6), (-14.35, -3.1), (-12.3, -2.95)])
    for z in (1.0, 3.4):
        prism(mesh, fin, ((0.0, 0.0, z), (1, 0, 0), (0, 1, 0)), 0.04, -0.04,
              ("trim", "trim", "trim"), smooth=False)


def antenna(mesh):
    """A shark-fin antenna on the roof: a triangle extruded 0.16 wide."""
    mesh.begin("antenna")
    fin = np.array([(-5.1, 3.7), (-3.6, 3.85), (-4.9, 4.35)])
    prism(mesh, fin, ((0.0, 0.0, 0.0), (1, 0, 0), (0, 1, 0)), 0.08, -0.08,
          ("trim", "trim", "trim"), smooth=False)


def build_mesh():
    mesh = Mesh()
    body(mesh)
    cabin(mesh)
    for axle, end in zip(AXLES_X, ("front", "rear")):
        for mirrored in (False, True):
            wheel(mesh, f"wheel_{end}_{'left' if mirrored else 'right'}", axle, mirrored)
    for mirrored in (False, True):
        headlight(mesh, mirrored)
        tail_light(mesh, mirrored)
        mirror(mesh, mirrored)
        exhaust(mesh, mirrored)
        diffuser(mesh, mirrored)
    bumpers(mesh)
    spoiler(mesh)
    antenna(mesh)
    return mesh


# --- Texture painting -------------------------------------------------------------------------
class Material(NamedTuple):
    albedo: tuple[float, float, float]
    ks: float
    gloss: float


PAINT = Material((0.09, 0.32, 0.78), 0.5, 0.80)
STRIPE = Material((0.93, 0.93, 0.90), 0.5, 0.80)
GLASS = Material((0.03, 0.05, 0.08), 0.90, 1.00)
TRIM = Material((0.05, 0.05, 0.055), 0.15, 0.35)
RUBBER = Material((0.045, 0.045, 0.045), 0.06, 0.15)
CHROME = Material((0.55, 0.56, 0.58), 1.00, 0.95)
RIM = Material((0.78, 0.79, 0.81), 0.80, 0.90)
HEADLIGHT = Material((0.98, 0.97, 0.90), 0.90, 1.00)
TAILLIGHT = Material((0.80, 0.04, 0.03), 0.80, 0.95)
AMBER = Material((0.98, 0.55, 0.05), 0.80, 0.95)
PLATE = Material((0.95, 0.95, 0.92), 0.20, 0.40)
INK = Material((0.02, 0.02, 0.02), 0.10, 0.30)
UNDERBODY = Material((0.07, 0.07, 0.075), 0.05, 0.20)
MIRROR_GLASS = Material((0.62, 0.67, 0.72), 1.00, 1.00)
HOLE = Material((0.015, 0.015, 0.015), 0.02, 0.10)


def smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def box_sdf(a, b, centre, half, radius=0.0):
    """Signed distance to a rounded box (negative inside)."""
    qa = np.abs(a - centre[0]) - (half[0] - radius)
    qb = np.abs(b - centre[1]) - (half[1] - radius)
    outside = np.hypot(np.maximum(qa, 0.0), np.maximum(qb, 0.0))
    return outside + np.minimum(np.maximum(qa, qb), 0.0) - radius


def circle_sdf(a, b, centre, radius):
    return np.hypot(a - centre[0], b - centre[1]) - radius


SEVEN_SEGMENTS = {"0": "abcdef", "1": "bc", "2": "abged", "3": "abgcd", "4": "fgbc", "5": "afgcd",
                  "6": "afgedc", "7": "abc", "8": "abcdefg", "9": "abcdfg"}


def digits_sdf(a, b, text, centre, height):
    """Signed distance to a row of seven-segment digits centred on centre."""
    width, stroke = 0.55 * height, 0.2 * height
    left = centre[0] - (1.35 * width * (len(text) - 1) + width) / 2
    bottom = centre[1] - height / 2
    sdf = np.full(a.shape, np.inf)
    for k, digit in enumerate(text):
        x0 = left + k * 1.35 * width
        places = {"a": (x0 + width / 2, bottom + height - stroke / 2, True),
                  "d": (x0 + width / 2, bottom + stroke / 2, True),
                  "g": (x0 + width / 2, bottom + height / 2, True),
                  "b": (x0 + width - stroke / 2, bottom + 0.75 * height - stroke / 4, False),
                  "c": (x0 + width - stroke / 2, bottom + 0.25 * height + stroke / 4, False),
                  "e": (x0 + stroke / 2, bottom + 0.25 * height + stroke / 4, False),
                  "f": (x0 + stroke / 2, bottom + 0.75 * height - stroke / 4, False)}
        for seg in SEVEN_SEGMENTS[digit]:
            ca, cb, horizontal = places[seg]
            half = (width / 2, stroke / 2) if horizontal else (stroke / 2, height / 4)
            sdf = np.minimum(sdf, box_sdf(a, b, (ca, cb), half, stroke * 0.4))
    return sdf


def smooth_noise(shape, cells, seed):
    """Deterministic value noise in about [-1, 1]: a random lattice, linearly interpolated."""
    lattice = np.random.default_rng(seed).uniform(-1.0, 1.0, (cells + 1, cells + 1))
    rows = np.linspace(0, cells, shape[0])
    cols = np.linspace(0, cells, shape[1])
    knots = np.arange(cells + 1)
    across = np.array([np.interp(cols, knots, line) for line in lattice])
    return np.array([np.interp(rows, knots, column) for column in across.T]).T


class Layer:
    """The maps of one island while it is painted: albedo, ks, gloss and a height field."""

    def __init__(self, island, base, seed):
        self.island = island
        self.a, self.b = island.texel_centres()
        self.texel = min(island.texel_size())
        shape = self.a.shape
        self.albedo = np.broadcast_to(np.array(base.albedo), shape + (3,)).copy()
        self.ks = np.full(shape + (3,), base.ks)
        self.gloss = np.full(shape, base.gloss)
        self.height = np.zeros(shape)
        self.noise = smooth_noise(shape, 12, seed)

    def cover(self, sdf):
        """Anti-aliased coverage of the region sdf < 0."""
        return np.clip(0.5 - sdf / self.texel, 0.0, 1.0)

    def paint(self, sdf, material):
        alpha = self.cover(sdf)
        self.albedo += (np.array(material.albedo) - self.albedo) * alpha[..., None]
        self.ks += (material.ks - self.ks) * alpha[..., None]
        self.gloss += (material.gloss - self.gloss) * alpha
        return alpha

    def groove(self, sdf, width, depth):
        """A rounded channel along the sdf = 0 line (a panel gap, a seal)."""
        self.height -= depth * (1.0 - smoothstep(np.abs(sdf) / (width / 2)))

    def plateau(self, sdf, height, bevel):
        """Raise (or, with height < 0, sink) the region sdf < 0 with a bevelled edge."""
        self.height += height * smoothstep(-sdf / bevel)

    def rivet(self, centre, radius, height=0.05):
        d = np.minimum(np.hypot(self.a - centre[0], self.b - centre[1]) / radius, 1.0)
        self.height += height * (0.5 + 0.5 * np.cos(np.pi * d))

    def vary_gloss(self, amount):
        self.gloss = np.clip(self.gloss + amount * self.noise, 0.0, 1.0)

    def normals(self):
        """Tangent-space normals from the height field (see the module docstring)."""
        du, dv = self.island.texel_size()
        slope_row, slope_col = np.gradient(self.height, dv, du)
        s = np.stack([-slope_col, -slope_row, np.ones_like(self.height)], axis=-1)
        return s / np.linalg.norm(s, axis=-1, keepdims=True)


def paint_body_side(layer):
    a, b = layer.a, layer.b
    layer.albedo *= 1.0 + 0.03 * layer.noise[..., None]
    layer.vary_gloss(0.04)
    layer.paint(np.abs(b + 1.93) - 0.13, STRIPE)
    layer.paint(np.abs(b + 1.62) - 0.05, STRIPE)
    # Number roundel on the door: "8" reads the same on the mirrored left side.
    layer.paint(circle_sdf(a, b, (0.5, -0.55), 1.05), STRIPE)
    layer.paint(digits_sdf(a, b, "8", (0.5, -0.55), 1.2), INK)
    layer.groove(circle_sdf(a, b, (0.5, -0.55), 1.05), 0.08, 0.015)
    # Door: panel gaps front, rear and below; a recessed handle.
    door = box_sdf(a, b, (0.45, 0.0), (3.65, 2.6), 0.45)
    layer.groove(door, 0.16, 0.05)
    handle = box_sdf(a, b, (-2.3, 0.95), (0.45, 0.14), 0.1)
    layer.plateau(handle, -0.05, 0.06)
    layer.paint(handle + 0.03, CHROME)
    # Rocker panel.
    layer.paint(b + 2.68, TRIM)
    layer.groove(b + 2.68, 0.1, 0.03)
    # Bolted-on fender flares round both arches, and a vent behind the front wheel.
    for axle in AXLES_X:
        d = np.hypot(a - axle, b - WHEEL_Y)
        flare = np.maximum(np.abs(d - (ARCH_R + 0.2)) - 0.25, WHEEL_Y - 0.3 - b)
        layer.paint(flare, TRIM)
        layer.plateau(flare, 0.04, 0.08)
        for angle in np.linspace(0.15, np.pi - 0.15, 11):
            ring = ARCH_R + 0.25
            layer.rivet((axle + ring * np.cos(angle), WHEEL_Y + ring * np.sin(angle)), 0.11)
    for k in range(3):
        slot = box_sdf(a - 0.25 * (b + 1.1), b, (4.9, -1.45 + 0.35 * k), (0.35, 0.08), 0.06)
        layer.paint(slot, HOLE)
        layer.plateau(slot, -0.06, 0.06)
    # Racing fuel filler on the rear quarter, ringed with rivets; side markers.
    filler = circle_sdf(a, b, (-11.2, 0.75), 0.42)
    layer.paint(filler, CHROME)
    layer.groove(filler, 0.08, 0.04)
    for angle in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):
        layer.rivet((-11.2 + 0.31 * np.cos(angle), 0.75 + 0.31 * np.sin(angle)), 0.06, 0.03)
    layer.paint(box_sdf(a, b, (12.9, -0.55), (0.4, 0.13), 0.1), AMBER)
    layer.paint(box_sdf(a, b, (-13.0, -0.3), (0.4, 0.13), 0.1), TAILLIGHT)


def paint_cabin_side(layer):
    a, b = layer.a, layer.b
    layer.vary_gloss(0.04)
    top = CABIN_TOP(a)
    window = np.maximum.reduce([BELT_Y - b, b - (top - 0.5), a - 4.6, -7.2 - a,
                                0.25 - np.abs(a - sum(B_PILLAR) / 2)])
    layer.paint(window - 0.12, TRIM)
    layer.paint(window, GLASS)
    layer.groove(window - 0.12, 0.08, 0.03)
    layer.groove(window, 0.06, 0.015)
    layer.groove(np.abs(a - 0.45) - 3.65, 0.16, 0.05)  # the door gaps run on up to the roof


def cabin_top_edge(x):
    """z where the cabin's top island begins, at station x."""
    _, _, _, radius, centre_z = cabin_section(x)
    return centre_z + radius * np.cos(np.pi / 4)


def paint_cabin_top(layer):
    a, b = layer.a, layer.b
    z = np.abs(b)
    edge = np.vectorize(cabin_top_edge)(a[0])[None, :]
    layer.vary_gloss(0.04)
    layer.paint(np.abs(z - 0.9) - 0.32, STRIPE)
    windscreen = np.maximum.reduce([z - (edge - 0.3), 1.05 - a, a - 4.7])
    rear_window = np.maximum.reduce([z - (edge - 0.35), -9.3 - a, a + 4.7])
    for glass in (windscreen, rear_window):
        layer.paint(glass - 0.12, TRIM)
        layer.paint(glass, GLASS)
        layer.groove(glass - 0.12, 0.08, 0.03)
    for k in range(1, 9):  # demister lines
        line = np.maximum(np.abs(a + 4.8 + 0.5 * k) - 0.02, z - (edge - 0.6))
        layer.paint(line, Material((0.1, 0.06, 0.04), 0.5, 0.7))
    for side in (-1.0, 1.0):  # wipers at rest
        wiper = box_sdf(a - 0.18 * (b - side * 1.5), b, (4.3, side * 1.5 - 1.1), (0.05, 1.6), 0.04)
        layer.paint(wiper, TRIM)
        layer.plateau(wiper, 0.04, 0.03)
    layer.groove(box_sdf(a, b, (-1.7, 0.0), (1.5, 2.0), 0.4), 0.1, 0.03)  # sunroof


def paint_body_top(layer):
    a, b = layer.a, layer.b
    z = np.abs(b)
    layer.vary_gloss(0.04)
    layer.paint(np.abs(z - 0.9) - 0.32, STRIPE)
    layer.groove(box_sdf(a, b, (9.1, 0.0), (4.0, 4.6), 0.8), 0.16, 0.05)  # bonnet
    layer.groove(box_sdf(a, b, (-11.8, 0.0), (1.7, 4.3), 0.6), 0.16, 0.05)  # boot lid
    for side in (-1.0, 1.0):
        for k in range(4):
            slot = box_sdf(a, b, (9.6 - 0.45 * k, side * 2.6), (0.12, 0.7), 0.1)
            layer.paint(slot, HOLE)
            layer.plateau(slot, -0.05, 0.05)


def paint_front(layer):
    z, y = -layer.a, layer.b
    layer.vary_gloss(0.04)
    layer.paint(np.abs(np.abs(z) - 0.9) - 0.32, STRIPE)
    grille = box_sdf(z, y, (0.0, -1.3), (2.05, 0.62), 0.3)
    layer.paint(grille - 0.12, CHROME)
    layer.groove(grille - 0.12, 0.08, 0.04)
    layer.paint(grille, HOLE)
    slats = np.maximum(np.abs((y + 1.3 + 0.15) % 0.3 - 0.15) - 0.06, grille + 0.02)
    layer.paint(slats, CHROME)
    layer.plateau(slats, 0.05, 0.05)
    layer.plateau(grille, -0.08, 0.06)
    layer.paint(circle_sdf(z, y, (0.0, -0.4), 0.16), CHROME)
    layer.rivet((0.0, -0.4), 0.16, 0.04)
    for side in (-1.0, 1.0):
        layer.paint(box_sdf(z, y, (side * 3.35, -1.65), (0.45, 0.12), 0.1), AMBER)
    layer.paint(y + 2.5, TRIM)
    layer.groove(y + 2.5, 0.08, 0.03)


def paint_rear(layer):
    z, y = layer.a, layer.b
    layer.vary_gloss(0.04)
    layer.paint(np.abs(np.abs(z) - 0.9) - 0.32, STRIPE)
    layer.groove(box_sdf(z, y, (0.0, -0.4), (2.5, 1.45), 0.4), 0.16, 0.05)  # boot lid
    plate = box_sdf(z, y, (0.0, -1.15), (1.3, 0.4), 0.08)
    layer.paint(plate, PLATE)
    layer.plateau(plate, 0.03, 0.04)
    layer.paint(digits_sdf(z, y, "1024", (0.0, -1.15), 0.5), INK)
    for side in (-1.0, 1.0):
        layer.rivet((side * 1.12, -0.88), 0.07, 0.03)
        layer.paint(box_sdf(z, y, (side * 3.7, -1.4), (0.5, 0.09), 0.06), TAILLIGHT)
    diffuser = y + 2.3
    layer.paint(diffuser, TRIM)
    fins = np.maximum(np.abs((z + 0.3) % 0.6 - 0.3) - 0.05, diffuser)
    layer.plateau(fins, 0.06, 0.04)


def paint_bottom(layer):
    layer.vary_gloss(0.05)


def paint_rim(layer):
    a, b = layer.a, layer.b
    r = np.hypot(a, b)
    angle = np.arctan2(b, a)
    layer.albedo *= 1.0 + 0.04 * layer.noise[..., None]
    spoke = np.abs((angle * 5 / (2 * np.pi)) % 1.0 - 0.5) * 2 * np.pi / 5 * r - 0.16
    holes = np.maximum.reduce([-spoke, 0.85 - r, r - 1.3])
    layer.paint(holes, HOLE)
    layer.plateau(holes, -0.1, 0.06)
    layer.paint(r - 0.42, CHROME)
    layer.groove(r - 0.28, 0.06, 0.02)
    layer.groove(r - 1.38, 0.05, 0.02)
    for k in range(5):
        centre_angle = 2 * np.pi * (k + 0.5) / 5
        layer.rivet((0.68 * np.cos(centre_angle), 0.68 * np.sin(centre_angle)), 0.09, 0.05)


def paint_tire(layer):
    length, s = layer.a, layer.b
    angle = length / WHEEL_R
    layer.vary_gloss(0.05)
    tread = STRIP[list(TREAD)]
    middle, half = tread.mean(), (tread[1] - tread[0]) / 2 + 0.1
    across = np.abs(s - middle) - half  # < 0 on the tread
    chevron = (angle * 36 / (2 * np.pi) + 0.7 * np.abs(s - middle) / half) % 1.0
    lateral = np.maximum(np.abs(chevron - 0.5) * 2 * np.pi * WHEEL_R / 36 - 0.06, across)
    circumferential = np.maximum(np.abs(np.abs(s - middle) - 0.4 * half) - 0.05, across)
    grooves = np.minimum(lateral, circumferential)
    layer.plateau(grooves, -0.08, 0.04)
    layer.paint(grooves, HOLE)
    outer = STRIP_LENGTH - s  # length from the outer bead, up the visible sidewall
    layer.plateau(np.abs(outer - 0.1) - 0.03, 0.03, 0.03)  # rib along the rim
    letter = np.abs((angle * 24 / (2 * np.pi)) % 1.0 - 0.5) * 2 * np.pi * 1.85 / 24  # 24 blocks
    lettering = np.maximum(letter - 0.1, np.abs(outer - 0.3) - 0.07)
    layer.plateau(lettering, 0.03, 0.03)
    layer.paint(lettering, Material((0.35, 0.35, 0.35), 0.06, 0.2))


def paint_head_lens(layer):
    a, b = layer.a * 1.5, layer.b * 0.64  # back to lens units (1.5 x 0.64)
    for centre in (0.42, 1.08):
        reflector = circle_sdf(a, b, (centre, 0.32), 0.26)
        layer.paint(reflector - 0.04, CHROME)
        layer.groove(reflector, 0.06, 0.03)
        layer.plateau(reflector, -0.06, 0.2)
        layer.paint(circle_sdf(a, b, (centre, 0.32), 0.09), HEADLIGHT)


def paint_tail_lens(layer):
    a, b = layer.a * 1.7, layer.b * 0.72
    ribs = np.abs((b + 0.06) % 0.12 - 0.06) - 0.015
    layer.groove(ribs, 0.05, 0.015)
    reverse = box_sdf(a, b, (0.25, 0.36), (0.2, 0.3), 0.1)  # inboard: the white reversing lamp
    layer.paint(reverse, HEADLIGHT)


def paint_exhaust_tip(layer):
    r = np.hypot(layer.a - 0.5, layer.b - 0.5)
    layer.paint(r - 0.4, HOLE)
    layer.groove(r - 0.4, 0.08, 0.05)


PAINTERS = {
    "body_side": (PAINT, paint_body_side), "cabin_side": (PAINT, paint_cabin_side),
    "front": (PAINT, paint_front), "rear": (PAINT, paint_rear),
    "cabin_top": (PAINT, paint_cabin_top), "body_top": (PAINT, paint_body_top),
    "bottom": (UNDERBODY, paint_bottom), "rim": (RIM, paint_rim), "tire": (RUBBER, paint_tire),
    "head_lens": (HEADLIGHT, paint_head_lens), "tail_lens": (TAILLIGHT, paint_tail_lens),
    "chrome": (CHROME, None), "trim": (TRIM, None), "paint": (PAINT, None),
    "mirror_glass": (MIRROR_GLASS, None), "exhaust_tip": (CHROME, paint_exhaust_tip),
    "dark": (HOLE, None),
}


def build_textures():
    """Paint every island into four atlases: diffuse, normal, specular (RGB) and gloss (L)."""
    diffuse = np.zeros((TEX, TEX, 3))
    normal = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (TEX, TEX, 3)).copy()
    specular = np.zeros((TEX, TEX, 3))
    gloss = np.zeros((TEX, TEX))
    for seed, (name, island) in enumerate(ISLANDS.items()):
        base, painter = PAINTERS[name]
        layer = Layer(island, base, seed)
        if painter is not None:
            painter(layer)
        rows = slice(island.row, island.row + island.height)
        cols = slice(island.col, island.col + island.width)
        diffuse[rows, cols] = layer.albedo
        normal[rows, cols] = layer.normals()
        specular[rows, cols] = layer.ks
        gloss[rows, cols] = layer.gloss

    def to8(values):
        return np.rint(np.clip(values, 0.0, 1.0) * 255.0).astype(np.uint8)

    return {"diffuse": Image.fromarray(to8(diffuse), "RGB"),
            "normal": Image.fromarray(to8((normal + 1.0) / 2.0), "RGB"),
            "specular": Image.fromarray(to8(specular), "RGB"),
            "gloss": Image.fromarray(to8(gloss), "L")}


def main(argv):
    out = Path(argv[1]) if len(argv) > 1 else Path("rastercli/data")
    out.mkdir(parents=True, exist_ok=True)
    build_mesh().write(out / "vehicle.obj")
    for kind, image in build_textures().items():
        image.save(out / f"vehicle_{kind}.png")


if __name__ == "__main__":
    main(sys.argv)
