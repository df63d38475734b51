"""PLY files (ASCII and binary, either byte order) to a Model (render spec, "glTF 2.0, STL and
PLY, as read").

Read: the `vertex` element's x y z, optional nx ny nz, texture coordinates (s t, u v, texture_u
texture_v or texture_s texture_t) and red green blue (alpha); the `face` element's
vertex_indices (or vertex_index) list, polygons ear-clipped as OBJ's are; the `tristrips`
element's vertex_indices list, triangle strips separated by -1 (some of Stanford's scans are
stored so). Other elements and properties are skipped. The same handedness rule as OBJ: z
negated, winding swapped, v replaced by 1 - v. Records are decoded with numpy in one go; only a
binary face list whose polygons differ in size is walked face by face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rastercli.errors import MeshError
from rastercli.mesh import Mesh, smooth_normals
from rastercli.model_formats import Model
from rastercli.polygons import triangulate_faces

_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
          "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4",
          "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))


@dataclass
class _Property:
    name: str
    dtype: str
    count_dtype: str | None = None  # a list property's count type


@dataclass
class _Element:
    name: str
    count: int
    line: int
    properties: list[_Property]


def _header(data: bytes, shown: str) -> tuple[str, list[_Element], int, int]:
    """The format's byte order ("" for ASCII), the elements, the body's byte offset and the
    header's line count."""
    if not data.startswith(b"ply"):
        raise MeshError(shown, "not a PLY file: it does not start with 'ply'", 1)
    end = data.find(b"end_header")
    if end < 0:
        raise MeshError(shown, "the header has no end_header line")
    body = data.index(b"\n", end) + 1 if b"\n" in data[end:] else len(data)
    lines = data[:end].decode("latin-1").replace("\r", "").split("\n")
    order = None
    elements: list[_Element] = []
    for number, line in enumerate(lines, start=1):
        tokens = line.split()
        if not tokens or tokens[0] in ("ply", "comment", "obj_info"):
            continue
        if tokens[0] == "format":
            if len(tokens) != 3 or tokens[1] not in _FORMATS:
                raise MeshError(shown, f"format must be one of {', '.join(_FORMATS)}", number)
            order = _FORMATS[tokens[1]]
        elif tokens[0] == "element":
            if len(tokens) != 3 or not tokens[2].isdigit():
                raise MeshError(shown, "'element' needs a name and a count", number)
            elements.append(_Element(tokens[1], int(tokens[2]), number, []))
        elif tokens[0] == "property":
            if not elements:
                raise MeshError(shown, "'property' before any 'element'", number)
            if len(tokens) == 5 and tokens[1] == "list" and tokens[2] in _TYPES \
                    and tokens[3] in _TYPES:
                elements[-1].properties.append(_Property(tokens[4], _TYPES[tokens[3]],
                                                         _TYPES[tokens[2]]))
            elif len(tokens) == 3 and tokens[1] in _TYPES:
                elements[-1].properties.append(_Property(tokens[2], _TYPES[tokens[1]]))
            else:
                raise MeshError(shown, f"cannot read the property {' '.join(tokens[1:])!r} "
                                       f"(types are {', '.join(sorted(_TYPES))})", number)
        else:
            raise MeshError(shown, f"unknown header line {tokens[0]!r}", number)
    if order is None:
        raise MeshError(shown, "the header has no format line")
    return order, elements, body, len(lines) + 1


def _ends_inside(element: _Element) -> str:
    records = f"{element.count} record{'' if element.count == 1 else 's'}"
    return f"the file ends inside its '{element.name}' element ({records})"


def _binary_element(data: bytes, offset: int, element: _Element, order: str,
                    shown: str) -> tuple[dict[str, np.ndarray | list[np.ndarray]], int]:
    """One element's records from `offset`: each property's values (a list property's as a
    (count, k) array when every record's list has k entries, else a list of arrays)."""
    fields = [(p.name, order + p.dtype) for p in element.properties if p.count_dtype is None]
    if len(fields) == len(element.properties):
        dtype = np.dtype(fields)
        if offset + dtype.itemsize * element.count > len(data):
            raise MeshError(shown, _ends_inside(element))
        records = np.frombuffer(data, dtype, element.count, offset)
        return {name: records[name] for name, _ in fields}, offset + dtype.itemsize * element.count
    # Lists: try every list as long as the first record's, and check.
    layout = []
    position = offset
    try:
        for p in element.properties:
            if p.count_dtype is None:
                layout.append((p.name, order + p.dtype))
                position += np.dtype(p.dtype).itemsize
            else:
                k = int(np.frombuffer(data, order + p.count_dtype, 1, position)[0])
                layout.append((p.name + "#", order + p.count_dtype))
                layout.append((p.name, order + p.dtype, (k,)))
                position += np.dtype(p.count_dtype).itemsize + k * np.dtype(p.dtype).itemsize
        dtype = np.dtype(layout)
        if element.count and offset + dtype.itemsize * element.count <= len(data):
            records = np.frombuffer(data, dtype, element.count, offset)
            if all((records[p.name + "#"] == records[p.name].shape[1]).all()
                   for p in element.properties if p.count_dtype is not None):
                return ({p.name: records[p.name] for p in element.properties},
                        offset + dtype.itemsize * element.count)
    except ValueError:
        pass
    return _binary_records(data, offset, element, order, shown)


def _binary_records(data: bytes, offset: int, element: _Element, order: str,
                    shown: str) -> tuple[dict[str, list[np.ndarray]], int]:
    """An element with lists of varying length, record by record."""
    values: dict[str, list] = {p.name: [] for p in element.properties}
    try:
        for _ in range(element.count):
            for p in element.properties:
                if p.count_dtype is None:
                    values[p.name].append(np.frombuffer(data, order + p.dtype, 1, offset))
                    offset += np.dtype(p.dtype).itemsize
                else:
                    k = int(np.frombuffer(data, order + p.count_dtype, 1, offset)[0])
                    offset += np.dtype(p.count_dtype).itemsize
                    values[p.name].append(np.frombuffer(data, order + p.dtype, k, offset))
                    offset += k * np.dtype(p.dtype).itemsize
    except ValueError:
        raise MeshError(shown, _ends_inside(element)) from None
    return values, offset


def _ascii_element(lines: list[str], first: int, element: _Element, line_base: int,
                   shown: str) -> dict[str, np.ndarray | list[np.ndarray]]:
    """One element's records, one per line from lines[first]."""
    rows = lines[first:first + element.count]
    if len(rows) < element.count:
        raise MeshError(shown, _ends_inside(element))
    split = [row.split() for row in rows]
    if len({len(tokens) for tokens in split}) == 1:
        try:
            values = _ascii_table(split, element)
        except ValueError:
            values = None
        if values is not None:
            return values
    try:
        return _ascii_records(split, element)
    except (ValueError, IndexError):
        for i, tokens in enumerate(split):
            try:
                _ascii_records([tokens], _Element(element.name, 1, 0, element.properties))
            except (ValueError, IndexError):
                raise MeshError(shown, f"{element.name} {i}: cannot read "
                                       f"{' '.join(tokens)!r}", line_base + first + i) from None
        raise MeshError(shown, f"cannot read the {element.name}s") from None


def _ascii_table(split: list[list[str]], element: _Element) -> dict[str, np.ndarray] | None:
    """Records of one width as columns; None when their lists differ in length."""
    table = np.array(split, dtype=np.float64).reshape(element.count, -1)
    values: dict[str, np.ndarray] = {}
    column = 0
    for p in element.properties:
        if p.count_dtype is None:
            values[p.name] = table[:, column]
            column += 1
        else:
            k = int(table[0, column]) if element.count else 0
            if element.count and (table[:, column] != k).any():
                return None
            values[p.name] = table[:, column + 1:column + 1 + k]
            column += 1 + k
    return values if column == table.shape[1] or not element.count else None


def _ascii_records(split: list[list[str]], element: _Element) -> dict[str, list[np.ndarray]]:
    values: dict[str, list] = {p.name: [] for p in element.properties}
    for tokens in split:
        at = 0
        for p in element.properties:
            if p.count_dtype is None:
                values[p.name].append(np.array([float(tokens[at])]))
                at += 1
            else:
                k = int(tokens[at])
                values[p.name].append(np.array(tokens[at + 1:at + 1 + k], dtype=np.float64))
                if len(values[p.name][-1]) != k:
                    raise ValueError
                at += 1 + k
        if at != len(tokens):
            raise ValueError
    return values


def _column(values: dict, name: str) -> np.ndarray:
    column = values[name]
    return np.concatenate(column) if isinstance(column, list) else np.asarray(column)


def _index_lists(values: dict, element: str, shown: str) -> tuple[np.ndarray, np.ndarray]:
    """The sizes of an element's vertex_indices (or vertex_index) lists and their indices,
    concatenated, as int64."""
    key = "vertex_indices" if "vertex_indices" in values else "vertex_index"
    if key not in values:
        raise MeshError(shown, f"the {element} element has no vertex_indices list")
    lists = values[key]
    if isinstance(lists, list):
        sizes = np.fromiter((len(f) for f in lists), np.int64, len(lists))
        indices = np.concatenate(lists).astype(np.int64) if lists else np.zeros(0, np.int64)
    else:
        sizes = np.full(len(lists), lists.shape[1], np.int64)
        indices = lists.reshape(-1).astype(np.int64)
    return sizes, indices


def _check_indices(indices: np.ndarray, count: int, below: np.ndarray, where: str,
                   shown: str) -> None:
    bad = below | (indices >= count)
    if bad.any():
        raise MeshError(shown, f"{where}vertex index {indices[np.flatnonzero(bad)[0]]} is out of "
                               f"range ({count} vertices)")


def strip_triangles(indices: np.ndarray) -> np.ndarray:
    """(T, 3) triangles of triangle strips: `indices` (int64) lists strips one after another,
    each ended by -1 (the last may be unended). Triangle k of a strip is its vertices k, k+1 and
    k+2, the first two swapped when k is odd, so that every triangle winds as the strip's first
    (OpenGL's GL_TRIANGLE_STRIP). Triangles that repeat a vertex, which stripifiers put in to join
    strips, have no area and are left out; the count k goes on across them."""
    if len(indices) < 3:
        return np.zeros((0, 3), np.int64)
    position = np.arange(len(indices))
    start = np.zeros(len(indices), np.int64)  # where each entry's strip starts
    after = np.flatnonzero(indices[:-1] < 0) + 1
    start[after] = after
    start = np.maximum.accumulate(start)
    a, b, c = indices[:-2], indices[1:-1], indices[2:]
    odd = (position[:-2] - start[:-2]) % 2 == 1
    triangles = np.stack([np.where(odd, b, a), np.where(odd, a, b), c], axis=1)
    keep = (a >= 0) & (b >= 0) & (c >= 0) & (a != b) & (b != c) & (a != c)
    return triangles[keep]


def parse_ply(data: bytes, shown: str) -> Model:
    """A PLY file's bytes to a Model (its colours, if any, per vertex); `shown` names it in
    errors. Raises MeshError."""
    order, elements, body, header_lines = _header(data, shown)
    found: dict[str, dict] = {}
    if order:
        offset = body
        for element in elements:
            found[element.name], offset = _binary_element(data, offset, element, order, shown)
    else:
        lines = data[body:].decode("latin-1").replace("\r", "").split("\n")
        if lines[-1] == "":
            lines.pop()  # the newline that ends the last line starts no record
        first = 0
        for element in elements:
            found[element.name] = _ascii_element(lines, first, element, header_lines, shown)
            first += element.count
    if "vertex" not in found or not ("face" in found or "tristrips" in found):
        raise MeshError(shown, "a PLY model needs a 'vertex' element and a 'face' or "
                               "'tristrips' element")
    vertex = found["vertex"]
    missing = [axis for axis in "xyz" if axis not in vertex]
    if missing:
        raise MeshError(shown, f"the vertex element has no {', '.join(missing)}")
    positions = np.stack([_column(vertex, axis) for axis in "xyz"], axis=1).astype(np.float64)
    if not np.isfinite(positions).all():
        raise MeshError(shown, "a vertex coordinate is not a finite number")
    parts = []
    if "face" in found:
        sizes, indices = _index_lists(found["face"], "face", shown)
        if (sizes < 3).any():
            i = int(np.flatnonzero(sizes < 3)[0])
            raise MeshError(shown, f"face {i} has {sizes[i]} vertices: a face needs at least 3")
        _check_indices(indices, len(positions), indices < 0, "", shown)
        if len(sizes):
            parts.append(indices[triangulate_faces(positions[indices], sizes, shown)])
    if "tristrips" in found:
        sizes, indices = _index_lists(found["tristrips"], "tristrips", shown)
        # Each record's list is strips of its own: a -1 after each keeps them apart.
        ends = np.cumsum(sizes)
        indices = np.insert(indices, ends, -1)
        _check_indices(indices, len(positions), indices < -1, "tristrips: ", shown)
        parts.append(strip_triangles(indices))
    if not sum(len(part) for part in parts):
        raise MeshError(shown, "no faces")
    triangles = np.concatenate(parts)[:, [0, 2, 1]]
    lh_positions = positions * (1.0, 1.0, -1.0)

    uvs = np.zeros((len(positions), 2))
    for u, v in _UV_NAMES:
        if u in vertex and v in vertex:
            uvs = np.stack([_column(vertex, u), 1.0 - _column(vertex, v)], axis=1)
            break
    if all(name in vertex for name in ("nx", "ny", "nz")):
        normals = np.stack([_column(vertex, n) for n in ("nx", "ny", "nz")], axis=1)
        normals = normals * (1.0, 1.0, -1.0)
    else:
        count = len(positions)
        normals = smooth_normals(lh_positions, triangles, np.arange(count), count)
    colors = None
    if all(name in vertex for name in ("red", "green", "blue")):
        channels = ["red", "green", "blue"] + (["alpha"] if "alpha" in vertex else [])
        props = {p.name: p.dtype for e in elements if e.name == "vertex" for p in e.properties}
        scale = 255.0 if props["red"] in ("u1",) else 65535.0 if props["red"] == "u2" else 1.0
        rgba = np.ones((len(positions), 4))
        rgba[:, :len(channels)] = np.stack([_column(vertex, c) for c in channels], axis=1) / scale
        colors = np.ascontiguousarray(rgba, dtype=np.float32)
    mesh = Mesh(positions=np.ascontiguousarray(lh_positions, dtype=np.float32),
                uvs=np.ascontiguousarray(uvs, dtype=np.float32),
                normals=np.ascontiguousarray(normals, dtype=np.float32),
                triangles=np.ascontiguousarray(triangles, dtype=np.int32), source=shown)
    return Model(mesh, colors=colors)
