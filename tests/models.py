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


# Models that stand in for what users bring: OBJ in its own right-handed convention (faces
# counter-clockwise seen from outside), .mtl files, maps of a few texels. Every one is made the
# same way on every run.

def _box_faces(center, half, first: int) -> tuple[list[str], list[str]]:
    """A box's 24 corner lines (v) and its 6 quads, each face with its own four vertices and the
    uvs (0,0) (1,0) (1,1) (0,1) of _BOX_UVS; `first` is the 1-based index of its first v."""
    vertices, faces = [], []
    center, half = np.asarray(center, float), np.asarray(half, float)
    for axis in range(3):
        for sign in (1.0, -1.0):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                u, v = v, u  # keep u × v pointing out of the box
            corners = []
            for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = center.copy()
                p[axis] += sign * half[axis]
                p[u] += su * half[u]
                p[v] += sv * half[v]
                corners.append(p)
            for p in corners:
                vertices.append(f"v {float(p[0])!r} {float(p[1])!r} {float(p[2])!r}")
            index = first + len(vertices) - 4
            faces.append("f " + " ".join(f"{index + k}/{k + 1}" for k in range(4)))
    return vertices, faces


_BOX_UVS = ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]


def write_offset_box(path: Path, size: float = 0.02, center=(3.0, 5.0, -7.0)) -> Path:
    """A tiny box far from its file's origin: at the default camera it is a dot, or nothing."""
    path.parent.mkdir(parents=True, exist_ok=True)
    vertices, faces = _box_faces(center, (size / 2, size * 0.75, size * 0.3), 1)
    path.write_text("\n".join(vertices + _BOX_UVS + faces) + "\n")
    return path


def _image(path: Path, rgb, size: int = 4, pattern: int = 0) -> Path:
    pixels = np.empty((size, size, 3), np.uint8)
    pixels[:] = rgb
    if pattern:
        pixels[::2, ::2] = np.clip(np.asarray(rgb) + pattern, 0, 255)
    Image.fromarray(pixels).save(path)
    return path


# The three materials of write_materials_model, with the colour its diffuse map or Kd gives.
MATERIAL_COLOURS = {"red": (200, 30, 30), "green": (30, 200, 30), "blue": (30, 30, 200)}


def write_materials_model(folder: Path) -> Path:
    """Three boxes side by side along x (red, green, blue from -x to +x), one mesh, one .mtl.

    Their maps and constants differ: red has map_Kd, Ks, Ns and norm; green has Kd, map_Ks,
    map_Ns and map_Bump with a neutral -bm; blue has map_Kd, map_Ks, Ns and bump. All three can
    render every mode, the normal map included.
    """
    folder.mkdir(parents=True, exist_ok=True)
    _image(folder / "red.png", MATERIAL_COLOURS["red"], pattern=20)
    _image(folder / "blue.png", MATERIAL_COLOURS["blue"], pattern=20)
    _image(folder / "spec.png", (90, 90, 90))
    _image(folder / "gloss.png", (160, 0, 0))
    _image(folder / "flat_normal.png", (128, 128, 255))
    _image(folder / "tilted normal.png", (150, 128, 240))
    r, g, b = (c / 255 for c in MATERIAL_COLOURS["green"])
    (folder / "boxes.mtl").write_text(
        "# three materials, each giving its maps differently\n"
        "newmtl red\nmap_Kd red.png\nKs 0.2 0.2 0.2\nNs 10\nnorm flat_normal.png\n\n"
        f"newmtl green\nKd {r!r} {g!r} {b!r}\nmap_Ks spec.png\nmap_Ns -imfchan r gloss.png\n"
        "map_Bump -bm 1.000000 tilted normal.png\n\n"
        "newmtl blue\nKa 1 1 1\nillum 2\nmap_Kd blue.png\nmap_Ks spec.png\nNs 50\n"
        "bump -bm 1 flat_normal.png\n")
    lines = ["mtllib boxes.mtl"]
    faces = []
    count = 0
    for name, x in (("red", -1.0), ("green", 0.0), ("blue", 1.0)):
        vertices, box = _box_faces((x, 0.0, 0.0), (0.45, 0.5, 0.2), count + 1)
        lines += vertices
        faces += [f"usemtl {name}"] + box
        count += len(vertices)
    path = folder / "boxes.obj"
    path.write_text("\n".join(lines + _BOX_UVS + faces) + "\n")
    return path


def write_sphere(path: Path, rings: int = 12, segments: int = 24, radius: float = 1.0,
                 inward_normals: bool = False, mtllib: str | None = None) -> Path:
    """A UV sphere with vn per vertex; `inward_normals` writes them pointing inside, as some
    exporters do: lit from outside, such a model renders black with the file's normals."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"mtllib {mtllib}"] if mtllib else []
    sign = -1.0 if inward_normals else 1.0
    for j in range(rings + 1):
        theta = math.pi * j / rings
        for i in range(segments + 1):
            phi = 2 * math.pi * i / segments
            n = (math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi))
            lines.append(f"v {radius * n[0]:.6f} {radius * n[1]:.6f} {radius * n[2]:.6f}")
            lines.append(f"vn {sign * n[0]:.6f} {sign * n[1]:.6f} {sign * n[2]:.6f}")
            lines.append(f"vt {i / segments:.6f} {1 - j / rings:.6f}")
    if mtllib:
        lines.append("usemtl skin")
    width = segments + 1
    for j in range(rings):
        for i in range(segments):
            a, b = j * width + i + 1, j * width + i + 2
            c, d = (j + 1) * width + i + 2, (j + 1) * width + i + 1
            # Counter-clockwise seen from outside: along the ring (b - a), then down (c - b).
            lines.append(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c} {d}/{d}/{d}")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_figure(folder: Path) -> Path:
    """A figure of three OBJ files (a body box, a head sphere, one eye sphere used twice) and
    the scene that puts them together with [[vehicle.parts]]; returns the scene."""
    folder.mkdir(parents=True, exist_ok=True)
    _image(folder / "skin.png", (220, 180, 140))
    (folder / "head.mtl").write_text("newmtl skin\nmap_Kd skin.png\nKs 0.1 0.1 0.1\nNs 20\n")
    vertices, faces = _box_faces((0.0, 0.0, 0.0), (0.5, 0.8, 0.3), 1)
    (folder / "body.obj").write_text("\n".join(vertices + _BOX_UVS + faces) + "\n")
    write_sphere(folder / "head.obj", radius=0.4, mtllib="head.mtl")
    write_sphere(folder / "eye.obj", rings=6, segments=8, radius=0.08)
    scene = folder / "figure.toml"
    scene.write_text(
        "[camera]\nframe = true\n[vehicle]\nposition = [0.0, 0.0, 0.0]\npivot = \"center\"\n"
        "[[vehicle.parts]]\nmesh = \"body.obj\"\ntextures = { diffuse = [0.2, 0.3, 0.8], "
        "specular = 0.1, gloss = 0.5 }\n"
        "[[vehicle.parts]]\nmesh = \"head.obj\"\noffset = [0.0, 1.2, 0.0]\n"
        "[[vehicle.parts]]\nmesh = \"eye.obj\"\noffset = [-0.15, 1.3, 0.37]\n"
        "textures = { diffuse = [0.05, 0.05, 0.05], specular = 1.0, gloss = 2.0 }\n"
        "[[vehicle.parts]]\nmesh = \"eye.obj\"\noffset = [0.15, 1.3, 0.37]\n"
        "textures = { diffuse = [0.05, 0.05, 0.05], specular = 1.0, gloss = 2.0 }\n"
        "[shading]\nnormal_map = false\n")
    return scene
