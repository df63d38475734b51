"""rastercli: an exact, multi-threaded software rasterizer for TOML scenes, compiled with numba.

    >>> import rastercli
    >>> scene = rastercli.load_scene()          # the embedded default scene
    >>> image = rastercli.Renderer(scene).render(t=0.0)   # (480, 640, 3) uint8
"""

from rastercli.errors import AssetError, MeshError, RastercliError, RenderError, SceneError
from rastercli.pipeline import Frame, Renderer, render
from rastercli.scene import (Camera, Light, RenderSettings, Scene, Shading, Textures, Vehicle,
                             load_scene)

__version__ = "0.1.0"
__all__ = [
    "AssetError", "Camera", "Frame", "Light", "MeshError", "RastercliError", "RenderError",
    "RenderSettings", "Renderer", "Scene", "SceneError", "Shading", "Textures", "Vehicle",
    "load_scene", "render",
]
