"""Materials: what each part of a mesh is made of, as the shading stage reads it.

A mesh's triangles each name one material (`Mesh.triangle_materials`). A material gives each map
kind an image, a constant or nothing:
  - an image: (h, w, 3) uint8, row 0 at the top, sampled with the scene's filter;
  - a constant: an (r, g, b) tuple of floats, the value every sample of that map would give, in
    the map's own units (a diffuse albedo in [0, 1], a specular colour, a gloss factor that
    multiplies shading.shininess in its first component);
  - None: the material does not give that kind.
The normal map is an image or None (a constant normal map is the unmapped normal).

A kind the mode needs that a material does not give is DEFAULTS' constant: the diffuse albedo
and the specular colour of OpenGL's default material (0.8 grey, no highlight) and a gloss of 1,
so that the exponent is shading.shininess. Without a normal map a material is shaded with its
interpolated normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAP_KINDS = ("diffuse", "normal", "specular", "gloss")

MapValue = np.ndarray | tuple[float, float, float] | None

DEFAULTS: dict[str, tuple[float, float, float]] = {
    "diffuse": (0.8, 0.8, 0.8), "specular": (0.0, 0.0, 0.0), "gloss": (1.0, 1.0, 1.0)}


@dataclass(frozen=True)
class Material:
    """One material's maps; `name` is as the file or the scene calls it."""

    name: str = ""
    diffuse: MapValue = None
    normal: np.ndarray | None = None
    specular: MapValue = None
    gloss: MapValue = None

    def map_of(self, kind: str) -> MapValue:
        return getattr(self, kind)
