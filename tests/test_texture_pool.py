"""The texture pool and its sampler: layout, sharing, mipmap levels and every filter, exactly."""

import math

import numpy as np
import pytest
from numba import njit

from rastercli.kernels import (FILTER_ANISOTROPIC, FILTER_BILINEAR, FILTER_NEAREST,
                               FILTER_TRILINEAR, KIND_COUNT, KIND_DIFFUSE, KIND_EMISSIVE,
                               KIND_GLOSS, KIND_NORMAL, KIND_SPECULAR)
from rastercli.kernels.texture import MAP_BASE, MAP_COLUMNS, MAP_STRIDE, Textures, \
    sample_filtered, sample_map, sample_nearest
from rastercli.materials import MAP_KINDS, Material
from rastercli.mipmaps import mipmap_levels, next_level
from rastercli.texture_pool import build_texture_pool

RNG = np.random.default_rng(8)
FILTERS = (FILTER_NEAREST, FILTER_BILINEAR, FILTER_TRILINEAR, FILTER_ANISOTROPIC)


def random_image(height, width):
    return RNG.integers(0, 256, (height, width, 3), dtype=np.uint8)


# Not cached: numba's cache does not see changes in the functions a cached one inlines, and this
# must always test the sampler as it is now.
@njit
def sample_all(textures, material, kind, u, v, filter_mode, derivatives, max_anisotropy,
               lod_bias):
    """sample_map at every (u[i], v[i]) with derivatives[i] = (du_dx, dv_dx, du_dy, dv_dy)."""
    out = np.empty((u.shape[0], 3))
    for i in range(u.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = sample_map(
            textures, material, kind, u[i], v[i], filter_mode,
            derivatives[i, 0], derivatives[i, 1], derivatives[i, 2], derivatives[i, 3],
            max_anisotropy, lod_bias)
    return out


def sample(pool, material, kind, u, v, filter_mode, derivatives=(0.0, 0.0, 0.0, 0.0),
           max_anisotropy=16, lod_bias=0.0):
    u = np.atleast_1d(np.asarray(u, dtype=np.float64))
    v = np.broadcast_to(np.asarray(v, dtype=np.float64), u.shape).copy()
    derivatives = np.broadcast_to(np.asarray(derivatives, dtype=np.float64), (len(u), 4)).copy()
    return sample_all(textures_of(pool), material, kind, u, v, filter_mode, derivatives,
                      max_anisotropy, lod_bias)


def textures_of(pool):
    return Textures(**{name: getattr(pool, name) for name in Textures._fields})


# The sampling formulas of the shader before the pool, in numpy: nearest and bilinear must give
# exactly these bits.
def reference_wrap(index, size):
    with np.errstate(invalid="ignore"):
        wrapped = np.where(np.isfinite(index), np.remainder(index, size), 0.0)
    result = np.where(np.isfinite(wrapped), wrapped, 0.0).astype(np.int64)
    return np.where((0 <= result) & (result < size), result, 0)


def reference_texel(texture, u, v, bilinear):
    h, w = texture.shape[:2]
    with np.errstate(invalid="ignore", over="ignore"):
        if not bilinear:
            col = reference_wrap(np.floor(u * w), w)
            row = reference_wrap(np.floor(v * h), h)
            return texture[row, col] / 255.0
        x = u * w - 0.5
        y = v * h - 0.5
        x_floor = np.floor(x)
        y_floor = np.floor(y)
        fx = (x - x_floor)[:, None]
        fy = (y - y_floor)[:, None]
        c0 = reference_wrap(x_floor, w)
        c1 = (c0 + 1) % w
        r0 = reference_wrap(y_floor, h)
        r1 = (r0 + 1) % h
        w00 = (1.0 - fx) * (1.0 - fy)
        w01 = fx * (1.0 - fy)
        w10 = (1.0 - fx) * fy
        w11 = fx * fy
        return (w00 * texture[r0, c0] + w01 * texture[r0, c1] + w10 * texture[r1, c0]
                + w11 * texture[r1, c1]) / 255.0


def assert_same_bits(actual, expected):
    """Equal bit for bit (-0.0 is not 0.0), NaN where the other is NaN."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape
    np.testing.assert_array_equal(np.isnan(actual), np.isnan(expected))
    finite = ~np.isnan(expected)
    np.testing.assert_array_equal(actual[finite].view(np.uint64), expected[finite].view(np.uint64))


# --- Layout -----------------------------------------------------------------------------------

def test_the_kernels_kinds_are_the_materials():
    assert len(MAP_KINDS) == KIND_COUNT
    assert [MAP_KINDS.index(kind) for kind in ("diffuse", "normal", "specular", "gloss",
                                               "emissive")] == [
        KIND_DIFFUSE, KIND_NORMAL, KIND_SPECULAR, KIND_GLOSS, KIND_EMISSIVE]


def texels_of(pool, material, kind, count):
    """The first `count` texels (count, 3) of a map, at the bytes the kernel reads them from:
    texel t's channel c at MAP_BASE + t · MAP_STRIDE + c."""
    base, stride = pool.maps[material, kind, MAP_BASE], pool.maps[material, kind, MAP_STRIDE]
    return pool.texels[base + stride * np.arange(count)[:, None] + np.arange(3)]


def test_descriptors_point_at_each_map_and_its_levels():
    diffuse, gloss = random_image(2, 4), random_image(3, 5)
    materials = [Material("a", diffuse=diffuse, specular=(0.25, 0.5, 0.75), gloss=gloss),
                 Material("b", diffuse=(0.1, 0.2, 0.3), normal=gloss)]
    pool = build_texture_pool(materials, ("diffuse", "specular", "gloss"), mipmaps=True)
    assert pool.texels.dtype == np.uint8 and pool.texels.shape == (3 * (8 + 2 + 1 + 15 + 2 + 1),)
    kinds = len(MAP_KINDS)
    assert pool.maps.dtype == np.int64 and pool.maps.shape == (2, kinds, MAP_COLUMNS)
    assert pool.constants.dtype == np.float64 and pool.constants.shape == (2, kinds, 3)
    assert not (pool.texels.flags.writeable or pool.maps.flags.writeable
                or pool.constants.flags.writeable)
    # (base byte, width, height, levels, stride): two sizes, two blocks of one map each; the
    # normal kind was not asked for.
    np.testing.assert_array_equal(pool.maps, [
        [[0, 4, 2, 3, 3], [0] * 5, [0] * 5, [33, 5, 3, 3, 3], [0] * 5],
        [[0] * 5] * 5,
    ])
    np.testing.assert_array_equal(pool.constants[0, KIND_SPECULAR], (0.25, 0.5, 0.75))
    np.testing.assert_array_equal(pool.constants[1, KIND_DIFFUSE], (0.1, 0.2, 0.3))
    assert np.count_nonzero(pool.constants) == 6
    for image, kind in ((diffuse, KIND_DIFFUSE), (gloss, KIND_GLOSS)):
        chain = np.concatenate([level.reshape(-1, 3) for level in mipmap_levels(image)])
        np.testing.assert_array_equal(texels_of(pool, 0, kind, len(chain)), chain)


def test_a_materials_maps_of_one_size_are_interleaved_texel_by_texel():
    """The texels a fragment reads of each map lie side by side, one image a column however
    many kinds it serves; a map of another size is a block of its own."""
    diffuse, normal, specular, glow = (random_image(4, 8) for _ in range(4))
    small = random_image(2, 2)
    material = Material("m", diffuse=diffuse, normal=normal, specular=specular, gloss=diffuse,
                        emissive=small)
    pool = build_texture_pool([material, Material("n", diffuse=glow)], MAP_KINDS, mipmaps=True)
    chain = 32 + 8 + 2 + 1
    np.testing.assert_array_equal(pool.maps[0], [
        [0, 8, 4, 4, 9], [3, 8, 4, 4, 9], [6, 8, 4, 4, 9], [0, 8, 4, 4, 9],
        [9 * chain, 2, 2, 2, 3]])
    np.testing.assert_array_equal(pool.maps[1, KIND_DIFFUSE], [9 * chain + 3 * 5, 8, 4, 4, 3])
    assert len(pool.texels) == 9 * chain + 3 * 5 + 3 * chain
    for image, material, kind in ((diffuse, 0, KIND_DIFFUSE), (normal, 0, KIND_NORMAL),
                                  (specular, 0, KIND_SPECULAR), (diffuse, 0, KIND_GLOSS),
                                  (small, 0, KIND_EMISSIVE), (glow, 1, KIND_DIFFUSE)):
        levels = np.concatenate([level.reshape(-1, 3) for level in mipmap_levels(image)])
        np.testing.assert_array_equal(texels_of(pool, material, kind, len(levels)), levels)
    # Texel 0 of each of the three images, then texel 1 of each.
    np.testing.assert_array_equal(pool.texels[:18].reshape(2, 3, 3), np.stack(
        [diffuse.reshape(-1, 3)[:2], normal.reshape(-1, 3)[:2], specular.reshape(-1, 3)[:2]],
        axis=1))


def test_without_mipmaps_a_map_is_its_level_zero():
    image = random_image(3, 5)
    pool = build_texture_pool([Material(normal=image)], MAP_KINDS, mipmaps=False)
    np.testing.assert_array_equal(pool.maps[0, KIND_NORMAL], (0, 5, 3, 1, 3))
    np.testing.assert_array_equal(pool.texels, image.reshape(-1))


def test_a_material_without_images_gives_an_empty_pool():
    pool = build_texture_pool([Material(diffuse=(1.0, 0.5, 0.0))], MAP_KINDS, mipmaps=True)
    assert pool.texels.shape == (0,)
    assert sample(pool, 0, KIND_DIFFUSE, 0.3, 0.3, FILTER_TRILINEAR).tolist() == [[1.0, 0.5, 0.0]]


def test_images_with_the_same_content_share_their_texels():
    """Images of the same content are stored once: materials whose maps of one size are the
    same images share their block, and an image paired with different images in different
    materials is a block of its own."""
    atlas, other = random_image(4, 4), random_image(4, 4)
    materials = ([Material(f"part{i}", diffuse=atlas, gloss=atlas) for i in range(30)]
                 + [Material("copy", diffuse=atlas.copy(), specular=other),
                    Material("view", diffuse=np.asfortranarray(atlas))])
    pool = build_texture_pool(materials, MAP_KINDS, mipmaps=True)
    chain = 16 + 4 + 1
    assert len(pool.texels) == 2 * 3 * chain
    assert (pool.maps[:30, KIND_DIFFUSE] == (0, 4, 4, 3, 3)).all()
    assert (pool.maps[:30, KIND_GLOSS] == (0, 4, 4, 3, 3)).all()
    assert (pool.maps[30:, KIND_DIFFUSE] == (0, 4, 4, 3, 3)).all()
    np.testing.assert_array_equal(pool.maps[30, KIND_SPECULAR], (3 * chain, 4, 4, 3, 3))


def test_a_map_many_materials_pair_differently_is_stored_once():
    detail = random_image(4, 4)
    colours = [random_image(4, 4) for _ in range(20)]
    materials = [Material(f"m{i}", diffuse=colour, normal=detail) for i, colour in
                 enumerate(colours)] + [Material("both", diffuse=colours[0], normal=detail),
                                        Material("pair", diffuse=colours[1], specular=colours[2])]
    pool = build_texture_pool(materials, MAP_KINDS, mipmaps=False)
    assert len(pool.texels) == 21 * 16 * 3  # each image once
    assert (pool.maps[:, KIND_NORMAL, MAP_STRIDE][:21] == 3).all()
    assert len(set(pool.maps[:21, KIND_NORMAL, MAP_BASE])) == 1
    for material, kind, image in [(0, KIND_DIFFUSE, colours[0]), (20, KIND_DIFFUSE, colours[0]),
                                  (5, KIND_NORMAL, detail), (21, KIND_SPECULAR, colours[2])]:
        np.testing.assert_array_equal(texels_of(pool, material, kind, 16), image.reshape(-1, 3))
    # Two materials with the same pair share one interleaved block.
    pair = build_texture_pool([Material("a", diffuse=colours[0], normal=detail),
                               Material("b", diffuse=colours[0].copy(), normal=detail)],
                              MAP_KINDS, mipmaps=False)
    assert len(pair.texels) == 2 * 16 * 3
    np.testing.assert_array_equal(pair.maps[0], pair.maps[1])
    assert pair.maps[0, KIND_NORMAL, MAP_STRIDE] == 6


def test_same_bytes_in_another_shape_are_another_image():
    image = random_image(2, 8)
    pool = build_texture_pool([Material(diffuse=image), Material(diffuse=image.reshape(8, 2, 3))],
                              ("diffuse",), mipmaps=False)
    np.testing.assert_array_equal(pool.maps[:, KIND_DIFFUSE], [[0, 8, 2, 1, 3], [48, 2, 8, 1, 3]])


def test_a_gltf_metallic_roughness_stands_in_the_gloss_maps_place():
    """Its image is the material's gloss kind, flagged (the shader makes the exponent of its
    green); without gloss asked for, neither."""
    packed, gloss = random_image(2, 2), random_image(2, 2)
    materials = [Material("gltf", gloss=gloss, metallic_roughness=packed),
                 Material("obj", gloss=gloss)]
    pool = build_texture_pool(materials, ("gloss",), mipmaps=False)
    assert pool.materials["metallic_roughness"].tolist() == [True, False]
    np.testing.assert_array_equal(texels_of(pool, 0, KIND_GLOSS, 4), packed.reshape(-1, 3))
    np.testing.assert_array_equal(texels_of(pool, 1, KIND_GLOSS, 4), gloss.reshape(-1, 3))
    unread = build_texture_pool(materials, ("diffuse",), mipmaps=False)
    assert unread.materials["metallic_roughness"].tolist() == [False, False]
    assert len(unread.texels) == 0


def test_the_emissive_and_normal_scales_come_with_their_kinds():
    materials = [Material(emissive=(1.0, 1.0, 1.0), emissive_scale=(2.0, 0.5, 0.0),
                          normal=random_image(2, 2), normal_scale=0.25), Material()]
    pool = build_texture_pool(materials, MAP_KINDS, mipmaps=False)
    np.testing.assert_array_equal(pool.materials["emissive_scale"],
                                  [(2.0, 0.5, 0.0), (1.0, 1.0, 1.0)])
    assert pool.materials["normal_scale"].tolist() == [0.25, 1.0]
    np.testing.assert_array_equal(pool.constants[0, KIND_EMISSIVE], (1.0, 1.0, 1.0))
    unread = build_texture_pool(materials, ("diffuse",), mipmaps=False)
    np.testing.assert_array_equal(unread.materials["emissive_scale"], np.ones((2, 3)))
    assert unread.materials["normal_scale"].tolist() == [1.0, 1.0]


def test_a_map_that_is_not_an_rgb_byte_image_is_refused():
    with pytest.raises(ValueError, match="material 'paint': the gloss map must be an"):
        build_texture_pool([Material("paint", gloss=np.zeros((2, 2, 4), np.uint8))], MAP_KINDS,
                           mipmaps=False)
    with pytest.raises(ValueError, match="unknown map kinds"):
        build_texture_pool([], ("albedo",), mipmaps=False)


@pytest.mark.parametrize("filter_mode", FILTERS)
def test_constants_come_back_exactly(filter_mode):
    constant = (0.1, 1.0 / 3.0, 2.5)
    pool = build_texture_pool([Material(diffuse=random_image(2, 2), gloss=constant)], MAP_KINDS,
                              mipmaps=True)
    u = np.array([0.3, np.nan, np.inf, -1e300])
    result = sample(pool, 0, KIND_GLOSS, u, u, filter_mode, (np.inf, 1.0, 0.0, 0.0))
    assert_same_bits(result, np.tile(constant, (4, 1)))
    assert (sample(pool, 0, KIND_SPECULAR, u, u, filter_mode) == 0.0).all()


# --- Nearest and bilinear: the shader's formulas, bit for bit ----------------------------------

ADVERSARIAL = np.array([0.0, -0.0, 1.0, -1.0, 0.5, 1.0 - 2.0 ** -53, -2.0 ** -60, -1e-300,
                        2.0 ** -1074, 2.0 ** 52, 2.0 ** 60, -2.0 ** 60, 2.0 ** 62, 2.0 ** 63,
                        3e38, -1e300, 1.7e308, np.inf, -np.inf, np.nan, 0.25, 0.125, 7.0 / 3.0])


def uv_cases():
    """Every adversarial value against every other, and random uv near the map, a few tiles
    away and at every magnitude up to 2^70."""
    u, v = (grid.ravel() for grid in np.meshgrid(ADVERSARIAL, ADVERSARIAL))
    near = RNG.uniform(-3.0, 3.0, (2, 4000))
    magnitudes = RNG.choice([-1.0, 1.0], (2, 4000)) * 2.0 ** RNG.uniform(-30, 70, (2, 4000))
    return np.concatenate([u, near[0], magnitudes[0]]), np.concatenate([v, near[1], magnitudes[1]])


@pytest.mark.parametrize("shape", [(8, 4), (3, 5), (1, 1), (1, 6), (7, 16)])
@pytest.mark.parametrize("filter_mode", [FILTER_NEAREST, FILTER_BILINEAR])
def test_nearest_and_bilinear_are_the_shaders_formulas_bit_for_bit(shape, filter_mode):
    image = random_image(*shape)
    # Behind another map, so the offset is not 0; with mipmaps, so levels follow it; between
    # two maps of its size, so its texels are interleaved with theirs.
    pool = build_texture_pool([Material(diffuse=random_image(3, 3)),
                               Material(diffuse=random_image(*shape), specular=image,
                                        gloss=random_image(*shape))],
                              MAP_KINDS, mipmaps=True)
    assert pool.maps[1, KIND_SPECULAR, MAP_STRIDE] == 9
    u, v = uv_cases()
    assert_same_bits(sample(pool, 1, KIND_SPECULAR, u, v, filter_mode),
                     reference_texel(image, u, v, filter_mode == FILTER_BILINEAR))


def test_u_equal_to_one_is_texel_zero_of_the_next_tile():
    image = random_image(2, 3)
    pool = build_texture_pool([Material(diffuse=image)], MAP_KINDS, mipmaps=False)
    result = sample(pool, 0, KIND_DIFFUSE, [1.0, 2.0, -1.0, -0.0], [1.0, 0.0, 3.0, 0.0],
                    FILTER_NEAREST)
    assert (result == image[0, 0] / 255.0).all()


# --- Mipmap levels ----------------------------------------------------------------------------

def test_levels_of_a_4x4_image_are_2x2_means_rounded_half_to_even():
    red = np.arange(16).reshape(4, 4)
    image = np.stack([red, red + 1, np.full((4, 4), 255)], axis=2).astype(np.uint8)
    levels = mipmap_levels(image)
    assert [level.shape for level in levels] == [(4, 4, 3), (2, 2, 3), (1, 1, 3)]
    # Red: 2.5, 4.5, 10.5, 12.5 round to even; green: 3.5, 5.5, 11.5, 13.5 likewise.
    np.testing.assert_array_equal(levels[1], [[[2, 4, 255], [4, 6, 255]],
                                              [[10, 12, 255], [12, 14, 255]]])
    np.testing.assert_array_equal(levels[2], [[[7, 9, 255]]])


def test_levels_of_a_5x3_image_weigh_the_overlap_of_each_footprint():
    image = np.zeros((3, 5, 3), np.uint8)
    image[0, 2, 0] = 255  # the middle column: half in each footprint of level 1
    image[1, 0, 1] = 150  # column 0: whole in the first footprint only
    image[:, :, 2] = 255
    levels = mipmap_levels(image)
    assert [level.shape for level in levels] == [(3, 5, 3), (1, 2, 3), (1, 1, 3)]
    # Footprints 2.5 × 3 texels: weights (1, 1, ½) and (½, 1, 1) across, (1, 1, 1) down, over 7.5.
    # Red 255·½/7.5 = 17 in both; green 150/7.5 = 20, then 0.
    np.testing.assert_array_equal(levels[1], [[[17, 20, 255], [17, 0, 255]]])
    np.testing.assert_array_equal(levels[2], [[[17, 10, 255]]])


def test_levels_of_a_2x3_image_round_ties_to_even():
    image = np.zeros((3, 2, 3), np.uint8)
    image[2, 1] = (3, 15, 21)  # sums over 6 texels: 0.5, 2.5 and 3.5
    np.testing.assert_array_equal(next_level(image), [[[0, 2, 4]]])


def test_a_level_of_the_transposed_image_is_the_transposed_level():
    for shape in [(5, 7), (9, 4), (1, 5), (6, 1), (11, 13)]:
        image = random_image(*shape)
        np.testing.assert_array_equal(next_level(image.transpose(1, 0, 2)),
                                      next_level(image).transpose(1, 0, 2))


def test_a_level_of_a_flat_image_is_flat():
    image = np.full((33, 17, 3), (0, 128, 255), np.uint8)
    for level in mipmap_levels(image):
        assert (level == (0, 128, 255)).all()
    assert [level.shape[:2] for level in mipmap_levels(image)] == [
        (33, 17), (16, 8), (8, 4), (4, 2), (2, 1), (1, 1)]


# --- Trilinear --------------------------------------------------------------------------------

def level_bilinear(image, level, u, v):
    return reference_texel(mipmap_levels(image)[level], u, v, bilinear=True)


@pytest.fixture(scope="module", params=[(8, 8), (2, 8), (5, 3)], ids=lambda s: f"{s[1]}x{s[0]}")
def mipmapped(request):
    image = random_image(*request.param)
    # Interleaved with a normal map of its size, behind another material's map.
    pool = build_texture_pool([Material(diffuse=random_image(2, 2)),
                               Material(diffuse=image, normal=random_image(*request.param))],
                              ("diffuse", "normal"), mipmaps=True)
    assert pool.maps[1, KIND_DIFFUSE, MAP_STRIDE] == 6
    u, v = RNG.uniform(-2.0, 3.0, (2, 500))
    return image, pool, u, v


def derivatives_for(image, rho_x, rho_y=0.0):
    """uv derivatives whose footprint is rho_x level-0 texels along s per pixel in x, rho_y
    along t in y."""
    height, width = image.shape[:2]
    return (rho_x / width, 0.0, 0.0, rho_y / height)


@pytest.mark.parametrize("rho", [0.0, 0.25, 0.75, 1.0, np.nan])
def test_trilinear_magnified_is_bilinear_on_level_zero(mipmapped, rho):
    image, pool, u, v = mipmapped
    assert_same_bits(sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_TRILINEAR,
                            derivatives_for(image, rho, rho / 2)),
                     reference_texel(image, u, v, bilinear=True))


@pytest.mark.parametrize("lod", [1, 2])
def test_trilinear_at_an_integer_lod_is_bilinear_on_that_level(mipmapped, lod):
    image, pool, u, v = mipmapped
    lod = min(lod, len(mipmap_levels(image)) - 1)
    for derivatives in (derivatives_for(image, 2.0 ** lod, 0.5),
                        derivatives_for(image, 0.5, 2.0 ** lod)):
        assert_same_bits(sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_TRILINEAR, derivatives),
                         level_bilinear(image, lod, u, v))


def test_trilinear_halfway_between_levels_blends_them_equally(mipmapped):
    image, pool, u, v = mipmapped
    height, width = image.shape[:2]
    # ρ² = 2² + 2² = 8 along a diagonal: λ = 1.5.
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_TRILINEAR,
                    (2.0 / width, 2.0 / height, 0.0, 0.0))
    expected = 0.5 * level_bilinear(image, 1, u, v) + 0.5 * level_bilinear(image, 2, u, v)
    assert_same_bits(result, expected)
    assert not np.array_equal(result, level_bilinear(image, 1, u, v))


def test_trilinear_weighs_the_nearer_level_more(mipmapped):
    image, pool, u, v = mipmapped
    rho = 2.0 * 2.0 ** 0.1  # λ = 1.1
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_TRILINEAR, derivatives_for(image, rho))
    frac = math.log2(rho) - 1.0
    expected = (1.0 - frac) * level_bilinear(image, 1, u, v) + frac * level_bilinear(image, 2, u, v)
    np.testing.assert_allclose(result, expected, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("rho", [2.0 ** 3, 2.0 ** 3.5, 1e6, 1e200, np.inf])
def test_trilinear_beyond_the_last_level_clamps_to_it(mipmapped, rho):
    image, pool, u, v = mipmapped
    last = len(mipmap_levels(image)) - 1
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_TRILINEAR, derivatives_for(image, rho))
    assert_same_bits(result, level_bilinear(image, last, u, v))


def test_trilinear_without_mipmaps_is_bilinear():
    image = random_image(8, 8)
    pool = build_texture_pool([Material(diffuse=image)], MAP_KINDS, mipmaps=False)
    u, v = RNG.uniform(0.0, 1.0, (2, 200))
    assert_same_bits(sample(pool, 0, KIND_DIFFUSE, u, v, FILTER_TRILINEAR, (4.0, 0.0, 0.0, 4.0)),
                     reference_texel(image, u, v, bilinear=True))


# --- Anisotropic ------------------------------------------------------------------------------

def probes_mean(image, level, u, v, du, dv, probes):
    """The mean of `probes` bilinear lookups on one level at uv + d·(i/(N+1) - ½), i = 1…N."""
    total = 0.0
    for i in range(1, probes + 1):
        along = i / (probes + 1) - 0.5
        total = total + level_bilinear(image, level, u + du * along, v + dv * along)
    return total / probes


@pytest.mark.parametrize("rho", [0.5, 2.0, 2.0 ** 1.3])
def test_anisotropic_of_a_round_footprint_is_trilinear(mipmapped, rho):
    image, pool, u, v = mipmapped
    height, width = image.shape[:2]
    turned = (0.6 * rho / width, 0.8 * rho / height, -0.8 * rho / width, 0.6 * rho / height)
    for derivatives in (derivatives_for(image, rho, rho), turned):
        assert_same_bits(sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC, derivatives),
                         sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_TRILINEAR, derivatives))


def test_anisotropic_probes_along_the_longer_axis_at_a_finer_level(mipmapped):
    image, pool, u, v = mipmapped
    height, width = image.shape[:2]
    # ρx = 8, ρy = 2: N = 4 probes along x's derivative, at λ = log2(8/4) = 1, level 1 alone.
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC,
                    derivatives_for(image, 8.0, 2.0))
    levels = len(mipmap_levels(image))
    expected = probes_mean(image, min(1, levels - 1), u, v, 8.0 / width, 0.0, 4)
    np.testing.assert_allclose(result, expected, rtol=0.0, atol=1e-12)
    if width >= 4:  # level 1 varies along u: the probes are not one lookup
        assert np.abs(result - level_bilinear(image, 1, u, v)).max() > 0.01
    # The same footprint turned: ρy = 8 is the longer, its derivative (along v) is probed.
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC,
                    (2.0 / width, 0.0, 0.0, 8.0 / height))
    expected = probes_mean(image, min(1, levels - 1), u, v, 0.0, 8.0 / height, 4)
    np.testing.assert_allclose(result, expected, rtol=0.0, atol=1e-12)


def test_anisotropic_rounds_the_ratio_up_and_caps_it(mipmapped):
    image, pool, u, v = mipmapped
    width = image.shape[1]
    # ρx/ρy = 6/2.5 = 2.4: N = 3, λ = log2(6/3) = 1.
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC,
                    derivatives_for(image, 6.0, 2.5))
    levels = len(mipmap_levels(image))
    np.testing.assert_allclose(
        result, probes_mean(image, min(1, levels - 1), u, v, 6.0 / width, 0.0, 3), atol=1e-12)
    # ρx/ρy = 8 with at most 2 probes: N = 2 at λ = log2(8/2) = 2.
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC,
                    derivatives_for(image, 8.0, 1.0), max_anisotropy=2)
    np.testing.assert_allclose(
        result, probes_mean(image, min(2, levels - 1), u, v, 8.0 / width, 0.0, 2), atol=1e-12)


def test_a_footprint_of_no_width_takes_max_anisotropy_probes(mipmapped):
    image, pool, u, v = mipmapped
    width = image.shape[1]
    # ρy = 0: N = max_anisotropy = 3, λ = log2(12/3) = 2.
    result = sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC,
                    derivatives_for(image, 12.0, 0.0), max_anisotropy=3)
    levels = len(mipmap_levels(image))
    np.testing.assert_allclose(
        result, probes_mean(image, min(2, levels - 1), u, v, 12.0 / width, 0.0, 3), atol=1e-12)


def test_anisotropic_magnified_and_without_a_finite_footprint(mipmapped):
    image, pool, u, v = mipmapped
    # No footprint at all: 16 probes at uv itself, the bilinear texel (up to the mean's rounding).
    np.testing.assert_allclose(sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC),
                               reference_texel(image, u, v, bilinear=True), rtol=0, atol=1e-15)
    # No footprint to probe along: trilinear's one lookup, level 0 for NaN, the last for inf.
    for derivatives in ((np.nan, 0.5, 0.0, 0.0), (np.inf, 0.0, 0.0, 0.0), (1e300, 1e300, 0, 0)):
        assert_same_bits(sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_ANISOTROPIC, derivatives),
                         sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_TRILINEAR, derivatives))


# --- Level of detail bias ---------------------------------------------------------------------

@pytest.mark.parametrize("filter_mode", [FILTER_TRILINEAR, FILTER_ANISOTROPIC])
def test_a_lod_bias_moves_the_level(mipmapped, filter_mode):
    image, pool, u, v = mipmapped
    last = len(mipmap_levels(image)) - 1
    # ρ = 4 (λ = 2) biased by -1: level 1 alone; ρ = 2 biased by +0.5: halfway 1…2 when there.
    result = sample(pool, 1, KIND_DIFFUSE, u, v, filter_mode, derivatives_for(image, 4.0, 4.0),
                    lod_bias=-1.0)
    assert_same_bits(result, level_bilinear(image, min(1, last), u, v))
    result = sample(pool, 1, KIND_DIFFUSE, u, v, filter_mode, derivatives_for(image, 2.0, 2.0),
                    lod_bias=0.5)
    if last >= 2:
        np.testing.assert_allclose(result, 0.5 * level_bilinear(image, 1, u, v)
                                   + 0.5 * level_bilinear(image, 2, u, v), rtol=0, atol=1e-15)
    # Magnified past level 0 (λ = -2 + 1): still bilinear on level 0; a positive bias can
    # minify a magnified footprint (λ = -1 + 1.5).
    assert_same_bits(sample(pool, 1, KIND_DIFFUSE, u, v, filter_mode,
                            derivatives_for(image, 0.25, 0.25), lod_bias=1.0),
                     reference_texel(image, u, v, bilinear=True))
    result = sample(pool, 1, KIND_DIFFUSE, u, v, filter_mode, derivatives_for(image, 0.5, 0.5),
                    lod_bias=1.5)
    np.testing.assert_allclose(result, 0.5 * level_bilinear(image, 0, u, v)
                               + 0.5 * level_bilinear(image, min(1, last), u, v), rtol=0,
                               atol=1e-15)


def test_a_lod_bias_leaves_bilinear_alone(mipmapped):
    image, pool, u, v = mipmapped
    assert_same_bits(sample(pool, 1, KIND_DIFFUSE, u, v, FILTER_BILINEAR,
                            derivatives_for(image, 4.0, 4.0), lod_bias=-2.0),
                     reference_texel(image, u, v, bilinear=True))


def two_materials():
    """One material with four maps of 16×8 and one of 8×16, another with two sizes and
    constants, sharing some images with the first."""
    big, other = random_image(8, 16), random_image(16, 8)
    return [Material("a", diffuse=big, normal=random_image(8, 16), specular=other,
                     gloss=random_image(8, 16), emissive=random_image(8, 16)),
            Material("b", diffuse=(0.1, 0.2, 0.3), normal=other, specular=0.5,
                     gloss=random_image(5, 3), emissive=big)]


# Not cached, as sample_all.
@njit
def sample_filtered_all(textures, reads, materials, u, v, derivatives, filter_mode,
                        max_anisotropy, lod_bias):
    out = np.full((reads.shape[0], 3, u.shape[0]), -1.0)
    n = u.shape[0]
    sample_filtered(textures, reads, materials, u, v, derivatives, filter_mode, max_anisotropy,
                    lod_bias, out, n, np.empty((4, n), np.int64), np.empty((4, n)))
    return out


@pytest.mark.parametrize("filter_mode", [FILTER_BILINEAR, FILTER_TRILINEAR, FILTER_ANISOTROPIC])
@pytest.mark.parametrize("mipmaps", [False, True])
def test_maps_of_one_size_read_together_are_each_read_alone_bit_for_bit(filter_mode, mipmaps):
    # Maps of one size share their taps in the shader's pass: each must still be its own.
    materials = two_materials()
    pool = build_texture_pool(materials, MAP_KINDS, mipmaps=mipmaps)
    textures = textures_of(pool)
    n = 400
    u = RNG.uniform(-3.0, 3.0, n)
    v = RNG.uniform(-3.0, 3.0, n)
    scale = 10.0 ** RNG.uniform(-4.0, 0.5, (4, n))
    derivatives = RNG.uniform(-1.0, 1.0, (4, n)) * scale
    derivatives[:, :20] = 0.0  # no footprint: magnified, and anisotropic's widthless case
    derivatives[1, 20:30] = np.inf
    derivatives[2, 30:40] = np.nan
    u[40:45] = 1e300
    material_of = RNG.integers(0, 2, n).astype(np.int64)
    for max_anisotropy, lod_bias in [(16, 0.0), (3, -1.0), (1, 0.5)]:
        for reads in [np.ones(KIND_COUNT, np.bool_), np.array([1, 0, 1, 1, 0], np.bool_)]:
            got = sample_filtered_all(textures, reads, material_of, u, v, derivatives,
                                      filter_mode, max_anisotropy, lod_bias)
            for kind in range(KIND_COUNT):
                if not reads[kind]:
                    assert (got[kind] == -1.0).all()  # kinds not read are left alone
                    continue
                for material in range(2):
                    at = material_of == material
                    want = sample(pool, material, kind, u[at], v[at], filter_mode,
                                  derivatives[:, at].T, max_anisotropy, lod_bias)
                    np.testing.assert_array_equal(got[kind][:, at].T, want)


# Not cached, as sample_all.
@njit
def sample_texels_all(textures, reads, materials, u, v, bilinear=False):
    out = np.full((reads.shape[0], 3, u.shape[0]), -1.0)
    n = u.shape[0]
    taps, weights = np.empty((4, n), np.int64), np.empty((4, n))
    if bilinear:
        sample_filtered(textures, reads, materials, u, v, np.zeros((4, n)), FILTER_BILINEAR, 1,
                        0.0, out, n, taps, weights)
    else:
        sample_nearest(textures, reads, materials, u, v, out, n, taps[0])
    return out


@pytest.mark.parametrize("shape", [(8, 4), (1, 1), (2, 16), (3, 5)])
@pytest.mark.parametrize("tail", ["nothing", "2^51 + 1 texels", "NaN", "-inf"])
@pytest.mark.parametrize("bilinear", [False, True])
def test_nearest_and_bilinear_of_a_run_are_the_shaders_formulas_bit_for_bit(shape, tail,
                                                                           bilinear):
    # A run is addressed in one pass where every floored coordinate is below 2^51 texels and
    # the map's sides are powers of two, else fragment by fragment: both must give the formula's
    # texels, up to the largest coordinates that pass takes and with one fragment that it does
    # not (then the whole run is addressed again).
    image = random_image(*shape)
    pool = build_texture_pool([Material(diffuse=random_image(*shape), specular=image)],
                              MAP_KINDS, mipmaps=False)
    height, width = shape
    n = 400
    u = RNG.uniform(-3.0, 3.0, n)
    v = RNG.uniform(-3.0, 3.0, n)
    # In texels, the largest floored coordinate of the one pass (exact in uv for the sides that
    # are powers of two; for the others, coordinates that pass takes).
    largest = 2.0 ** 51 - 1.0 if width & (width - 1) == height & (height - 1) == 0 else 1e6
    u[:6] = [largest / width, -largest / width, -0.0, 1.0 - 2.0 ** -53, -(2.0 ** -60), 0.5]
    v[:6] = [-largest / height, 0.5, largest / height, -0.0, 1.0, -(2.0 ** 40) - 0.25]
    u[200] = {"nothing": 0.25, "2^51 + 1 texels": (2.0 ** 51 + 1.0) / width,
              "NaN": np.nan, "-inf": -np.inf}[tail]
    reads = np.zeros(KIND_COUNT, np.bool_)
    reads[KIND_SPECULAR] = True
    if bilinear:  # the same floored coordinates, of u·W - ½
        u[[0, 1, 200]] += 0.5 / width
        v[[0, 2]] += 0.5 / height
    got = sample_texels_all(textures_of(pool), reads, np.zeros(n, np.int64), u, v, bilinear)
    assert_same_bits(got[KIND_SPECULAR].T, reference_texel(image, u, v, bilinear))


@pytest.mark.parametrize("runs", ["first material", "second material", "stretches", "mixed"])
def test_nearest_reads_a_run_of_one_material_as_each_fragment_alone(runs):
    # A run of one material is read a map at a time, a run of several a stretch of one material
    # at a time: both must be what each fragment reads alone (sample_map), for every kind.
    materials = two_materials()
    pool = build_texture_pool(materials, MAP_KINDS, mipmaps=False)
    n = 300
    u = RNG.uniform(-3.0, 3.0, n)
    v = RNG.uniform(-3.0, 3.0, n)
    u[:5] = [1e300, -1e300, np.inf, np.nan, 1.0]
    material_of = {"first material": np.zeros(n, np.int64),
                   "second material": np.ones(n, np.int64),
                   "stretches": np.repeat(np.array([0, 1, 0], np.int64), n // 3),
                   "mixed": RNG.integers(0, 2, n).astype(np.int64)}[runs]
    for reads in [np.ones(KIND_COUNT, np.bool_), np.array([0, 1, 1, 0, 1], np.bool_)]:
        got = sample_texels_all(textures_of(pool), reads, material_of, u, v)
        for kind in range(KIND_COUNT):
            if not reads[kind]:
                assert (got[kind] == -1.0).all()  # kinds not read are left alone
                continue
            for material in np.unique(material_of):
                at = material_of == material
                want = sample(pool, material, kind, u[at], v[at], FILTER_NEAREST)
                np.testing.assert_array_equal(got[kind][:, at].T, want)
