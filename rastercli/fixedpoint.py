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
