"""Sub-pixel precision, the guard band and the band height, with their derivation.

Render spec, "Clipping, culling, coverage": vertices snap to a grid of 1/256 pixel, edge functions
are exact int64, and a sample on an edge belongs to the triangle only when that edge is a top or a
left edge.

Overflow: the guard band keeps every snapped coordinate within ±2^20 pixels = ±2^28 sub-pixel
units (a render is at most 16384 = 2^14 pixels wide). Differences of two coordinates are then below
2^29, each product in an edge function below 2^58, and the edge function (a difference of two
products, or A·x + B·y + C) below 2^60: int64 holds it with room to spare. Triangles reaching past
the guard band are clipped against it in homogeneous space; the new vertices lie ≥ 2^20 - 16384
pixels off screen, so the 1/256-pixel snap of a clip vertex moves an edge by less than 1e-8 pixel
on screen.
"""

SUBPIXEL_BITS = 8
SUBPIXEL_ONE = 1 << SUBPIXEL_BITS
SUBPIXEL_HALF = SUBPIXEL_ONE // 2  # pixel (i, j) is sampled at its centre (i + 0.5, j + 0.5)
GUARD_BAND_PIXELS = 1 << 20

# Rows of pixels per raster band: one band is one unit of parallel work, 16-32 rows measured best
# on a 2-core machine.
BAND_ROWS = 16


def guard_band_ndc(pixels: int) -> float:
    """The |ndc| up to which screen coordinates stay within ±GUARD_BAND_PIXELS on an axis."""
    return 2.0 * GUARD_BAND_PIXELS / pixels - 1.0

# Multisample positions (render spec, "Quality settings beyond the handout"), in 1/16 pixel
# from the pixel centre, y down. They are Direct3D's standard sample patterns
# (D3D11_STANDARD_MULTISAMPLE_PATTERN), which Vulkan's standard sample locations and Mesa's
# llvmpipe use too: the reason for taking
# them is that a render then has the same edge samples as the GPU renders it is compared with,
# and each pattern is a rotated grid (no two samples share a row or a column), so near-vertical
# and near-horizontal edges get k coverage levels. 1/16 pixel is 16 sub-pixel units: every
# position is exact on the sub-pixel grid.
MSAA_POSITIONS_16TH = {
    1: ((0, 0),),
    2: ((4, 4), (-4, -4)),
    4: ((-2, -6), (6, -2), (-6, 2), (2, 6)),
    8: ((1, -3), (-1, 3), (5, 1), (-3, -5), (-5, 5), (-7, -1), (3, 7), (7, -7)),
}
MSAA_POSITION_UNIT = SUBPIXEL_ONE // 16
