"""The v, vt, vn and f statements of an OBJ file read from its bytes: the fast pass of
mesh.parse_obj.

What it does per byte (kernels.obj, compiled, serial): two passes. The first finds each line's
end and, in face lines, each corner's end. The second, at each line start, reads up to three
bytes to tell the statement; inside a statement it compares each byte with the few it may be
(blank, digit, sign, '.', 'e', '/', '#', '\\n') and adds each digit to the integer being built;
elsewhere it only looks for the '\\n'. A number is an integer mantissa M and a decimal exponent
e; when M ≤ 2^53 and |e| ≤ 22 its float64 is M·10^e or M / 10^-e, one correctly rounded
operation on two exact numbers, which is what Python's float() gives. Other numbers (more
digits, larger exponents) are read with float() here, one by one. Memory: the file's bytes and
the statements' arrays; nothing per line.

A numpy scan was tried first: on a 2-core host a 256-entry table lookup or a cumulative sum over
a 200 MB file's bytes took 6–9 ns per byte, a comparison 0.2; a scan needs several of each.

The scan gives up (returns None) at anything it might not read as the careful pass would: a
statement line led by blanks, a byte other than digits, signs, '.', 'e', 'E', '/' and blanks in a
statement, a malformed number or corner, an index 0 or out of range, a statement with the wrong
count of numbers. The careful pass then reads the file and names the line of the error.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from rastercli import kernel_cache
from rastercli.kernels import obj

# More lines to look at than this (led by a blank, by u or m, or by v or f without being one of
# the four statements) hand the file to the careful pass rather than check each in Python.
MAX_LINES_LOOKED_AT = 100_000
_FLOAT32_MAX = float(np.finfo(np.float32).max)
MATERIAL_STATEMENT = re.compile(rb"^[ \t]*(usemtl|mtllib)(?=[ \t#]|$)([^\n#]*)", re.MULTILINE)


@dataclass(frozen=True)
class Scanned:
    """A file's statements as arrays.

    positions (P, 3), uvs (T, 2), normals (N, 3) float64 (components past those dropped, a
    missing vt v is 0); corners (C, 3) int64, the 0-based v, vt, vn of each corner (-1 where
    absent); face_sizes (F,) int64 corners per face; face_lines (F,) int64 each face's 1-based
    line; materials: (line, keyword, the rest of the line) of every usemtl and mtllib statement.
    """

    positions: np.ndarray
    uvs: np.ndarray
    normals: np.ndarray
    corners: np.ndarray
    face_sizes: np.ndarray
    face_lines: np.ndarray
    materials: list[tuple[int, str, str]]


def scan_is_compiled() -> bool:
    """Whether scan_obj would run without compiling its kernels first."""
    return all(kernel_cache.is_ready(kernel) for kernel in (obj.count, obj.fill))


def scan_obj(data: bytes) -> Scanned | None:
    """The statements of `data` (lines ending in '\\n' only), or None where the careful pass
    must read the file."""
    array = np.frombuffer(data, dtype=np.uint8)
    counts = np.zeros(obj.COUNT_SLOTS, dtype=np.int64)
    obj.count(array, counts)
    if counts[obj.COUNT_LOOKED_AT] > MAX_LINES_LOOKED_AT:
        return None
    rows = [int(counts[slot]) for slot in (obj.COUNT_V, obj.COUNT_VT, obj.COUNT_VN)]
    faces = int(counts[obj.COUNT_F])
    targets = {kind: np.empty((rows[kind - 1], obj.KEEP[kind])) for kind in (obj.V, obj.VT,
                                                                              obj.VN)}
    corners = np.empty((int(counts[obj.COUNT_CORNERS]), 3), np.int64)
    face_sizes, face_lines = np.empty(faces, np.int64), np.empty(faces, np.int64)
    # At most one row per number kept; the pages of rows never written are never touched.
    slow = np.empty((sum(r * obj.KEEP[k] for k, r in zip((obj.V, obj.VT, obj.VN), rows)), 4),
                    np.int64)
    looked_at = np.empty((int(counts[obj.COUNT_LOOKED_AT]), 3), np.int64)
    if obj.fill(array, targets[obj.V], targets[obj.VT], targets[obj.VN], corners, face_sizes,
                face_lines, slow, looked_at, counts) != obj.OK:
        return None
    largest = counts[[obj.LARGEST_V, obj.LARGEST_VT, obj.LARGEST_VN]]
    if (largest >= np.array(rows)).any():
        return None  # an index past the end: the careful pass names it
    for start, end, kind, index in slow[:counts[obj.COUNT_SLOW]].tolist():
        value = float(data[start:end])
        if not abs(value) <= _FLOAT32_MAX:  # also not finite: the careful pass says so
            return None
        targets[kind].reshape(-1)[index] = value
    materials = []
    for start, end, line in looked_at.tolist():
        text = data[start:end]
        tokens = text.decode("latin-1").split("#", 1)[0].split()
        if tokens and tokens[0] in ("v", "vt", "vn", "f"):
            return None
        match = MATERIAL_STATEMENT.match(text)
        if match:
            materials.append((line, match.group(1).decode(), match.group(2).decode("latin-1")))
    return Scanned(positions=targets[obj.V], uvs=targets[obj.VT], normals=targets[obj.VN],
                   corners=corners, face_sizes=face_sizes, face_lines=face_lines,
                   materials=materials)
