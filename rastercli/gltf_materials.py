"""glTF metallic-roughness materials in the render spec's terms ("glTF 2.0, STL and PLY, as
read": Materials).

Per texel, base = baseColorFactor · baseColorTexture, metallic = metallicFactor · B and
roughness = roughnessFactor · G of the metallicRoughnessTexture; albedo = (1 - metallic)·base.rgb
and ks = mix(0.04, base.rgb, metallic) are baked into the diffuse and specular maps here (exact
where the factors are 1 and metallic 0 or 1 per texel; otherwise rounded to 8 bits, half a level
at most). The normal map's s.y negation is its green channel replaced by 255 - g, which is exact.
Roughness and metallic are kept as `Material.metallic_roughness`, from which the shader makes the
Phong exponent per texel after filtering (and, with vertex colours, ks = mix(0.04, base·COLOR_0,
metallic) of the baked ks), and the normal texture's scale as `Material.normal_scale`; what the
shading stage cannot apply yet (alpha BLEND) is carried in the Material and said once on stderr
by the caller.
"""

from __future__ import annotations

import io
from typing import Callable

import numpy as np
from PIL import Image

from rastercli.errors import AssetError, MeshError
from rastercli.kernels import DIELECTRIC_KS
from rastercli.materials import Material
from rastercli.notices import say_once
from rastercli.textures import decode_texture

# Texture slots of a material, as the spec lists them.
_TEXTURES = ("baseColorTexture", "metallicRoughnessTexture", "normalTexture", "emissiveTexture",
             "occlusionTexture")

UvTransform = tuple[int, tuple[float, float], float, tuple[float, float]]
_IDENTITY: UvTransform = (0, (0.0, 0.0), 0.0, (1.0, 1.0))


def _texture_infos(material: dict) -> dict[str, dict]:
    pbr = material.get("pbrMetallicRoughness", {})
    infos = {}
    for key in _TEXTURES:
        info = pbr.get(key) if key in pbr else material.get(key)
        if isinstance(info, dict):
            infos[key] = info
    return infos


def _transform_of(info: dict) -> UvTransform:
    extension = info.get("extensions", {}).get("KHR_texture_transform")
    uv_set = int(info.get("texCoord", 0))
    if not extension:
        return (uv_set, (0.0, 0.0), 0.0, (1.0, 1.0))
    offset = tuple(float(v) for v in extension.get("offset", (0.0, 0.0)))
    scale = tuple(float(v) for v in extension.get("scale", (1.0, 1.0)))
    return (int(extension.get("texCoord", uv_set)), offset, float(extension.get("rotation", 0.0)),
            scale)  # type: ignore[return-value]


def texture_transform(gltf, material: dict, slot: int) -> UvTransform:
    """The uv set and KHR_texture_transform (offset, rotation, scale) of the material's
    textures. They share one set of uvs here: where they differ, the base colour texture's is
    used, said once."""
    transforms = {key: _transform_of(info) for key, info in _texture_infos(material).items()
                  if key != "occlusionTexture"}
    if not transforms:
        return _IDENTITY
    chosen = transforms.get("baseColorTexture", next(iter(transforms.values())))
    if any(t != chosen for t in transforms.values()):
        say_once(f"{gltf.shown}: materials[{slot}]: its textures use different uv sets or "
                 f"transforms; all are read with the base colour texture's")
    return chosen


def transform_uvs(uvs: np.ndarray, transform: UvTransform) -> np.ndarray:
    """(N, 2) uvs through KHR_texture_transform: uv' = offset + R(rotation)·(scale·uv), with
    R = [[cos, sin], [-sin, cos]] as the extension defines it."""
    _, (du, dv), rotation, (su, sv) = transform
    if (du, dv, rotation, su, sv) == (0.0, 0.0, 0.0, 1.0, 1.0):
        return uvs
    c, s = np.cos(rotation), np.sin(rotation)
    u, v = uvs[:, 0] * su, uvs[:, 1] * sv
    return np.stack([c * u + s * v + du, -s * u + c * v + dv], axis=1)


def _decode(gltf, texture_index: int, image_bytes: Callable, cache: dict
            ) -> tuple[np.ndarray, np.ndarray | None]:
    """A texture's (h, w, 3) uint8 RGB and (h, w) uint8 alpha (None if it has none)."""
    texture = gltf.item("textures", texture_index)
    source = texture.get("source")
    if source is None:
        in_extension = any(isinstance(e, dict) and "source" in e
                           for e in texture.get("extensions", {}).values())
        raise gltf.error(f"textures[{texture_index}] has no source image rastercli can read"
                         + (" (only one in an extension's format)" if in_extension else ""))
    if source not in cache:
        data, name = image_bytes(gltf, source)
        try:
            rgb = decode_texture(data, name)
        except AssetError as exc:
            raise MeshError(gltf.shown, f"images[{source}]: {exc}") from None
        with Image.open(io.BytesIO(data)) as image:
            has_alpha = "A" in image.getbands() or "transparency" in image.info
            alpha = (np.asarray(image.convert("RGBA"), dtype=np.uint8)[:, :, 3].copy()
                     if has_alpha else None)
        cache[source] = (rgb, alpha)
    return cache[source]


def _nearest(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """The image resampled to height × width by the texel each new texel's centre falls in."""
    rows = ((np.arange(height) + 0.5) * image.shape[0] / height).astype(np.int64)
    columns = ((np.arange(width) + 0.5) * image.shape[1] / width).astype(np.int64)
    return image[rows][:, columns]


def _to_uint8(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.rint(np.clip(values, 0.0, 1.0) * 255.0).astype(np.uint8))


def _image_or_constant(values: np.ndarray) -> np.ndarray | tuple[float, float, float]:
    if values.ndim == 1:
        return (float(values[0]), float(values[1]), float(values[2]))
    return _to_uint8(values)


def material_of(gltf, slot: int, image_bytes: Callable) -> Material:
    """materials[slot] (the glTF default material when slot is past the list) as a Material:
    diffuse and specular baked, normal map with s.y negated, metallic_roughness an image or a
    constant, and the rest carried as the render spec names it."""
    document = gltf.document
    materials = document.get("materials", [])
    material = materials[slot] if slot < len(materials) else {}
    name = material.get("name") or (f"materials[{slot}]" if slot < len(materials)
                                    else "default material")
    if sum(1 for m in materials if m.get("name") == material.get("name")) > 1:
        name = f"{name} (materials[{slot}])"
    pbr = material.get("pbrMetallicRoughness", {})
    cache = gltf.images
    infos = _texture_infos(material)

    factor = np.asarray(pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0)), dtype=np.float64)
    base_rgb: np.ndarray = factor[:3]
    alpha: np.ndarray | float = float(factor[3])
    if "baseColorTexture" in infos:
        rgb, texture_alpha = _decode(gltf, infos["baseColorTexture"]["index"], image_bytes, cache)
        base_rgb = rgb / 255.0 * factor[:3]
        if texture_alpha is not None:
            alpha = texture_alpha / 255.0 * factor[3]
    metallic: np.ndarray = np.asarray(float(pbr.get("metallicFactor", 1.0)))
    roughness: np.ndarray = np.asarray(float(pbr.get("roughnessFactor", 1.0)))
    if "metallicRoughnessTexture" in infos:
        rgb, _ = _decode(gltf, infos["metallicRoughnessTexture"]["index"], image_bytes, cache)
        metallic = metallic * rgb[:, :, 2] / 255.0
        roughness = roughness * rgb[:, :, 1] / 255.0
    if base_rgb.ndim == 3 and metallic.ndim == 2 and base_rgb.shape[:2] != metallic.shape:
        height = max(base_rgb.shape[0], metallic.shape[0])
        width = max(base_rgb.shape[1], metallic.shape[1])
        base_rgb = _nearest(base_rgb, height, width)
        metallic, roughness = _nearest(metallic, height, width), _nearest(roughness, height, width)
    m = metallic[..., None] if metallic.ndim == 2 else metallic
    if base_rgb.ndim == 1 and metallic.ndim == 2:
        base_rgb = np.broadcast_to(base_rgb, metallic.shape + (3,))
    albedo = (1.0 - m) * base_rgb
    ks = DIELECTRIC_KS * (1.0 - m) + m * base_rgb
    if ks.ndim == 1 or (ks.ndim == 3 and (ks == ks[:1, :1]).all()):
        ks = ks.reshape(-1, 3)[0]

    normal = None
    normal_scale = 1.0
    if "normalTexture" in infos:
        rgb, _ = _decode(gltf, infos["normalTexture"]["index"], image_bytes, cache)
        normal = rgb.copy()
        normal[:, :, 1] = 255 - normal[:, :, 1]
        normal_scale = float(infos["normalTexture"].get("scale", 1.0))

    # The texture as stored and factor · strength apart: a strength above 1 would make the
    # 8-bit rounding of a baked product visible.
    emissive_factor = np.asarray(material.get("emissiveFactor", (0.0, 0.0, 0.0)), dtype=float)
    strength = float(material.get("extensions", {}).get("KHR_materials_emissive_strength", {})
                     .get("emissiveStrength", 1.0))
    emissive: np.ndarray | tuple[float, float, float] | None = None
    emissive_scale = (1.0, 1.0, 1.0)
    if (emissive_factor * strength).any():
        emissive = (1.0, 1.0, 1.0)
        if "emissiveTexture" in infos:
            emissive, _ = _decode(gltf, infos["emissiveTexture"]["index"], image_bytes, cache)
        emissive_scale = tuple(float(v) * strength for v in emissive_factor)

    if metallic.ndim:  # as glTF stores them: roughness in green, metallic in blue
        metallic_roughness: np.ndarray | tuple[float, float, float] = _to_uint8(
            np.stack([np.zeros_like(roughness), roughness, metallic], axis=-1))
    else:
        metallic_roughness = (0.0, float(roughness), float(metallic))
    return Material(
        name=name, diffuse=_image_or_constant(albedo), normal=normal,
        specular=_image_or_constant(ks),
        alpha_mode=str(material.get("alphaMode", "OPAQUE")),
        alpha=_to_uint8(alpha) if isinstance(alpha, np.ndarray) else alpha,
        alpha_cutoff=float(material.get("alphaCutoff", 0.5)),
        double_sided=bool(material.get("doubleSided", False)),
        emissive=emissive, emissive_scale=emissive_scale,  # type: ignore[arg-type]
        metallic_roughness=metallic_roughness, normal_scale=normal_scale)
