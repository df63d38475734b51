"""Numba kernels: @njit functions over contiguous arrays and scalars only.

The stages, in order: vertex.transform_vertices (parallel over vertices), setup.setup_triangles
(serial: clip, cull, snap, edge equations, binning into bands of rows), raster.rasterize (parallel
over bands: coverage and depth, the visible triangle per pixel), shade.shade (parallel over bands:
PixelShading of each visible pixel, MaxToOne, 8-bit rounding).
"""

from rastercli import kernel_cache

# Python runs this before any module of the package, so before any kernel is decorated: every
# cached kernel gets a cache whose faults cost a compile, never a run.
kernel_cache.install()

# Outcode bits of a clip-space vertex (kernels.vertex) and the planes setup clips against.
NEAR = 1  # z < 0
FAR = 2  # z > w: only for trivial rejection; pixels past far are rejected one by one
RIGHT = 4  # x > guard·w
LEFT = 8  # x < -guard·w
TOP = 16  # y > guard·w
BOTTOM = 32  # y < -guard·w
CLIP_PLANES = NEAR | RIGHT | LEFT | TOP | BOTTOM

# Shading modes, an explicit tag per variant.
MODE_OBSERVED_AREA = 0
MODE_DIFFUSE = 1
MODE_SPECULAR = 2
MODE_COMBINED = 3
MODE_DEPTH = 4

CULL_BACK = 0
CULL_FRONT = 1
CULL_NONE = 2

# Map kinds: the index of each kind in materials.MAP_KINDS, as the texture pool's tables use it.
KIND_DIFFUSE = 0
KIND_NORMAL = 1
KIND_SPECULAR = 2
KIND_GLOSS = 3

# Texture filters (render spec, "Textures" and "Mipmaps").
FILTER_NEAREST = 0
FILTER_BILINEAR = 1
FILTER_TRILINEAR = 2


def specialized(kernel, args, literal):
    """The compiled code of `kernel` for `args`, with the arguments named in `literal` as
    compile-time constants (the kernel asks for them with numba.literally), as a
    plain callable for arguments of the same types.

    Calling the dispatcher itself would give the same result, but a dispatcher looks literal
    signatures up through numba's Python compile path, which took 12 ms per call; the compiled
    code is found once (or compiled, or loaded from numba's cache) and called directly.
    """
    import inspect

    import numba
    from numba.core import types

    names = list(inspect.signature(kernel.py_func).parameters)
    signature = tuple(types.literal(value) if name in literal else numba.typeof(value)
                      for name, value in zip(names, args, strict=True))
    return kernel.compile(signature)
