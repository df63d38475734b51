"""The texture pool: every map of every material in one texel array, as the shading kernel reads
it (rastercli.kernels.texture.sample_map; render spec, "Textures" and "Mipmaps").

The maps of a material that have one size (the usual case: a model's diffuse, normal, specular
and gloss maps painted on one layout) are one block of the pool, interleaved texel by texel:
a fragment reads the same texel of each, and this way those reads share one cache line where
four maps apart would take four. Materials whose maps of one size are the same images (the same
arrays, or others with the same content: a mesh whose materials all sample one atlas) share
their block; an image is one column of a block however many of the material's kinds it serves.
No image is stored twice: one that materials pair with different images (a detail normal map
under many colour maps) is a block of its own, read apart from the others.
Mipmap levels are built once per image content and kept in a small module-level cache, so
building a pool again for the same images (another mode, another renderer of the scene) costs
hashing and one copy.
"""

from __future__ import annotations

import collections
import hashlib
from dataclasses import dataclass

import numpy as np

from rastercli.kernels.texture import MAP_BASE, MAP_COLUMNS, MAP_HEIGHT, MAP_LEVELS, MAP_STRIDE, \
    MAP_WIDTH, MATERIAL_DTYPE
from rastercli.materials import MAP_KINDS, Material
from rastercli.mipmaps import mipmap_levels

# Mipmap chains of the last few distinct images, by content: as many as the renderer keeps
# decoded images (a 1024² map's chain is 4 MB).
_CHAIN_CACHE_SIZE = 16
_chains: collections.OrderedDict[bytes, np.ndarray] = collections.OrderedDict()


@dataclass(frozen=True)
class TexturePool:
    """texels (B,) uint8: every level of every map, a block per material and size, its maps
    interleaved (kernels.texture, "MAP_BASE"). maps (n_materials, K, MAP_COLUMNS) int64, K =
    len(MAP_KINDS): per material and kind (in MAP_KINDS order) the kernel's MAP_* columns: the
    byte of the map's first red, width, height, number of levels and stride; width 0 means "the
    constant". constants (n_materials, K, 3) float64: the constant where width is 0 (0 for kinds
    not asked for or not given). materials (n_materials,) kernels.texture.MATERIAL_DTYPE: per
    material, how its maps are read: emissive_scale and normal_scale as the Material says (1
    where that kind is not asked for), and metallic_roughness, whether its gloss kind is its
    Material.metallic_roughness."""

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


def _blocks(groups: list[list[list[tuple[int, bytes]]]]) -> dict[bytes, tuple[bytes, ...]]:
    """The block of every image (by content key): the distinct images of one material's
    maps of one size, interleaved in the order of their kinds, unless the image is also in
    another such set of another material; then it is a block of its own, so that no image is
    stored twice (an image that a hundred materials pair with their own maps would otherwise be
    a hundred copies)."""
    wanted = [tuple(dict.fromkeys(key for _, key in group))
              for material_groups in groups for group in material_groups]
    sets_of: dict[bytes, set[tuple[bytes, ...]]] = {}
    for block in wanted:
        for key in block:
            sets_of.setdefault(key, set()).add(block)
    blocks: dict[bytes, tuple[bytes, ...]] = {}
    for block in wanted:
        alone = tuple(key for key in block if len(sets_of[key]) == 1)
        for key in block:
            blocks[key] = alone if len(sets_of[key]) == 1 else (key,)
    return blocks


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
    maps = np.zeros((len(materials), len(MAP_KINDS), MAP_COLUMNS), np.int64)
    constants = np.zeros((len(materials), len(MAP_KINDS), 3))
    keys_by_id: dict[int, bytes] = {}  # the images stay referenced by materials meanwhile
    images: dict[bytes, np.ndarray] = {}
    # Per material, its images by size: [(kind index, content key)] for each size.
    groups: list[list[list[tuple[int, bytes]]]] = []
    for m, material in enumerate(materials):
        by_size: dict[tuple[int, int], list[tuple[int, bytes]]] = {}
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
            images[key] = image
            by_size.setdefault(image.shape[:2], []).append((k, key))
        groups.append(list(by_size.values()))
    blocks = _blocks(groups)
    placed: dict[tuple[bytes, ...], int] = {}  # a block's content keys -> its first byte
    chains_of: dict[tuple[bytes, ...], list[np.ndarray]] = {}  # and its images' (T, 3) levels
    byte_count = 0
    for m, material_groups in enumerate(groups):
        for group in material_groups:
            for k, key in group:
                block = blocks[key]
                height, width = images[key].shape[:2]
                levels = max(height, width).bit_length() if mipmaps else 1
                if block not in placed:
                    chains_of[block] = [_mipmap_chain(images[c], c) if mipmaps
                                        else images[c].reshape(-1, 3) for c in block]
                    placed[block] = byte_count
                    byte_count += 3 * len(block) * len(chains_of[block][0])
                maps[m, k, MAP_BASE] = placed[block] + 3 * block.index(key)
                maps[m, k, MAP_WIDTH] = width
                maps[m, k, MAP_HEIGHT] = height
                maps[m, k, MAP_LEVELS] = levels
                maps[m, k, MAP_STRIDE] = 3 * len(block)
    # Each block written in place: the pool is the only copy made of the levels.
    texels = np.empty(byte_count, np.uint8)
    for block, start in placed.items():
        chains = chains_of[block]
        rows = texels[start:start + 3 * len(block) * len(chains[0])].reshape(len(chains[0]), -1)
        for c, chain in enumerate(chains):
            for channel in range(3):  # a byte column numpy copies as one strided run
                rows[:, 3 * c + channel] = chain[:, channel]
    reading = np.zeros(len(materials), MATERIAL_DTYPE)
    for m, material in enumerate(materials):
        reading[m] = (material.emissive_scale if "emissive" in kinds else (1.0, 1.0, 1.0),
                   material.normal_scale if "normal" in kinds else 1.0,
                   material.metallic_roughness is not None and "gloss" in kinds)
    for array in (texels, maps, constants, reading):
        array.flags.writeable = False
    return TexturePool(texels=texels, maps=maps, constants=constants, materials=reading)
