"""Write small glTF 2.0 (.gltf, .glb), STL and PLY files, each beside the same model written as
OBJ where OBJ can say it, for the tests of the model readers (render spec, "glTF 2.0, STL and PLY,
as read").

Usage: python scenes/formats/make_formats.py OUTDIR

  hierarchy.glb      two meshes under a node hierarchy (TRS parent, matrix child, a mirroring
                     node), two materials, positions and normals interleaved in one strided
                     buffer view, uint16 indices
  quantized.gltf     KHR_mesh_quantization: int16 positions scaled by the node, normalized int8
                     normals and uint16 uvs, buffer in a data: URI
  sparse.gltf        positions from a sparse accessor over zeros, and one over a buffer view
  strips.gltf        triangle strips (mode 5) and fans (mode 6), no indices, external .bin
  textured.gltf      a base colour texture in an external PNG with KHR_texture_transform, no
                     normals (flat); textured_embedded.glb the same with the image in the BIN chunk
  alpha.gltf         MASK, BLEND, doubleSided and emissive materials (checked by their values:
                     OBJ cannot say them)
  colored.ply, colored.glb  a box with vertex colours (and its OBJ, without them)
  mask.glb           a MASK box with holes in front of an opaque one (and their OBJ)
  double_sided.glb   two open half cylinders, one doubleSided, with a normal texture (and their
                     OBJ)
  normal_mapped.glb  a normal texture with and without TANGENT (and its OBJ, but for the
                     tangents)
  box_binary.stl, box_ascii.stl, box_binary.ply, box_ascii.ply, and l_shape.ply (a concave
                     polygon)
  emissive.glb       an emissive texture with a factor and KHR_materials_emissive_strength (and
                     its OBJ); emissive_black.glb a black box that only emits
  rough.glb          a roughness that varies per texel (and its OBJ)
  normal_scaled.glb  a normal texture with a scale (and its OBJ)
  metal_colored.glb  a partly metallic box with vertex colours (and its OBJ, without them)
Each *.obj beside a file is the same model: world positions, normals and uvs written out, and an
.mtl with Kd for each base colour.
"""

from __future__ import annotations

import base64
import io
import json
import math
import struct
import sys
from pathlib import Path

import numpy as np
from PIL import Image

FLOAT, SHORT, USHORT, BYTE, UBYTE, UINT = 5126, 5122, 5123, 5120, 5121, 5125
_DTYPES = {FLOAT: "<f4", SHORT: "<i2", USHORT: "<u2", BYTE: "i1", UBYTE: "u1", UINT: "<u4"}
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}

# A unit box: 24 vertices (4 per face, so normals and uvs are per face), 12 triangles,
# counter-clockwise from outside (glTF and OBJ are right-handed).
_FACES = [((1, 0, 0), (0, 0, -1)), ((-1, 0, 0), (0, 0, 1)), ((0, 1, 0), (1, 0, 0)),
          ((0, -1, 0), (1, 0, 0)), ((0, 0, 1), (1, 0, 0)), ((0, 0, -1), (-1, 0, 0))]


def box(half=(0.5, 0.5, 0.5), center=(0.0, 0.0, 0.0)):
    """(positions (24, 3), normals (24, 3), uvs (24, 2), triangles (12, 3)) float64 / int64."""
    positions, normals, uvs, triangles = [], [], [], []
    for normal, right in _FACES:
        n, r = np.array(normal, float), np.array(right, float)
        up = np.cross(n, r)
        base = len(positions)
        for u, v in ((0, 0), (1, 0), (1, 1), (0, 1)):
            corner = n + (2 * u - 1) * r + (2 * v - 1) * up
            positions.append(np.asarray(center) + corner * half)
            normals.append(n)
            uvs.append((u, 1 - v))
        triangles += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return (np.array(positions), np.array(normals), np.array(uvs, float),
            np.array(triangles, np.int64))


def png_bytes(pixels: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(np.asarray(pixels, np.uint8)).save(out, "PNG")
    return out.getvalue()


def checker(size: int = 8, seed: int = 3, alpha: bool = False) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (size, size, 4 if alpha else 3), dtype=np.uint8)


class Builder:
    """A glTF document and its one binary buffer, built up accessor by accessor."""

    def __init__(self, extensions: tuple[str, ...] = ()):
        self.doc: dict = {"asset": {"version": "2.0", "generator": "make_formats.py"},
                          "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": [],
                          "materials": [], "accessors": [], "bufferViews": []}
        if extensions:
            self.doc["extensionsUsed"] = list(extensions)
        self.blob = bytearray()

    def _align(self) -> None:
        self.blob += bytes(-len(self.blob) % 4)

    def view(self, data: bytes, stride: int | None = None) -> int:
        self._align()
        view = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if stride:
            view["byteStride"] = stride
        self.blob += data
        self.doc["bufferViews"].append(view)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, values, component: int = FLOAT, normalized: bool = False,
                 view: int | None = None, offset: int = 0, sparse: dict | None = None,
                 count: int | None = None) -> int:
        values = np.asarray(values)
        width = 1 if values.ndim == 1 else values.shape[1]
        item = {"componentType": component, "count": count if count is not None else len(values),
                "type": _TYPES[width]}
        if view is None and values.size:
            view = self.view(values.astype(_DTYPES[component]).tobytes())
        if view is not None:
            item["bufferView"] = view
            if offset:
                item["byteOffset"] = offset
        if normalized:
            item["normalized"] = True
        if component == FLOAT and values.ndim == 2 and values.size:
            item["min"] = values.min(axis=0).tolist()
            item["max"] = values.max(axis=0).tolist()
        if sparse:
            item["sparse"] = sparse
        self.doc["accessors"].append(item)
        return len(self.doc["accessors"]) - 1

    def interleaved(self, columns: list[tuple[np.ndarray, int]], stride: int) -> list[int]:
        """Columns of one count, each (values, component), packed into one strided view (with
        `stride` ≥ their size: the rest is padding); their accessors."""
        count = len(columns[0][0])
        record = np.zeros((count, stride), np.uint8)
        offsets, at = [], 0
        for values, component in columns:
            raw = np.asarray(values).astype(_DTYPES[component])
            size = raw.dtype.itemsize * raw.shape[1]
            record[:, at:at + size] = raw.view(np.uint8).reshape(count, size)
            offsets.append(at)
            at += size + (-size % 4)
        view = self.view(record.tobytes(), stride)
        return [self.accessor(values, component, view=view, offset=o)
                for (values, component), o in zip(columns, offsets)]

    def material(self, **fields) -> int:
        self.doc["materials"].append(fields)
        return len(self.doc["materials"]) - 1

    def image(self, pixels: np.ndarray, how: str, folder: Path, name: str) -> int:
        """An image as a data: URI ("data"), a file beside the .gltf ("file") or in the buffer."""
        data = png_bytes(pixels)
        images = self.doc.setdefault("images", [])
        if how == "data":
            images.append({"uri": "data:image/png;base64," + base64.b64encode(data).decode()})
        elif how == "file":
            (folder / name).write_bytes(data)
            images.append({"uri": name})
        else:
            images.append({"bufferView": self.view(data), "mimeType": "image/png"})
        self.doc.setdefault("textures", []).append({"source": len(images) - 1})
        return len(self.doc["textures"]) - 1

    def mesh(self, primitives: list[dict]) -> int:
        self.doc["meshes"].append({"primitives": primitives})
        return len(self.doc["meshes"]) - 1

    def node(self, parent: int | None = None, **fields) -> int:
        self.doc["nodes"].append(fields)
        index = len(self.doc["nodes"]) - 1
        if parent is None:
            self.doc["scenes"][0]["nodes"].append(index)
        else:
            self.doc["nodes"][parent].setdefault("children", []).append(index)
        return index

    def write(self, path: Path, buffer: str = "glb") -> Path:
        """The file: a .glb with a BIN chunk, or a .gltf with the buffer as a data: URI ("data")
        or a .bin file beside it ("file")."""
        self._align()
        doc = json.loads(json.dumps(self.doc))
        doc = {k: v for k, v in doc.items() if v != []}
        if self.blob:
            doc["buffers"] = [{"byteLength": len(self.blob)}]
            if buffer == "data":
                doc["buffers"][0]["uri"] = ("data:application/octet-stream;base64,"
                                            + base64.b64encode(bytes(self.blob)).decode())
            elif buffer == "file":
                path.with_suffix(".bin").write_bytes(bytes(self.blob))
                doc["buffers"][0]["uri"] = path.with_suffix(".bin").name
        text = json.dumps(doc, indent=1).encode()
        if buffer != "glb":
            path.write_bytes(text)
            return path
        text += b" " * (-len(text) % 4)
        chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
        if self.blob:
            chunks += struct.pack("<II", len(self.blob), 0x004E4942) + bytes(self.blob)
        path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)
        return path


def write_obj(path: Path, parts: list[tuple], materials: dict[str, tuple] | None = None,
              textures: dict[str, str] | None = None) -> Path:
    """parts: (positions, normals or None, uvs or None, triangles, material name) in glTF's
    own (right-handed) world space; OBJ's vt is 1 - v of glTF's uv."""
    lines, base = [], 0
    if materials:
        lines.append(f"mtllib {path.stem}.mtl")
        mtl = []
        for name, kd in materials.items():
            mtl += [f"newmtl {name}", "Kd " + " ".join(repr(float(c)) for c in kd)]
            if textures and name in textures:
                mtl.append(f"map_Kd {textures[name]}")
        path.with_suffix(".mtl").write_text("\n".join(mtl) + "\n")
    for positions, normals, uvs, triangles, name in parts:
        lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(positions, float).tolist()]
        if uvs is not None:
            lines += [f"vt {u!r} {1.0 - v!r}" for u, v in np.asarray(uvs, float).tolist()]
        if normals is not None:
            lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in np.asarray(normals, float).tolist()]
        if name:
            lines.append(f"usemtl {name}")
        for tri in np.asarray(triangles) + 1 + base:
            if uvs is not None and normals is not None:
                corners = [f"{i}/{i}/{i}" for i in tri]
            elif normals is not None:
                corners = [f"{i}//{i}" for i in tri]
            elif uvs is not None:
                corners = [f"{i}/{i}" for i in tri]
            else:
                corners = [str(i) for i in tri]
            lines.append("f " + " ".join(corners))
        base += len(positions)
    path.write_text("\n".join(lines) + "\n")
    return path


def _quaternion(axis, angle) -> list[float]:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return (axis * math.sin(angle / 2)).tolist() + [math.cos(angle / 2)]


def _trs(translation, rotation, scale) -> np.ndarray:
    x, y, z, w = rotation
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * np.asarray(scale, float)
    m[:3, 3] = translation
    return m


def _apply(matrix: np.ndarray, positions, normals):
    p = positions @ matrix[:3, :3].T + matrix[:3, 3]
    n = normals @ np.linalg.inv(matrix[:3, :3])
    return p, n / np.linalg.norm(n, axis=1, keepdims=True)


RED, BLUE = (0.8, 0.2, 0.1), (0.1, 0.3, 0.9)


def write_hierarchy(folder: Path) -> tuple[Path, Path]:
    b = Builder()
    red = b.material(name="red", pbrMetallicRoughness={"baseColorFactor": [*RED, 1.0],
                                                       "metallicFactor": 0.0})
    blue = b.material(name="blue", pbrMetallicRoughness={"baseColorFactor": [*BLUE, 1.0],
                                                         "metallicFactor": 0.0})
    p, n, _, t = box((0.5, 0.3, 0.4))
    position, normal = b.interleaved([(p, FLOAT), (n, FLOAT)], stride=28)
    indices = b.accessor(t.reshape(-1), USHORT)
    primitive = {"attributes": {"POSITION": position, "NORMAL": normal}, "indices": indices}
    red_mesh = b.mesh([dict(primitive, material=red)])
    blue_mesh = b.mesh([dict(primitive, material=blue), dict(primitive, material=red,
                                                             mode=1)])
    parent_trs = ([0.2, 0.1, 0.0], _quaternion((0, 1, 0), 0.5), [1.0, 1.5, 1.0])
    parent = b.node(translation=parent_trs[0], rotation=parent_trs[1], scale=parent_trs[2],
                    mesh=red_mesh)
    child = _trs([1.2, 0.3, -0.2], _quaternion((1, 0, 1), 0.7), [0.5, 0.5, 0.8])
    b.node(parent, matrix=child.T.reshape(-1).tolist(), mesh=blue_mesh)
    b.node(None, translation=[-1.0, -0.4, 0.3], mesh=red_mesh)
    # A mirroring node: its triangles turn round, so outside stays outside.
    mirror = ([0.3, -1.0, 0.5], _quaternion((0, 0, 1), 0.3), [-0.6, 0.6, 0.6])
    b.node(None, translation=mirror[0], rotation=mirror[1], scale=mirror[2], mesh=blue_mesh)
    path = b.write(folder / "hierarchy.glb")
    world_parent = _trs(*parent_trs)
    parts = []
    for matrix, name in ((world_parent, "red"), (world_parent @ child, "blue"),
                         (_trs([-1.0, -0.4, 0.3], [0, 0, 0, 1], [1, 1, 1]), "red"),
                         (_trs(*mirror), "blue")):
        wp, wn = _apply(matrix, p, n)
        turned = t if np.linalg.det(matrix[:3, :3]) > 0 else t[:, ::-1]
        parts.append((wp, wn, None, turned, name))
    return path, write_obj(folder / "hierarchy.obj", parts, {"red": RED, "blue": BLUE})


def write_quantized(folder: Path) -> tuple[Path, Path]:
    b = Builder(("KHR_mesh_quantization",))
    b.doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    p, n, uv, t = box((0.5, 0.25, 0.75))
    step = 1.0 / 1000.0  # positions in thousandths, the node scales them back
    q = np.rint(p / step).astype(np.int64)
    qn = np.rint(n * 127).astype(np.int64)
    quv = np.rint(uv * 65535).astype(np.int64)
    attributes = {"POSITION": b.accessor(q, SHORT), "NORMAL": b.accessor(qn, BYTE, True),
                  "TEXCOORD_0": b.accessor(quv, USHORT, True)}
    red = b.material(name="red", pbrMetallicRoughness={"baseColorFactor": [*RED, 1.0],
                                                       "metallicFactor": 0.0})
    mesh = b.mesh([{"attributes": attributes, "indices": b.accessor(t.reshape(-1), UBYTE),
                    "material": red}])
    b.node(scale=[step] * 3, mesh=mesh)
    path = b.write(folder / "quantized.gltf", "data")
    normals = np.maximum(qn / 127.0, -1.0)
    return path, write_obj(folder / "quantized.obj",
                           [(q * step, normals, quv / 65535.0, t, "red")], {"red": RED})


def write_sparse(folder: Path) -> tuple[Path, Path]:
    b = Builder()
    p, n, _, t = box((0.4, 0.4, 0.4))
    blue = b.material(name="blue", pbrMetallicRoughness={"baseColorFactor": [*BLUE, 1.0],
                                                         "metallicFactor": 0.0})
    rows = np.arange(len(p))
    # All positions from the sparse values over an accessor of zeros (no buffer view).
    everything = {"count": len(p), "indices": {"bufferView": b.view(rows.astype("<u2").tobytes()),
                                               "componentType": USHORT},
                  "values": {"bufferView": b.view(p.astype("<f4").tobytes())}}
    first = b.accessor(np.zeros((0, 3)), count=len(p), sparse=everything)
    # A second box whose buffer has its top face at y = 0; sparse lifts those 4 vertices.
    moved = p + (1.2, 0.0, 0.0)
    flattened = moved.copy()
    top = np.flatnonzero(p[:, 1] > 0.3)
    flattened[top, 1] = 0.0
    lift = {"count": len(top), "indices": {"bufferView": b.view(top.astype("<u4").tobytes()),
                                           "componentType": UINT},
            "values": {"bufferView": b.view(moved[top].astype("<f4").tobytes())}}
    second = b.accessor(flattened, sparse=lift)
    normals = b.accessor(n)
    indices = b.accessor(t.reshape(-1), USHORT)
    mesh = b.mesh([{"attributes": {"POSITION": a, "NORMAL": normals}, "indices": indices,
                    "material": blue} for a in (first, second)])
    b.node(mesh=mesh)
    path = b.write(folder / "sparse.gltf", "data")
    return path, write_obj(folder / "sparse.obj", [(p, n, None, t, "blue"),
                                                    (moved, n, None, t, "blue")],
                           {"blue": BLUE})


def write_strips(folder: Path) -> tuple[Path, Path]:
    """A strip of 6 vertices and a fan of 6, flat (no normals), non-indexed."""
    b = Builder()
    angles = np.linspace(0, math.pi, 5)
    fan = np.concatenate([[[0.0, 0.0, 0.2]], np.stack([np.cos(angles), np.sin(angles),
                                                       0.2 * np.cos(angles)], axis=1)])
    strip = np.array([[x, y, 0.1 * x] for x in (0.0, 0.5, 1.0) for y in (-1.5, -0.8)])
    strip[:, 0] -= 0.5
    red = b.material(name="red", pbrMetallicRoughness={"baseColorFactor": [*RED, 1.0],
                                                       "metallicFactor": 0.0})
    mesh = b.mesh([{"attributes": {"POSITION": b.accessor(strip)}, "mode": 5, "material": red},
                   {"attributes": {"POSITION": b.accessor(fan)}, "mode": 6, "material": red}])
    b.node(mesh=mesh)
    path = b.write(folder / "strips.gltf", "file")
    strip_triangles = [(0, 1, 2), (2, 1, 3), (2, 3, 4), (4, 3, 5)]
    fan_triangles = [(i, i + 1, 0) for i in range(1, 5)]
    # OBJ cannot say "flat": one vertex per corner, and vn the face normal.
    parts = []
    for positions, triangles in ((strip, strip_triangles), (fan, fan_triangles)):
        corners = positions[np.asarray(triangles).reshape(-1)]
        face = np.cross(corners[1::3] - corners[0::3], corners[2::3] - corners[0::3])
        face /= np.linalg.norm(face, axis=1, keepdims=True)
        parts.append((corners, np.repeat(face, 3, axis=0), None,
                      np.arange(len(corners)).reshape(-1, 3), "red"))
    return path, write_obj(folder / "strips.obj", parts, {"red": RED})


TEXTURE_OFFSET, TEXTURE_SCALE = (0.25, 0.5), (2.0, 1.5)


def write_textured(folder: Path, embedded: bool = False) -> tuple[Path, Path]:
    """A box with a base colour texture through KHR_texture_transform, without normals."""
    b = Builder(("KHR_texture_transform",))
    p, _, uv, t = box((0.5, 0.5, 0.5))
    pixels = checker(8)
    texture = b.image(pixels, "buffer" if embedded else "file", folder, "checker.png")
    info = {"index": texture, "extensions": {"KHR_texture_transform": {
        "offset": list(TEXTURE_OFFSET), "scale": list(TEXTURE_SCALE)}}}
    mat = b.material(name="checker", pbrMetallicRoughness={"baseColorTexture": info,
                                                           "metallicFactor": 0.0})
    mesh = b.mesh([{"attributes": {"POSITION": b.accessor(p), "TEXCOORD_0": b.accessor(uv)},
                    "indices": b.accessor(t.reshape(-1), UINT), "material": mat}])
    b.node(rotation=_quaternion((1, 1, 0), 0.6), mesh=mesh)
    name = "textured_embedded" if embedded else "textured"
    path = b.write(folder / f"{name}{'.glb' if embedded else '.gltf'}",
                   "glb" if embedded else "file")
    (folder / "checker_obj.png").write_bytes(png_bytes(pixels))
    matrix = _trs([0, 0, 0], _quaternion((1, 1, 0), 0.6), [1, 1, 1])
    wp = p @ matrix[:3, :3].T
    corners = wp[t.reshape(-1)]
    face = np.cross(corners[1::3] - corners[0::3], corners[2::3] - corners[0::3])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    moved_uv = uv[t.reshape(-1)] * TEXTURE_SCALE + TEXTURE_OFFSET
    return path, write_obj(folder / f"{name}.obj",
                           [(corners, np.repeat(face, 3, axis=0), moved_uv,
                             np.arange(len(corners)).reshape(-1, 3), "checker")],
                           {"checker": (1.0, 1.0, 1.0)}, {"checker": "checker_obj.png"})


def write_alpha(folder: Path) -> Path:
    """Four boxes: MASK (cutoff 0.3) with a texture alpha, BLEND with a factor alpha,
    doubleSided, emissive with KHR_materials_emissive_strength."""
    b = Builder(("KHR_materials_emissive_strength",))
    p, n, uv, t = box((0.3, 0.3, 0.3))
    texture = b.image(checker(4, seed=5, alpha=True), "data", folder, "")
    materials = [
        b.material(name="mask", alphaMode="MASK", alphaCutoff=0.3,
                   pbrMetallicRoughness={"baseColorTexture": {"index": texture},
                                         "metallicFactor": 0.0}),
        b.material(name="blend", alphaMode="BLEND",
                   pbrMetallicRoughness={"baseColorFactor": [0.2, 0.9, 0.2, 0.4]}),
        b.material(name="two sides", doubleSided=True),
        b.material(name="glow", emissiveFactor=[1.0, 0.5, 0.0],
                   extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 3.0}}),
    ]
    attributes = {"POSITION": b.accessor(p), "NORMAL": b.accessor(n),
                  "TEXCOORD_0": b.accessor(uv)}
    indices = b.accessor(t.reshape(-1), USHORT)
    for i, material in enumerate(materials):
        mesh = b.mesh([{"attributes": attributes, "indices": indices, "material": material}])
        b.node(translation=[0.8 * i - 1.2, 0.0, 0.0], mesh=mesh)
    return b.write(folder / "alpha.gltf", "data")


def write_mask(folder: Path) -> Path:
    """A MASK box (cutoff 0.5, the alpha of its base colour texture: an 8 × 8 checker) in front
    of an opaque one, not metallic. Beside it mask.obj, the same boxes (the first with the
    texture's colours, mask_rgb.png), and mask_alpha.png, the texture's alpha."""
    b = Builder()
    p, n, uv, t = box((0.4, 0.4, 0.4))
    pixels = checker(8, seed=6, alpha=True)
    texture = b.image(pixels, "buffer", folder, "")
    holed = b.material(name="holed", alphaMode="MASK", pbrMetallicRoughness={
        "baseColorTexture": {"index": texture}, "metallicFactor": 0.0})
    solid = b.material(name="solid", pbrMetallicRoughness={
        "baseColorFactor": [0.2, 0.5, 0.9, 1.0], "metallicFactor": 0.0})
    attributes = {"POSITION": b.accessor(p), "NORMAL": b.accessor(n),
                  "TEXCOORD_0": b.accessor(uv)}
    indices = b.accessor(t.reshape(-1), USHORT)
    for offset, material in (((0.0, 0.0, 0.0), holed), ((0.3, 0.2, -1.0), solid)):
        b.node(translation=list(offset), mesh=b.mesh([{
            "attributes": attributes, "indices": indices, "material": material}]))
    (folder / "mask_rgb.png").write_bytes(png_bytes(pixels[:, :, :3]))
    (folder / "mask_alpha.png").write_bytes(png_bytes(pixels[:, :, 3]))
    write_obj(folder / "mask.obj", [(p, n, uv, t, "holed"),
                                    (p + (0.3, 0.2, -1.0), n, uv, t, "solid")],
              {"holed": (1.0, 1.0, 1.0), "solid": (0.2, 0.5, 0.9)}, {"holed": "mask_rgb.png"})
    return b.write(folder / "mask.glb")


def write_colored(folder: Path) -> tuple[Path, Path]:
    """A box with a colour per vertex (random bytes, 4 per face), as ASCII PLY (normals and red
    green blue) and as glTF (COLOR_0 as floats); beside them colored.obj, the
    same box without the colours, and VERTEX_COLORS."""
    p, n, uv, t = box((0.5, 0.4, 0.3))
    colors = vertex_colors()
    header = ["ply", "format ascii 1.0", f"element vertex {len(p)}", "property float x",
              "property float y", "property float z", "property float nx", "property float ny",
              "property float nz", "property uchar red", "property uchar green",
              "property uchar blue", f"element face {len(t)}",
              "property list uchar int vertex_indices", "end_header"]
    body = [" ".join([*(repr(float(c)) for c in (*position, *normal)), *map(str, color)])
            for position, normal, color in zip(p.astype(np.float32).tolist(),
                                               n.astype(np.float32).tolist(), colors.tolist())]
    body += ["3 " + " ".join(map(str, tri)) for tri in t]
    ply = folder / "colored.ply"
    ply.write_text("\n".join(header + body) + "\n")
    b = Builder()
    mat = b.material(name="white", pbrMetallicRoughness={"metallicFactor": 0.0})
    b.node(mesh=b.mesh([{"attributes": {
        "POSITION": b.accessor(p), "NORMAL": b.accessor(n),
        "COLOR_0": b.accessor(colors / 255.0)},
        "indices": b.accessor(t.reshape(-1), USHORT), "material": mat}]))
    write_obj(folder / "colored.obj", [(p, n, None, t, "")])
    return ply, b.write(folder / "colored.glb")


def vertex_colors() -> np.ndarray:
    """(24, 3) uint8: the colours of write_colored's vertices, in order."""
    return np.random.default_rng(11).integers(0, 256, (24, 3), dtype=np.uint8)


def sheet(columns: int = 12, rows: int = 4, radius: float = 0.5, height: float = 0.8,
          turn: float = math.pi):
    """An open half cylinder about +y: (positions (V, 3), normals (V, 3) outwards, uvs (V, 2),
    triangles (T, 3)), counter-clockwise seen from outside, as one grid of quads."""
    angles = np.linspace(0.0, turn, columns + 1)
    heights = np.linspace(-height / 2, height / 2, rows + 1)
    a, h = np.meshgrid(angles, heights)
    positions = np.stack([radius * np.cos(a), h, radius * np.sin(a)], axis=-1).reshape(-1, 3)
    normals = np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], axis=-1).reshape(-1, 3)
    uvs = np.stack([a / turn, 1.0 - (h + height / 2) / height], axis=-1).reshape(-1, 2)
    index = np.arange((rows + 1) * (columns + 1)).reshape(rows + 1, columns + 1)
    q0, q1 = index[:-1, :-1].reshape(-1), index[:-1, 1:].reshape(-1)
    q2, q3 = index[1:, 1:].reshape(-1), index[1:, :-1].reshape(-1)
    triangles = np.concatenate([np.stack([q0, q2, q1], 1), np.stack([q0, q3, q2], 1)])
    return positions, normals, uvs, triangles


def write_double_sided(folder: Path) -> Path:
    """Two open half cylinders side by side, the inside of each in view from -z: the left one
    doubleSided, the right one not (its inside is culled); both with a normal texture, no
    TANGENT. Beside it double_sided.obj (the same, one usemtl per sheet) and the normal
    texture turned y-down, double_sided_y_down.png."""
    b = Builder()
    p, n, uv, t = sheet()
    pixels = checker(8, seed=4)
    texture = b.image(pixels, "buffer", folder, "")
    common = {"normalTexture": {"index": texture},
              "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.5}}
    two = b.material(name="two", doubleSided=True, **common)
    one = b.material(name="one", **common)
    attributes = {"POSITION": b.accessor(p), "NORMAL": b.accessor(n),
                  "TEXCOORD_0": b.accessor(uv)}
    indices = b.accessor(t.reshape(-1), USHORT)
    for offset, material in ((-0.6, two), (0.6, one)):
        b.node(translation=[offset, 0.0, 0.0], mesh=b.mesh([{
            "attributes": attributes, "indices": indices, "material": material}]))
    y_down = pixels.copy()
    y_down[:, :, 1] = 255 - y_down[:, :, 1]
    (folder / "double_sided_y_down.png").write_bytes(png_bytes(y_down))
    write_obj(folder / "double_sided.obj",
              [(p + (-0.6, 0.0, 0.0), n, uv, t, "two"), (p + (0.6, 0.0, 0.0), n, uv, t, "one")],
              {"two": (1.0, 1.0, 1.0), "one": (1.0, 1.0, 1.0)})
    return b.write(folder / "double_sided.glb")


def write_normal_mapped(folder: Path) -> Path:
    """Two boxes sharing a normal texture: the first with TANGENT (w = -1 on one face, as a
    mirrored uv layout gives), the second without; roughness 0.5, not metallic. Beside it, the
    same boxes as normal_mapped.obj and the normal texture turned y-down (green 255 - g, the
    render spec's convention) as normal_mapped_y_down.png: all but the tangents, which OBJ
    cannot say (they are GIVEN_TANGENTS)."""
    b = Builder()
    p, n, uv, t = box((0.4, 0.4, 0.4))
    texture = b.image(checker(4, seed=9), "buffer", folder, "")
    mat = b.material(name="bumpy", normalTexture={"index": texture},
                     pbrMetallicRoughness={"metallicFactor": 0.0, "roughnessFactor": 0.5})
    common = {"POSITION": b.accessor(p), "NORMAL": b.accessor(n), "TEXCOORD_0": b.accessor(uv)}
    indices = b.accessor(t.reshape(-1), USHORT)
    mesh = b.mesh([{"attributes": dict(common, TANGENT=b.accessor(given_tangents())),
                    "indices": indices, "material": mat}])
    b.node(mesh=mesh)
    b.node(translation=[1.0, 0, 0],
           mesh=b.mesh([{"attributes": common, "indices": indices, "material": mat}]))
    y_down = checker(4, seed=9)
    y_down[:, :, 1] = 255 - y_down[:, :, 1]
    (folder / "normal_mapped_y_down.png").write_bytes(png_bytes(y_down))
    write_obj(folder / "normal_mapped.obj",
              [(p, n, uv, t, "bumpy"), (p + (1.0, 0.0, 0.0), n, uv, t, "bumpy")],
              {"bumpy": (1.0, 1.0, 1.0)})
    return b.write(folder / "normal_mapped.glb")


def given_tangents() -> np.ndarray:
    """(24, 4): the TANGENT of write_normal_mapped's first box, in glTF's right-handed space:
    each face's uv right direction, w = -1 on face 2."""
    tangents = np.zeros((24, 4))
    for f, (_, right) in enumerate(_FACES):
        tangents[4 * f:4 * f + 4] = (*right, -1.0 if f == 2 else 1.0)
    return tangents


def write_stl_ply(folder: Path) -> dict[str, Path]:
    """A tilted box as binary and ASCII STL and PLY, and as OBJ (flat normals are asked of it by
    the scene, as STL has none)."""
    p, _, _, t = box((0.5, 0.3, 0.4))
    matrix = _trs([0.1, 0.2, 0.3], _quaternion((1, 2, 0), 0.8), [1, 1, 1])
    p = p @ matrix[:3, :3].T + matrix[:3, 3]
    corners = p[t].astype(np.float32)
    paths = {"obj": write_obj(folder / "box.obj", [(p, None, None, t, "")])}
    face = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    records = np.zeros(len(t), np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    records["n"], records["v"] = face, corners
    paths["stl_binary"] = folder / "box_binary.stl"
    paths["stl_binary"].write_bytes(b"solid but binary".ljust(80, b" ")
                                    + struct.pack("<I", len(t)) + records.tobytes())
    lines = ["solid box"]
    for normal, tri in zip(face.tolist(), corners.tolist()):
        lines += [f"  facet normal {normal[0]!r} {normal[1]!r} {normal[2]!r}", "    outer loop"]
        lines += [f"      vertex {x!r} {y!r} {z!r}" for x, y, z in tri]
        lines += ["    endloop", "  endfacet"]
    paths["stl_ascii"] = folder / "box_ascii.stl"
    paths["stl_ascii"].write_text("\n".join(lines + ["endsolid box"]) + "\n")
    # PLY: the box's 8 corners shared, quads as polygons (ear-clipped like OBJ's).
    unique, inverse = np.unique(p.round(9), axis=0, return_inverse=True)
    quads = inverse.reshape(-1)[t.reshape(-1)].reshape(-1, 6)[:, [0, 1, 2, 5]]
    header = ["ply", "format {}", "comment make_formats.py", f"element vertex {len(unique)}",
              "property float x", "property float y", "property float z",
              f"element face {len(quads)}", "property list uchar int vertex_indices",
              "end_header"]
    ascii_body = [" ".join(repr(float(c)) for c in v) for v in unique.astype(np.float32)]
    ascii_body += ["4 " + " ".join(str(i) for i in q) for q in quads]
    paths["ply_ascii"] = folder / "box_ascii.ply"
    paths["ply_ascii"].write_text("\n".join(header).format("ascii 1.0") + "\n"
                                  + "\n".join(ascii_body) + "\n")
    faces = np.zeros(len(quads), np.dtype([("k", "u1"), ("i", ">i4", 4)]))
    faces["k"], faces["i"] = 4, quads
    paths["ply_binary"] = folder / "box_binary.ply"
    paths["ply_binary"].write_bytes(("\n".join(header).format("binary_big_endian 1.0") + "\n")
                                    .encode() + unique.astype(">f4").tobytes() + faces.tobytes())
    return paths


def write_blend(folder: Path) -> Path:
    """Two BLEND boxes in front of an opaque one, not metallic: "glass", alpha 0.5 from its
    baseColorFactor, and behind it "lace", its alpha from its base colour texture (an 8 × 8
    checker), overlapping the glass in part. Beside it blend.obj, the same boxes with MTL
    `d 0.5` and `map_d blend_alpha.png` (the texture's alpha), blend_rgb.png its colours."""
    b = Builder()
    p, n, uv, t = box((0.4, 0.4, 0.4))
    pixels = checker(8, seed=8, alpha=True)
    texture = b.image(pixels, "buffer", folder, "")
    glass = b.material(name="glass", alphaMode="BLEND", pbrMetallicRoughness={
        "baseColorFactor": [0.9, 0.3, 0.2, 0.5], "metallicFactor": 0.0})
    lace = b.material(name="lace", alphaMode="BLEND", pbrMetallicRoughness={
        "baseColorTexture": {"index": texture}, "metallicFactor": 0.0})
    solid = b.material(name="solid", pbrMetallicRoughness={
        "baseColorFactor": [0.2, 0.5, 0.9, 1.0], "metallicFactor": 0.0})
    attributes = {"POSITION": b.accessor(p), "NORMAL": b.accessor(n),
                  "TEXCOORD_0": b.accessor(uv)}
    indices = b.accessor(t.reshape(-1), USHORT)
    placed = (((0.0, 0.0, 0.0), glass, "glass"), ((0.35, 0.25, -0.6), lace, "lace"),
              ((0.1, 0.1, -1.5), solid, "solid"))
    for offset, material, _ in placed:
        b.node(translation=list(offset), mesh=b.mesh([{
            "attributes": attributes, "indices": indices, "material": material}]))
    (folder / "blend_rgb.png").write_bytes(png_bytes(pixels[:, :, :3]))
    (folder / "blend_alpha.png").write_bytes(png_bytes(pixels[:, :, 3]))
    write_obj(folder / "blend.obj", [(p + offset, n, uv, t, name) for offset, _, name in placed],
              {"glass": (0.9, 0.3, 0.2), "lace": (1.0, 1.0, 1.0), "solid": (0.2, 0.5, 0.9)},
              {"lace": "blend_rgb.png"})
    mtl = folder / "blend.mtl"
    mtl.write_text(mtl.read_text().replace("newmtl lace",
                                           "d 0.5\nnewmtl lace\nmap_d blend_alpha.png"))
    return b.write(folder / "blend.glb")


EMISSIVE_FACTOR, EMISSIVE_STRENGTH = (1.0, 0.6, 0.3), 2.5
BLACK_EMISSION = (1.0, 0.6, 0.2, 5.0)  # emissive_black.glb's factor and strength


def write_emissive(folder: Path) -> tuple[Path, Path]:
    """A box with an emissive texture (an 8 × 8 checker) times EMISSIVE_FACTOR and
    EMISSIVE_STRENGTH, its base colour a constant, not metallic, roughness 0.5; beside it
    emissive.obj (Kd the base colour) and the texture as emissive.png. And emissive_black.glb:
    the box black and fully metallic (no diffuse, no specular colour), emitting BLACK_EMISSION's
    factor times its strength, without a texture."""
    p, n, uv, t = box((0.5, 0.4, 0.3))
    pixels = checker(8, seed=12)
    base = (0.3, 0.5, 0.7)
    b = Builder(("KHR_materials_emissive_strength",))
    texture = b.image(pixels, "buffer", folder, "")
    mat = b.material(name="glowing", emissiveTexture={"index": texture},
                     emissiveFactor=list(EMISSIVE_FACTOR),
                     extensions={"KHR_materials_emissive_strength": {
                         "emissiveStrength": EMISSIVE_STRENGTH}},
                     pbrMetallicRoughness={"baseColorFactor": [*base, 1.0],
                                           "metallicFactor": 0.0, "roughnessFactor": 0.5})
    attributes = {"POSITION": b.accessor(p), "NORMAL": b.accessor(n),
                  "TEXCOORD_0": b.accessor(uv)}
    indices = b.accessor(t.reshape(-1), USHORT)
    b.node(mesh=b.mesh([{"attributes": attributes, "indices": indices, "material": mat}]))
    path = b.write(folder / "emissive.glb")
    (folder / "emissive.png").write_bytes(png_bytes(pixels))
    write_obj(folder / "emissive.obj", [(p, n, uv, t, "glowing")], {"glowing": base})
    black = Builder(("KHR_materials_emissive_strength",))
    mat = black.material(name="black", emissiveFactor=list(BLACK_EMISSION[:3]),
                         extensions={"KHR_materials_emissive_strength": {
                             "emissiveStrength": BLACK_EMISSION[3]}},
                         pbrMetallicRoughness={"baseColorFactor": [0.0, 0.0, 0.0, 1.0],
                                               "metallicFactor": 1.0})
    black.node(mesh=black.mesh([{"attributes": {
        "POSITION": black.accessor(p), "NORMAL": black.accessor(n)},
        "indices": black.accessor(t.reshape(-1), USHORT), "material": mat}]))
    return path, black.write(folder / "emissive_black.glb")


ROUGHNESS_LEVELS = (40, 90, 160, 255)  # the green bytes of rough.glb's metallicRoughnessTexture


def write_rough(folder: Path) -> tuple[Path, Path]:
    """A box whose metallicRoughnessTexture (8 × 8) has a green (roughness) of one of
    ROUGHNESS_LEVELS per texel, a blue of 255 (metallic: the specular colour is the base
    colour, no 8-bit rounding of 0.04 in it) and a random red (which glTF leaves to occlusion),
    a constant base colour of whole bytes; beside it rough.obj (Kd the base colour) and the
    texture as rough.png."""
    rng = np.random.default_rng(13)
    pixels = np.zeros((8, 8, 3), np.uint8)
    pixels[:, :, 0] = rng.integers(0, 256, (8, 8))
    pixels[:, :, 1] = rng.choice(ROUGHNESS_LEVELS, (8, 8))
    pixels[:, :, 2] = 255
    p, n, uv, t = box((0.5, 0.4, 0.3))
    base = (0.2, 0.4, 0.8)
    b = Builder()
    texture = b.image(pixels, "buffer", folder, "")
    mat = b.material(name="rough", pbrMetallicRoughness={
        "baseColorFactor": [*base, 1.0], "metallicRoughnessTexture": {"index": texture}})
    b.node(mesh=b.mesh([{"attributes": {
        "POSITION": b.accessor(p), "NORMAL": b.accessor(n), "TEXCOORD_0": b.accessor(uv)},
        "indices": b.accessor(t.reshape(-1), USHORT), "material": mat}]))
    (folder / "rough.png").write_bytes(png_bytes(pixels))
    obj = write_obj(folder / "rough.obj", [(p, n, uv, t, "rough")], {"rough": base})
    return b.write(folder / "rough.glb"), obj


NORMAL_SCALE = 0.4


def write_normal_scaled(folder: Path) -> tuple[Path, Path]:
    """A box with a normal texture (8 × 8, every texel's z > 0.25) of scale NORMAL_SCALE, no
    TANGENT, roughness 0.5, not metallic; beside it normal_scaled.obj and the texture turned
    y-down as normal_scaled_y_down.png."""
    rng = np.random.default_rng(14)
    pixels = rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)
    pixels[:, :, 2] = rng.integers(160, 256, (8, 8))
    p, n, uv, t = box((0.4, 0.4, 0.4))
    b = Builder()
    texture = b.image(pixels, "buffer", folder, "")
    mat = b.material(name="scaled", normalTexture={"index": texture, "scale": NORMAL_SCALE},
                     pbrMetallicRoughness={"metallicFactor": 0.0, "roughnessFactor": 0.5})
    b.node(mesh=b.mesh([{"attributes": {
        "POSITION": b.accessor(p), "NORMAL": b.accessor(n), "TEXCOORD_0": b.accessor(uv)},
        "indices": b.accessor(t.reshape(-1), USHORT), "material": mat}]))
    y_down = pixels.copy()
    y_down[:, :, 1] = 255 - y_down[:, :, 1]
    (folder / "normal_scaled_y_down.png").write_bytes(png_bytes(y_down))
    obj = write_obj(folder / "normal_scaled.obj", [(p, n, uv, t, "scaled")],
                    {"scaled": (1.0, 1.0, 1.0)})
    return b.write(folder / "normal_scaled.glb"), obj


METAL_BASE, METAL_METALLIC, METAL_ROUGHNESS = (0.9, 0.7, 0.5), 0.7, 0.35


def write_metal_colored(folder: Path) -> tuple[Path, Path]:
    """write_colored's box and vertex colours (COLOR_0) with a constant base colour METAL_BASE,
    metallicFactor METAL_METALLIC and roughnessFactor METAL_ROUGHNESS, no textures; beside it
    metal_colored.obj, the same box without the colours."""
    p, n, uv, t = box((0.5, 0.4, 0.3))
    b = Builder()
    mat = b.material(name="metal", pbrMetallicRoughness={
        "baseColorFactor": [*METAL_BASE, 1.0], "metallicFactor": METAL_METALLIC,
        "roughnessFactor": METAL_ROUGHNESS})
    b.node(mesh=b.mesh([{"attributes": {
        "POSITION": b.accessor(p), "NORMAL": b.accessor(n),
        "COLOR_0": b.accessor(vertex_colors() / 255.0)},
        "indices": b.accessor(t.reshape(-1), USHORT), "material": mat}]))
    obj = write_obj(folder / "metal_colored.obj", [(p, n, None, t, "")])
    return b.write(folder / "metal_colored.glb"), obj


def write_all(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    write_hierarchy(folder)
    write_quantized(folder)
    write_sparse(folder)
    write_strips(folder)
    write_textured(folder)
    write_textured(folder, embedded=True)
    write_alpha(folder)
    write_normal_mapped(folder)
    write_double_sided(folder)
    write_mask(folder)
    write_colored(folder)
    write_blend(folder)
    write_stl_ply(folder)
    write_emissive(folder)
    write_rough(folder)
    write_normal_scaled(folder)
    write_metal_colored(folder)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__.split("\n\n")[1])
    write_all(Path(sys.argv[1]))
