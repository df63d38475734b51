"""rastercli: an exact, numba-parallel software rasterizer for TOML scenes.

    >>> import rastercli
    >>> scene = rastercli.load_scene()          # the embedded default scene
    >>> image = rastercli.Renderer(scene).render(t=0.0)   # (480, 640, 3) uint8
"""

import os

# libgomp (numba's omp threading layer) lets idle workers spin after each parallel region. On a
# shared machine they take the core the frame's serial work needs: with one other busy process on
# 2 cores a 640×480 frame took 61-75 ms spinning and 8-10 ms passive, and the same 5 ms either way
# on a quiet machine. Read when the layer first loads; a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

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
