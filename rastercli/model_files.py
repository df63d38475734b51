"""What lies beside a model given on its own, and the scene `init --mesh` writes for it.

A model from another project often comes with its maps beside it, named after it
(`head_diffuse.tga`, `head_nm_tangent.tga`, `head_spec.tga`), or with a .mtl of its name that its
OBJ never names with `mtllib`. rastercli never uses such files unasked: `beside_hints` names them
with the exact flag or line that would.
"""

from __future__ import annotations

import dataclasses
import shlex
from pathlib import Path

from PIL import Image

from rastercli.assets import load_geometry, material_kinds, material_notes, resolve_scene, \
    scene_for_mesh
from rastercli.errors import RastercliError
from rastercli.provenance import has_making_record
from rastercli.scene import TEXTURE_KINDS, Scene, override, scene_to_toml

# Extensions of the images Pillow reads that models ship maps in.
IMAGE_SUFFIXES = (".png", ".tga", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".gif")
# What follows the model's name in a map's name, by kind, most telling first: tinyrenderer's
# `_nm.tga` is an object-space map and `_nm_tangent.tga` the tangent-space one rastercli reads.
MAP_NAME_SUFFIXES = {
    "diffuse": ("diffuse", "diff", "albedo", "basecolor", "base_color", "color", "colour", "kd"),
    "normal": ("nm_tangent", "tangent", "normal", "normals", "nrm", "norm", "nm"),
    "specular": ("spec", "specular", "ks"),
    "gloss": ("gloss", "glossiness", "ns"),
}
_FLAG_ORDER = ("diffuse", "normal", "specular", "gloss")


def maps_beside(mesh_path: Path) -> dict[str, Path]:
    """The image beside the model that each kind's usual name suffix finds, at most one per
    kind; an image named after the model with no known suffix (`tuktuk.png`) counts as its
    diffuse map when nothing else does. Images rastercli rendered, and animations (a map is
    one still image), are left out."""
    folder = mesh_path.parent
    stem = mesh_path.stem.lower()
    try:
        candidates = sorted(p for p in folder.iterdir() if p.is_file()
                            and p.suffix.lower() in IMAGE_SUFFIXES
                            and p.stem.lower().startswith(stem))
    except OSError:
        return {}
    rests = {p: p.stem.lower()[len(stem):].lstrip("_-. ") for p in candidates}
    found: dict[str, Path] = {}
    for kind, suffixes in MAP_NAME_SUFFIXES.items():
        for suffix in suffixes:
            match = next((p for p, rest in rests.items() if rest == suffix
                          and _could_be_a_map(p)), None)
            if match is not None:
                found[kind] = match
                break
    known = {suffix for suffixes in MAP_NAME_SUFFIXES.values() for suffix in suffixes}
    if "diffuse" not in found:
        other = next((p for p, rest in rests.items() if rest not in known
                      and _could_be_a_map(p)), None)
        if other is not None:
            found["diffuse"] = other
    return found


def _could_be_a_map(path: Path) -> bool:
    """Whether an image beside the model could be one of its maps: not a frame rastercli
    rendered (its making record says so), and not an animation, such as the GIF, WebP or APNG
    turntable of the model that rastercli wrote beside it, which records no making."""
    try:
        with Image.open(path) as image:
            if getattr(image, "is_animated", False):
                return False
    except (OSError, SyntaxError, ValueError):
        pass  # not an image Pillow reads: as before, it is named, and reading it will say why
    return not has_making_record(path)


def beside_hints(mesh_path: Path, scene: Scene) -> list[str]:
    """Lines that name, for the kinds some material of the scene made for the model lacks, the
    maps beside the model and the flags that would use them, and a .mtl of the model's name
    that no mtllib line names."""
    hints = []
    try:
        mesh = load_geometry(scene).parts[0]
    except RastercliError:
        return []
    lacking = {kind for _, has in material_kinds(scene) for kind in TEXTURE_KINDS
               if kind not in has}
    library = mesh_path.with_suffix(".mtl")
    if mesh_path.suffix.lower() == ".obj" and not mesh.material_libraries and library.is_file():
        hints.append(f"{library} is beside it, but it has no mtllib line: add "
                     f"`mtllib {library.name}` as its first line to use it")
    found = maps_beside(mesh_path)
    flags = [f"--{kind} {shlex.quote(str(found[kind]))}" for kind in _FLAG_ORDER
             if kind in found and kind in lacking]
    if flags:
        hints.append(f"maps beside it that it does not use; to use them, pass {' '.join(flags)}")
    return hints


def maps_needed_in(scene: Scene, modes: tuple[str, ...]) -> tuple[str, ...]:
    """The map kinds that rendering the scene in these modes reads, each once, in the order a
    Renderer of the first mode that reads it asks for them (pipeline.maps_needed)."""
    from rastercli.pipeline import maps_needed

    needed: list[str] = []
    for mode in modes:
        needed += [kind for kind in maps_needed(override(scene, mode=mode)) if kind not in needed]
    return tuple(needed)


def material_notes_for(scene: Scene, modes: tuple[str, ...]) -> list[str]:
    """assets.material_notes for every kind that rendering the scene in these modes reads; []
    when a file it needs cannot be read, which the Renderer reports, wherever it runs."""
    needed = maps_needed_in(scene, modes)
    try:
        return material_notes(scene, tuple(k for k in TEXTURE_KINDS if k in needed))
    except RastercliError:
        return []


INIT_HEADER = """rastercli scene for {mesh}, written by `rastercli init --mesh`: every key does
what it says when edited. The camera frames the model's whole turn from camera.elevation degrees
above, camera.margin of each half of the frame left free; the fixed camera that this framing
places at this width and height is below it as comments (set frame = false and uncomment them
to pin it). pivot is the
centre of the mesh's bounding box, in the OBJ file's coordinates; shading.mode and normal_map
are the richest that every material of the .mtl can give."""


def init_scene_text(mesh_path: Path, folder: Path) -> str:
    """The scene.toml that `init FOLDER --mesh MODEL` writes: the scene `render MODEL` shows,
    with its pivot pinned, framing on, and the camera that framing places as comments."""
    scene = scene_for_mesh(mesh_path)[0]
    resolved = resolve_scene(scene)
    written = dataclasses.replace(resolved, camera=scene.camera)
    fixed = {key: getattr(resolved.camera, key) for key in ("position", "target", "near", "far")}
    return scene_to_toml(written, folder, INIT_HEADER.format(mesh=mesh_path.name),
                         commented={"camera": fixed})
