"""glTF 2.0 files (.gltf with its buffers and images, .glb) to a Model (render spec, "glTF 2.0,
STL and PLY, as read").

The container is small enough to read here (a JSON document, and for .glb a 12-byte header and
two chunks); what matters is the accessor decoding (strides, normalized integers, sparse
substitution, quantized attributes), done with numpy views over the buffers. Every primitive is
placed by its node's world matrix, converted to the renderer's left-handed space, and appended to
one Mesh whose triangle_materials index the file's materials (`gltf_materials`).
"""

from __future__ import annotations

import base64
import binascii
import json
import struct
import urllib.parse
from pathlib import Path

import numpy as np

from rastercli.errors import MeshError
from rastercli.gltf_materials import material_of, texture_transform, transform_uvs
from rastercli.materials import Material
from rastercli.mesh import Mesh
from rastercli.model_formats import Model
from rastercli.notices import say_once

_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
               5126: np.float32}
# Normalized integers to [-1, 1] or [0, 1] (glTF 2.0 §3.11: max(c / (2^(b-1) - 1), -1) signed).
_NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0, 5125: 4294967295.0}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# What this reader applies; anything else a file uses is said once (or refused if required).
KNOWN_EXTENSIONS = ("KHR_mesh_quantization", "KHR_texture_transform",
                    "KHR_materials_emissive_strength")
_COMPRESSION = ("KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression")
_MODES = {0: "points", 1: "lines", 2: "line loops", 3: "line strips"}


class _File:
    """The document, its buffers as they are needed, and where to report errors."""

    def __init__(self, document: dict, binary: bytes | None, path: Path, shown: str):
        self.document = document
        self.binary = binary
        self.folder = path.parent
        self.shown = shown
        self.buffers: dict[int, bytes] = {}
        self.files: list[Path] = []
        self.images: dict[int, tuple[np.ndarray, np.ndarray | None]] = {}  # decoded, by image

    def error(self, message: str) -> MeshError:
        return MeshError(self.shown, message)

    def item(self, kind: str, index: object) -> dict:
        items = self.document.get(kind, [])
        if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(items) \
                or not isinstance(items[index], dict):
            raise self.error(f"{kind}[{index}] does not exist ({len(items)} {kind})")
        return items[index]

    def uri_bytes(self, uri: str, what: str) -> bytes:
        """A data: URI's bytes, or a file's beside the .gltf."""
        if uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            try:
                if head.endswith(";base64"):
                    return base64.b64decode(payload, validate=True)
                return urllib.parse.unquote_to_bytes(payload)
            except (binascii.Error, ValueError):
                raise self.error(f"{what}: its data: URI is not valid base64") from None
        path = self.folder / urllib.parse.unquote(uri)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise self.error(f"{what}: cannot read {str(path)!r}: "
                             f"{exc.strerror or exc}") from None
        self.files.append(path)
        return data

    def buffer(self, index: int) -> bytes:
        if index not in self.buffers:
            buffer = self.item("buffers", index)
            if "uri" in buffer:
                data = self.uri_bytes(buffer["uri"], f"buffers[{index}]")
            elif index == 0 and self.binary is not None:
                data = self.binary
            else:
                raise self.error(f"buffers[{index}] has no uri and there is no GLB BIN chunk")
            if len(data) < buffer.get("byteLength", 0):
                raise self.error(f"buffers[{index}] holds {len(data)} bytes, fewer than its "
                                 f"byteLength {buffer['byteLength']}")
            self.buffers[index] = data
        return self.buffers[index]

    def view_bytes(self, index: int) -> tuple[bytes, int, int, int | None]:
        """A bufferView's buffer, its start and length in it, and its byteStride."""
        view = self.item("bufferViews", index)
        data = self.buffer(view.get("buffer"))
        start, length = view.get("byteOffset", 0), view.get("byteLength", 0)
        if start + length > len(data):
            raise self.error(f"bufferViews[{index}] runs past the end of its buffer")
        return data, start, length, view.get("byteStride")


def _elements(gltf: _File, where: str, view: int, offset: int, component: int, width: int,
              count: int) -> np.ndarray:
    """(count, width) raw components of a bufferView from `offset`, respecting its stride."""
    if component not in _COMPONENTS:
        raise gltf.error(f"{where}: componentType {component} is not a glTF component type")
    dtype = np.dtype(_COMPONENTS[component]).newbyteorder("<")
    data, start, length, stride = gltf.view_bytes(view)
    element = dtype.itemsize * width
    stride = stride or element
    if count and offset + stride * (count - 1) + element > length:
        raise gltf.error(f"{where}: {count} elements do not fit in bufferViews[{view}]")
    if not count:
        return np.zeros((0, width), dtype)
    # One record per stride, the element at its start; the last record may end before a stride.
    span = stride * (count - 1) + element
    raw = data[start + offset:start + offset + span] + bytes(stride * count - span)
    record = np.dtype({"names": ["v"], "formats": [(dtype, (width,))], "offsets": [0],
                       "itemsize": stride})
    return np.frombuffer(raw, record, count)["v"].copy()


def accessor(gltf: _File, index: int) -> np.ndarray:
    """An accessor's values as (count, width) float64 (normalized integers scaled, sparse
    values substituted) — or int64 for unnormalized integer accessors (indices)."""
    where = f"accessors[{index}]"
    item = gltf.item("accessors", index)
    component, count = item.get("componentType"), item.get("count", 0)
    width = _WIDTHS.get(item.get("type"))
    if width is None:
        raise gltf.error(f"{where}: type {item.get('type')!r} is not a glTF accessor type")
    if "bufferView" in item:
        values = _elements(gltf, where, item["bufferView"], item.get("byteOffset", 0), component,
                           width, count)
    else:
        values = np.zeros((count, width), _COMPONENTS.get(component, np.float32))
    sparse = item.get("sparse")
    if sparse:
        many = sparse.get("count", 0)
        where_indices = sparse.get("indices", {})
        where_values = sparse.get("values", {})
        rows = _elements(gltf, f"{where}.sparse.indices", where_indices.get("bufferView"),
                         where_indices.get("byteOffset", 0), where_indices.get("componentType"),
                         1, many)[:, 0].astype(np.int64)
        if (rows >= count).any():
            raise gltf.error(f"{where}.sparse: an index is past the accessor's {count} elements")
        replaced = _elements(gltf, f"{where}.sparse.values", where_values.get("bufferView"),
                             where_values.get("byteOffset", 0), component, width, many)
        values = values.copy()
        values[rows] = replaced
    if component == 5126:
        return values.astype(np.float64)
    if item.get("normalized"):
        return np.maximum(values.astype(np.float64) / _NORMALIZE[component], -1.0)
    return values.astype(np.int64)


def _quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _local_matrix(gltf: _File, index: int, node: dict) -> np.ndarray:
    """A node's 4×4 local matrix for column vectors: `matrix` (column-major), else T·R·S."""
    try:
        if "matrix" in node:
            matrix = np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
        else:
            rotation = np.asarray(node.get("rotation", (0, 0, 0, 1)), dtype=np.float64)
            scale = np.asarray(node.get("scale", (1, 1, 1)), dtype=np.float64)
            matrix = np.eye(4)
            matrix[:3, :3] = _quaternion_matrix(*rotation / np.linalg.norm(rotation)) * scale
            matrix[:3, 3] = np.asarray(node.get("translation", (0, 0, 0)), dtype=np.float64)
    except (ValueError, TypeError):
        raise gltf.error(f"nodes[{index}]: matrix, translation, rotation or scale is not a "
                         f"list of 16, 3, 4 and 3 numbers") from None
    if not np.isfinite(matrix).all():
        raise gltf.error(f"nodes[{index}]: its transform is not finite")
    return matrix


def _mesh_instances(gltf: _File) -> list[tuple[int, np.ndarray]]:
    """(mesh index, world matrix) for every node with a mesh in the default scene."""
    document = gltf.document
    scenes = document.get("scenes", [])
    if scenes:
        roots = gltf.item("scenes", document.get("scene", 0)).get("nodes", [])
    else:
        children = {c for node in document.get("nodes", []) for c in node.get("children", [])}
        roots = [i for i in range(len(document.get("nodes", []))) if i not in children]
    instances = []
    stack = [(root, np.eye(4), ()) for root in reversed(roots)]
    while stack:
        index, parent, path = stack.pop()
        if index in path:
            raise gltf.error(f"nodes[{index}] is its own ancestor")
        node = gltf.item("nodes", index)
        world = parent @ _local_matrix(gltf, index, node)
        if "mesh" in node:
            instances.append((node["mesh"], world))
        if "skin" in node or "weights" in node:
            say_once(f"{gltf.shown}: skins and morph targets are drawn in their rest pose")
        stack.extend((child, world, path + (index,))
                     for child in reversed(node.get("children", [])))
    if document.get("animations"):
        say_once(f"{gltf.shown}: animations are not played: the rest pose is drawn")
    return instances


def _triangle_indices(mode: int, indices: np.ndarray) -> np.ndarray:
    """(M, 3) int64 triangles of a mode 4, 5 or 6 primitive, counter-clockwise as in the file."""
    if mode == 4:
        return indices[:len(indices) // 3 * 3].reshape(-1, 3)
    count = max(len(indices) - 2, 0)
    i = np.arange(count)
    if mode == 5:  # strips: every other triangle reversed to keep the winding
        odd = i % 2
        return np.stack([indices[i], indices[i + 1 + odd], indices[i + 2 - odd]], axis=1)
    return np.stack([indices[i + 1], indices[i + 2], np.full(count, indices[0])], axis=1)


def _flat(positions: np.ndarray, triangles: np.ndarray, *attributes: np.ndarray | None):
    """Three vertices per triangle, with the face normal (for primitives without NORMAL)."""
    corners = triangles.reshape(-1)
    p = positions[corners].reshape(-1, 3, 3)
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(face, axis=1, keepdims=True)
    face = np.where(length > 0.0, face / np.where(length > 0.0, length, 1.0), 0.0)
    flat = [positions[corners], np.repeat(face, 3, axis=0)]
    flat += [None if a is None else a[corners] for a in attributes]
    return flat, np.arange(len(corners)).reshape(-1, 3)


def _unit(vectors: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=1, keepdims=True)
    return np.where(length > 1e-12, vectors / np.where(length > 1e-12, length, 1.0), 0.0)


def _check_extensions(gltf: _File) -> None:
    document = gltf.document
    required = document.get("extensionsRequired", [])
    used = set(document.get("extensionsUsed", [])) | set(required)
    for name in _COMPRESSION:
        if name in used:
            raise gltf.error(f"uses {name}, which rastercli does not decode: export the "
                             f"model again without mesh compression")
    refused = [name for name in required if name not in KNOWN_EXTENSIONS]
    if refused:
        raise gltf.error(f"requires the extension{'s' if len(refused) > 1 else ''} "
                         f"{', '.join(refused)}, which rastercli does not read")
    ignored = sorted(used - set(KNOWN_EXTENSIONS))
    if ignored:
        say_once(f"{gltf.shown}: ignored the extension{'s' if len(ignored) > 1 else ''} "
                 f"{', '.join(ignored)}")


def _document(data: bytes, shown: str) -> tuple[dict, bytes | None]:
    """The JSON document and the GLB BIN chunk (None for a .gltf)."""
    binary = None
    if data[:4] == _GLB_MAGIC:
        if len(data) < 20:
            raise MeshError(shown, "a GLB file needs a 12-byte header and a JSON chunk")
        version, length = struct.unpack_from("<II", data, 4)
        if version != 2:
            raise MeshError(shown, f"GLB version {version}: rastercli reads glTF 2.0")
        offset, chunks = 12, []
        while offset + 8 <= min(length, len(data)):
            size, kind = struct.unpack_from("<II", data, offset)
            chunks.append((kind, data[offset + 8:offset + 8 + size]))
            offset += 8 + size + (-size % 4)
        if not chunks or chunks[0][0] != _CHUNK_JSON:
            raise MeshError(shown, "a GLB file's first chunk must be its JSON")
        text = chunks[0][1]
        binary = next((chunk for kind, chunk in chunks[1:] if kind == _CHUNK_BIN), None)
    else:
        text = data
    try:
        document = json.loads(text.decode("utf-8-sig"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MeshError(shown, f"not a glTF file: its JSON cannot be read ({exc})") from None
    if not isinstance(document, dict):
        raise MeshError(shown, "not a glTF file: its JSON is not an object")
    version = str(document.get("asset", {}).get("version", ""))
    if not version.startswith("2."):
        raise MeshError(shown, f"glTF version {version or '(none)'}: rastercli reads glTF 2.0")
    return document, binary


def image_bytes(gltf: _File, index: int) -> tuple[bytes, str]:
    """An image's encoded bytes and a name for it in errors."""
    image = gltf.item("images", index)
    what = f"images[{index}]"
    if "uri" in image:
        return gltf.uri_bytes(image["uri"], what), (image["uri"] if not
                                                    image["uri"].startswith("data:") else what)
    if "bufferView" in image:
        data, start, length, _ = gltf.view_bytes(image["bufferView"])
        return data[start:start + length], what
    raise gltf.error(f"{what} has neither uri nor bufferView")


def parse_gltf(data: bytes, path: Path, shown: str) -> Model:
    """A .gltf's or .glb's bytes to a Model; `path` locates the files a .gltf names. Raises
    MeshError naming the file (and the glTF object) of what cannot be read."""
    document, binary = _document(data, shown)
    gltf = _File(document, binary, path, shown)
    _check_extensions(gltf)
    if document.get("cameras") or any("KHR_lights_punctual" in node.get("extensions", {})
                                       for node in document.get("nodes", [])):
        say_once(f"{shown}: the file's cameras and lights are not used")
    material_count = len(document.get("materials", []))
    arrays: dict[str, list[np.ndarray]] = {k: [] for k in
                                           ("positions", "normals", "uvs", "tangents", "colors",
                                            "triangles", "materials")}
    has_tangents = has_colors = False
    skipped = set()
    base = 0
    for mesh_index, world in _mesh_instances(gltf):
        mesh = gltf.item("meshes", mesh_index)
        linear = world[:3, :3]
        mirrored = np.linalg.det(linear) < 0.0
        normal_matrix = np.linalg.inv(linear).T if abs(np.linalg.det(linear)) > 0 else linear
        for p, primitive in enumerate(mesh.get("primitives", [])):
            where = f"meshes[{mesh_index}].primitives[{p}]"
            mode = primitive.get("mode", 4)
            if mode not in (4, 5, 6):
                skipped.add(_MODES.get(mode, f"mode {mode}"))
                continue
            if any(name in primitive.get("extensions", {}) for name in _COMPRESSION):
                raise gltf.error(f"{where} is compressed: rastercli does not decode it")
            if primitive.get("targets"):
                say_once(f"{shown}: skins and morph targets are drawn in their rest pose")
            attributes = primitive.get("attributes", {})
            if "POSITION" not in attributes:
                raise gltf.error(f"{where} has no POSITION")
            positions = accessor(gltf, attributes["POSITION"])[:, :3].astype(np.float64)
            count = len(positions)
            if "indices" in primitive:
                indices = accessor(gltf, primitive["indices"])[:, 0].astype(np.int64)
                if len(indices) and (indices.min() < 0 or indices.max() >= count):
                    raise gltf.error(f"{where}: an index is past its {count} vertices")
            else:
                indices = np.arange(count, dtype=np.int64)
            triangles = _triangle_indices(mode, indices)
            if not len(triangles):
                continue
            material_index = primitive.get("material")
            if material_index is not None:
                gltf.item("materials", material_index)
            slot = material_count if material_index is None else material_index
            material = document["materials"][material_index] if material_index is not None \
                else {}
            transform = texture_transform(gltf, material, slot)
            uv_set = transform[0]
            uvs = (accessor(gltf, attributes[f"TEXCOORD_{uv_set}"])[:, :2]
                   if f"TEXCOORD_{uv_set}" in attributes else np.zeros((count, 2)))
            uvs = transform_uvs(uvs, transform)
            normals = (accessor(gltf, attributes["NORMAL"])[:, :3]
                       if "NORMAL" in attributes else None)
            tangents = (accessor(gltf, attributes["TANGENT"])[:, :4]
                        if "TANGENT" in attributes else None)
            colors = None
            if "COLOR_0" in attributes:
                colors = accessor(gltf, attributes["COLOR_0"]).astype(np.float64)
                if colors.shape[1] == 3:
                    colors = np.concatenate([colors, np.ones((count, 1))], axis=1)
            for name, values in (("NORMAL", normals), ("TANGENT", tangents),
                                 ("COLOR_0", colors), ("TEXCOORD", uvs)):
                if values is not None and len(values) != count:
                    raise gltf.error(f"{where}: {name} has {len(values)} elements, "
                                     f"POSITION {count}")
            # Into the node's world, then to left-handed: z negated, winding swapped.
            positions = positions @ linear.T + world[:3, 3]
            flip = np.array([1.0, 1.0, -1.0])
            positions = positions * flip
            if mirrored:  # a mirroring node matrix turns the winding around (glTF 2.0 §3.7.4)
                triangles = triangles[:, [0, 2, 1]]
            triangles = triangles[:, [0, 2, 1]]
            if normals is None:
                (positions, normals, uvs, tangents, colors), triangles = _flat(
                    positions, triangles, uvs, tangents, colors)
            else:
                normals = _unit(normals @ normal_matrix.T) * flip
            if tangents is not None:
                w = np.where(tangents[:, 3] < 0.0, -1.0, 1.0) * (-1.0 if mirrored else 1.0)
                tangents = np.concatenate([_unit(tangents[:, :3] @ linear.T) * flip,
                                           w[:, None]], axis=1)
                has_tangents = True
            has_colors |= colors is not None
            arrays["positions"].append(positions)
            arrays["normals"].append(normals)
            arrays["uvs"].append(uvs)
            arrays["tangents"].append(tangents if tangents is not None else
                                      np.full((len(positions), 4), np.nan))
            arrays["colors"].append(colors if colors is not None else
                                    np.ones((len(positions), 4)))
            arrays["triangles"].append(triangles + base)
            arrays["materials"].append(np.full(len(triangles), slot))
            base += len(positions)
    if skipped:
        say_once(f"{shown}: {', '.join(sorted(skipped))} are not drawn (triangles only)")
    if not arrays["triangles"]:
        raise gltf.error("no triangles in the default scene")
    slots = np.concatenate(arrays["materials"])
    used, local = np.unique(slots, return_inverse=True)
    materials: list[Material] = []
    names = []
    for slot in used.tolist():
        material = material_of(gltf, int(slot), image_bytes)
        materials.append(material)
        names.append(material.name)
    tangents = np.concatenate(arrays["tangents"]) if has_tangents else None
    mesh = Mesh(
        positions=np.ascontiguousarray(np.concatenate(arrays["positions"]), dtype=np.float32),
        uvs=np.ascontiguousarray(np.concatenate(arrays["uvs"]), dtype=np.float32),
        normals=np.ascontiguousarray(np.concatenate(arrays["normals"]), dtype=np.float32),
        triangles=np.ascontiguousarray(np.concatenate(arrays["triangles"]), dtype=np.int32),
        source=shown, triangle_materials=np.ascontiguousarray(local, dtype=np.int32),
        material_names=tuple(names), material_lines=tuple(0 for _ in names))
    return Model(mesh, materials=tuple(materials),
                 tangents=None if tangents is None else np.ascontiguousarray(tangents,
                                                                             dtype=np.float32),
                 colors=(np.ascontiguousarray(np.concatenate(arrays["colors"]), dtype=np.float32)
                         if has_colors else None),
                 files=tuple(dict.fromkeys(gltf.files)))

