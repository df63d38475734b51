"""The OBJ reader's compiled parts: the byte scanner of the fast pass (rastercli.obj_scan drives
it) and the deduplication of corners, which both passes use.

The scanner is two serial passes over the file's bytes: `count` finds how many statements and
corners there are, `fill` parses them into arrays of exactly that size. It never decides what is
an error: where the careful pass might read a line differently, `fill` stops with GIVE_UP.
"""

import numpy as np
from numba import njit

V, VT, VN, F = 1, 2, 3, 4
OK, GIVE_UP = 0, 1
# Slots of the `counts` array: what count and fill found; the largest 0-based index that a
# positive index of each kind names (-1: none).
COUNT_V, COUNT_VT, COUNT_VN, COUNT_F, COUNT_CORNERS, COUNT_LOOKED_AT, COUNT_SLOW = range(7)
LARGEST_V, LARGEST_VT, LARGEST_VN = 7, 8, 9
COUNT_SLOTS = 10
# Components kept per statement and the number count allowed (the careful pass's limits).
KEEP = (0, 3, 2, 3)  # by kind: v, vt, vn
LOW = (0, 3, 1, 3)
HIGH = (0, 7, 3, 3)
MAX_DIGITS = 18  # an int64 holds every 18-digit integer
MAX_EXPONENT_DIGITS = 5
EXACT_MANTISSA = 2**53  # every integer up to here is a float64
EXACT_POWER = 22  # 10^22 is the largest power of ten a float64 holds exactly
POWERS_OF_TEN = np.array([float(10**k) for k in range(EXACT_POWER + 1)])

_NEWLINE, _HASH, _SPACE, _TAB = 10, 35, 32, 9
_MINUS, _PLUS, _DOT, _SLASH = 45, 43, 46, 47
_LOWER_E, _UPPER_E = 101, 69
_LOWER_V, _LOWER_T, _LOWER_N, _LOWER_F, _LOWER_U, _LOWER_M = 118, 116, 110, 102, 117, 109


@njit(cache=True, nogil=True, inline="always")
def _separator(c):
    return c == _SPACE or c == _TAB


@njit(cache=True, nogil=True, inline="always")
def _token_end(c):
    return c == _SPACE or c == _TAB or c == _NEWLINE or c == _HASH


@njit(cache=True, nogil=True, inline="always")
def _digit(c):
    return 48 <= c <= 57


@njit(cache=True, nogil=True, inline="always")
def _line_kind(data, i, n):
    """The statement of the line starting at i (0: none of the four); and whether a line that is
    none must be looked at in Python: led by a blank (str.split()'s whitespace of a latin-1
    file), or by v or f (vp, v#, ...), or by u or m (usemtl, mtllib)."""
    c0 = data[i]
    c1 = data[i + 1] if i + 1 < n else _NEWLINE
    c2 = data[i + 2] if i + 2 < n else _NEWLINE
    if c0 == _LOWER_V:
        if _separator(c1):
            return V, False
        if c1 == _LOWER_T and _separator(c2):
            return VT, False
        if c1 == _LOWER_N and _separator(c2):
            return VN, False
        return 0, True
    if c0 == _LOWER_F:
        return (F, False) if _separator(c1) else (0, True)
    blank = (9 <= c0 <= 13) or (28 <= c0 <= 32) or c0 == 133 or c0 == 160
    return 0, blank or c0 == _LOWER_U or c0 == _LOWER_M


@njit(cache=True, nogil=True)
def count(data, counts):
    """The first pass: counts[COUNT_V … COUNT_LOOKED_AT] of `data` (uint8)."""
    n = len(data)
    i = 0
    while i < n:
        kind, look = _line_kind(data, i, n)
        if kind == F:
            i += 1
            tokens = 0
            while True:
                while i < n and _separator(data[i]):
                    i += 1
                if i >= n or data[i] == _NEWLINE or data[i] == _HASH:
                    break
                while i < n and not _token_end(data[i]):
                    i += 1
                tokens += 1
            counts[COUNT_CORNERS] += tokens
        elif kind:
            counts[kind - 1] += 1  # COUNT_V, COUNT_VT, COUNT_VN
        elif look and data[i] != _NEWLINE:
            counts[COUNT_LOOKED_AT] += 1
        if kind == F:
            counts[COUNT_F] += 1
        while i < n and data[i] != _NEWLINE:
            i += 1
        i += 1


@njit(cache=True, nogil=True)
def fill(data, positions, uvs, normals, corners, face_sizes, face_lines, slow, looked_at,
         counts):
    """The second pass over `data` (uint8); returns OK or GIVE_UP.

    Fills, at the sizes `count` found: positions (P, 3), uvs (T, 2), normals (N, 3) float64;
    corners (C, 3) int64, the 0-based v, vt, vn of each corner (-1 where absent; a negative index
    resolved against the elements before the face); face_sizes (F,) and face_lines (F,) int64;
    looked_at (L, 3) int64 (start, end, line) of the lines Python must look at; slow (S, 4) int64
    (start, end, kind, flat index into that kind's array) of numbers to read with float(), at
    most one per number kept. counts[COUNT_SLOW] and counts[LARGEST_*] are set.
    """
    n = len(data)
    i = 0
    line = 1
    found = np.zeros(4, np.int64)  # statements of each kind so far (index: kind)
    largest = np.full(4, -1, np.int64)
    corner = 0
    face = 0
    looked = 0
    slow_count = 0
    while i < n:
        start = i
        kind, look = _line_kind(data, i, n)
        if kind == 0:
            while i < n and data[i] != _NEWLINE:
                i += 1
            if look and i > start:
                if looked >= len(looked_at):
                    return GIVE_UP
                looked_at[looked, 0] = start
                looked_at[looked, 1] = i
                looked_at[looked, 2] = line
                looked += 1
            i += 1
            line += 1
            continue
        i += 1 if kind == V or kind == F else 2
        tokens = 0
        row = found[kind]
        while True:
            while i < n and _separator(data[i]):
                i += 1
            if i >= n or data[i] == _NEWLINE or data[i] == _HASH:
                break
            if kind == F:
                if corner + tokens >= len(corners):
                    return GIVE_UP
                field = 0
                while True:
                    negative = False
                    if i < n and data[i] == _MINUS:
                        negative = True
                        i += 1
                    value = 0
                    digits = 0
                    while i < n and _digit(data[i]):
                        if digits < MAX_DIGITS:
                            value = value * 10 + (data[i] - 48)
                        digits += 1
                        i += 1
                    if (digits > MAX_DIGITS or (negative and digits == 0)
                            or (digits > 0 and value == 0) or (field == 0 and digits == 0)):
                        return GIVE_UP
                    index = -1
                    if negative:
                        index = found[field + 1] - value
                        if index < 0:
                            return GIVE_UP
                    elif digits:
                        index = value - 1
                        largest[field + 1] = max(largest[field + 1], index)
                    corners[corner + tokens, field] = index
                    field += 1
                    if i < n and data[i] == _SLASH and field < 3:
                        i += 1
                        continue
                    break
                if i < n and not _token_end(data[i]):
                    return GIVE_UP
                for rest in range(field, 3):
                    corners[corner + tokens, rest] = -1
            else:
                token_start = i
                negative = False
                if data[i] == _MINUS or data[i] == _PLUS:
                    negative = data[i] == _MINUS
                    i += 1
                mantissa = 0
                digits = 0
                fraction = 0
                dot = False
                while i < n:
                    c = data[i]
                    if _digit(c):
                        if digits < MAX_DIGITS:
                            mantissa = mantissa * 10 + (c - 48)
                        digits += 1
                        if dot:
                            fraction += 1
                    elif c == _DOT and not dot:
                        dot = True
                    else:
                        break
                    i += 1
                if digits == 0:
                    return GIVE_UP
                exponent = 0
                exponent_digits = 0
                if i < n and (data[i] == _LOWER_E or data[i] == _UPPER_E):
                    i += 1
                    exponent_negative = False
                    if i < n and (data[i] == _MINUS or data[i] == _PLUS):
                        exponent_negative = data[i] == _MINUS
                        i += 1
                    while i < n and _digit(data[i]):
                        if exponent_digits <= MAX_EXPONENT_DIGITS:
                            exponent = exponent * 10 + (data[i] - 48)
                        exponent_digits += 1
                        i += 1
                    if exponent_digits == 0:
                        return GIVE_UP
                    if exponent_negative:
                        exponent = -exponent
                if i < n and not _token_end(data[i]):
                    return GIVE_UP
                keep = KEEP[kind]
                if tokens < keep:  # numbers past those kept (w, a colour) are not read
                    power = exponent - fraction
                    x = 0.0
                    if (digits <= MAX_DIGITS and exponent_digits <= MAX_EXPONENT_DIGITS
                            and mantissa <= EXACT_MANTISSA
                            and -EXACT_POWER <= power <= EXACT_POWER):
                        # Two exact float64 numbers, one correctly rounded operation.
                        x = float(mantissa)
                        x = x * POWERS_OF_TEN[power] if power >= 0 else x / POWERS_OF_TEN[-power]
                        x = -x if negative else x
                    else:
                        if slow_count >= len(slow):
                            return GIVE_UP
                        slow[slow_count, 0] = token_start
                        slow[slow_count, 1] = i
                        slow[slow_count, 2] = kind
                        slow[slow_count, 3] = row * keep + tokens
                        slow_count += 1
                    target = positions if kind == V else uvs if kind == VT else normals
                    if row >= len(target):
                        return GIVE_UP
                    target[row, tokens] = x
            tokens += 1
        while i < n and data[i] != _NEWLINE:  # the comment
            i += 1
        if kind == F:
            if tokens < 3 or face >= len(face_sizes):
                return GIVE_UP
            face_sizes[face] = tokens
            face_lines[face] = line
            face += 1
            corner += tokens
        else:
            if tokens < LOW[kind] or tokens > HIGH[kind]:
                return GIVE_UP
            if kind == VT and tokens < 2:
                uvs[row, 1] = 0.0
            found[kind] += 1
        i += 1
        line += 1
    counts[COUNT_SLOW] = slow_count
    counts[LARGEST_V] = largest[V]
    counts[LARGEST_VT] = largest[VT]
    counts[LARGEST_VN] = largest[VN]
    return OK


@njit(cache=True, nogil=True)
def unique_corners(corners, vertex_of_corner, first_corner):
    """Number the distinct rows of corners (C, 3) int64 in order of first appearance; returns
    their count V. vertex_of_corner (C,) int64 receives each corner's number, first_corner[:V]
    (C,) int64 the first corner of each number. An open-addressing hash table, at most half
    full."""
    total = len(corners)
    bits = 4
    while (1 << bits) < 2 * total:
        bits += 1
    table = np.full(1 << bits, -1, np.int32)  # fewer than 2^31 corners: 48 GiB of them
    mask = (1 << bits) - 1
    distinct = 0
    for c in range(total):
        a, b, d = corners[c, 0], corners[c, 1], corners[c, 2]
        mixed = (np.uint64(a) * np.uint64(0x9E3779B97F4A7C15)
                 ^ np.uint64(b) * np.uint64(0xC2B2AE3D27D4EB4F)
                 ^ np.uint64(d) * np.uint64(0x165667B19E3779F9))
        slot = np.int64((mixed >> np.uint64(64 - bits)) & np.uint64(mask))
        while True:
            number = table[slot]
            if number < 0:
                table[slot] = distinct
                first_corner[distinct] = c
                vertex_of_corner[c] = distinct
                distinct += 1
                break
            f = first_corner[number]
            if corners[f, 0] == a and corners[f, 1] == b and corners[f, 2] == d:
                vertex_of_corner[c] = number
                break
            slot = (slot + 1) & mask
    return distinct
