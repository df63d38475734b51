"""The Renderer: the one place that knows the order of the stages.

scene → mesh and maps (only those the mode needs) → vertex stage → clip, cull and bin → raster
(visibility per band) → shade (per visible pixel) → uint8 image. A Renderer loads its assets and
allocates its buffers once; every `render(t)` after that only runs the kernels.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from rastercli import compat, kernels
from rastercli.assets import ContentCache, content_key, load_vehicle, resolve_scene
from rastercli.compiling import compile_beside
from rastercli.errors import RenderError
from rastercli.fixedpoint import BAND_ROWS, MSAA_POSITION_UNIT, MSAA_POSITIONS_16TH, \
    guard_band_ndc
from rastercli.framing import orbiting_camera
from rastercli.kernels.blend import SampleColors, accumulate_colors, composite, new_layer, \
    opaque_layer, peel, start_colors
from rastercli.kernels.raster import AlphaTest, rasterize
from rastercli.kernels.setup import bin_triangles, plan_setup, screen_triangles, setup_chunks
from rastercli.kernels.shade import Attributes, Bands, Lighting, ShadeOptions, WorldMesh, \
    accumulate_depth, depth_range, last_passes, resolve, resolve_depth, setup_attributes, \
    shade, shade_depth
from rastercli.kernels.texture import Textures
from rastercli.kernels.vertex import transform_vertices
from rastercli.materials import MAP_KINDS, Material
from rastercli.mesh import Mesh, compute_tangents
from rastercli.scene import MAX_IMAGE_SIDE, RenderSettings, Scene
from rastercli.threads import contiguous, ctrl_c_held, interleaved, run_parts, thread_count
from rastercli.texture_pool import build_texture_pool
from rastercli.transforms import clip_from_view, view_from_world, world_from_object

MODE_TAGS = {
    "observed-area": kernels.MODE_OBSERVED_AREA,
    "diffuse": kernels.MODE_DIFFUSE,
    "specular": kernels.MODE_SPECULAR,
    "combined": kernels.MODE_COMBINED,
    "depth": kernels.MODE_DEPTH,
}
CULL_TAGS = {"back": kernels.CULL_BACK, "front": kernels.CULL_FRONT, "none": kernels.CULL_NONE}
FILTER_TAGS = {"nearest": kernels.FILTER_NEAREST, "bilinear": kernels.FILTER_BILINEAR,
               "trilinear": kernels.FILTER_TRILINEAR,
               "anisotropic": kernels.FILTER_ANISOTROPIC}
SPECULAR_AA_TAGS = {"none": kernels.SPECULAR_AA_NONE, "toksvig": kernels.SPECULAR_AA_TOKSVIG}
_MAPS_BY_MODE = {
    "observed-area": (),
    "depth": (),
    "diffuse": ("diffuse",),
    "specular": ("specular", "gloss"),
    "combined": ("diffuse", "specular", "gloss", "emissive"),
}
# Buffer bytes per pixel: depth (8), triangle id (4), the image (3), the caller's copy (3), and
# room for PNG encoding.
_BYTES_PER_PIXEL = 24
_BYTES_PER_SAMPLE = 12  # depth and triangle id
# Supersampling on the regular grid renders the grid itself, m·W × m·H samples, in one pass
# (sample_grid_side) when its depth and id buffers take at most this; else one pass per sample.
SAMPLE_GRID_BYTES = 512 * 2**20


def sample_grid_side(render: RenderSettings) -> int:
    """m when the render's k = m² samples are rendered as one screen of m × m samples per pixel,
    else 1 (one pass per sample position).

    The regular grid's sample (i, j) of pixel (x, y) is the centre of sample (m·x + i, m·y + j)
    of that screen, and a corner snapped on the pixels' sub-pixel grid and scaled by m lies on
    the samples' grid (kernels.setup._snap): the same coverage, depth and shading as a pass per
    sample, up to the rounding of the attribute planes' origin, at one vertex, setup and raster
    pass instead of k (trilinear and anisotropic scale the planes' derivatives by m: their
    footprint is the pixel's). Not for the rotated grid (no lattice), nor beyond the largest screen (fixedpoint)
    or SAMPLE_GRID_BYTES."""
    m = math.isqrt(render.samples)
    if (render.samples == 1 or render.sample_grid != "regular"
            or max(render.width, render.height) * m > MAX_IMAGE_SIDE
            or render.width * render.height * render.samples * _BYTES_PER_SAMPLE
            > SAMPLE_GRID_BYTES):
        return 1
    return m


def read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view. Every array a kernel only reads is passed read-only: numba types
    read-only and writable arrays apart, and one signature per kernel means one compilation."""
    view = array.view()
    view.flags.writeable = False
    return view


# Stand-ins for the arrays a render does not use (kernels take arrays, never None).
_NO_TANGENTS = read_only(np.zeros((0, 3), np.float32))
_NO_HANDEDNESS = np.zeros((0, 1))
_NO_COVERAGE = np.zeros((0, 0), np.int32)
_NO_COLORS = np.zeros((0, 3))
STAGES = ("vertex", "setup", "raster", "shade")
# Triangle setup runs over this many index ranges per thread, so one slow range does not hold up
# the frame; the output does not depend on it.
SETUP_CHUNKS_PER_THREAD = 4
# The attribute planes of the visible triangles, likewise (Renderer._set_up_attributes).
ATTRIBUTE_CHUNKS_PER_THREAD = 4


def maps_needed(scene: Scene) -> tuple[str, ...]:
    """The texture kinds the scene's shading mode reads (render spec, "PixelShading"): every
    mode that shades with n, observed area included, reads the normal map when it is on. A
    material without a normal map is flat: it shades the interpolated normal (kernels.shade), and
    when no material has one the Renderer computes no tangents. Combined mode reads the emissive
    map (render spec, "glTF 2.0, STL and PLY, as read"); when no material glows, the Renderer
    reads none."""
    kinds = _MAPS_BY_MODE[scene.shading.mode]
    if scene.shading.mode != "depth" and scene.shading.normal_map:
        kinds += ("normal",)
    return kinds



_TANGENTS = ContentCache(8)


def _read_only_mesh(mesh: Mesh) -> Mesh:
    materials = mesh.triangle_materials
    return dataclasses.replace(
        mesh, positions=read_only(mesh.positions), uvs=read_only(mesh.uvs),
        normals=read_only(mesh.normals), triangles=read_only(mesh.triangles),
        triangle_materials=None if materials is None else read_only(materials))


def _tangents_of(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's tangents and handedness (read-only), from a cache keyed by its arrays."""
    arrays = (mesh.positions, mesh.uvs, mesh.normals, mesh.triangles)
    if mesh.tangents is not None:
        arrays += (mesh.tangents,)
    key = content_key(*(memoryview(np.ascontiguousarray(a)).cast("B") for a in arrays))
    return _TANGENTS.get(key, lambda: tuple(map(read_only, compute_tangents(mesh))))


def _available_memory() -> int | None:
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def alpha_test_of(materials: list[Material], triangles: np.ndarray,
                  triangle_materials: np.ndarray, vertex: np.ndarray,
                  alpha_mode: str = "MASK") -> AlphaTest:
    """The raster stage's AlphaTest: a cutoff and an alpha map (or constant) per MASK
    material, -1 for the others; inactive when no material is MASK. With alpha_mode "BLEND",
    the alphas of the BLEND materials instead (cutoff 0), which kernels.blend reads."""
    count = max(1, len(materials))
    cutoff = np.full(count, -1.0)
    maps = np.zeros((count, 3), np.int64)
    constants = np.ones(count)
    images = []
    offset = 0
    for index, material in enumerate(materials):
        if material.alpha_mode != alpha_mode:
            continue
        cutoff[index] = material.alpha_cutoff if alpha_mode == "MASK" else 0.0
        alpha = material.alpha
        if isinstance(alpha, np.ndarray):
            maps[index] = (offset, alpha.shape[1], alpha.shape[0])
            images.append(alpha.reshape(-1))
            offset += alpha.size
        elif alpha is not None:
            constants[index] = float(alpha)
    texels = np.concatenate(images) if images else np.zeros(1, np.uint8)
    return AlphaTest(active=bool((cutoff >= 0.0).any()), cutoff=read_only(cutoff),
                     maps=read_only(maps), constants=read_only(constants),
                     texels=read_only(np.ascontiguousarray(texels, dtype=np.uint8)),
                     triangles=triangles, triangle_materials=triangle_materials,
                     vertex=vertex)


def check_buffer_memory(width: int, height: int, images: int = 1) -> None:
    """Raise RenderError when the frame buffers would not fit in the memory available."""
    needed = width * height * _BYTES_PER_PIXEL * images
    available = _available_memory()
    if available is not None and needed > available:
        raise RenderError(f"a {width}×{height} render needs about {needed / 2**30:.1f} GiB of "
                          f"buffers, but only {available / 2**30:.1f} GiB of memory is available")


class _Kept:
    """Arrays a Renderer keeps from frame to frame, by name: each frame's is a view of the first
    rows of one at least as long, made a quarter longer than asked when it is made. The arrays
    sized by a mesh's triangles came back from the system as new pages every frame otherwise:
    on a 268,686-triangle scan, page faults and the kernel's zeroing of those pages were 18 %
    of the frame's time (perf)."""

    def __init__(self) -> None:
        self._arrays: dict[tuple, np.ndarray] = {}

    def empty(self, name: tuple, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        """An array of shape and dtype, unset; the same memory as the last one of this name
        when that was as long."""
        dtype = np.dtype(dtype)
        kept = self._arrays.get(name)
        if kept is None or kept.shape[0] < shape[0] or kept.shape[1:] != shape[1:] \
                or kept.dtype != dtype:
            kept = np.empty((shape[0] + shape[0] // 4,) + shape[1:], dtype)
            self._arrays[name] = kept
        return kept[:shape[0]]

    def zeros(self, name: tuple, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        array = self.empty(name, shape, dtype)
        array.fill(0)
        return array


@dataclass(frozen=True)
class Frame:
    """One rendered frame and the buffers behind it.

    image (H, W, 3) uint8 (or RGBA); depth (H, W) float64 z/w (+inf where uncovered);
    triangle_ids (H, W) int32, the visible mesh triangle (-1 where uncovered), both (H, W, K)
    with K multisamples; coverage (H, W) int32, how many samples triangles covered in each
    pixel before the depth test, or None when not asked for; color (H, W, 3) float64 in
    [0, 1], the colour after MaxToOne and the box filter that the image rounds to 8 bits
    ((H, W, 4) when transparent: alpha is the covered share), or None when not asked for (and
    in depth mode).
    """

    image: np.ndarray
    depth: np.ndarray
    triangle_ids: np.ndarray
    coverage: np.ndarray | None
    color: np.ndarray | None = None


class Renderer:
    """Renders frames of one scene. Build once, then call `render(t)` for each frame.

    Raises SceneError, MeshError or RenderError (all RastercliError) for bad input.
    """

    def __init__(self, scene: Scene, mesh: Mesh | None = None,
                 materials: list[Material] | None = None):
        """mesh: a mesh to render instead of the scene's vehicle (for benchmarks); materials: the
        materials its triangle_materials index (None: the scene's vehicle's). The scene's
        framing and pivot are resolved from its mesh first (assets.resolve_scene)."""
        scene = resolve_scene(scene)
        self.scene = scene
        self.width = scene.render.width
        self.height = scene.render.height
        msaa = scene.render.msaa
        # The screen the raster stage covers: the image, or its grid of samples.
        self._grid = sample_grid_side(scene.render)
        self._screen_width = self.width * self._grid
        self._screen_height = self.height * self._grid
        check_buffer_memory(self.width, self.height,
                            images=1 + 8 * (scene.render.samples > 1) + (msaa - 1)
                            + (self._grid ** 2 - 1) // 2)
        self.mode = MODE_TAGS[scene.shading.mode]
        self.maps = maps_needed(scene)
        if mesh is None or materials is None:
            vehicle_mesh, vehicle_materials = load_vehicle(scene, self.maps)
            mesh = vehicle_mesh if mesh is None else mesh
            materials = vehicle_materials if materials is None else materials
        if "normal" in self.maps and all(material.normal is None for material in materials):
            self.maps = tuple(kind for kind in self.maps if kind != "normal")  # all flat
        if "emissive" in self.maps and all(material.emissive is None for material in materials):
            self.maps = tuple(kind for kind in self.maps if kind != "emissive")  # none glows
        self._differences = compat.DIFFERENCES[scene.render.compat]
        if "normal" in self.maps and compat.FACE_TANGENTS in self._differences:
            mesh = compat.unwelded(mesh)
        self.mesh = _read_only_mesh(mesh)
        self._tangents = self._handedness = None
        if "normal" in self.maps:
            self._tangents, self._handedness = _tangents_of(self.mesh)
            if compat.BINORMAL in self._differences:
                self._handedness = read_only(compat.without_handedness(self._handedness))
        self.timings_ms: dict[str, float] = {}
        self._kept = _Kept()
        # With a cold cache, the shading kernel compiles in a helper process during the first
        # frame's other stages (rastercli.compiling).
        self._compile_helper_started = False
        self._compile_helper = None

        n = self.mesh.vertex_count
        try:
            self._clip = np.empty((n, 4))
            self._world = np.empty((n, 3))
            self._world_normals = np.empty((n, 3))
            self._world_tangents = np.empty((n if self._tangents is not None else 0, 3))
            self._outcodes = np.empty(n, np.int32)
            self._depth = np.empty((self._screen_height, self._screen_width, msaa))
            self._triangle_ids = np.empty((self._screen_height, self._screen_width, msaa),
                                          np.int32)
        except MemoryError:
            raise RenderError(f"not enough memory for a {self.width}×{self.height} render") from None

        camera = scene.camera
        self._view_projection = view_from_world(camera) @ clip_from_view(
            camera, self.width / self.height)
        # camera.orbit: the model stands at its yaw, and the camera moves instead (_placement).
        self._still = dataclasses.replace(scene.vehicle, rotate=False)
        self._guard_x = guard_band_ndc(self._screen_width)
        self._guard_y = guard_band_ndc(self._screen_height)
        self._lighting = Lighting(
            direction=read_only(np.asarray(scene.light.unit_direction, dtype=np.float64)),
            intensity=float(scene.light.intensity), shininess=float(scene.shading.shininess),
            ambient=read_only(np.asarray(scene.shading.ambient, dtype=np.float64)),
            camera_position=read_only(np.asarray(camera.position, dtype=np.float64)))
        self._filter = FILTER_TAGS[scene.render.filter]
        pool = build_texture_pool(materials, self.maps,
                                  mipmaps=scene.render.filter in ("trilinear", "anisotropic"))
        self._textures = Textures(**{name: getattr(pool, name) for name in Textures._fields})
        self._background = read_only(np.asarray(scene.render.background, dtype=np.float64))
        self._cull = CULL_TAGS[scene.render.cull]
        self._transparent = scene.render.transparent
        self._sample_offsets = (scene.render.sample_offsets() if self._grid == 1
                                else [(0.0, 0.0)])
        self._msaa_offsets = read_only(np.array(MSAA_POSITIONS_16TH[msaa], np.int64)
                                       * MSAA_POSITION_UNIT)
        self._sample_reach = int(np.abs(self._msaa_offsets).max())
        # A band's rows are whole pixels of a sample grid (BAND_ROWS is a multiple of m), so
        # one thread adds up each pixel's samples, in the order a pass per sample would.
        self._bands = (self._screen_height + BAND_ROWS - 1) // BAND_ROWS
        self._band_order = read_only(np.arange(self._bands, dtype=np.int64))
        # The columns each band drew last (kernels.raster): all of them before the first frame.
        self._band_spans = np.tile(np.array([0, self._screen_width - 1], np.int64),
                                   (self._bands, 1))
        self._normal_map = "normal" in self.maps
        self._needs_uv = bool(self.maps)
        self._needs_world = scene.shading.mode in ("specular", "combined")
        # Vertex colours tint the albedo, and the specular colour of glTF materials.
        self._vertex_colors = self.mesh.colors is not None and (
            scene.shading.mode in ("diffuse", "combined")
            or bool(pool.materials["metallic_roughness"].any()))
        self._options = ShadeOptions(
            mode=self.mode, normal_map=self._normal_map, filter_mode=self._filter,
            max_anisotropy=scene.render.max_anisotropy,
            lod_bias=scene.render.lod_bias,
            specular_aa=SPECULAR_AA_TAGS[scene.render.specular_aa],
            reads=read_only(np.array([kind in self.maps for kind in MAP_KINDS])),
            needs_uv=self._needs_uv, needs_world=self._needs_world,
            accumulate=scene.render.samples > 1, grid_shift=self._grid.bit_length() - 1,
            centroid=scene.render.centroid and msaa > 1,
            vertex_colors=self._vertex_colors, transparent=self._transparent,
            background=self._background)
        per_triangle = getattr(self.mesh, "triangle_materials", None)
        if per_triangle is None:
            per_triangle = np.zeros(self.mesh.triangles.shape[0], np.int32)
        # Per mesh triangle: its material's doubleSided (render spec, "glTF 2.0, STL and PLY, as
        # read").
        sided = np.array([material.double_sided for material in materials], np.bool_)
        self._double_sided = read_only(sided[per_triangle] if sided.any()
                                       else np.zeros(len(per_triangle), np.bool_))
        # Writable float64 copies of the read-only float32 uv and handedness, for the attribute
        # setup: the planes are float64 either way, and with the world positions' and normals'
        # type they compile _set_planes once instead of twice.
        handedness = (self._handedness.reshape(-1, 1).astype(np.float64)
                      if self._handedness is not None else _NO_HANDEDNESS)
        uv = self.mesh.uvs.astype(np.float64)
        self._world_mesh = WorldMesh(
            triangles=self.mesh.triangles, triangle_materials=read_only(per_triangle),
            world=self._world, normal=self._world_normals, tangent=self._world_tangents,
            handedness=handedness, uv=uv,
            color=(self.mesh.colors[:, :3].astype(np.float64) if self._vertex_colors
                   else _NO_COLORS),
            double_sided=self._double_sided)
        # The alpha tests read uv and the vertex colours' alpha (render spec: alpha is base.a).
        vertex_alpha = (self.mesh.colors[:, 3:4].astype(np.float64)
                        if self.mesh.colors is not None else np.ones((len(uv), 1)))
        vertex = read_only(np.concatenate([uv, vertex_alpha], axis=1))
        self._alpha_test = alpha_test_of(materials, self.mesh.triangles,
                                         read_only(per_triangle), vertex)
        # BLEND materials (render spec, "glTF 2.0, STL and PLY, as read"): their triangles are
        # left out of the opaque pass and composited after it (kernels.blend); in depth mode,
        # which has no colour to composite, they are drawn as opaque.
        blended = np.array([material.alpha_mode == "BLEND" for material in materials],
                           np.bool_)
        self._blended = None
        if blended.any() and self.mode != kernels.MODE_DEPTH:
            self._blended = read_only(blended[per_triangle])
            self._blend_alpha = alpha_test_of(materials, self.mesh.triangles,
                                              read_only(per_triangle), vertex, alpha_mode="BLEND")
            samples_per_pixel = (self._screen_height, self._screen_width, msaa)
            self._layers = (new_layer(*samples_per_pixel), new_layer(*samples_per_pixel))
            self._sample_colors = SampleColors(
                color=np.empty((msaa, self._screen_height, self._screen_width, 3)),
                coverage=np.empty((msaa, self._screen_height, self._screen_width)))
            self._shaded = np.empty((self._screen_height, self._screen_width, 3))

    def render(self, t: float = 0.0) -> np.ndarray:
        """The frame at time t seconds: a new (height, width, 3) uint8 array, or (height, width,
        4) RGBA with straight alpha when render.transparent."""
        return self._run(t, count_coverage=False)[0]

    def render_frame(self, t: float = 0.0, count_coverage: bool = False,
                     float_color: bool = False) -> Frame:
        """The frame at time t with copies of its depth and visibility buffers (those of the
        last sample when supersampling), and with float_color its colour before rounding."""
        image, source, coverage, color = self._run(t, count_coverage, float_color)
        # (H, W) with one multisample, (H, W, K) with K; of a sample grid, its last samples.
        last = slice(self._grid - 1, None, self._grid)
        ids = self._triangle_ids[last, last]
        depth = self._depth[last, last]
        if self.scene.render.msaa == 1:
            ids, depth = ids[..., 0], depth[..., 0]
        if count_coverage:
            coverage = coverage[last, last]
        mesh_ids = (np.where(ids >= 0, source[np.maximum(ids, 0)], -1) if len(source)
                    else ids.copy())
        return Frame(image=image, depth=depth.copy(), triangle_ids=mesh_ids.astype(np.int32),
                     coverage=coverage if count_coverage else None,
                     color=color if float_color else None)

    def in_view(self, t: float = 0.0) -> bool:
        """Whether any of the model can reach the image at time t. False when every vertex lies
        beyond one and the same plane of the view volume (all nearer than the near plane, which
        includes behind the camera; all past far; all beyond one image edge): then so does every
        triangle, and the frame is the background alone."""
        world, view_projection, _ = self._placement(t)
        clip_from_object = world @ view_projection
        x, y, z, w = (self.mesh.positions.astype(np.float64) @ clip_from_object[:3]
                      + clip_from_object[3]).T
        return not ((z < 0).all() or (z > w).all() or (x > w).all() or (x < -w).all()
                    or (y > w).all() or (y < -w).all())

    def _placement(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (4, 4), View · Projection (4, 4) and the camera position (3,), float64, at
        time t: with camera.orbit, the model still and the camera turned the other way about
        the vertical through the model's position (framing.orbiting_camera), else the turning
        model and the scene's camera."""
        scene = self.scene
        if not scene.camera.orbit:
            return (world_from_object(scene.vehicle, t), self._view_projection,
                    self._lighting.camera_position)
        vehicle = scene.vehicle
        camera = orbiting_camera(scene.camera, vehicle.yaw - vehicle.yaw_at(t), vehicle.position)
        view_projection = view_from_world(camera) @ clip_from_view(camera,
                                                                  self.width / self.height)
        return (world_from_object(self._still, t), view_projection,
                read_only(np.asarray(camera.position, dtype=np.float64)))

    def _run(self, t: float, count_coverage: bool, float_color: bool = False):
        """_run_frame, with a Ctrl-C held until the frame is done (threads.ctrl_c_held)."""
        with ctrl_c_held():
            return self._run_frame(t, count_coverage, float_color)

    def _run_frame(self, t: float, count_coverage: bool, float_color: bool = False):
        """Run every stage, once per sample; returns the image, the mesh triangle of each of
        the last pass's screen triangles, the coverage of the last pass and the float colour
        (None unless asked for).

        The float colour is the supersampling accumulator's: with one sample the shader adds
        each pixel's colour after MaxToOne to a zeroed accumulator, and resolve rounds it, so
        the image is the same bytes either way."""
        clock = time.perf_counter
        spent = dict.fromkeys(STAGES, 0.0)
        start = clock()
        if not self._compile_helper_started:
            self._compile_helper_started = True
            if self.mode != kernels.MODE_DEPTH:
                arguments = self._shade_argument_types()
                self._compile_helper = compile_beside(
                    [(shade, arguments)], here=lambda: last_passes(*arguments))
        world, view_projection, camera_position = self._placement(t)
        clip_from_object = world @ view_projection
        lighting = self._lighting._replace(camera_position=camera_position)
        mesh = self.mesh
        tangents = self._tangents if self._tangents is not None else _NO_TANGENTS
        threads = thread_count()

        def transform(part: tuple[int, int]) -> None:
            share = slice(*part)
            transform_vertices(mesh.positions[share], mesh.normals[share], tangents[share],
                               clip_from_object, world, self._guard_x, self._guard_y,
                               self._clip[share], self._world[share],
                               self._world_normals[share], self._world_tangents[share],
                               self._outcodes[share])

        run_parts(transform, contiguous(mesh.vertex_count, threads))
        spent["vertex"] += clock() - start
        band_threads = min(threads, self._bands)  # threads that claim bands, one each at least
        channels = 4 if self._transparent else 3
        image = np.empty((self.height, self.width, channels), np.uint8)
        offsets = self._sample_offsets
        samples = self.scene.render.samples
        # The course's truncation rounds the float colour its own way (compat.truncated).
        truncate = compat.TRUNCATE in self._differences and self.mode != kernels.MODE_DEPTH
        float_color = truncate or (float_color and self.mode != kernels.MODE_DEPTH)
        accumulated = samples > 1 or float_color or self._blended is not None
        accumulator = self._kept.zeros(("accumulator",), (self.height, self.width, channels)
                                       if accumulated else (0, 0, channels))
        coverage = _NO_COVERAGE
        z_range = [np.inf, -np.inf]  # depth mode: the frame's z/w range over every sample
        triangles_in = mesh.triangles
        if compat.NEAR_CULL in self._differences:
            triangles_in = read_only(compat.culled_at_near_plane(mesh.triangles, self._outcodes))
        blended_in = None
        if self._blended is not None:  # each pass draws its own triangles, the others a point
            blended_in = _collapsed(triangles_in, ~self._blended)
            triangles_in = _collapsed(triangles_in, self._blended)
        for offset_x, offset_y in offsets:
            before = clock()
            screen, band_start, band_triangles = self._setup(triangles_in, offset_x, offset_y,
                                                             threads)
            after_setup = clock()
            coverage = (np.zeros((self._screen_height, self._screen_width), np.int32)
                        if count_coverage else _NO_COVERAGE)
            visible = self._kept.zeros(("visible", "opaque"), (len(screen.areas),), np.uint8)
            taken = np.zeros(1, np.int64)  # the bands claimed so far (kernels.claim)
            run_parts(lambda _: rasterize(
                self._band_order, taken, band_start, band_triangles, screen, BAND_ROWS,
                self._msaa_offsets, self._depth, self._triangle_ids, coverage, visible,
                self._band_spans, self._alpha_test),
                range(band_threads))
            after_raster = clock()
            if blended_in is None:
                self._shade(band_threads, screen, visible, lighting, image, accumulator,
                            z_range, self._options._replace(accumulate=accumulated))
            else:
                self._shade_blended(screen, visible, blended_in, offset_x, offset_y, threads,
                                    lighting, image, accumulator)
            spent["setup"] += after_setup - before
            spent["raster"] += after_raster - after_setup
            spent["shade"] += clock() - after_raster
        color = None
        if accumulated:
            before = clock()
            rows = [np.array(part, np.int64) for part in contiguous(self.height, threads)]
            if self.mode == kernels.MODE_DEPTH:
                z_min, z_max = z_range if z_range[0] <= z_range[1] else (0.0, 0.0)
                run_parts(lambda part: resolve_depth(accumulator, samples, z_min, z_max,
                                                     self._background, self._transparent,
                                                     part, image), rows)
            else:
                run_parts(lambda part: resolve(accumulator, samples, self._transparent, part,
                                               image), rows)
            if float_color:
                color = self._float_color(accumulator, samples, image)
            if truncate:
                image[..., :3] = compat.truncated(color[..., :3])
            spent["shade"] += clock() - before
        self.timings_ms.update({stage: seconds * 1e3 for stage, seconds in spent.items()})
        return image, screen.mesh_triangle, coverage, color

    def _float_color(self, accumulator: np.ndarray, samples: int,
                     image: np.ndarray) -> np.ndarray:
        """The colour resolve rounded, in [0, 1] (its very products: the sum times 1/samples,
        or transparent, times 1/covered); alpha the covered share. With one sample and K > 1
        multisamples the shader wrote each pixel's alpha into the image, and the accumulator
        counted a covered pixel once: alpha comes from the triangle ids instead."""
        if not self._transparent:
            return accumulator * (1.0 / samples)
        covered = accumulator[..., 3:]
        color = accumulator[..., :3] * np.where(covered > 0.0, 1.0 / np.maximum(covered, 1.0),
                                                0.0)
        if samples > 1 or self._blended is not None:  # composited: alpha is accumulated
            alpha = covered / samples
        else:
            alpha = (self._triangle_ids >= 0).mean(axis=-1, keepdims=True)
            image[..., 3] = np.rint(alpha[..., 0] * 255.0).astype(np.uint8)
        return np.concatenate([color, alpha], axis=-1)

    def _attributes(self, count: int, role: str = "opaque") -> Attributes:
        """Room for the attribute planes of `count` screen triangles, for what the mode needs;
        the memory of the last frame's of the same role (the opaque or the blended triangles)."""
        def empty(name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
            return self._kept.empty(("attributes", role, name), shape, dtype)

        def planes(name: str, components: int, needed: bool) -> np.ndarray:
            return empty(name, (count if needed else 0, components, 4))

        return Attributes(
            one_over_w=empty("one_over_w", (count, 3)), normal=planes("normal", 3, True),
            face_normal=empty("face_normal", (count, 3)), uv=planes("uv", 2, self._needs_uv),
            tangent=planes("tangent", 3, self._normal_map),
            handedness=planes("handedness", 1, self._normal_map),
            world=planes("world", 3, self._needs_world),
            color=planes("color", 3, self._vertex_colors),
            material=empty("material", (count,), np.int32),
            origin=empty("origin", (count, 2)))

    def _set_up_attributes(self, visible: np.ndarray, screen, options: ShadeOptions,
                           attributes: Attributes) -> None:
        """kernels.shade.setup_attributes of the visible screen triangles, on every thread: the
        triangles cut into ATTRIBUTE_CHUNKS_PER_THREAD chunks a thread, each thread claiming the
        next chunk left (the visible ones bunch together where the model faces the camera)."""
        count = len(visible)
        threads = max(1, min(thread_count(), count))
        chunks = np.array(contiguous(count, ATTRIBUTE_CHUNKS_PER_THREAD * threads),
                          np.int64).reshape(-1, 2)
        taken = np.zeros(1, np.int64)
        run_parts(lambda _: setup_attributes(chunks, taken, visible, screen, self._world_mesh,
                                             options, attributes),
                  range(threads))

    def _shade_argument_types(self) -> tuple:
        """Arguments of kernels.shade.shade of the types every frame passes it, for no work
        (rastercli.compiling compiles the kernel for their types)."""
        channels = 4 if self._transparent else 3
        return (self._claimed_bands(1, self._band_spans)[0], self._triangle_ids,
                self._attributes(0), self._textures, self._lighting,
                self._options._replace(accumulate=True), np.empty((0, 0, channels), np.uint8),
                np.zeros((0, 0, channels)))

    def _shading_compiled(self) -> None:
        """Before the first call of the shading kernel: wait for the helper compiling it."""
        if self._compile_helper is not None:
            self._compile_helper.wait()
            self._compile_helper = None

    def _setup(self, triangles: np.ndarray, offset_x: float, offset_y: float, threads: int,
               role: str = "opaque"):
        """Clip, cull, snap and bin the mesh triangles (M, 3) for one sample position: the
        ScreenTriangles, band_start and band_triangles (kernels.setup), each thread claiming the
        next chunk of triangles left. The ScreenTriangles are in the memory of the last
        frame's of the same role (the opaque or the blended triangles)."""
        bounds, slots, clip_slots = plan_setup(triangles, self._outcodes,
                                               SETUP_CHUNKS_PER_THREAD * threads)
        screen = screen_triangles(
            int(slots[-1]), int(clip_slots[-1]),
            lambda name, shape, dtype: self._kept.empty(("screen", role, name), shape, dtype))
        used = np.zeros(len(bounds) - 1, np.int64)
        taken = np.zeros(1, np.int64)  # the chunks claimed so far (kernels.claim)
        run_parts(lambda _: setup_chunks(
            taken, bounds, slots, clip_slots, triangles, self._clip, self._outcodes,
            self._screen_width, self._screen_height, offset_x, offset_y, self._grid,
            self._sample_reach, self._guard_x, self._guard_y, self._cull, self._double_sided,
            screen, used),
            range(min(threads, len(used))))
        band_start, band_triangles = bin_triangles(screen, slots, used,
                                                   self._screen_height, BAND_ROWS)
        return screen, band_start, band_triangles

    def _claimed_bands(self, threads: int, spans: np.ndarray) -> list[Bands]:
        """The Bands of one shading pass for each of `threads` calls: one order of every band
        and one counter, so that each call claims the next band left (kernels.claim)."""
        shared = Bands(order=self._band_order, taken=np.zeros(1, np.int64), rows=BAND_ROWS,
                       spans=spans)
        return [shared] * threads

    def _shade(self, band_threads: int, screen, visible, lighting, image, accumulator, z_range,
               options: ShadeOptions) -> None:
        shares = self._claimed_bands(band_threads, self._band_spans)
        if self.mode == kernels.MODE_DEPTH:
            found = [np.array([np.inf, -np.inf]) for _ in shares]
            run_parts(lambda job: depth_range(job[0], self._triangle_ids, self._depth, job[1]),
                      list(zip(self._claimed_bands(band_threads, self._band_spans), found)))
            low, high = min(f[0] for f in found), max(f[1] for f in found)
            covered = low <= high  # some sample of this pass is covered
            if covered:
                z_range[0] = min(z_range[0], float(low))
                z_range[1] = max(z_range[1], float(high))
            if options.accumulate:
                run_parts(lambda bands: accumulate_depth(
                    bands, self._triangle_ids, self._depth, options.grid_shift,
                    accumulator), shares)
            else:
                z_min, z_max = z_range if covered else (0.0, 0.0)
                run_parts(lambda bands: shade_depth(bands, self._triangle_ids, self._depth,
                                                    z_min, z_max, options, image), shares)
            return
        attributes = self._attributes(len(screen.areas))
        self._set_up_attributes(visible, screen, options, attributes)
        self._shading_compiled()
        run_parts(lambda bands: shade(bands, self._triangle_ids, attributes, self._textures,
                                      lighting, options, image, accumulator),
                  shares)

    def _shade_blended(self, screen, visible, blended_in, offset_x, offset_y, threads, lighting,
                       image, accumulator) -> None:
        """Shade one pass with blended triangles (kernels.blend): the opaque colour of every
        sample, then the blended triangles (blended_in, the others a point) set up, peeled in
        layers and composited far to near, and each pixel's samples into the accumulator. The
        peel takes the bands dealt out in turn (threads.interleaved); shading claims them."""
        band_shares = interleaved(self._bands, threads)
        colors = self._sample_colors
        shaded = self._shaded
        transparent = self._transparent
        rows = [np.array(part, np.int64) for part in contiguous(self._screen_height, threads)]
        # One multisample at a time, each alone: a fragment is shaded at the pixel centre
        # whatever sample it covers, so this is the colour multisampling gives that sample.
        alone = self._options._replace(accumulate=True, grid_shift=0, transparent=False)

        def shade_samples(triangle_ids, attributes, spans, then) -> None:
            self._shading_compiled()
            for j in range(triangle_ids.shape[2]):
                sample_ids = (triangle_ids if triangle_ids.shape[2] == 1
                              else np.ascontiguousarray(triangle_ids[:, :, j:j + 1]))
                shaded.fill(0.0)
                run_parts(lambda bands: shade(bands, sample_ids, attributes, self._textures,
                                              lighting, alone, image, shaded),
                          self._claimed_bands(len(band_shares), spans))
                run_parts(lambda part: then(j, part), rows)

        attributes = self._attributes(len(screen.areas))
        self._set_up_attributes(visible, screen, alone, attributes)
        shade_samples(self._triangle_ids, attributes, self._band_spans,
                      lambda j, part: start_colors(j, self._triangle_ids, shaded, transparent,
                                                   part, colors))
        blend_screen, band_start, band_triangles = self._setup(blended_in, offset_x, offset_y,
                                                               threads, "blended")
        attributes = self._attributes(len(blend_screen.areas), "blended")
        spans = np.empty((self._bands, 2), np.int64)
        behind, layer = opaque_layer(self._depth), self._layers[0]
        spare = self._layers[1]
        while True:
            visible = self._kept.zeros(("visible", "blended"), (len(blend_screen.areas),),
                                       np.uint8)
            covered = [0] * len(band_shares)

            def peel_share(index: int) -> None:
                covered[index] = peel(band_shares[index], band_start, band_triangles,
                                      blend_screen, BAND_ROWS, self._msaa_offsets, behind,
                                      layer, self._blend_alpha, visible, spans)

            run_parts(peel_share, range(len(band_shares)))
            if sum(covered) == 0:
                break
            self._set_up_attributes(visible, blend_screen, alone, attributes)
            shade_samples(layer.triangle_ids, attributes, spans,
                          lambda j, part: composite(j, layer, shaded, part, colors))
            behind, layer, spare = layer, spare, layer
        out_rows = [np.array(part, np.int64) for part in contiguous(self.height, threads)]
        run_parts(lambda part: accumulate_colors(colors, self._grid, transparent, part,
                                                 accumulator), out_rows)


def _collapsed(triangles: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """triangles (M, 3) int32 with those in mask made a point at their first corner: setup
    rejects them, and the others keep their index."""
    return read_only(np.where(mask[:, None], triangles[:, :1], triangles).astype(np.int32))


def render(scene: Scene, t: float = 0.0) -> np.ndarray:
    """Render one frame of a scene (builds a Renderer; use Renderer for many frames)."""
    return Renderer(scene).render(t)

