"""STL files (binary and ASCII) to a Mesh (render spec, "glTF 2.0, STL and PLY, as read").

STL is a list of triangles, counter-clockwise from the front in a right-handed space, as OBJ:
z is negated and the winding swapped. The file's facet normals are not read: each triangle gets
its own three vertices and its face normal (flat), as `vehicle.normals = "flat"` gives an OBJ.
"""

from __future__ import annotations

import re

import numpy as np

from rastercli.errors import MeshError
from rastercli.mesh import Mesh

_HEADER_BYTES = 80
_RECORD = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
_VERTEX = re.compile(r"^[ \t]*vertex[ \t]+(\S+)[ \t]+(\S+)[ \t]+(\S+)[ \t]*\r?$", re.MULTILINE)
_KEYWORDS = re.compile(r"^[ \t]*(vertex|endloop)\b", re.MULTILINE)


def flat_mesh(corners: np.ndarray, shown: str) -> Mesh:
    """Triangles given corner by corner, right-handed and counter-clockwise ((M, 3, 3) float),
    to a left-handed Mesh with three vertices per triangle and face normals."""
    if not len(corners):
        raise MeshError(shown, "no faces")
    if not np.isfinite(corners).all():
        raise MeshError(shown, "a vertex coordinate is not a finite number")
    positions = (corners.astype(np.float64) * (1.0, 1.0, -1.0))[:, [0, 2, 1]]
    p0, p1, p2 = positions[:, 0], positions[:, 1], positions[:, 2]
    face = np.cross(p1 - p0, p2 - p0)
    length = np.linalg.norm(face, axis=1, keepdims=True)
    face = np.where(length > 0.0, face / np.where(length > 0.0, length, 1.0), 0.0)
    count = len(positions)
    return Mesh(positions=np.ascontiguousarray(positions.reshape(-1, 3), dtype=np.float32),
                uvs=np.zeros((3 * count, 2), np.float32),
                normals=np.ascontiguousarray(np.repeat(face, 3, axis=0), dtype=np.float32),
                triangles=np.arange(3 * count, dtype=np.int32).reshape(-1, 3), source=shown)


def _binary(data: bytes) -> np.ndarray:
    count = int(np.frombuffer(data, "<u4", 1, _HEADER_BYTES)[0])
    records = np.frombuffer(data, _RECORD, count, _HEADER_BYTES + 4)
    return records["corners"]


def _ascii(data: bytes, shown: str) -> np.ndarray:
    text = data.decode("latin-1")
    vertices = _VERTEX.findall(text)
    statements = _KEYWORDS.findall(text)
    if len(vertices) != statements.count("vertex"):
        line = _first_bad_vertex(text)
        raise MeshError(shown, "'vertex' needs 3 numbers", line)
    if len(vertices) != 3 * statements.count("endloop"):
        line, found = _first_bad_facet(text)
        raise MeshError(shown, f"a facet needs exactly 3 vertices, this one has {found}"
                        if line is not None else "the file ends inside a facet", line)
    try:
        values = np.array(vertices, dtype=np.float64)
    except ValueError:
        raise MeshError(shown, "'vertex' needs 3 numbers", _first_bad_vertex(text)) from None
    return values.reshape(-1, 3, 3)


def _first_bad_facet(text: str) -> tuple[int | None, int]:
    """The line of the first endloop after other than 3 vertices, and their count; (None, n) when
    the file ends after n vertices of a facet."""
    found = 0
    for match in _KEYWORDS.finditer(text):
        if match.group(1) == "vertex":
            found += 1
        elif found != 3:
            return text.count("\n", 0, match.start()) + 1, found
        else:
            found = 0
    return None, found


def _first_bad_vertex(text: str) -> int | None:
    for number, line in enumerate(text.split("\n"), start=1):
        tokens = line.split()
        if tokens and tokens[0] == "vertex":
            try:
                if len(tokens) != 4:
                    raise ValueError
                [float(t) for t in tokens[1:]]
            except ValueError:
                return number
    return None


def parse_stl(data: bytes, shown: str) -> Mesh:
    """An STL file's bytes to a flat-shaded Mesh; `shown` names it in errors. A file is binary
    when its size is exactly what its triangle count says (ASCII files that start with "solid"
    are common, and so are binary headers that do)."""
    if len(data) >= _HEADER_BYTES + 4:
        count = int(np.frombuffer(data, "<u4", 1, _HEADER_BYTES)[0])
        if len(data) == _HEADER_BYTES + 4 + count * _RECORD.itemsize:
            return flat_mesh(_binary(data), shown)
    if data.lstrip()[:5].lower() != b"solid":
        raise MeshError(shown, "neither a binary STL (its size does not match its triangle "
                               "count) nor an ASCII one (it does not start with 'solid')")
    return flat_mesh(_ascii(data, shown), shown)
