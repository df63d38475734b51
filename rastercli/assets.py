"""The vehicle's files to what the renderer draws: one merged Mesh and its list of Materials.

A vehicle is one model file (`vehicle.mesh`: OBJ, glTF, STL or PLY, by extension) or several
(`[[vehicle.parts]]`, each moved by its offset). Every `usemtl` name of every OBJ part, and every
material a glTF part uses, is one material, in order of part and first use. A material's map of
each kind comes from, in this order: the part's `textures`, the scene's `[vehicle.textures]`, the
glTF material, the .mtl's map, the .mtl's constant (Kd, Ks, and Ns as a gloss of
Ns / shading.shininess), else the default of materials.DEFAULTS. Only the kinds the mode needs are
looked up, and only then are .mtl files and images read; `material_notes` says, in one line,
which defaults a mode takes.

Also here: the scene keys that need the mesh before a frame can be set up (vehicle.pivot =
"center", camera.frame = true) are turned into plain values by `resolve_scene`, and a bare OBJ
becomes a scene of its own (`scene_for_mesh`).
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from rastercli import file_reads
from rastercli.errors import AssetError, MeshError, RastercliError, SceneError
from rastercli.framing import framed_camera
from rastercli.materials import DEFAULTS, MAP_KINDS, Material, MapValue
from rastercli.mesh import Mesh, smooth_normals
from rastercli.model_formats import Model, parse_model
from rastercli.mtl import MtlMaterial, parse_mtl
from rastercli.scene import TEXTURE_KINDS, Camera, Part, Scene, Textures, Vehicle, Vec3
from rastercli.textures import decode_texture
from rastercli.transforms import pivot_in_object

# How a user gives each kind in a .mtl, for the error that lists what is missing.
MTL_STATEMENTS = {"diffuse": "Kd or map_Kd", "normal": "norm or map_Bump",
                  "specular": "Ks or map_Ks", "gloss": "Ns or map_Ns"}


def content_key(*parts: bytes | memoryview) -> bytes:
    """The SHA-256 of the parts, each preceded by its length (never joined: a copy of a big
    mesh's bytes would cost as much memory as the mesh)."""
    digest = hashlib.sha256()  # OpenSSL's: twice as fast as blake2b on x86 with SHA-NI
    for part in parts:
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return digest.digest()


class ContentCache:
    """The last few values built from files, keyed by the files' contents (and, where the
    value holds paths resolved from the file's folder or its name, by that too)."""

    def __init__(self, size: int):
        self._size = size
        self._items: collections.OrderedDict[bytes, object] = collections.OrderedDict()

    def get(self, key: bytes, build: Callable[[], object]):
        """The value under `key` (a content_key), built when missing."""
        if key not in self._items:
            self._items[key] = build()
            while len(self._items) > self._size:
                self._items.popitem(last=False)
        self._items.move_to_end(key)
        return self._items[key]

    def of_file(self, path: Path, name: bytes, build: Callable[[bytes], object]):
        """The value built from the file's bytes (and `name`); the file is not read again
        when this command has read it and the value is here (file_reads). Raises OSError and
        ValueError as reading does."""
        known = file_reads.known_digest(path)
        if known is not None and content_key(name, known) in self._items:
            return self.get(content_key(name, known), lambda: None)
        data, digest = file_reads.read(path)
        return self.get(content_key(name, digest), lambda: build(data))


_MESHES = ContentCache(8)
_LIBRARIES = ContentCache(16)
_IMAGES = ContentCache(32)


def _unreadable(key: str, path: Path, scene: Scene, exc: OSError | ValueError) -> SceneError:
    reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return SceneError(key, f"cannot read {str(path)!r}: {reason}", scene.source)


def _part_key(vehicle: Vehicle, index: int) -> str:
    return f"vehicle.parts[{index}]" if vehicle.parts else "vehicle"


def _with_normals(model: Model, source: str) -> Model:
    """The model with its normals as vehicle.normals asks: "file" keeps them; "smooth" recomputes
    them area-weighted per distinct position (welding any seams the file has); "flat" gives each
    triangle its own three vertices and its face normal (and their tangents and colours)."""
    mesh = model.mesh
    if source == "file":
        return model
    positions = mesh.positions.astype(np.float64)
    if source == "smooth":
        unique, index = np.unique(positions, axis=0, return_inverse=True)
        normals = smooth_normals(positions, mesh.triangles, index.reshape(-1), len(unique))
        return dataclasses.replace(model, mesh=dataclasses.replace(
            mesh, normals=np.ascontiguousarray(normals, dtype=np.float32)))
    corners = mesh.triangles.reshape(-1)
    p0, p1, p2 = (positions[mesh.triangles[:, k]] for k in range(3))
    face = np.cross(p1 - p0, p2 - p0)
    length = np.linalg.norm(face, axis=1, keepdims=True)
    face = np.where(length > 0.0, face / np.where(length > 0.0, length, 1.0), 0.0)
    flat = dataclasses.replace(
        mesh, positions=np.ascontiguousarray(mesh.positions[corners]),
        uvs=np.ascontiguousarray(mesh.uvs[corners]),
        normals=np.ascontiguousarray(np.repeat(face, 3, axis=0), dtype=np.float32),
        triangles=np.arange(len(corners), dtype=np.int32).reshape(-1, 3))
    return dataclasses.replace(
        model, mesh=flat,
        tangents=None if model.tangents is None else np.ascontiguousarray(model.tangents[corners]),
        colors=None if model.colors is None else np.ascontiguousarray(model.colors[corners]))


def _read_model(scene: Scene, index: int, part: Part) -> Model:
    shown = str(part.mesh)
    # The folder is in the key: a .gltf's buffers and images are found beside it.
    name = str(Path(part.mesh).resolve()).encode() + b"\0" + shown.encode()
    try:
        model = _MESHES.of_file(part.mesh, name,
                                lambda data: parse_model(data, part.mesh, shown))
    except (OSError, ValueError) as exc:
        raise _unreadable(f"{_part_key(scene.vehicle, index)}.mesh", part.mesh, scene,
                          exc) from None
    return _with_normals(model, scene.vehicle.normals)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Geometry:
    """The merged mesh of every part, with triangle_materials indexing `slots`: one
    (part index, material name) per material, in order of part and first use; `models` holds
    what each part's file gives beyond its mesh (a glTF file's materials). tangents (N, 4) and
    colors (N, 4) float32 per vertex of the merged mesh, or None when no part's file gives them:
    the files' tangents and handedness (NaN rows where a file gives none) and vertex colours
    (1 where a file gives none)."""

    mesh: Mesh
    slots: list[tuple[int, str]]
    parts: list[Mesh]
    models: list[Model]
    tangents: np.ndarray | None = None
    colors: np.ndarray | None = None


def load_geometry(scene: Scene) -> Geometry:
    """Read every part's model, apply vehicle.normals and each part's offset, and merge them."""
    models = [_read_model(scene, i, part) for i, part in enumerate(scene.vehicle.pieces())]
    meshes = [model.mesh for model in models]
    slots: list[tuple[int, str]] = []
    positions, uvs, normals, triangles, materials = [], [], [], [], []
    vertex_base = 0
    for i, (part, mesh) in enumerate(zip(scene.vehicle.pieces(), meshes)):
        names = mesh.material_names or ("",)
        local = (mesh.triangle_materials if mesh.triangle_materials is not None
                 else np.zeros(mesh.triangle_count, np.int32))
        materials.append(local + len(slots))
        slots.extend((i, name) for name in names)
        offset = np.asarray(part.offset, dtype=np.float64) * (1.0, 1.0, -1.0)  # to left-handed
        positions.append(mesh.positions if not offset.any()
                         else (mesh.positions.astype(np.float64) + offset).astype(np.float32))
        uvs.append(mesh.uvs)
        normals.append(mesh.normals)
        triangles.append(mesh.triangles + vertex_base)
        vertex_base += mesh.vertex_count
    extras = {"tangents": _merged(models, "tangents", np.nan),
              "colors": _merged(models, "colors", 1.0)}
    first = meshes[0]
    if len(meshes) == 1 and not any(scene.vehicle.pieces()[0].offset):
        # One mesh where it stands: its own arrays, as the file gave them.
        return Geometry(dataclasses.replace(
            first, triangle_materials=np.ascontiguousarray(materials[0], dtype=np.int32),
            material_names=tuple(name for _, name in slots)), slots, meshes, models, **extras)
    merged = Mesh(
        positions=np.ascontiguousarray(np.concatenate(positions), dtype=np.float32),
        uvs=np.ascontiguousarray(np.concatenate(uvs), dtype=np.float32),
        normals=np.ascontiguousarray(np.concatenate(normals), dtype=np.float32),
        triangles=np.ascontiguousarray(np.concatenate(triangles), dtype=np.int32),
        source=", ".join(m.source for m in meshes),
        triangle_materials=np.ascontiguousarray(np.concatenate(materials), dtype=np.int32),
        material_names=tuple(name for _, name in slots))
    return Geometry(merged, slots, meshes, models, **extras)


def _merged(models: list[Model], field: str, fill: float) -> np.ndarray | None:
    """A per-vertex (N, 4) array of the models, part after part, `fill` for parts without it."""
    arrays = [getattr(model, field) for model in models]
    if all(a is None for a in arrays):
        return None
    return np.ascontiguousarray(np.concatenate([
        a if a is not None else np.full((model.mesh.vertex_count, 4), fill, np.float32)
        for a, model in zip(arrays, models)]), dtype=np.float32)


def mesh_center(mesh: Mesh) -> np.ndarray:
    """(3,) float64: the centre of the mesh's bounding box, in object space."""
    positions = mesh.positions.astype(np.float64)
    return (positions.min(axis=0) + positions.max(axis=0)) / 2.0


def resolve_scene(scene: Scene) -> Scene:
    """The scene with vehicle.pivot = "center" and camera.frame = true replaced by the point and
    the camera they stand for (read from the mesh); any other scene as it is."""
    vehicle, camera = scene.vehicle, scene.camera
    if vehicle.pivot != "center" and not camera.frame:
        return scene
    mesh = load_geometry(scene).mesh
    if vehicle.pivot == "center":
        x, y, z = (float(v) for v in mesh_center(mesh))
        vehicle = dataclasses.replace(vehicle, pivot=(x, y, -z + 0.0))  # in the file's z
    if camera.frame:
        try:
            camera = framed_camera(camera, vehicle, mesh.positions, pivot_in_object(vehicle),
                                   scene.render.width / scene.render.height)
        except SceneError as exc:
            raise exc.with_file(scene.source) from None
    return dataclasses.replace(scene, vehicle=vehicle, camera=camera)


def _libraries(scene: Scene, index: int, part: Part, mesh: Mesh) -> dict[str, MtlMaterial]:
    """Every material the part's mtllib statements define (a later library does not replace a
    name an earlier one defined)."""
    found: dict[str, MtlMaterial] = {}
    folder = Path(part.mesh).parent
    for text, line in mesh.material_libraries:
        path = folder / text.replace("\\", "/")
        try:
            library = _LIBRARIES.of_file(path, str(path.resolve()).encode(),
                                         lambda data: parse_mtl(data, path))
        except OSError as exc:
            raise MeshError(str(part.mesh), f"mtllib {text!r}: cannot read {str(path)!r}: "
                                            f"{exc.strerror or exc}", line) from None
        for name, material in library.items():  # type: ignore[union-attr]
            found.setdefault(name, material)
    return found


def material_files(scene: Scene) -> list[Path]:
    """Every .mtl file the vehicle's OBJs name and every map those files name, in order of part
    and statement: the files besides the scene's own whose bytes can change a frame. What cannot
    be read is left out here: the Renderer reports it, when and if the mode needs it."""
    return [path for path, _ in _material_files(scene)]


def _material_files(scene: Scene) -> list[tuple[Path, str]]:
    """material_files, each with what names it ("the mtllib of car.obj:1", "a map of
    car.mtl:4")."""
    try:
        geometry = load_geometry(scene)
    except RastercliError:
        return []
    files: list[tuple[Path, str]] = []
    for index, (part, mesh) in enumerate(zip(scene.vehicle.pieces(), geometry.parts)):
        files.extend((path, f"a file {part.mesh} reads") for path in geometry.models[index].files)
        if not mesh.material_libraries:
            continue
        folder = Path(part.mesh).parent
        files.extend((folder / text.replace("\\", "/"), f"the mtllib of {part.mesh}:{line}")
                     for text, line in mesh.material_libraries)
        try:
            libraries = _libraries(scene, index, part, mesh)
        except RastercliError:
            continue
        for material in libraries.values():
            files.extend((material.maps[kind], f"a map of {material.file}:"
                                               f"{material.map_lines[kind]}")
                         for kind in sorted(material.maps))
    return files


def input_files(scene: Scene) -> list[tuple[Path, str]]:
    """Every file a render of the scene may read, each with what it is to the scene: the scene
    file, each part's mesh, each map the scene names, the .mtl files and their maps."""
    files: list[tuple[Path, str]] = []
    if scene.source is not None:
        files.append((Path(scene.source), "the scene"))
    vehicle = scene.vehicle
    for index, part in enumerate(vehicle.pieces()):
        files.append((Path(part.mesh), f"the mesh of {_part_key(vehicle, index)}"
                      if vehicle.parts else "the mesh"))
        files.extend((value, f"the {kind} map ({_part_key(vehicle, index)}.textures.{kind})")
                     for kind, value in part.textures.given().items() if isinstance(value, Path))
    files.extend((value, f"the {kind} map (vehicle.textures.{kind}, or --{kind})")
                 for kind, value in vehicle.textures.given().items() if isinstance(value, Path))
    return files + _material_files(scene)


def _image(value: Path, where: Callable[[str], Exception]) -> np.ndarray:
    try:
        image = _IMAGES.of_file(value, b"", lambda data: decode_texture(data, value))
    except OSError as exc:
        raise where(f"cannot read {str(value)!r}: {exc.strerror or exc}") from None
    except AssetError as exc:
        raise where(str(exc)) from None
    view = image.view()  # type: ignore[union-attr]
    view.flags.writeable = False
    return view


def _is_gray(image: np.ndarray) -> bool:
    return bool((image == image[:, :, :1]).all())


def _gloss_of_exponent(scene: Scene, exponent: float, name: str, where: object) -> Vec3:
    """Ns is the Phong exponent itself; the renderer's exponent is gloss × shininess."""
    shininess = scene.shading.shininess
    if shininess == 0.0:
        if exponent == 0.0:
            return (0.0, 0.0, 0.0)
        raise SceneError("shading.shininess", f"is 0, so the exponent {exponent:g} of material "
                                              f"{name!r} ({where}) cannot be reached",
                         scene.source)
    gloss = exponent / shininess
    return (gloss, gloss, gloss)


def _label(part: Part, name: str, definition: MtlMaterial | None) -> str:
    if definition is not None:
        return f"{name!r} ({definition.file}:{definition.line})"
    if name:
        return f"{name!r} of {part.mesh} (no .mtl defines it)"
    return str(part.mesh)


def load_vehicle(scene: Scene, kinds: tuple[str, ...]) -> tuple[Mesh, list[Material]]:
    """The vehicle's merged mesh (triangle_materials set) and one Material per material slot,
    each with an image or a constant for every kind in `kinds` (materials.DEFAULTS where it
    gives none) and None for the others. A material without a normal map has normal None, even
    when asked for: it is flat.

    Raises MeshError for a bad OBJ or .mtl (file and line); SceneError naming the key or .mtl
    line of an unreadable map.
    """
    geometry = load_geometry(scene)
    vehicle = scene.vehicle
    pieces = vehicle.pieces()
    libraries: dict[int, dict[str, MtlMaterial]] = {}
    result: list[Material] = []
    for slot, (index, name) in enumerate(geometry.slots):
        part, mesh = pieces[index], geometry.parts[index]
        given = {**vehicle.textures.given(), **part.textures.given()}
        embedded = _embedded(geometry, slot)
        if embedded is not None:
            result.append(_embedded_material(scene, index, part, kinds, given, embedded))
            continue
        definition = None
        # (A .mtl gives no emissive map: only the kinds a scene can name are looked up there.)
        if any(kind not in given for kind in kinds if kind in TEXTURE_KINDS) \
                and mesh.material_libraries:
            if index not in libraries:
                libraries[index] = _libraries(scene, index, part, mesh)
            definition = libraries[index].get(name)
            if definition is None and name:
                line = mesh.material_lines[mesh.material_names.index(name)]
                shown = ", ".join(text for text, _ in mesh.material_libraries)
                raise MeshError(str(part.mesh), f"usemtl {name!r}: no such material in {shown}",
                                line)
        values: dict[str, MapValue] = {}
        for kind in kinds:
            values[kind] = _value(scene, index, part, kind, given, definition)
            if values[kind] is None and kind == "diffuse" \
                    and geometry.models[index].colors is not None:
                values[kind] = (1.0, 1.0, 1.0)  # the vertex colours are the albedo
            elif values[kind] is None:  # without a normal map: flat; emissive: none
                values[kind] = DEFAULTS.get(kind)
        result.append(Material(name=name, **values, **_mtl_alpha(definition)))
    return dataclasses.replace(geometry.mesh, tangents=geometry.tangents,
                               colors=geometry.colors), result


def _embedded(geometry: Geometry, slot: int) -> Material | None:
    """The file's own material (glTF) of a material slot, or None (an OBJ's usemtl name)."""
    index = geometry.slots[slot][0]
    materials = geometry.models[index].materials
    if materials is None:
        return None
    first = next(i for i, (part, _) in enumerate(geometry.slots) if part == index)
    return materials[slot - first]


def _embedded_material(scene: Scene, index: int, part: Part, kinds: tuple[str, ...],
                       given: dict[str, Path | Vec3], material: Material) -> Material:
    """A glTF material with the scene's textures in place of its own, and only `kinds` kept.
    Its metallic_roughness stands in the gloss map's place (render spec: the scene's shininess
    does not apply to glTF materials), unless the scene gives a gloss map."""
    values: dict[str, MapValue] = {}
    for kind in MAP_KINDS:
        if kind not in kinds:
            values[kind] = None
        elif kind in given:
            values[kind] = _value(scene, index, part, kind, given, None)
        else:
            values[kind] = material.map_of(kind)
    if "gloss" in given:
        values["metallic_roughness"] = None
    elif "specular" in given and material.metallic_roughness is not None:
        values["metallic_roughness"] = _without_metallic(material.metallic_roughness)
    return dataclasses.replace(material, **values)


def _without_metallic(metallic_roughness: MapValue) -> MapValue:
    """The metallic-roughness with metallic 0: a specular map the scene gives is no mix of the
    base colour, so the vertex colours must not tint it (kernels.shade)."""
    if isinstance(metallic_roughness, np.ndarray):
        plain = metallic_roughness.copy()
        plain[:, :, 2] = 0
        return plain
    return (metallic_roughness[0], metallic_roughness[1], 0.0)  # type: ignore[index]


def _mtl_alpha(definition: MtlMaterial | None) -> dict[str, object]:
    """MTL d < 1 or map_d as the render spec reads them: BLEND with that alpha."""
    if definition is None or (definition.alpha_map is None and
                              (definition.alpha is None or definition.alpha >= 1.0)):
        return {}
    if definition.alpha_map is not None:
        line = definition.map_lines["alpha"]
        image = _image(definition.alpha_map, lambda message: MeshError(definition.file,
                                                                       message, line))
        scale = 1.0 if definition.alpha is None else definition.alpha
        alpha = np.rint(image[:, :, 0] * scale).astype(np.uint8)
        return {"alpha_mode": "BLEND", "alpha": alpha}
    return {"alpha_mode": "BLEND", "alpha": float(definition.alpha)}  # type: ignore[arg-type]


def _value(scene: Scene, index: int, part: Part, kind: str, given: dict[str, Path | Vec3],
           definition: MtlMaterial | None) -> MapValue:
    """One kind of one material: the scene's value, else the .mtl's map, else its constant."""
    if kind in given:
        value = given[kind]
        if not isinstance(value, Path):
            return value
        key = (f"{_part_key(scene.vehicle, index)}.textures.{kind}" if kind in
               part.textures.given() else f"vehicle.textures.{kind}")
        return _image(value, lambda message: SceneError(key, message, scene.source))
    if definition is None:
        return None
    if kind in definition.maps:
        line = definition.map_lines[kind]
        image = _image(definition.maps[kind],
                       lambda message: MeshError(definition.file, message, line))
        if kind == "normal" and _is_gray(image):
            # bump and map_Bump often name a height map, which is no normal map: every texel
            # would tilt the normal the same way.
            raise MeshError(definition.file, f"{definition.maps[kind].name!r} is a gray image, "
                                             f"a height map: rastercli reads tangent-space "
                                             f"normal maps (RGB) only", line)
        return image
    if kind in definition.colours:
        return definition.colours[kind]
    if kind == "gloss" and definition.exponent is not None:
        return _gloss_of_exponent(scene, definition.exponent, definition.name,
                                  f"{definition.file}:{definition.line}")
    return None


def material_kinds(scene: Scene) -> list[tuple[str, set[str]]]:
    """Per material slot, its label and the kinds it would have in any mode (reads the OBJ
    files and .mtl files, no images). A .mtl that cannot be read gives its materials nothing,
    and their labels say why."""
    geometry = load_geometry(scene)
    pieces = scene.vehicle.pieces()
    libraries: dict[int, dict[str, MtlMaterial]] = {}
    unreadable: dict[int, str] = {}
    found = []
    for slot, (index, name) in enumerate(geometry.slots):
        part, mesh = pieces[index], geometry.parts[index]
        embedded = _embedded(geometry, slot)
        if embedded is not None:
            kinds = {"diffuse", "specular", "gloss"} | ({"normal"} if embedded.normal is not None
                                                        else set())
            given = set(scene.vehicle.textures.given()) | set(part.textures.given())
            found.append((f"{name!r} of {part.mesh}", kinds | given))
            continue
        if index not in libraries:
            try:
                libraries[index] = _libraries(scene, index, part, mesh)
            except MeshError as exc:
                libraries[index], unreadable[index] = {}, str(exc)
        definition = libraries[index].get(name)
        kinds = set(scene.vehicle.textures.given()) | set(part.textures.given())
        if definition is not None:
            kinds |= set(definition.maps) | set(definition.colours)
            if definition.exponent is not None:
                kinds.add("gloss")
        if geometry.models[index].colors is not None:
            kinds.add("diffuse")  # the vertex colours
        label = _label(part, name, definition)
        found.append((f"{label} [{unreadable[index]}]" if index in unreadable else label, kinds))
    return found


def material_notes(scene: Scene, kinds: tuple[str, ...]) -> list[str]:
    """One line for the defaults (materials.DEFAULTS) that materials take for the kinds a mode
    reads, and one when the normal map is asked for and some material has none; [] when every
    material gives every kind. Reads the OBJ and .mtl files, no images; raises MeshError for a
    .mtl that cannot be read when `kinds` needs one (as the Renderer would)."""
    if not kinds:
        return []
    geometry = load_geometry(scene)
    for index, (part, mesh) in enumerate(zip(scene.vehicle.pieces(), geometry.parts)):
        _libraries(scene, index, part, mesh)
    found = material_kinds(scene)
    lacking = {kind: [label for label, has in found if kind not in has] for kind in kinds}

    def first(kind: str) -> str:
        more = len(lacking[kind]) - 1
        return lacking[kind][0] + (f" and {more} more" if more else "")

    effects = {"diffuse": "diffuse 0.8", "specular": "specular 0, no highlight",
               "gloss": f"gloss 1, the exponent is shading.shininess "
                        f"({scene.shading.shininess:g})"}
    defaults = [f"no {MTL_STATEMENTS[kind]} in {first(kind)}: {effects[kind]}"
                for kind in kinds if kind in effects and lacking[kind]]
    notes = ["defaults: " + "; ".join(defaults)] if defaults else []
    if "normal" in kinds and lacking["normal"]:
        notes.append(f"shading.normal_map is on, but {first('normal')} has no norm or map_Bump: "
                     f"shaded with its interpolated normals")
    return notes


def scene_for_mesh(path: str | Path,
                   textures: Textures | None = None) -> tuple[Scene, dict[str, str]]:
    """A scene that shows one OBJ as it is: its materials (under `textures`, which the command
    line's map flags give), the default light, the model turning about its centre, the camera
    framing the whole turn from 15° above.

    The mode is the richest every material can give: combined with specular and gloss, else
    diffuse, else observed area; the normal map is on when every material has one. Returns the
    (unresolved) scene and, for "mode" and "normal_map" where the choice leaves something out,
    a line that says why, to tell the user.
    """
    mesh_path = Path(path)
    scene = Scene(camera=Camera(frame=True),
                  vehicle=Vehicle(mesh=mesh_path, position=(0.0, 0.0, 0.0), pivot="center",
                                  textures=textures or Textures()),
                  name=mesh_path.stem)
    kinds = material_kinds(scene)
    lacking = {kind: [label for label, has in kinds if kind not in has] for kind in TEXTURE_KINDS}

    def first(kind: str) -> str:
        more = len(lacking[kind]) - 1
        return lacking[kind][0] + (f" and {more} more" if more else "")

    # STL and PLY have no materials: their maps can only come from the command line.
    plain = mesh_path.suffix.lower() in (".stl", ".ply")
    notes = {}
    if not lacking["diffuse"] and not lacking["specular"] and not lacking["gloss"]:
        mode = "combined"
    elif not lacking["diffuse"]:
        mode = "diffuse"
        short = [k for k in ("specular", "gloss") if lacking[k]]
        notes["mode"] = (
            f"diffuse mode: {first(short[0])} has no {' or '.join(short)} map (--"
            f"{' and --'.join(short)} {'gives one' if len(short) == 1 else 'give them'})" if plain
            else f"diffuse mode: no {' or '.join(MTL_STATEMENTS[k] for k in short)} "
                 f"in {first(short[0])}")
    else:
        mode = "observed-area"
        notes["mode"] = (f"observed-area mode: {first('diffuse')} has no colours (--diffuse "
                         f"gives a map or a colour)" if plain
                         else f"observed-area mode: no Kd or map_Kd in {first('diffuse')}")
    normal_map = not lacking["normal"]
    if not normal_map:
        if plain:
            notes["normal_map"] = (f"normal map off: {first('normal')} has no normal map "
                                   f"(--normal gives one)")
        else:
            how = "normalTexture" if mesh_path.suffix.lower() in (".gltf", ".glb") else \
                "norm or map_Bump"
            notes["normal_map"] = f"normal map off: no {how} in {first('normal')}"
    shading = dataclasses.replace(scene.shading, mode=mode, normal_map=normal_map)
    return dataclasses.replace(scene, shading=shading), notes
