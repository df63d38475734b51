"""The program a user would write instead of rastercli: the same scene in plain OpenGL, Mesa's
llvmpipe through moderngl. The other side of the speed comparison (tests/gl_timing.py); the
accuracy oracle is tests/gl_oracle.py, which this is not.

    GLProgram(scene).render(t)  -> (H, W, 3) uint8, the frame at t seconds
    python -m tests.gl_ordinary [SCENE] [--size WxH] [--msaa K] [--filter F] [--time T] -o PNG
        (from the repository's folder)

Written as such programs are written, with none of the oracle's exactness devices:
- one shader program for every shaded mode, the mode and the normal map chosen by uniforms;
- GL's own texture() sampling: GL_NEAREST, GL_LINEAR, or GL_LINEAR_MIPMAP_LINEAR on the mipmaps
  glGenerateMipmap makes (the scene's render.filter), GL_REPEAT wrapping, RGB8 maps;
- GL's default clip volume and a default 24-bit depth buffer, GL_LESS against 1.0: the scene's
  clip matrix with its z column rescaled to GL's -w..w (what glm::perspective gives for the same
  near and far), no clip control, no reversed z, no float depth;
- one normalize per vector, the tangent frame from the vertex attributes (B = h·cross(N, T), h
  the tangent's w), no fallback for a zero-length normal or tangent, 0^0 left to GLSL's pow;
- y up as GL has it: the front face is GL's clockwise (the spec's clockwise-on-screen seen with y
  up), and the read-back (glReadPixels into a numpy array, RGBA8) is turned right way up;
- render.msaa > 1: a multisampled colour and depth renderbuffer resolved by a blit.
The same mesh arrays, tangents, maps and matrices as rastercli (rastercli.mesh, .textures,
.transforms). Depth mode, render.samples > 1 and render.transparent are not drawn: the scenes
timed against it shade colour on one sample per pixel.

It makes a standalone EGL context of its own and leaves it current, so it does not share a
process with gl_oracle's context: tests run it as a program, gl_timing in a process of its own.
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import numpy as np

from rastercli.mesh import compute_tangents, read_obj
from rastercli.scene import Scene
from rastercli.textures import load_texture
from rastercli.transforms import clip_from_view, view_from_world, world_from_object
from tests.gl_oracle import standalone_context

SHADED_MODES = {"observed-area": 0, "diffuse": 1, "specular": 2, "combined": 3}
MAP_KINDS = ("diffuse", "normal", "specular", "gloss")

_VERTEX_SHADER = """
#version 330
uniform mat4 clip_from_object;
uniform mat4 world_from_object;

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in vec4 in_tangent;  // xyz the tangent, w the handedness

out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_tangent;

void main() {
    gl_Position = clip_from_object * vec4(in_position, 1.0);
    v_world = (world_from_object * vec4(in_position, 1.0)).xyz;
    mat3 normal_matrix = mat3(world_from_object);  // uniform scale
    v_normal = normal_matrix * in_normal;
    v_tangent = vec4(normal_matrix * in_tangent.xyz, in_tangent.w);
    v_uv = in_uv;
}
"""

_FRAGMENT_SHADER = """
#version 330
uniform int mode;  // 0 observed area, 1 diffuse, 2 specular, 3 combined
uniform bool normal_mapping;
uniform vec3 light;  // unit direction the light travels
uniform float intensity;
uniform float shininess;
uniform vec3 ambient;
uniform vec3 camera_position;
uniform sampler2D diffuse_map;
uniform sampler2D normal_map;
uniform sampler2D specular_map;
uniform sampler2D gloss_map;

in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_tangent;

out vec4 frag_color;

const float PI = 3.14159265358979;

void main() {
    vec3 n = normalize(v_normal);
    if (normal_mapping) {
        vec3 t = normalize(v_tangent.xyz);
        vec3 b = v_tangent.w * cross(n, t);
        vec3 s = texture(normal_map, v_uv).rgb * 2.0 - 1.0;
        n = normalize(mat3(t, b, n) * s);
    }
    float observed_area = max(0.0, -dot(n, light));
    vec3 color = vec3(observed_area);
    if (mode != 0) {
        color = vec3(0.0);
        if (mode == 1 || mode == 3) {
            color += texture(diffuse_map, v_uv).rgb * (intensity / PI * observed_area);
        }
        if (mode == 2 || mode == 3) {
            vec3 view = normalize(v_world - camera_position);
            float cosine = max(0.0, -dot(reflect(light, n), view));
            float exponent = texture(gloss_map, v_uv).r * shininess;
            color += texture(specular_map, v_uv).rgb * (pow(cosine, exponent) * observed_area);
        }
        if (mode == 3) {
            color += ambient;
        }
    }
    color /= max(1.0, max(color.r, max(color.g, color.b)));  // the scene's MaxToOne
    frag_color = vec4(color, 1.0);
}
"""


@functools.lru_cache(maxsize=1)
def _context():
    """The process's own standalone EGL context (gl_oracle.GLUnavailable when there is none)."""
    return standalone_context()


def gl_clip_from_view(scene: Scene) -> np.ndarray:
    """The scene's projection (row vectors, z/w in 0..1) with z rescaled to GL's -1..1:
    z' = 2z - w, so GL's clip planes are the scene's near and far. (4, 4) float64."""
    camera = scene.camera
    projection = clip_from_view(camera, scene.render.width / scene.render.height).copy()
    projection[:, 2] = 2.0 * projection[:, 2] - projection[:, 3]
    return projection


def _matrix_bytes(m: np.ndarray) -> bytes:
    """A row-vector matrix for a GLSL mat4: C-order bytes read column-major are M^T, and
    M^T * p == (p · M)^T."""
    return np.ascontiguousarray(m, dtype=np.float32).tobytes()


class GLProgram:
    """One scene drawn by an ordinary OpenGL program: built once (mesh, maps, shaders, buffers),
    then `render(t)` draws a frame and reads it back."""

    def __init__(self, scene: Scene):
        render = scene.render
        if scene.shading.mode not in SHADED_MODES:
            raise ValueError(f"the ordinary GL program shades {sorted(SHADED_MODES)}, "
                             f"not {scene.shading.mode!r}")
        if render.samples > 1 or render.transparent:
            raise ValueError("the ordinary GL program draws one opaque sample per pixel")
        import moderngl

        self.moderngl = moderngl
        ctx = _context()
        self.ctx = ctx
        self.scene = scene
        self.width, self.height = render.width, render.height
        self.description = f"{ctx.info['GL_RENDERER']}, {ctx.info['GL_VERSION']}"

        mesh = read_obj(scene.vehicle.mesh)
        self.mesh = mesh
        tangents, handedness = compute_tangents(mesh)
        vertices = np.concatenate([mesh.positions, mesh.normals, mesh.uvs, tangents,
                                   handedness[:, None]], axis=1).astype(np.float32)
        self.program = ctx.program(vertex_shader=_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER)
        self._vbo = ctx.buffer(vertices.tobytes())
        self._ibo = ctx.buffer(mesh.triangles.astype(np.int32).tobytes())
        self.vao = ctx.vertex_array(
            self.program, [(self._vbo, "3f 3f 2f 4f", "in_position", "in_normal", "in_uv",
                            "in_tangent")], self._ibo, index_element_size=4)

        gl_filter = {"nearest": (moderngl.NEAREST, moderngl.NEAREST),
                     "bilinear": (moderngl.LINEAR, moderngl.LINEAR),
                     "trilinear": (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)}[render.filter]
        self._textures = []
        for unit, kind in enumerate(MAP_KINDS):
            path = scene.texture_path(kind)
            pixels = load_texture(path) if path is not None else np.full((1, 1, 3), 255, np.uint8)
            texture = ctx.texture((pixels.shape[1], pixels.shape[0]), 3, pixels.tobytes(),
                                  alignment=1)
            if render.filter == "trilinear":
                texture.build_mipmaps()
            texture.filter = gl_filter
            self._textures.append(texture)
            self.program[f"{kind}_map"].value = unit

        camera = scene.camera
        self._view_projection = view_from_world(camera) @ gl_clip_from_view(scene)
        shading = scene.shading
        uniforms = {"mode": SHADED_MODES[shading.mode], "normal_mapping": shading.normal_map,
                    "light": scene.light.unit_direction, "intensity": scene.light.intensity,
                    "shininess": shading.shininess, "ambient": shading.ambient,
                    "camera_position": camera.position}
        for name, value in uniforms.items():
            if name in self.program:  # the compiler drops what a scene's values make unused
                self.program[name].value = value

        size = (self.width, self.height)
        samples = render.msaa if render.msaa > 1 else 0  # moderngl's 0: not multisampled
        self._buffers = [ctx.renderbuffer(size, 4, samples=samples),
                         ctx.depth_renderbuffer(size, samples=samples)]
        self.fbo = ctx.framebuffer(color_attachments=[self._buffers[0]],
                                   depth_attachment=self._buffers[1])
        self._read_from = self.fbo
        if render.msaa > 1:
            self._buffers.append(ctx.renderbuffer(size, 4))
            self._read_from = ctx.framebuffer(color_attachments=[self._buffers[-1]])
        self._pixels = np.empty((self.height, self.width, 4), np.uint8)

    def render(self, t: float = 0.0) -> np.ndarray:
        """The frame at t seconds: a new (height, width, 3) uint8 array, row 0 at the top."""
        moderngl = self.moderngl
        ctx = self.ctx
        world = world_from_object(self.scene.vehicle, t)
        self.program["clip_from_object"].write(_matrix_bytes(world @ self._view_projection))
        if "world_from_object" in self.program:
            self.program["world_from_object"].write(_matrix_bytes(world))
        for unit, texture in enumerate(self._textures):
            texture.use(unit)
        self.fbo.use()
        ctx.viewport = (0, 0, self.width, self.height)
        cull = self.scene.render.cull
        ctx.enable_only(moderngl.DEPTH_TEST | (moderngl.CULL_FACE if cull != "none" else 0))
        if cull != "none":
            ctx.cull_face = cull
        ctx.front_face = "cw"
        ctx.depth_func = "<"
        self.fbo.clear(*self.scene.render.background, 1.0, depth=1.0)
        self.vao.render(moderngl.TRIANGLES)
        if self._read_from is not self.fbo:
            ctx.copy_framebuffer(self._read_from, self.fbo)  # glBlitFramebuffer: the resolve
        self._read_from.read_into(self._pixels, components=4)
        return self._pixels[::-1, :, :3].copy()

    def release(self) -> None:
        framebuffers = {self.fbo, self._read_from}
        for obj in (self.vao, self.program, self._vbo, self._ibo, *framebuffers, *self._buffers,
                    *self._textures):
            obj.release()


def main(argv: list[str] | None = None) -> int:
    """Write one frame of a scene as a PNG, as a user's program would."""
    from PIL import Image

    from rastercli import load_scene
    from rastercli.scene import override

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", nargs="?", default="default",
                        help="a scene file, or 'default' for the embedded scene")
    parser.add_argument("--size", help="WxH (default: the scene's)")
    parser.add_argument("--msaa", type=int, help="render.msaa (default: the scene's)")
    parser.add_argument("--filter", help="render.filter (default: the scene's)")
    parser.add_argument("--time", type=float, default=0.0, help="seconds (default 0)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="the PNG to write")
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x")) if args.size else None
    scene = override(load_scene(None if args.scene == "default" else args.scene), size=size,
                     msaa=args.msaa, filter=args.filter)
    program = GLProgram(scene)
    Image.fromarray(program.render(args.time)).save(args.output)
    program.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
