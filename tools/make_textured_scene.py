"""Generate scenes/textured/: a rover with four 1024² maps that fills a good part of the frame.

Usage: python tools/make_textured_scene.py [OUTDIR]      (default: scenes/textured)

Writes rover.obj, rover_{diffuse,normal,specular,gloss}.png and textured.toml. The benchmark and
speed-comparison scene with big textures: the model covers at least 200,000 pixels at 1920×1080
at every yaw (tests/test_textured_scene.py counts them), so a frame's cost is the per-pixel path,
and its maps have texel-sized detail (panel seams, rivets, stripes) that minification turns into
shimmer, which trilinear filtering is for. The output is a pure function of this file: no seeds,
no clock, so two runs give byte-identical files.

The model: a superellipsoid hull (lat-long grid, u around, v from bottom to top; the u seam has
its own column of uvs, the positions are shared, so the smooth normals of the renderer have no
crease there) on four tori for wheels whose uvs repeat the map twice around (repeat wrapping)
and keep to the bottom quarter of the map (OBJ v below 0.25: rows 768-1023 once flipped).
No vn: the renderer computes area-weighted smooth normals (render spec, "OBJ, as read"). The OBJ
is standard: right-handed, y up, counter-clockwise front faces seen from outside.

The maps are painted in the atlas's own texel grid. The normal map is tangent-space from a height
field H(col, row): s = normalize(-dH/dcol, -dH/drow, 1), rgb = round((s + 1)/2 · 255), with T along
increasing u (column) and the binormal along increasing row, as the renderer's tangents are.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image

TEX = 1024
HULL_AROUND, HULL_UP = 96, 48  # grid cells of the hull
HULL_RADII = (11.0, 4.2, 6.5)  # x (length), y (height), z (width), half-extents
HULL_EXPONENTS = (0.45, 0.35)  # superellipsoid shape: boxy, rounded edges
WHEEL_AROUND, WHEEL_TUBE = 32, 12
WHEEL_RADIUS, WHEEL_TUBE_RADIUS = 2.6, 1.1
WHEEL_CENTRES = [(x, -4.0, z) for x in (-6.5, 6.5) for z in (-6.4, 6.4)]

SCENE_TOML = """\
# The textured benchmark scene: a rover with four 1024x1024 maps (tools/make_textured_scene.py).
# At 1920x1080 it covers at least 200,000 pixels at every yaw.
version = 1

[camera]
position = [0.0, 6.0, 0.0]
target = [0.0, -1.0, 30.0]

[vehicle]
mesh = "rover.obj"
position = [0.0, 0.0, 30.0]
yaw = 0.6

[vehicle.textures]
diffuse = "rover_diffuse.png"
normal = "rover_normal.png"
specular = "rover_specular.png"
gloss = "rover_gloss.png"
"""


def _signed_power(x: np.ndarray, exponent: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** exponent


Face = list[tuple[int, int]]  # the (position, uv) corners of a polygon, 0-based, CCW outside


def hull() -> tuple[np.ndarray, np.ndarray, list[Face]]:
    """Positions (P, 3), uvs (T, 2) and the faces: quads (fanned by the reader from their first
    corner), triangles at the poles."""
    a, b = HULL_EXPONENTS
    rx, ry, rz = HULL_RADII
    phi = np.linspace(-np.pi / 2, np.pi / 2, HULL_UP + 1)  # bottom pole to top pole
    theta = np.linspace(0.0, 2 * np.pi, HULL_AROUND + 1)[:-1]
    c_phi, s_phi = _signed_power(np.cos(phi), a), _signed_power(np.sin(phi), a)
    c_th, s_th = _signed_power(np.cos(theta), b), _signed_power(np.sin(theta), b)
    positions = [(0.0, -ry, 0.0)]  # the bottom pole, then the rings, then the top pole
    for j in range(1, HULL_UP):
        for i in range(HULL_AROUND):
            positions.append((rx * c_phi[j] * c_th[i], ry * s_phi[j], -rz * c_phi[j] * s_th[i]))
    positions.append((0.0, ry, 0.0))
    top = len(positions) - 1

    def ring(j: int, i: int) -> int:
        return 1 + (j - 1) * HULL_AROUND + i % HULL_AROUND

    uvs = [(i / HULL_AROUND, j / HULL_UP) for j in range(HULL_UP + 1)
           for i in range(HULL_AROUND + 1)]

    def uv(j: int, i: int) -> int:
        return j * (HULL_AROUND + 1) + i

    faces = []
    for j in range(HULL_UP):
        for i in range(HULL_AROUND):
            if j == 0:
                faces.append([(0, uv(0, i)), (ring(1, i + 1), uv(1, i + 1)),
                              (ring(1, i), uv(1, i))])
            elif j == HULL_UP - 1:
                faces.append([(ring(j, i), uv(j, i)), (ring(j, i + 1), uv(j, i + 1)),
                              (top, uv(j + 1, i))])
            else:
                faces.append([(ring(j, i), uv(j, i)), (ring(j, i + 1), uv(j, i + 1)),
                              (ring(j + 1, i + 1), uv(j + 1, i + 1)),
                              (ring(j + 1, i), uv(j + 1, i))])
    return np.array(positions), np.array(uvs), faces


def wheel(centre: tuple[float, float, float], p_base: int, t_base: int):
    """A torus about the z axis at `centre`; its uvs run twice around u and once around v."""
    cx, cy, cz = centre
    positions, uvs, faces = [], [], []
    for j in range(WHEEL_TUBE):
        tube = 2 * np.pi * j / WHEEL_TUBE
        for i in range(WHEEL_AROUND):
            around = 2 * np.pi * i / WHEEL_AROUND
            radius = WHEEL_RADIUS + WHEEL_TUBE_RADIUS * np.cos(tube)
            positions.append((cx + radius * np.cos(around), cy + radius * np.sin(around),
                              cz + WHEEL_TUBE_RADIUS * np.sin(tube)))
    for j in range(WHEEL_TUBE + 1):
        for i in range(WHEEL_AROUND + 1):
            uvs.append((2.0 * i / WHEEL_AROUND, 0.01 + 0.23 * j / WHEEL_TUBE))

    def p(j: int, i: int) -> int:
        return p_base + (j % WHEEL_TUBE) * WHEEL_AROUND + i % WHEEL_AROUND

    def t(j: int, i: int) -> int:
        return t_base + j * (WHEEL_AROUND + 1) + i

    for j in range(WHEEL_TUBE):
        for i in range(WHEEL_AROUND):
            faces.append([(p(j, i), t(j, i)), (p(j, i + 1), t(j, i + 1)),
                          (p(j + 1, i + 1), t(j + 1, i + 1)), (p(j + 1, i), t(j + 1, i))])
    return np.array(positions), np.array(uvs), faces


def write_obj(path: Path) -> int:
    positions, uvs, faces = hull()
    all_p, all_t, all_f = [positions], [uvs], list(faces)
    for centre in WHEEL_CENTRES:
        p_base = sum(len(p) for p in all_p)
        t_base = sum(len(t) for t in all_t)
        wheel_p, wheel_t, wheel_f = wheel(centre, p_base, t_base)
        all_p.append(wheel_p)
        all_t.append(wheel_t)
        all_f += wheel_f
    lines = ["# rover: tools/make_textured_scene.py"]
    lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in np.concatenate(all_p)]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in np.concatenate(all_t)]
    lines += ["f " + " ".join(f"{p + 1}/{t + 1}" for p, t in face) for face in all_f]
    path.write_text("\n".join(lines) + "\n")
    return sum(len(face) - 2 for face in all_f)


def _height(col: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Height field in texels: panel seams every 128 texels (2 deep), rivets along them."""
    height = np.zeros(col.shape)
    for coordinate in (col, row):
        distance = np.abs(((coordinate + 64) % 128) - 64)
        height -= 2.0 * np.clip(1.5 - distance, 0.0, 1.0)
    rivet_col, rivet_row = (col % 32) - 16, (row % 128) - 8
    rivet = np.clip(1.0 - (rivet_col ** 2 + rivet_row ** 2) / 9.0, 0.0, 1.0)
    return height + 1.5 * rivet


def maps() -> dict[str, np.ndarray]:
    row, col = np.mgrid[0:TEX, 0:TEX].astype(np.float64)
    # Diffuse: a two-tone camouflage of hard-edged blobs, a stripe band with 2-texel pinstripes,
    # a checker of 8 texels on the wheel band (rows 768-1023 hold v in [0.25, 0.5]).
    blob = (np.sin(col / 37.0) + np.sin(row / 23.0 + np.cos(col / 51.0) * 2.0)
            + np.sin((col + row) / 71.0))
    diffuse = np.where(blob[..., None] > 0.4, (196, 150, 64), (92, 108, 56)).astype(np.float64)
    diffuse[blob < -1.0] = (60, 58, 40)
    band = (row >= 560) & (row < 620)
    diffuse[band] = (200, 30, 30)
    diffuse[band & (col % 6 < 2)] = (240, 230, 220)
    wheel_band = row >= 768
    checker = ((col // 8 + row // 8) % 2 == 0)
    diffuse[wheel_band] = np.where(checker[wheel_band, None], (40, 40, 44), (200, 200, 200))
    height = _height(col, row)
    height[wheel_band] = 1.5 * checker[wheel_band]
    seams = height < -0.5
    diffuse[seams] *= 0.45
    d_col = (np.roll(height, -1, axis=1) - np.roll(height, 1, axis=1)) / 2.0
    d_row = (np.roll(height, -1, axis=0) - np.roll(height, 1, axis=0)) / 2.0
    s = np.stack([-d_col, -d_row, np.ones_like(height)], axis=-1)
    s /= np.linalg.norm(s, axis=-1, keepdims=True)
    normal = (s + 1.0) / 2.0 * 255.0
    # Specular: painted metal bright, the camouflage's dark blobs and the seams dull, rubber.
    specular = np.full((TEX, TEX, 3), 170.0)
    specular[blob < -1.0] = 60.0
    specular[seams] = 20.0
    specular[wheel_band] = 35.0
    # Gloss (red channel): exponent scale, high on the stripe band, low on rubber.
    gloss = np.full((TEX, TEX, 3), 150.0)
    gloss[band] = 255.0
    gloss[wheel_band] = 40.0
    return {kind: np.rint(np.clip(image, 0, 255)).astype(np.uint8)
            for kind, image in (("diffuse", diffuse), ("normal", normal),
                                ("specular", specular), ("gloss", gloss))}


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parent.parent / \
        "scenes" / "textured"
    out.mkdir(parents=True, exist_ok=True)
    triangles = write_obj(out / "rover.obj")
    for kind, image in maps().items():
        Image.fromarray(image).save(out / f"rover_{kind}.png", optimize=True)
    (out / "textured.toml").write_text(SCENE_TOML)
    print(f"wrote {out}: rover.obj ({triangles} triangles), four {TEX}x{TEX} maps, textured.toml")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
