"""Materials: what each part of a mesh is made of, as the shading stage reads it.

A mesh's triangles each name one material (`Mesh.triangle_materials`). A material gives each map
kind an image, a constant or nothing:
  - an image: (h, w, 3) uint8, row 0 at the top, sampled with the scene's filter;
  - a constant: an (r, g, b) tuple of floats, the value every sample of that map would give, in
    the map's own units (a diffuse albedo in [0, 1], a specular colour, a gloss factor that
    multiplies shading.shininess in its first component);
  - None: the material does not give that kind; a mode that needs it is a scene error.
The normal map is an image or None (a constant normal map is the unmapped normal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAP_KINDS = ("diffuse", "normal", "specular", "gloss")

MapValue = np.ndarray | tuple[float, float, float] | None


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
