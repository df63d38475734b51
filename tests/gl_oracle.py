"""An oracle nobody here wrote: the render spec (docs/render-spec.md) on OpenGL, Mesa's llvmpipe
through moderngl.

A test helper, not a runtime dependency. The rasterization (clipping, snapping, coverage, depth
test, perspective-correct interpolation) is Mesa's; the shaders below implement the spec's
PixelShading. Only the mesh arrays (rastercli.mesh: read_obj, compute_tangents), the texture
decoding (rastercli.textures.load_texture) and the matrices (rastercli.transforms) are shared with
rastercli: the OBJ reader and the matrices are tested elsewhere; what this checks is the rest.

    render_gl(scene, t)            -> (H, W, 3) uint8
    GLRenderer(scene).render(t)    -> the same; build once, render many frames (for timing)

How the spec's conventions map to GL
------------------------------------
- Row vectors. The spec's matrices act as `p · M`; the C-order bytes of M uploaded into a GLSL
  mat4 (column-major) are M transposed, and `M^T · p^T = (p · M)^T`: the shader writes `G * p`.
- Screen y down. The spec maps `y = (1 - ndc.y)/2 · H` with row 0 at the top; GL's window y is
  `(1 + ndc.y)/2 · H`, counted from the bottom row. The vertex shader negates clip y, so GL's window
  y equals the spec's screen y, and the framebuffer's first row in memory (GL's y = 0) is the
  spec's row 0: the read-back needs no mirroring.
- Front faces. The spec's front face has `(x1-x0)(y2-y0) - (y1-y0)(x2-x0) > 0` in its y-down screen
  coordinates ("clockwise on screen"). After the y flip those are GL's window coordinates, where
  the same positive signed area is what GL calls counter-clockwise: front_face = "ccw".
- Clipping. GL clips to -w ≤ z ≤ w by default; the spec (D3D) clips at z = 0. glClipControl(
  GL_LOWER_LEFT, GL_ZERO_TO_ONE) (GL 4.5, llvmpipe has it) makes GL clip at 0 ≤ z ≤ w and take
  window depth = z/w, the spec's depth. Without it the vertex shader writes z' = 2z - w, which
  clips at the same planes and gives window depth (z'/w + 1)/2 = z/w (with one more rounding).
- Depth. A 32-bit float depth buffer (moderngl makes 24-bit unorm ones; where the context has
  GL 4.5 the storage is respecified to GL_DEPTH_COMPONENT32F), drawn in triangle index order with
  a strict test, so equal depths keep the earlier triangle, as the spec says. The spec's z/w is
  float64; stored as float32 it is 0.998… for the default scene, where one ulp (6e-8) is 1.5e-3
  units of distance at 50 units (the vehicle is 28 long): parts that close z-fight. So by default
  the oracle stores the reversed depth 1 - z/w ("reversed-Z"): the clip matrix's z column is
  replaced by (w column - z column), formed in float64, so GL's z' = w - z, its window depth is
  1 - z/w, the test is GL_GREATER against a buffer cleared to 0, and float32 has ~1e-10
  resolution there. The order of depths, the ties and the clip planes (0 ≤ z' ≤ w is 0 ≤ z ≤ w)
  are unchanged: it is the same depth test, resolved finer. `reversed_z=False` gives the
  textbook GL_LESS on z/w against a buffer cleared to 1.0.
- Far plane. The spec keeps a pixel with z/w == 1 exactly and rejects z/w > 1; GL clips geometry
  at z/w = 1 and the strict test against the cleared value (0 reversed, 1.0 textbook: GL clamps
  clear values to [0, 1], so "+inf" cannot be had) then also drops z/w == 1 exactly. Only
  geometry exactly on the far plane can differ.
- Attributes and depth are interpolated by llvmpipe over the triangle as the vertex shader gave
  it, while rastercli interpolates over the triangle snapped to the 1/256-pixel grid (coverage
  is the snapped triangle's in both). The spec does not say which; the difference moves a
  texel boundary by up to ~1/512 pixel times the uv gradient. `presnap=True` snaps in the vertex
  shader (not clipped vertices) so that GL interpolates over the snapped triangle too: a
  diagnostic that isolates this from everything else.
- Colour. The fragment shader writes the shaded colour after MaxToOne, unquantized, into an RGBA32F
  target, with gl_FragCoord.z (the stored depth) in alpha; alpha is cleared to -1, which marks
  uncovered pixels. numpy then does `round(clamp(c, 0, 1) · 255)` (np.rint, as rastercli) and the
  background, and, in depth mode, zmin/zmax of z/w over the covered pixels: GL's own 8-bit
  conversion plays no part.
- Textures. Nearest (the default): integer (usampler2D) RGB8 textures, row 0 of the image
  uploaded first, read with texelFetch at `(floor(u·W) mod W, floor(v·H) mod H)`: exactly the
  spec's nearest sampling with repeat wrapping, row 0 at the top; values / 255. Bilinear and
  trilinear are GL's own: normalized RGB8 textures, repeat wrapping, GL_LINEAR, or
  GL_LINEAR_MIPMAP_LINEAR on the mipmaps glGenerateMipmap makes (GL 4.6 §8.14: the same λ and the
  same blend of levels floor(λ) and floor(λ) + 1 as the spec, but with llvmpipe's own LOD, taken
  from finite differences over 2×2 pixel quads rather than analytic derivatives, and its own
  fixed-point filter weights). Anisotropic is that with GL_TEXTURE_MAX_ANISOTROPY set to the
  scene's max_anisotropy: llvmpipe's own probe count, placement and weights along the footprint
  (ARB_texture_filter_anisotropic leaves them to the implementation). So these agree with
  rastercli to a bar, not to the byte.
- PixelShading as the spec writes it, edge rules included: 0^0 = 1 explicitly (GLSL leaves
  pow(0, 0) undefined); a zero-length interpolated normal falls back to the face normal (the
  object-space cross(p1 - p0, p2 - p0) per triangle in a float texture, fetched by
  gl_PrimitiveID, which survives clipping, and turned by the World 3×3); a zero tangent to the
  perpendicular rastercli.mesh picks. The maps each mode reads are the spec's ("PixelShading"):
  observed area reads the normal map when it is on (and only it), and no map when it is off.
- Multisampling (`samples` > 1, unorm8 output only, for timing): a multisampled RGBA8 target
  resolved into a single-sampled one by a blit, as a GL application does; GL's sample positions,
  not rastercli's.
- Precision. Everything on the GL side is float32 (rastercli shades in float64).
"""

from __future__ import annotations

import ctypes
import functools
import os

import numpy as np

from rastercli.mesh import compute_tangents, read_obj
from rastercli.scene import Scene
from rastercli.pipeline import MODE_TAGS
from rastercli.textures import load_texture
from rastercli.transforms import clip_from_view, view_from_world, world_from_object

# GL enums used through ctypes (moderngl does not expose them).
_GL_LOWER_LEFT = 0x8CA1
_GL_ZERO_TO_ONE = 0x935F
_GL_CLIP_DEPTH_MODE = 0x935D
_GL_DEPTH_COMPONENT32F = 0x8CAC
_FACE_TEXTURE_WIDTH = 1024
_FILTERS = ("nearest", "bilinear", "trilinear", "anisotropic")
_SURFACE_MAPS = {"observed-area": (), "depth": (), "diffuse": ("diffuse",),
                 "specular": ("specular", "gloss"), "combined": ("diffuse", "specular", "gloss")}


def spec_maps(mode: str, normal_map: bool) -> tuple[str, ...]:
    """The maps a mode reads (render spec, "PixelShading"): the normal map in every mode that
    shades with n when it is on, observed area included; depth reads none."""
    if mode == "depth":
        return ()
    return _SURFACE_MAPS[mode] + (("normal",) if normal_map else ())


class GLUnavailable(RuntimeError):
    """No OpenGL 3.3+ context could be made (no EGL, no Mesa drivers): tests skip, saying why."""


def standalone_context():
    """A new standalone EGL context (OpenGL 3.3+), current from its creation. Raises
    GLUnavailable, saying why, when there is none."""
    try:
        import moderngl
    except ImportError as exc:
        raise GLUnavailable(f"moderngl is not installed ({exc})") from None
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as exc:  # glcontext raises plain Exceptions naming the EGL failure
        raise GLUnavailable(f"no standalone EGL context: {exc}") from None


class _Context:
    """One standalone EGL context per process, shared by every GLRenderer."""

    def __init__(self):
        import moderngl

        self.ctx = standalone_context()
        self.moderngl = moderngl
        self.renderer = self.ctx.info.get("GL_RENDERER", "?")
        self.version = self.ctx.info.get("GL_VERSION", "?")
        self._egl = ctypes.CDLL("libEGL.so.1")
        self._egl.eglGetProcAddress.restype = ctypes.c_void_p
        self._egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        self.clip_control = self._set_clip_control()

    def function(self, name: str, *argtypes):
        address = self._egl.eglGetProcAddress(name.encode())
        return ctypes.CFUNCTYPE(None, *argtypes)(address) if address else None

    def _set_clip_control(self) -> bool:
        """glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE) where the context has it; True if set."""
        if self.ctx.version_code < 450 and "GL_ARB_clip_control" not in self.ctx.extensions:
            return False
        clip_control = self.function("glClipControl", ctypes.c_uint, ctypes.c_uint)
        get_integer = self.function("glGetIntegerv", ctypes.c_uint, ctypes.POINTER(ctypes.c_int))
        if clip_control is None or get_integer is None:
            return False
        clip_control(_GL_LOWER_LEFT, _GL_ZERO_TO_ONE)
        value = ctypes.c_int(0)
        get_integer(_GL_CLIP_DEPTH_MODE, ctypes.byref(value))
        return value.value == _GL_ZERO_TO_ONE

    def float_depth_renderbuffer(self, size):
        """A depth renderbuffer with GL_DEPTH_COMPONENT32F storage (moderngl's are 24-bit)."""
        buffer = self.ctx.depth_renderbuffer(size)
        storage = self.function("glNamedRenderbufferStorage", ctypes.c_uint, ctypes.c_uint,
                                ctypes.c_int, ctypes.c_int)
        if storage is not None:
            storage(buffer.glo, _GL_DEPTH_COMPONENT32F, size[0], size[1])
        return buffer


@functools.lru_cache(maxsize=1)
def _shared_context() -> _Context:
    return _Context()


def gl_context_or_reason() -> tuple[_Context | None, str]:
    """The shared context, or None and why it cannot be had."""
    try:
        return _shared_context(), ""
    except GLUnavailable as exc:
        _shared_context.cache_clear()
        return None, str(exc)


_VERTEX_SHADER = """
uniform mat4 clip_from_object;   // the spec's row-vector World·View·Projection, C-order bytes
uniform mat4 world_from_object;  // so GLSL sees the transposes: p·M == M^T * p
uniform vec2 viewport_size;

in vec3 in_position;
in vec3 in_normal;
out vec3 v_normal;
#if NEEDS_VIEW
out vec3 v_world;
#endif
#if NEEDS_UV
in vec2 in_uv;
out vec2 v_uv;
#endif
#if NORMAL_MAP
in vec3 in_tangent;
in float in_handedness;
out vec3 v_tangent;
out float v_handedness;
#endif

vec3 unit_or_zero(vec3 a) {
    float length_a = length(a);
    return length_a > 1e-30 ? a / length_a : vec3(0.0);
}

void main() {
    vec4 clip = clip_from_object * vec4(in_position, 1.0);
#if PRESNAP
    // Snap to rastercli's 1/256-pixel grid here, so that llvmpipe (whose own snap then changes
    // nothing) interpolates attributes over the snapped triangle too. Diagnostic only.
    if (clip.w > 0.0) {
        vec2 screen = (vec2(clip.x, -clip.y) / clip.w + 1.0) * 0.5 * viewport_size;
        screen = roundEven(screen * 256.0) / 256.0;
        clip.xy = (screen / viewport_size * 2.0 - 1.0) * vec2(1.0, -1.0) * clip.w;
    }
#endif
#if CLIP_CONTROL
    gl_Position = vec4(clip.x, -clip.y, clip.z, clip.w);
#else
    gl_Position = vec4(clip.x, -clip.y, 2.0 * clip.z - clip.w, clip.w);
#endif
    mat3 rotation = mat3(world_from_object);  // uniform scale: the 3x3 part is the normal matrix
    v_normal = unit_or_zero(rotation * in_normal);
#if NEEDS_VIEW
    v_world = (world_from_object * vec4(in_position, 1.0)).xyz;
#endif
#if NEEDS_UV
    v_uv = in_uv;
#endif
#if NORMAL_MAP
    v_tangent = unit_or_zero(rotation * in_tangent);
    v_handedness = in_handedness;
#endif
}
"""

_FRAGMENT_SHADER = """
uniform vec3 light;          // unit direction from the light
uniform float intensity;
uniform float shininess;
uniform vec3 ambient;
uniform vec3 camera_position;
uniform mat4 world_from_object;
#if FILTERED
#define MAP sampler2D
#else
#define MAP usampler2D
#endif
uniform MAP diffuse_map;
uniform MAP normal_map;
uniform MAP specular_map;
uniform MAP gloss_map;
uniform sampler2D face_normals;  // object-space cross(p1 - p0, p2 - p0) per triangle

in vec3 v_normal;
#if NEEDS_VIEW
in vec3 v_world;
#endif
#if NEEDS_UV
in vec2 v_uv;
#endif
#if NORMAL_MAP
in vec3 v_tangent;
in float v_handedness;
#endif
layout(location = 0) out vec4 frag;
#if WITH_IDS
layout(location = 1) out int frag_id;
#endif

const float INV_PI = 0.31830988618379067;

#if FILTERED
// GL's own filtering (GL_LINEAR or GL_LINEAR_MIPMAP_LINEAR), repeat wrapping.
vec3 texel(sampler2D map, vec2 uv) {
    return texture(map, uv).rgb;
}
#else
// Nearest texel, repeat wrapping, row 0 at the top (row 0 of the image is uploaded first).
// floor(x) - size·floor(x/size) is the non-negative modulo, exact for |x| < 2^24.
vec3 texel(usampler2D map, vec2 uv) {
    ivec2 size = textureSize(map, 0);
    vec2 fsize = vec2(size);
    vec2 cell = floor(uv * fsize);
    cell = cell - fsize * floor(cell / fsize);
    ivec2 ij = clamp(ivec2(cell), ivec2(0), size - 1);
    return vec3(texelFetch(map, ij, 0).rgb) / 255.0;
}
#endif

bool normalize_into(inout vec3 a) {
    float length_a = length(a);
    if (length_a <= 1e-20) return false;
    a = a / length_a;
    return true;
}

// The spec's "any unit vector perpendicular to n", as rastercli.mesh picks it.
vec3 perpendicular(vec3 n) {
    vec3 a = abs(n);
    vec3 axis = (a.x <= a.y && a.x <= a.z) ? vec3(1.0, 0.0, 0.0)
              : (a.y <= a.z ? vec3(0.0, 1.0, 0.0) : vec3(0.0, 0.0, 1.0));
    vec3 p = axis - n * dot(n, axis);
    normalize_into(p);
    return p;
}

void main() {
    vec3 n = v_normal;
    if (!normalize_into(n)) {  // a zero-length normal falls back to the face normal
        ivec2 at = ivec2(gl_PrimitiveID % FACE_TEXTURE_WIDTH, gl_PrimitiveID / FACE_TEXTURE_WIDTH);
        n = mat3(world_from_object) * texelFetch(face_normals, at, 0).xyz;
        normalize_into(n);
    }
#if NEEDS_UV
    vec2 uv = v_uv;
#endif
#if NORMAL_MAP
    vec3 t = v_tangent;
    if (!normalize_into(t)) t = perpendicular(n);
    float sign_h = v_handedness < 0.0 ? -1.0 : 1.0;
    vec3 b = sign_h * cross(n, t);
    vec3 s = 2.0 * texel(normal_map, uv) - 1.0;
    vec3 mapped = s.x * t + s.y * b + s.z * n;
    if (normalize_into(mapped)) n = mapped;
#endif
    float observed_area = max(0.0, -dot(n, light));
    vec3 c = vec3(0.0);
#if MODE == 0
    c = vec3(observed_area);
#endif
#if MODE == 1 || MODE == 3
    c += texel(diffuse_map, uv) * (intensity * INV_PI * observed_area);
#endif
#if NEEDS_VIEW
    vec3 view = v_world - camera_position;
    normalize_into(view);
    vec3 r = reflect(light, n);  // L - 2 (n·L) n
    float cosine = max(0.0, -dot(r, view));
    float exponent = texel(gloss_map, uv).r * shininess;
    // GLSL leaves pow(0, 0) undefined; the spec says 0^0 = 1.
    float phong = exponent == 0.0 ? 1.0 : (cosine == 0.0 ? 0.0 : pow(cosine, exponent));
    c += texel(specular_map, uv) * (phong * observed_area);
#endif
#if MODE == 3
    c += ambient;
#endif
    float top = max(c.r, max(c.g, c.b));  // MaxToOne
    if (top > 1.0) c /= top;
    frag = vec4(c, gl_FragCoord.z);
#if WITH_IDS
    frag_id = gl_PrimitiveID;
#endif
}
"""


def _matrix_bytes(m: np.ndarray) -> bytes:
    """A row-vector matrix for a GLSL mat4: its C-order bytes are read column-major, i.e. as M^T."""
    return np.ascontiguousarray(m, dtype=np.float32).tobytes()


class GLRenderer:
    """Renders frames of one scene with OpenGL. Build once (mesh, maps, shaders, buffers), then
    `render(t)` does a whole frame: uniforms, clear, draw, read-back, quantize.

    `output="float"` (default) is the oracle: RGBA32F target quantized in numpy. `output="unorm8"`
    lets GL convert to an RGBA8 target itself, as an ordinary GL application would; it is there
    for timing (tests/gl_timing.py) and is not used by the cross-check. Depth mode is always
    float. The texture filter is the scene's render.filter unless `texture_filter` says
    otherwise (GL has trilinear whether or not the scene takes it); `samples` > 1 (unorm8 only)
    multisamples. `mesh`: a rastercli Mesh to draw instead of reading the scene's OBJ (a model
    file's, with the tangents it gives). Raises GLUnavailable when no context can be made.
    """

    def __init__(self, scene: Scene, output: str = "float", with_ids: bool = False,
                 reversed_z: bool = True, presnap: bool = False, samples: int = 1,
                 texture_filter: str | None = None, mesh=None):
        if output not in ("float", "unorm8"):
            raise ValueError(f"output must be 'float' or 'unorm8', got {output!r}")
        if samples > 1 and (output != "unorm8" or with_ids or scene.shading.mode == "depth"):
            raise ValueError("multisampling is for unorm8 colour output only")
        texture_filter = texture_filter or scene.render.filter
        if texture_filter not in _FILTERS:
            raise ValueError(f"no GL filter for {texture_filter!r}")
        filtered = texture_filter != "nearest"
        self.samples = samples
        self.scene = scene
        self.reversed_z = reversed_z
        self.gl = _shared_context()
        ctx = self.gl.ctx
        self.ctx = ctx
        mode = scene.shading.mode
        self.mode = mode
        self.width, self.height = scene.render.width, scene.render.height
        self.output = "float" if mode == "depth" else output
        maps = spec_maps(mode, scene.shading.normal_map)
        normal_mapped = "normal" in maps
        needs_uv = bool(maps)
        needs_view = mode in ("specular", "combined")

        mesh = read_obj(scene.vehicle.mesh) if mesh is None else mesh
        self.mesh = mesh
        columns = [mesh.positions, mesh.normals]
        attributes = ["in_position", "in_normal"]
        if needs_uv:
            columns.append(mesh.uvs)
            attributes.append("in_uv")
        if normal_mapped:
            tangents, handedness = compute_tangents(mesh)
            columns += [tangents, handedness[:, None]]
            attributes += ["in_tangent", "in_handedness"]
        vertices = np.ascontiguousarray(np.concatenate(columns, axis=1), dtype=np.float32)

        defines = {
            "MODE": MODE_TAGS[mode], "NEEDS_UV": int(needs_uv), "NEEDS_VIEW": int(needs_view),
            "NORMAL_MAP": int(normal_mapped), "CLIP_CONTROL": int(self.gl.clip_control),
            "FACE_TEXTURE_WIDTH": _FACE_TEXTURE_WIDTH, "WITH_IDS": int(with_ids),
            "PRESNAP": int(presnap), "FILTERED": int(filtered),
        }
        header = "#version 330\n" + "".join(f"#define {k} {v}\n" for k, v in defines.items())
        self.program = ctx.program(vertex_shader=header + _VERTEX_SHADER,
                                   fragment_shader=header + _FRAGMENT_SHADER)
        self._vbo = ctx.buffer(vertices.tobytes())
        self._ibo = ctx.buffer(np.ascontiguousarray(mesh.triangles, dtype=np.int32).tobytes())
        present = [a for a in attributes if a in self.program]
        # Attributes the compiler dropped are skipped by moderngl's "x" padding.
        sizes = {"in_position": 3, "in_normal": 3, "in_uv": 2, "in_tangent": 3, "in_handedness": 1}
        fmt = " ".join(f"{sizes[a]}f" if a in present else f"{sizes[a] * 4}x" for a in attributes)
        self.vao = ctx.vertex_array(self.program, [(self._vbo, fmt, *present)], self._ibo,
                                    index_element_size=4)

        self._textures = []
        moderngl = self.gl.moderngl
        dtype = "f1" if filtered else "u1"  # normalized for GL's filtering, integer for texelFetch
        for unit, kind in enumerate(("diffuse", "normal", "specular", "gloss")):
            name = f"{kind}_map"
            value = getattr(scene.vehicle.textures, kind)
            if kind in maps and isinstance(value, tuple):  # a constant, to the nearest byte
                pixels = np.rint(np.asarray([[value]]) * 255.0).astype(np.uint8)
                tex = ctx.texture((1, 1), 3, pixels.tobytes(), dtype=dtype, alignment=1)
            elif kind in maps:
                pixels = load_texture(scene.texture_path(kind))
                tex = ctx.texture((pixels.shape[1], pixels.shape[0]), 3, pixels.tobytes(),
                                  dtype=dtype, alignment=1)
            else:
                tex = ctx.texture((1, 1), 3, bytes(3), dtype=dtype, alignment=1)
            if texture_filter in ("trilinear", "anisotropic"):
                tex.build_mipmaps()  # glGenerateMipmap
                tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
                if texture_filter == "anisotropic":  # GL_TEXTURE_MAX_ANISOTROPY
                    tex.anisotropy = float(scene.render.max_anisotropy)
            elif texture_filter == "bilinear":
                tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            else:
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            tex.use(unit)
            self._textures.append((unit, tex))
            if name in self.program:
                self.program[name].value = unit
        # Object-space face normals for the zero-normal fallback, one texel per triangle.
        p = mesh.positions.astype(np.float64)[mesh.triangles]
        faces = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        rows = -(-len(faces) // _FACE_TEXTURE_WIDTH)
        grid = np.zeros((rows * _FACE_TEXTURE_WIDTH, 3), np.float32)
        grid[:len(faces)] = faces
        face_tex = ctx.texture((_FACE_TEXTURE_WIDTH, rows), 3, grid.tobytes(), dtype="f4")
        face_tex.filter = (self.gl.moderngl.NEAREST, self.gl.moderngl.NEAREST)
        face_tex.use(4)
        self._textures.append((4, face_tex))
        if "face_normals" in self.program:
            self.program["face_normals"].value = 4

        camera = scene.camera
        self._view_projection = view_from_world(camera) @ clip_from_view(
            camera, self.width / self.height)
        uniforms = {
            "light": scene.light.unit_direction, "intensity": scene.light.intensity,
            "shininess": scene.shading.shininess, "ambient": scene.shading.ambient,
            "camera_position": camera.position, "viewport_size": (self.width, self.height),
        }
        for name, value in uniforms.items():
            if name in self.program:
                self.program[name].value = value

        size = (self.width, self.height)
        color_dtype = "f4" if self.output == "float" else "f1"
        self._color = ctx.renderbuffer(size, 4, dtype=color_dtype)
        self._depth = self.gl.float_depth_renderbuffer(size)
        attachments = [self._color]
        self._ids = None
        if with_ids:
            self._ids = ctx.renderbuffer(size, 1, dtype="i4")
            attachments.append(self._ids)
            self._id_pixels = np.empty((self.height, self.width), np.int32)
        self._resolved = None
        if samples > 1:
            # Draw into multisampled buffers; read from a single-sampled copy (the resolve).
            self._color = ctx.renderbuffer(size, 4, samples=samples, dtype=color_dtype)
            self._depth = ctx.depth_renderbuffer(size, samples=samples)
            attachments = [self._color]
            self._resolved_color = ctx.renderbuffer(size, 4, dtype=color_dtype)
            self._resolved = ctx.framebuffer(color_attachments=[self._resolved_color])
        self.fbo = ctx.framebuffer(color_attachments=attachments, depth_attachment=self._depth)
        self._pixels = np.empty((self.height, self.width, 4),
                                np.float32 if self.output == "float" else np.uint8)
        self._background = np.rint(np.asarray(scene.render.background) * 255.0).astype(np.uint8)
        self._cull = scene.render.cull

    @property
    def description(self) -> str:
        return f"{self.gl.renderer}, {self.gl.version}, clip control {self.gl.clip_control}"

    def _draw(self, t: float) -> None:
        ctx = self.ctx
        moderngl = self.gl.moderngl
        world = world_from_object(self.scene.vehicle, t)
        clip = world @ self._view_projection
        if self.reversed_z:
            clip = clip.copy()
            clip[:, 2] = clip[:, 3] - clip[:, 2]  # z' = w - z, so z'/w = 1 - z/w (float64)
        self.program["clip_from_object"].write(_matrix_bytes(clip))
        if "world_from_object" in self.program:
            self.program["world_from_object"].write(_matrix_bytes(world))
        for unit, tex in self._textures:
            tex.use(unit)
        self.fbo.use()
        ctx.viewport = (0, 0, self.width, self.height)
        flags = moderngl.DEPTH_TEST
        if self._cull != "none":
            flags |= moderngl.CULL_FACE
            ctx.cull_face = self._cull
        ctx.enable_only(flags)
        ctx.front_face = "ccw"  # the spec's clockwise-on-screen, after the y flip (module doc)
        ctx.depth_func = ">" if self.reversed_z else "<"
        r, g, b = self.scene.render.background
        self.fbo.clear(r, g, b, -1.0 if self.output == "float" else 0.0,
                       depth=0.0 if self.reversed_z else 1.0)
        self.vao.render(moderngl.TRIANGLES)
        dtype = "f4" if self.output == "float" else "f1"
        source = self.fbo
        if self._resolved is not None:
            ctx.copy_framebuffer(self._resolved, self.fbo)  # glBlitFramebuffer: the resolve
            source = self._resolved
        source.read_into(self._pixels, components=4, dtype=dtype)
        if self._ids is not None:
            self.fbo.read_into(self._id_pixels, components=1, attachment=1, dtype="i4")

    def _z_over_w(self, stored: np.ndarray) -> np.ndarray:
        """The spec's z/w (float64) from the stored window depth."""
        z = stored.astype(np.float64)
        return 1.0 - z if self.reversed_z else z

    def render_buffers(self, t: float = 0.0) -> dict[str, np.ndarray]:
        """The frame's float colour (H, W, 3) after MaxToOne, depth z/w (H, W, +inf where
        uncovered), coverage mask and, when built with_ids, the visible mesh triangle (H, W; -1
        where uncovered), before quantization (float output only)."""
        if self.output != "float":
            raise ValueError("render_buffers needs output='float'")
        self._draw(t)
        covered = self._pixels[..., 3] >= 0.0
        depth = np.where(covered, self._z_over_w(self._pixels[..., 3]), np.inf)
        buffers = {"color": self._pixels[..., :3].copy(), "depth": depth, "covered": covered}
        if self._ids is not None:
            buffers["triangle_ids"] = np.where(covered, self._id_pixels, -1)
        return buffers

    def render(self, t: float = 0.0) -> np.ndarray:
        """The frame at time t seconds: a new (height, width, 3) uint8 array."""
        self._draw(t)
        if self.output == "unorm8":
            return self._pixels[..., :3].copy()
        pixels = self._pixels
        covered = pixels[..., 3] >= 0.0
        if self.mode == "depth":
            z = self._z_over_w(pixels[..., 3])
            if covered.any():
                z_min, z_max = float(z[covered].min()), float(z[covered].max())
            else:
                z_min = z_max = 0.0
            span = z_max - z_min
            gray = (z - z_min) * (1.0 / span if span > 0.0 else 0.0)
            value = np.rint(np.clip(gray, 0.0, 1.0) * 255.0).astype(np.uint8)
            image = np.repeat(value[..., None], 3, axis=2)
        else:
            image = np.rint(np.clip(pixels[..., :3].astype(np.float64), 0.0, 1.0)
                            * 255.0).astype(np.uint8)
        image[~covered] = self._background
        return image

    def release(self) -> None:
        resolved = (self._resolved, self._resolved_color) if self._resolved is not None else ()
        for obj in (self.vao, self.program, self._vbo, self._ibo, self.fbo, self._color,
                    self._depth, self._ids, *resolved, *(tex for _, tex in self._textures)):
            if obj is not None:
                obj.release()


def render_gl(scene: Scene, t: float = 0.0) -> np.ndarray:
    """One frame of a scene through OpenGL: (H, W, 3) uint8. Raises GLUnavailable."""
    renderer = GLRenderer(scene)
    try:
        return renderer.render(t)
    finally:
        renderer.release()


def llvmpipe_threads() -> str:
    """LP_NUM_THREADS as this process has it (llvmpipe reads it when the context is made)."""
    return os.environ.get("LP_NUM_THREADS", f"unset (llvmpipe uses one per core: {os.cpu_count()})")

