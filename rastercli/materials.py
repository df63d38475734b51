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
interpolated normal; without an emissive map it emits nothing.

A material also carries what the render spec reads from glTF and from MTL `d`/`map_d` beyond the
maps (see `Material`); the Renderer applies all of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAP_KINDS = ("diffuse", "normal", "specular", "gloss", "emissive")

MapValue = np.ndarray | tuple[float, float, float] | None

DEFAULTS: dict[str, tuple[float, float, float]] = {
    "diffuse": (0.8, 0.8, 0.8), "specular": (0.0, 0.0, 0.0), "gloss": (1.0, 1.0, 1.0)}


@dataclass(frozen=True)
class Material:
    """One material's maps; `name` is as the file or the scene calls it.

    Beyond the maps (render spec, "glTF 2.0, STL and PLY, as read"), applied by the Renderer:
      - double_sided: no culling, the normal flipped on back faces;
      - alpha_mode "OPAQUE", "MASK" or "BLEND", with `alpha` (an (h, w) uint8 image, row 0 at the
        top, /255, or a float constant; None: 1) and alpha_cutoff for MASK (BLEND: laid over
        the opaque triangles, kernels.blend);
      - emissive: the glTF emissiveTexture, an (h, w, 3) uint8 image (/255), or the constant
        (1, 1, 1) without one; None: no emission. Times emissive_scale, the (r, g, b)
        emissiveFactor · emissiveStrength, it is added before MaxToOne in combined mode;
      - metallic_roughness: glTF's metallic-roughness in the render spec's terms, roughness in
        the green channel and metallic in the blue (red 0), an (h, w, 3) uint8 image (/255) or
        an (r, g, b) constant; None: not glTF. It takes the gloss map's place: the shader
        filters it like any map and makes the Phong exponent of the filtered roughness at each
        shaded point, so the scene's shininess does not apply. With vertex colours, its metallic
        lets the shader make ks = mix(0.04, base·COLOR_0, metallic) of the specular map
        mix(0.04, base, metallic); a scene's specular map for the material has its metallic 0
        (no tint);
      - normal_scale: the glTF normal texture's scale, which multiplies s.x and s.y.
    """

    name: str = ""
    diffuse: MapValue = None
    normal: np.ndarray | None = None
    specular: MapValue = None
    gloss: MapValue = None
    alpha_mode: str = "OPAQUE"
    alpha: np.ndarray | float | None = None
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    emissive: MapValue = None
    emissive_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    metallic_roughness: MapValue = None
    normal_scale: float = 1.0

    def map_of(self, kind: str) -> MapValue:
        return getattr(self, kind)
