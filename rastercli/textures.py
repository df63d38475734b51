"""Image files to compact uint8 RGB arrays (render spec, "Textures").

Any mode Pillow reads is converted to RGB; wide integer images are scaled from 16 bits to 8
rather than clipped, by their mode alone (a 16-bit map that happens to hold only values up to 255
is a dark map, not an 8-bit one). Sampling itself is done per pixel by the shading kernel
(`rastercli.kernels.shade`), which reads these arrays with row 0 at the top of the image.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from rastercli.errors import AssetError

# Pillow's wide integer modes, and the value each maps to full scale. Mode I (32-bit) is how
# Pillow reads 16-bit PGM and, in some versions, 16-bit PNG files: 16 bits too; more clips.
_WIDE_MODES = {"I;16": 65535, "I;16B": 65535, "I;16L": 65535, "I;16N": 65535, "I": 65535}


def _to_rgb_uint8(image: Image.Image) -> np.ndarray:
    if image.mode in _WIDE_MODES or image.mode == "F":
        values = np.asarray(image, dtype=np.float64)
        top = 1.0 if image.mode == "F" else _WIDE_MODES[image.mode]
        gray = np.rint(np.clip(values / top, 0.0, 1.0) * 255.0).astype(np.uint8)
        return np.repeat(gray[:, :, None], 3, axis=2)
    return np.asarray(image.convert("RGB"), dtype=np.uint8)


def load_texture(path: str | Path) -> np.ndarray:
    """Read an image as a C-contiguous (height, width, 3) uint8 array.

    Raises AssetError with the reason when the file is missing or Pillow cannot read it.
    """
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise AssetError(f"cannot open {str(path)!r}: no such file") from None
    except OSError as exc:
        raise AssetError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    return decode_texture(data, path)


def decode_texture(data: bytes, path: str | Path) -> np.ndarray:
    """An image file's bytes as load_texture returns them; `path` names it in errors."""
    if not data:
        raise AssetError(f"cannot read {str(path)!r}: the file is empty")
    try:
        with Image.open(io.BytesIO(data)) as image:
            image.load()
            pixels = _to_rgb_uint8(image)
    except UnidentifiedImageError:
        raise AssetError(f"cannot read {str(path)!r}: not an image Pillow can read") from None
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise AssetError(f"cannot read {str(path)!r}: {exc}") from None
    return np.ascontiguousarray(pixels)
