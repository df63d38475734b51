"""OBJ files to contiguous vertex arrays and int32 triangles (render spec, "OBJ, as read").

A well-formed file is read from its bytes by a compiled scan (obj_scan); any other file, and any
error, is read line by line by the careful pass here, which names the line of the error. The
result is left-handed (z negated, winding swapped, v replaced by 1 - v) and its vertices are unique
(v, vt, vn) triples. Tangents are computed on request, because a render without the normal map
needs none.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rastercli.errors import MeshError
from rastercli.kernels.obj import unique_corners
from rastercli.obj_scan import MATERIAL_STATEMENT, Scanned, scan_is_compiled, scan_obj
from rastercli.polygons import triangulate_faces

# Files from this size on are read by the compiled scan, meshes from this many corners on are
# deduplicated by the compiled hash table: below, numpy and the careful pass take well under a
# second, and the first run after an install does not wait for their compile (several seconds).
COMPILED_SCAN_BYTES = 8 * 2**20
# From this size on the scan reads a file when its kernels are compiled already (in the cache):
# loading them costs less than the careful pass's 0.2–0.4 s a megabyte.
CACHED_SCAN_BYTES = 2 * 2**20
COMPILED_DEDUP_CORNERS = 500_000

# Below this |det| a triangle's UVs are taken as degenerate: it adds nothing to the tangents.
_UV_DET_EPSILON = 1e-12
_LENGTH_EPSILON = 1e-12


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh in the renderer's left-handed object space.

    positions (N, 3) float32, uvs (N, 2) float32, normals (N, 3) float32 (zero where no normal
    could be found), triangles (M, 3) int32 indexing the vertices, clockwise front faces.
    triangle_materials (M,) int32 indexes the material list of whoever loads the mesh, or is None
    (every triangle material 0). As parse_obj leaves it, the index is into `material_names`: the
    names of the file's `usemtl` statements in order of first use, "" for faces before any;
    `material_libraries` holds each `mtllib` statement as (its text, its line). tangents (N, 4)
    float32, or None: the tangents and handedness w a file gives (glTF TANGENT), NaN rows for
    vertices it gives none; compute_tangents uses them where given. colors (N, 4) float32 in
    [0, 1], or None: a file's vertex colours (glTF COLOR_0, PLY red green blue), 1 where a part
    gives none.
    """

    positions: np.ndarray
    uvs: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    source: str = ""
    triangle_materials: np.ndarray | None = None
    material_names: tuple[str, ...] = ()
    material_lines: tuple[int, ...] = ()  # the line of each name's first usemtl (0 for "")
    material_libraries: tuple[tuple[str, int], ...] = ()
    tangents: np.ndarray | None = None
    colors: np.ndarray | None = None

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    @property
    def triangle_count(self) -> int:
        return len(self.triangles)


def _parse_floats(path: str, rows: list[list[str]], line_numbers: list[int], kind: str,
                  min_count: int, max_count: int, keep: int) -> np.ndarray:
    """Rows of number tokens to an (n, keep) float64 array.

    Components past `keep` (a position's w or colour, a texture coordinate's w) are dropped;
    missing ones below `keep` are 0 (vt u has v = 0).
    """
    if not rows:
        return np.zeros((0, keep))
    lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    bad = np.flatnonzero((lengths < min_count) | (lengths > max_count))
    if bad.size:
        i = int(bad[0])
        raise MeshError(path, f"'{kind}' needs {min_count} to {max_count} numbers, got {lengths[i]}",
                        line_numbers[i])
    padding = ["0"] * keep
    flat = [token for row in rows for token in (row + padding)[:keep]]
    try:
        values = np.array(flat, dtype=np.float64)
    except ValueError:
        for row, line in zip(rows, line_numbers):
            for token in row[:keep]:
                try:
                    float(token)
                except ValueError:
                    raise MeshError(path, f"'{kind}': {token!r} is not a number", line) from None
        raise
    if not np.isfinite(values).all():
        i = int(np.flatnonzero(~np.isfinite(values))[0]) // keep
        raise MeshError(path, f"'{kind}': numbers must be finite", line_numbers[i])
    # The mesh is stored in float32: a number beyond its range would become inf.
    too_large = np.abs(values) > np.finfo(np.float32).max
    if too_large.any():
        i = int(np.flatnonzero(too_large)[0])
        raise MeshError(path, f"'{kind}': {values[i]:g} is beyond the float32 range (±3.4e38)",
                        line_numbers[i // keep])
    return values.reshape(-1, keep)


def _face_indices_fast(tokens: list[str]) -> np.ndarray | None:
    """(C, 3) raw v/vt/vn indices (0 where absent) when every corner has the same form and
    parses cleanly; None otherwise, and the checked path finds what is wrong."""
    slashes = tokens[0].count("/")
    if slashes > 2 or any(token.count("/") != slashes for token in tokens):
        return None
    parts = "/".join(tokens).split("/")
    table = np.array(parts, dtype=object).reshape(len(tokens), slashes + 1)
    raw = np.zeros((len(tokens), 3), dtype=np.int64)
    try:
        for k in range(slashes + 1):
            column = table[:, k]
            if k == 0 or (column != "").all():
                raw[:, k] = column.astype(np.int64)
                if (raw[:, k] == 0).any():  # a written 0 is malformed, not absent
                    return None
            elif (column == "").all():
                continue
            else:
                return None
    except (ValueError, OverflowError):
        return None
    return raw


def _face_indices_checked(path: str, faces: list[list[str]], line_numbers: list[int],
                          corners: int) -> np.ndarray:
    """The same as _face_indices_fast, token by token, raising MeshError at the first bad one."""
    raw = np.zeros((corners, 3), dtype=np.int64)
    corner = 0
    for face, line in zip(faces, line_numbers):
        for token in face:
            parts = token.split("/")
            if len(parts) > 3:
                raise MeshError(path, f"face vertex {token!r} has more than v/vt/vn", line)
            try:
                for k, part in enumerate(parts):
                    if part:
                        raw[corner, k] = int(part)
                        if raw[corner, k] == 0 and k > 0:
                            raise MeshError(path, f"face vertex {token!r}: {_KINDS[k]} index 0 is "
                                                  f"malformed (OBJ indices start at 1)", line)
            except ValueError:
                raise MeshError(path, f"face vertex {token!r} is not of the form v, v/vt, v//vn "
                                      f"or v/vt/vn", line) from None
            except OverflowError:
                raise MeshError(path, f"face vertex {token!r}: index out of range", line) from None
            if raw[corner, 0] == 0:
                raise MeshError(path, f"face vertex {token!r} has no position index", line)
            corner += 1
    return raw


def _resolve_corners(path: str, raw: np.ndarray, sizes: np.ndarray, counts_before: np.ndarray,
                     totals: np.ndarray, face_lines: list[int]) -> np.ndarray:
    """(C, 3) int64 0-based (v, vt, vn) of every corner of raw (C, 3) int64 as written, -1
    where absent.

    Positive indices may name any element of the file; negative ones count back from the last
    one defined before the face (counts_before (F, 3) int64: v, vt, vn before each face).
    """
    before = np.repeat(counts_before, sizes, axis=0)  # (C, 3)
    resolved = np.where(raw > 0, raw - 1, before + raw)
    resolved[raw == 0] = -1
    limit = np.where(raw > 0, totals[None, :], before)
    out_of_range = (raw != 0) & ((resolved < 0) | (resolved >= limit))
    if out_of_range.any():
        c, k = (int(x) for x in np.argwhere(out_of_range)[0])
        corner_lines = np.repeat(np.asarray(face_lines, dtype=np.int64), sizes)
        scope = "in the file" if raw[c, k] > 0 else "before this face"
        raise MeshError(path, f"{_KINDS[k]} index {raw[c, k]} is out of range ({limit[c, k]} "
                              f"defined {scope})", int(corner_lines[c]))
    return resolved


_KINDS = ("v", "vt", "vn", "f")


def _statements_careful(text: str) -> tuple[dict[str, list[list[str]]], dict[str, list[int]],
                                            list[tuple[int, int, int]]]:
    """The v, vt, vn and f statements line by line, with line numbers and, for every face, how
    many of each were defined before it."""
    rows: dict[str, list[list[str]]] = {kind: [] for kind in _KINDS}
    lines: dict[str, list[int]] = {kind: [] for kind in _KINDS}
    counts_before: list[tuple[int, int, int]] = []
    # Lines end at \n only (parse_obj has turned \r\n and \r into \n): numbers as an editor,
    # grep -n and wc -l count them, where str.splitlines would also break at \v, \f and \x85.
    for number, line in enumerate(text.split("\n"), start=1):
        tokens = line.split("#", 1)[0].split()
        if not tokens:
            continue
        keyword = tokens[0]
        # Statements other than v, vt, vn and f (o, g, s, mtllib, usemtl, l, ...) are skipped.
        if keyword in rows:
            if keyword == "f":
                counts_before.append((len(rows["v"]), len(rows["vt"]), len(rows["vn"])))
            rows[keyword].append(tokens[1:])
            lines[keyword].append(number)
    return rows, lines, counts_before


def _scan_careful(path: str, data: bytes) -> Scanned:
    """What obj_scan.scan_obj gives, from any file: line by line in Python, raising MeshError
    with the line of the first malformed statement."""
    rows, lines, counts_before = _statements_careful(data.decode("latin-1"))
    positions = _parse_floats(path, rows["v"], lines["v"], "v", 3, 7, keep=3)
    uvs = _parse_floats(path, rows["vt"], lines["vt"], "vt", 1, 3, keep=2)
    normals = _parse_floats(path, rows["vn"], lines["vn"], "vn", 3, 3, keep=3)
    faces, face_lines = rows["f"], lines["f"]
    if not faces:
        raise MeshError(path, "no faces")
    sizes = np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces))
    short = np.flatnonzero(sizes < 3)
    if short.size:
        i = int(short[0])
        raise MeshError(path, f"a face needs at least 3 vertices, got {sizes[i]}", face_lines[i])
    raw = _face_indices_fast([token for face in faces for token in face])
    if raw is None:
        raw = _face_indices_checked(path, faces, face_lines, int(sizes.sum()))
    totals = np.array([len(positions), len(uvs), len(normals)], dtype=np.int64)
    corners = _resolve_corners(path, raw, sizes, np.asarray(counts_before, dtype=np.int64),
                               totals, face_lines)
    materials = _material_lines(data)
    return Scanned(positions=positions, uvs=uvs, normals=normals, corners=corners,
                   face_sizes=sizes, face_lines=np.asarray(face_lines, dtype=np.int64),
                   materials=materials)


@dataclass(frozen=True)
class _Materials:
    face_materials: np.ndarray  # (F,) int64 index into names, per f statement
    names: tuple[str, ...]
    lines: tuple[int, ...]
    libraries: tuple[tuple[str, int], ...]


def _material_lines(data: bytes) -> list[tuple[int, str, str]]:
    """(line, keyword, the rest of the line up to a comment) of every usemtl and mtllib
    statement (the keyword first on its line after spaces and tabs), in file order."""
    statements, line, counted = [], 1, 0
    for match in MATERIAL_STATEMENT.finditer(data):
        line += data.count(b"\n", counted, match.start())
        counted = match.start()
        statements.append((line, match.group(1).decode(), match.group(2).decode("latin-1")))
    return statements


def _material_statements(path: str, statements: list[tuple[int, str, str]],
                         face_lines: np.ndarray) -> _Materials | None:
    """Which usemtl name each face has, and the mtllib statements; None when there are neither.

    `mtllib` and `usemtl` take the rest of the line as one name (names with spaces are common in
    exported files). Faces before the first usemtl get the name "".
    """
    if not statements:
        return None
    names: dict[str, int] = {}
    lines: list[int] = []
    libraries: list[tuple[str, int]] = []
    usemtl_lines: list[int] = []
    chosen: list[int] = []
    for line, keyword, rest in statements:
        name = rest.strip()
        if not name:
            raise MeshError(path, f"'{keyword}' needs a name", line)
        if keyword == "mtllib":
            libraries.append((name, line))
            continue
        if name not in names:
            names[name] = len(names)
            lines.append(line)
        usemtl_lines.append(line)
        chosen.append(names[name])
    face_count = len(face_lines)
    # Each face takes the last usemtl before it; faces before the first one get "".
    starts = np.searchsorted(face_lines, np.asarray(usemtl_lines, dtype=np.int64))
    last = np.searchsorted(starts, np.arange(face_count), side="right") - 1
    ordered = list(names)
    if (last < 0).any():
        ordered, lines = [""] + ordered, [0] + lines
        face_materials = np.asarray([0] + [i + 1 for i in chosen], dtype=np.int64)[last + 1]
    else:
        face_materials = np.asarray(chosen, dtype=np.int64)[last]
    # Names in order of first use by a face (a usemtl followed by no face names nothing).
    used, first = np.unique(face_materials, return_index=True)
    order = used[np.argsort(first)]
    remap = np.zeros(len(ordered), dtype=np.int64)
    remap[order] = np.arange(len(order))
    return _Materials(remap[face_materials], tuple(ordered[i] for i in order),
                      tuple(lines[i] for i in order), tuple(libraries))


def read_obj(path: str | Path) -> Mesh:
    """Read an OBJ file (render spec, "OBJ, as read"). Raises MeshError naming file and line."""
    shown = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise MeshError(shown, f"cannot read: {exc.strerror or exc}") from None
    return parse_obj(data, shown)


def parse_obj(data: bytes, shown: str) -> Mesh:
    """An OBJ file's bytes to a Mesh; `shown` names the file in errors.

    The fast pass (obj_scan) reads well-formed files; anything it does not read, and any error
    in what it read, is read again by the careful pass, which names the line.
    """
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    fast = len(data) >= COMPILED_SCAN_BYTES or (len(data) >= CACHED_SCAN_BYTES
                                                and scan_is_compiled())
    scanned = scan_obj(data) if fast else None
    if scanned is not None:
        try:
            return _build_mesh(shown, scanned)
        except MeshError:
            pass  # the careful pass names the line
    return _build_mesh(shown, _scan_careful(shown, data))


def _corner_triangles(shown: str, positions: np.ndarray, corners: np.ndarray,
                      sizes: np.ndarray) -> np.ndarray:
    """(sum(sizes - 2), 3) int64 corner indices of every face's triangles in face order (polygons
    ear-clipped, rastercli.polygons), with the winding swapped to (0, 2, 1) for left-handed
    space."""
    return triangulate_faces(positions[corners[:, 0]], sizes, shown)[:, [0, 2, 1]]


def _distinct_corners(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of corners (C, 3) int64 in order of first appearance (V, 3), and each
    corner's row number (C,) int64."""
    if len(corners) >= COMPILED_DEDUP_CORNERS:
        vertex_of_corner = np.empty(len(corners), dtype=np.int64)
        first_corner = np.empty(len(corners), dtype=np.int64)
        count = unique_corners(corners, vertex_of_corner, first_corner)
        return corners[first_corner[:count]], vertex_of_corner
    _, first, inverse = np.unique(corners, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")  # sorted rows, renumbered by first appearance
    number = np.empty(len(order), dtype=np.int64)
    number[order] = np.arange(len(order))
    return corners[first[order]], number[inverse.reshape(-1)]


def _build_mesh(shown: str, scanned: Scanned) -> Mesh:
    if not len(scanned.face_sizes):
        raise MeshError(shown, "no faces")
    positions, uvs, normals = scanned.positions, scanned.uvs, scanned.normals
    sizes = scanned.face_sizes

    # Deduplicate corners by their (v, vt, vn) triple, keeping first-appearance order.
    corners = scanned.corners
    vertices, vertex_of_corner = _distinct_corners(corners)
    if (sizes == 3).all():  # triangles only: the corners in file order, winding swapped
        triangles = vertex_of_corner.reshape(-1, 3)[:, [0, 2, 1]]
    else:
        triangles = vertex_of_corner[_corner_triangles(shown, positions, corners, sizes)]
    del vertex_of_corner

    # To left-handed: z negated, v replaced by 1 - v.
    lh_positions = positions[vertices[:, 0]] * (1.0, 1.0, -1.0)
    # A corner without vt gets uv (0, 0) before the flip.
    raw_uvs = np.zeros((len(vertices), 2))
    has_uv = vertices[:, 1] >= 0
    raw_uvs[has_uv] = uvs[vertices[has_uv, 1]]
    lh_uvs = raw_uvs * (1.0, -1.0) + (0.0, 1.0)

    has_normal = vertices[:, 2] >= 0
    lh_normals = np.zeros((len(vertices), 3))
    if len(normals):
        lh_normals[has_normal] = normals[vertices[has_normal, 2]] * (1.0, 1.0, -1.0)
    if not has_normal.all():
        smooth = smooth_normals(lh_positions, triangles, vertices[:, 0], len(positions))
        lh_normals[~has_normal] = smooth[~has_normal]

    mesh = Mesh(
        positions=np.ascontiguousarray(lh_positions, dtype=np.float32),
        uvs=np.ascontiguousarray(lh_uvs, dtype=np.float32),
        normals=np.ascontiguousarray(lh_normals, dtype=np.float32),
        triangles=np.ascontiguousarray(triangles, dtype=np.int32),
        source=shown,
    )
    materials = _material_statements(shown, scanned.materials, scanned.face_lines)
    if materials is None:
        return mesh
    return dataclasses.replace(
        mesh, triangle_materials=np.ascontiguousarray(
            np.repeat(materials.face_materials, sizes - 2), dtype=np.int32),
        material_names=materials.names, material_lines=materials.lines,
        material_libraries=materials.libraries)


def _normalize_rows(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit rows, with zero rows left zero; also returns the lengths."""
    lengths = np.linalg.norm(vectors, axis=1)
    safe = np.where(lengths > _LENGTH_EPSILON, lengths, 1.0)
    unit = np.where((lengths > _LENGTH_EPSILON)[:, None], vectors / safe[:, None], 0.0)
    return unit, lengths


def _sum_per_vertex(values: np.ndarray, triangles: np.ndarray, count: int) -> np.ndarray:
    """Add each triangle's (M, 3) value to its three vertices."""
    index = triangles.reshape(-1)
    repeated = np.repeat(values, 3, axis=0)
    return np.stack([np.bincount(index, repeated[:, k], minlength=count) for k in range(3)], axis=1)


def smooth_normals(positions: np.ndarray, triangles: np.ndarray, position_index: np.ndarray,
                   position_count: int) -> np.ndarray:
    """Area-weighted normals per OBJ position, given back per vertex (render spec: missing vn)."""
    p0, p1, p2 = (positions[triangles[:, k]] for k in range(3))
    face_area_normals = np.cross(p1 - p0, p2 - p0)  # |n| = twice the area; points to the front
    per_position = _sum_per_vertex(face_area_normals, position_index[triangles], position_count)
    unit, _ = _normalize_rows(per_position)
    return unit[position_index]


def _any_perpendicular(normals: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each unit row: the world axis of the row's smallest
    |component| (the first on ties), rejected against it; +x where the row is zero."""
    axis = np.eye(3)[np.argmin(np.abs(normals), axis=1)]
    perpendicular = axis - normals * np.sum(normals * axis, axis=1, keepdims=True)
    unit, lengths = _normalize_rows(perpendicular)
    unit[lengths <= _LENGTH_EPSILON] = (1.0, 0.0, 0.0)
    return unit


def compute_tangents(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex unit tangents (N, 3) float32 and handedness (N,) float32 of ±1.

    Render spec, "OBJ, as read": the handout's per-triangle formula, summed per vertex, made
    perpendicular to the normal, with h = sign(dot(cross(n, tangent), B)) and 0 counted as +1.
    Where the mesh has a file's tangent (Mesh.tangents), it is used as given, its w the
    handedness (render spec, "glTF 2.0, STL and PLY, as read").
    """
    positions = mesh.positions.astype(np.float64)
    uvs = mesh.uvs.astype(np.float64)
    tri = mesh.triangles
    p0, p1, p2 = (positions[tri[:, k]] for k in range(3))
    uv0, uv1, uv2 = (uvs[tri[:, k]] for k in range(3))
    e0, e1 = p1 - p0, p2 - p0
    dx = np.stack([uv1[:, 0] - uv0[:, 0], uv2[:, 0] - uv0[:, 0]], axis=1)
    dy = np.stack([uv1[:, 1] - uv0[:, 1], uv2[:, 1] - uv0[:, 1]], axis=1)
    det = dx[:, 0] * dy[:, 1] - dx[:, 1] * dy[:, 0]
    usable = np.abs(det) > _UV_DET_EPSILON
    inv_det = np.where(usable, 1.0 / np.where(usable, det, 1.0), 0.0)[:, None]
    face_t = (e0 * dy[:, 1:2] - e1 * dy[:, 0:1]) * inv_det
    face_b = (e1 * dx[:, 0:1] - e0 * dx[:, 1:2]) * inv_det

    count = mesh.vertex_count
    t_sum = _sum_per_vertex(face_t, tri, count)
    b_sum = _sum_per_vertex(face_b, tri, count)
    n, _ = _normalize_rows(mesh.normals.astype(np.float64))
    rejected = t_sum - n * np.sum(n * t_sum, axis=1, keepdims=True)
    tangents, lengths = _normalize_rows(rejected)
    degenerate = lengths <= _LENGTH_EPSILON
    if degenerate.any():
        tangents[degenerate] = _any_perpendicular(n[degenerate])
    handedness = np.where(np.sum(np.cross(n, tangents) * b_sum, axis=1) < 0.0, -1.0, 1.0)
    if mesh.tangents is not None:
        given = np.isfinite(mesh.tangents).all(axis=1)
        tangents[given] = mesh.tangents[given, :3]
        handedness[given] = np.where(mesh.tangents[given, 3] < 0.0, -1.0, 1.0)
    return (np.ascontiguousarray(tangents, dtype=np.float32),
            np.ascontiguousarray(handedness, dtype=np.float32))
