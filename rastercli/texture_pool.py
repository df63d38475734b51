"""The texture pool: every map of every material in one texel array, as the shading kernel reads
it (rastercli.kernels.texture.sample_map; render spec, "Textures" and "Mipmaps").

Materials that share an image (the same array, or another with the same content: a mesh whose
materials all sample one atlas) share its texels in the pool. Mipmap levels are built once per
image content and kept in a small module-level cache, so building a pool again for the same
images (another mode, another renderer of the scene) costs hashing and one copy.
"""

from __future__ import annotations

import collections
import hashlib
from dataclasses import dataclass

import numpy as np

from rastercli.kernels.texture import MAP_HEIGHT, MAP_LEVELS, MAP_OFFSET, MAP_WIDTH, \
    MATERIAL_DTYPE
from rastercli.materials import MAP_KINDS, Material
from rastercli.mipmaps import mipmap_levels

# Mipmap chains of the last few distinct images, by content: as many as the renderer keeps
# decoded images (a 1024² map's chain is 4 MB).
_CHAIN_CACHE_SIZE = 16
_chains: collections.OrderedDict[bytes, np.ndarray] = collections.OrderedDict()


@dataclass(frozen=True)
class TexturePool:
    """texels (T, 3) uint8: every level of every map, read-only. maps (n_materials, K, 4) int64,
    K = len(MAP_KINDS): per material and kind (in MAP_KINDS order) the offset into texels,
    width, height and number of levels; width 0 means "the constant". constants (n_materials,
    K, 3) float64: the constant where width is 0 (0 for kinds not asked for or not given).
    materials (n_materials,) kernels.texture.MATERIAL_DTYPE: per material, how its maps are read:
    emissive_scale and normal_scale as the Material says (1 where that kind is not asked for),
    and metallic_roughness, whether its gloss kind is its Material.metallic_roughness."""

    texels: np.ndarray
    maps: np.ndarray
    constants: np.ndarray
    materials: np.ndarray


def _content_key(image: np.ndarray) -> bytes:
    # SHA-256 runs in hardware on current x86 and ARM CPUs: 2 ms for a 1024² map, blake2b 5.
    digest = hashlib.sha256(np.ascontiguousarray(image).data)
    digest.update(repr(image.shape).encode())
    return digest.digest()


def _mipmap_chain(image: np.ndarray, key: bytes) -> np.ndarray:
    """All levels of the image, concatenated as (T, 3) uint8 rows, from the cache if it has them."""
    if key in _chains:
        _chains.move_to_end(key)
        return _chains[key]
    chain = np.concatenate([level.reshape(-1, 3) for level in mipmap_levels(image)])
    chain.flags.writeable = False
    _chains[key] = chain
    while len(_chains) > _CHAIN_CACHE_SIZE:
        _chains.popitem(last=False)
    return chain


def _checked_image(image: np.ndarray, material: Material, kind: str) -> np.ndarray:
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3 or 0 in image.shape:
        raise ValueError(f"material {material.name!r}: the {kind} map must be an (h, w, 3) uint8 "
                         f"image, got {image.dtype} of shape {image.shape}")
    return image


def build_texture_pool(materials: list[Material], kinds: tuple[str, ...],
                       mipmaps: bool) -> TexturePool:
    """Pack the maps of the given kinds of every material; see TexturePool. With mipmaps,
    every image has all its levels (render spec, "Mipmaps"), else level 0 alone."""
    unknown = [kind for kind in kinds if kind not in MAP_KINDS]
    if unknown:
        raise ValueError(f"unknown map kinds {unknown}: the kinds are {MAP_KINDS}")
    maps = np.zeros((len(materials), len(MAP_KINDS), 4), np.int64)
    constants = np.zeros((len(materials), len(MAP_KINDS), 3))
    keys_by_id: dict[int, bytes] = {}  # the images stay referenced by materials meanwhile
    placed: dict[bytes, np.ndarray] = {}  # content key -> its descriptor row
    chunks: list[np.ndarray] = []
    texel_count = 0
    for m, material in enumerate(materials):
        for kind in kinds:
            k = MAP_KINDS.index(kind)
            value = material.map_of(kind)
            if kind == "gloss" and material.metallic_roughness is not None:
                value = material.metallic_roughness
            if value is None:
                continue
            if not isinstance(value, np.ndarray):
                constants[m, k] = value
                continue
            image = _checked_image(value, material, kind)
            key = keys_by_id.get(id(image))
            if key is None:
                key = keys_by_id[id(image)] = _content_key(image)
            if key not in placed:
                chunk = _mipmap_chain(image, key) if mipmaps else image.reshape(-1, 3)
                height, width = image.shape[:2]
                row = np.zeros(4, np.int64)
                row[MAP_OFFSET] = texel_count
                row[MAP_WIDTH] = width
                row[MAP_HEIGHT] = height
                row[MAP_LEVELS] = max(height, width).bit_length() if mipmaps else 1
                placed[key] = row
                chunks.append(chunk)
                texel_count += len(chunk)
            maps[m, k] = placed[key]
    texels = np.concatenate(chunks) if chunks else np.zeros((0, 3), np.uint8)
    reading = np.zeros(len(materials), MATERIAL_DTYPE)
    for m, material in enumerate(materials):
        reading[m] = (material.emissive_scale if "emissive" in kinds else (1.0, 1.0, 1.0),
                   material.normal_scale if "normal" in kinds else 1.0,
                   material.metallic_roughness is not None and "gloss" in kinds)
    for array in (texels, maps, constants, reading):
        array.flags.writeable = False
    return TexturePool(texels=texels, maps=maps, constants=constants, materials=reading)
