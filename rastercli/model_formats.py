"""Model files by extension: OBJ, glTF 2.0 (.gltf, .glb), STL and PLY to one `Model`.

Wherever a model goes (a bare model on the command line, `init --mesh`, vehicle.mesh,
[[vehicle.parts]]), its file's extension picks the reader; any other extension is one error that
lists the supported ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rastercli.errors import MeshError
from rastercli.materials import Material
from rastercli.mesh import Mesh, parse_obj

MODEL_SUFFIXES = (".obj", ".gltf", ".glb", ".stl", ".ply")


@dataclass(frozen=True)
class Model:
    """A mesh and what its file gives beyond the mesh.

    materials: the file's own materials, indexed like mesh.material_names (glTF), or None when
    materials come from .mtl files (OBJ) or not at all (STL, PLY). tangents (N, 4) float32: the
    file's unit tangents and handedness w (±1) per vertex in the renderer's space, or None (the
    render spec's tangents are computed where needed); NaN rows where the file gives none for
    that vertex. colors (N, 4) float32 in [0, 1]: per-vertex
    colours (glTF COLOR_0, PLY red green blue), or None. files: the other files read with it
    (glTF buffers and images).
    """

    mesh: Mesh
    materials: tuple[Material, ...] | None = None
    tangents: np.ndarray | None = None
    colors: np.ndarray | None = None
    files: tuple[Path, ...] = ()


def is_model_file(path: str | Path) -> bool:
    """Whether the path's extension names a model file (rather than a scene)."""
    return Path(path).suffix.lower() in MODEL_SUFFIXES


def unsupported(path: str | Path) -> str:
    """The one-line reason a file is neither a model nor a scene rastercli reads."""
    return (f"{Path(path).suffix or 'a file without an extension'} is not a model rastercli "
            f"reads: models are {', '.join(MODEL_SUFFIXES)}; scenes are .toml")


def parse_model(data: bytes, path: str | Path, shown: str) -> Model:
    """A model file's bytes to a Model by the extension of `path` (whose folder holds the
    files a .gltf names); `shown` names it in errors. Raises MeshError."""
    suffix = Path(path).suffix.lower()
    if suffix == ".obj":
        return Model(parse_obj(data, shown))
    if suffix in (".gltf", ".glb"):
        from rastercli.gltf import parse_gltf

        return parse_gltf(data, Path(path), shown)
    if suffix == ".stl":
        from rastercli.stl import parse_stl

        return Model(parse_stl(data, shown))
    if suffix == ".ply":
        from rastercli.ply import parse_ply

        return parse_ply(data, shown)
    raise MeshError(shown, unsupported(path))
