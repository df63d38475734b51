"""Numba kernels: @njit functions over contiguous arrays and scalars only.

The stages, in order: vertex.transform_vertices (object to clip and world space),
setup.plan_setup, setup_chunks and bin_triangles (clip, cull, snap, edge equations, binning into
bands of rows), raster.rasterize (coverage and depth, the visible triangle per pixel),
shade.setup_attributes and shade.shade (PixelShading of each visible pixel, MaxToOne, 8-bit
rounding). Every kernel is serial and releases the GIL; rastercli.threads runs one per thread:
each takes its own share of the vertices, and claims chunks of triangles and bands of rows
one at a time until none is left (kernels.claim).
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
# Not a plane: w <= 0 or a coordinate not finite, so no projection places the vertex (setup
# checks the corners of a triangle that has one, or that it clips, one by one).
UNPLACEABLE = 64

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
KIND_EMISSIVE = 4
# len(materials.MAP_KINDS), here because the kernel cache is stamped with the files of kernels/
# and fixedpoint.py only (kernel_cache): the kernels take no constant from elsewhere.
KIND_COUNT = 5

# glTF's specular colour of a dielectric, ks = mix(DIELECTRIC_KS, base, metallic) (render spec,
# "glTF 2.0, STL and PLY, as read"): baked by the reader, undone for the vertex colour by the
# shader.
DIELECTRIC_KS = 0.04

# Texture filters (render spec, "Textures", "Mipmaps" and "Anisotropic").
FILTER_NEAREST = 0
FILTER_BILINEAR = 1
FILTER_TRILINEAR = 2
FILTER_ANISOTROPIC = 3

# Specular anti-aliasing (render spec, "Specular anti-aliasing").
SPECULAR_AA_NONE = 0
SPECULAR_AA_TOKSVIG = 1



def helper(function=None, **options):
    """@njit for a function only other kernels call, cached: numba compiles it without the
    Python and C wrappers that a call from Python needs (calling one from Python is not
    possible), which were most of a small helper's machine code and compile time."""
    from numba import njit

    settings = dict(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True, **options)
    return njit(**settings) if function is None else njit(function, **settings)
