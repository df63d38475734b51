"""Procedural test models with what real assets have: seams, mirrored UV islands, quads and
n-gons, faces without normals, detailed maps, PNG and TGA files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image


def _height_field(size: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    field = np.zeros((size, size))
    for _ in range(12):
        fx, fy = rng.integers(1, 9, 2)
        phase = rng.uniform(0, 2 * math.pi, 2)
        field += rng.uniform(0.2, 1.0) * np.sin(2 * math.pi * fx * x + phase[0]) \
            * np.cos(2 * math.pi * fy * y + phase[1])
    field += (rng.random((size, size)) < 0.002) * 4.0  # rivet-like spikes
    return field


def write_maps(folder: Path, stem: str, size: int, seed: int, suffix: str) -> dict[str, Path]:
    rng = np.random.default_rng(seed)
    height = _height_field(size, seed)
    gy, gx = np.gradient(height)
    strength = 2.0
    s = np.stack([-strength * gx, -strength * gy, np.ones_like(gx)], axis=-1)
    s /= np.linalg.norm(s, axis=-1, keepdims=True)
    normal = np.rint((s + 1.0) / 2.0 * 255).astype(np.uint8)
    base = rng.integers(40, 220, 3)
    diffuse = np.clip(base + 50 * height[..., None] * rng.uniform(-1, 1, 3), 0, 255).astype(np.uint8)
    specular = np.clip(128 + 60 * height[..., None], 0, 255).astype(np.uint8).repeat(3, axis=-1)
    gloss = np.clip(128 + 100 * np.sin(height), 0, 255).astype(np.uint8)
    maps = {"diffuse": diffuse, "normal": normal, "specular": specular, "gloss": gloss}
    paths = {}
    for kind, pixels in maps.items():
        path = folder / f"{stem}_{kind}{suffix}"
        Image.fromarray(pixels).save(path)
        paths[kind] = path
    return paths


def write_blob(path: Path, rings: int = 48, segments: int = 96, radius: float = 10.0) -> Path:
    """A lumpy closed surface (~2·rings·segments triangles), written in OBJ's convention.

    The UVs mirror across x = 0 (u runs 0→1→0 around), so half the faces have negative
    handedness; the poles are n-gons; the upper half has vn, the lower half does not.
    """
    lines = []
    for j in range(1, rings):
        theta = math.pi * j / rings
        for i in range(segments):
            phi = 2 * math.pi * i / segments
            r = radius * (1 + 0.12 * math.sin(5 * phi) * math.sin(3 * theta))
            x, y, z = (r * math.sin(theta) * math.cos(phi), r * math.cos(theta),
                       r * math.sin(theta) * math.sin(phi))
            lines.append(f"v {x:.6f} {y * 0.8:.6f} {z:.6f}")
            nx, ny, nz = math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)
            lines.append(f"vn {nx:.6f} {ny:.6f} {nz:.6f}")
    for j in range(1, rings):
        for i in range(segments + 1):
            u = 1.0 - abs(2.0 * i / segments - 1.0)  # mirrored: 0 → 1 → 0
            lines.append(f"vt {u * 2.0:.6f} {1.0 - j / rings:.6f}")  # u repeats twice

    def vid(j, i):
        return (j - 1) * segments + (i % segments) + 1

    def tid(j, i):
        return (j - 1) * (segments + 1) + i + 1

    for j in range(1, rings - 1):
        for i in range(segments):
            a, b, c, d = vid(j, i), vid(j, i + 1), vid(j + 1, i + 1), vid(j + 1, i)
            ta, tb, tc, td = tid(j, i), tid(j, i + 1), tid(j + 1, i + 1), tid(j + 1, i)
            # Counter-clockwise seen from outside (right-handed OBJ convention).
            if j < rings // 2:
                lines.append(f"f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c} {d}/{td}/{d}")
            else:
                lines.append(f"f {a}/{ta} {b}/{tb} {c}/{tc} {d}/{td}")
    # The poles: n-gons without texture coordinates of their own.
    lines.append("f " + " ".join(str(vid(1, i)) for i in range(segments - 1, -1, -1)))
    lines.append("f " + " ".join(str(vid(rings - 1, i)) for i in range(segments)))
    path.write_text("\n".join(lines) + "\n")
    return path
