"""The buffers behind a frame, for debugging a renderer against rastercli's: depth, triangle
ids, coverage, the interpolated normal, uv and tangent, and the colour before rounding.

The attributes are computed here in numpy, per pixel, from the visible triangle and the same
perspective-correct barycentrics the render spec defines ("Attributes"): the screen
barycentrics of the snapped triangle at the pixel centre, then Σ(λ·a/w) / Σ(λ/w). The
renderer clips a triangle that crosses the near plane and carries the result back to the
triangle's own corners; here the corners are projected as they are, a corner behind the camera
too (w < 0): Σ(λ·a/w) / Σ(λ/w) is the same function of the pixel either way, up to the snapping
of the clipped corners (measured against the reference renderer: tests/test_buffers.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rastercli.errors import RastercliError
from rastercli.fixedpoint import SUBPIXEL_ONE
from rastercli.mesh import compute_tangents
from rastercli.output import atomic_write_bytes
from rastercli.pipeline import Frame, Renderer
from rastercli.transforms import clip_from_view, view_from_world, world_from_object


def _normalized(vectors: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 1e-30)


def barycentrics(renderer: Renderer, pixels: np.ndarray, t: float) -> np.ndarray:
    """Perspective-correct barycentrics (P, 3) float64 at the centres of P pixels, given as
    pixels (P, 3) int: (mesh triangle id, x, y), at time t."""
    scene = renderer.scene
    clip_from_object = world_from_object(scene.vehicle, t) @ view_from_world(scene.camera) \
        @ clip_from_view(scene.camera, renderer.width / renderer.height)
    positions = renderer.mesh.positions.astype(np.float64)
    clip = positions @ clip_from_object[:3] + clip_from_object[3]
    corners = clip[renderer.mesh.triangles[pixels[:, 0]]]  # (P, 3, 4)
    x, y, _z, w = np.moveaxis(corners, -1, 0)  # each (P, 3)
    centre_x = pixels[:, 1] + 0.5
    centre_y = pixels[:, 2] + 0.5
    # Snapped screen positions (render spec, "Clipping, culling, coverage"): 1/SUBPIXEL_ONE
    # pixel, ties to even.
    screen_x = np.round((x / w + 1.0) / 2.0 * renderer.width * SUBPIXEL_ONE) / SUBPIXEL_ONE
    screen_y = np.round((1.0 - y / w) / 2.0 * renderer.height * SUBPIXEL_ONE) / SUBPIXEL_ONE
    weights = np.empty_like(x)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        weights[:, i] = ((screen_x[:, j] - centre_x) * (screen_y[:, k] - centre_y)
                         - (screen_x[:, k] - centre_x) * (screen_y[:, j] - centre_y))
    over_w = weights / w
    return over_w / over_w.sum(axis=1, keepdims=True)


def interpolated(renderer: Renderer, triangle_ids: np.ndarray,
                 t: float = 0.0) -> dict[str, np.ndarray]:
    """What the renderer's mode interpolates, per pixel: "normal" (H, W, 3) float64 in world
    space, normalized (every mode but depth), "uv" (H, W, 2) (modes that read a map) and
    "tangent" (H, W, 3) world space, normalized (with the normal map). NaN where no triangle
    covers the pixel. triangle_ids (H, W) int32: the frame's mesh triangle per pixel, -1 for
    none (Frame.triangle_ids; with multisamples, pass sample 0's)."""
    wanted = []
    if renderer.scene.shading.mode != "depth":
        wanted.append("normal")
    if renderer.maps:
        wanted.append("uv")
    if "normal" in renderer.maps:
        wanted.append("tangent")
    ys, xs = np.nonzero(triangle_ids >= 0)
    ids = triangle_ids[ys, xs]
    weights = barycentrics(renderer, np.stack([ids, xs, ys], axis=-1), t)
    corners = renderer.mesh.triangles[ids]  # (P, 3)
    rotation = world_from_object(renderer.scene.vehicle, t)[:3, :3]
    values = {"normal": _normalized(renderer.mesh.normals.astype(np.float64) @ rotation),
              "uv": renderer.mesh.uvs.astype(np.float64)}
    if "tangent" in wanted:
        tangents = compute_tangents(renderer.mesh)[0].astype(np.float64)
        values["tangent"] = _normalized(tangents @ rotation)
    result = {}
    for name in wanted:
        per_vertex = values[name]
        mixed = np.einsum("pk,pkc->pc", weights, per_vertex[corners])
        if name != "uv":
            mixed = _normalized(mixed)
        image = np.full(triangle_ids.shape + (per_vertex.shape[1],), np.nan)
        image[ys, xs] = mixed
        result[name] = image
    return result


def frame_buffers(renderer: Renderer, frame: Frame, t: float = 0.0) -> dict[str, np.ndarray]:
    """Every buffer of a frame rendered with count_coverage and float_color, by file name."""
    first = frame.triangle_ids if frame.triangle_ids.ndim == 2 else frame.triangle_ids[..., 0]
    buffers = {"depth": frame.depth, "triangle": frame.triangle_ids,
               "coverage": frame.coverage, **interpolated(renderer, first, t)}
    if frame.color is not None:
        buffers["color"] = frame.color
    return buffers


def write_buffers(folder: Path, buffers: dict[str, np.ndarray]) -> list[Path]:
    """Each buffer as NAME.npy in folder (created when missing), each whole or not at all.
    Raises RastercliError naming the file that could not be written."""
    import io

    written = []
    for name, array in buffers.items():
        data = io.BytesIO()
        np.save(data, np.ascontiguousarray(array))
        path = Path(folder) / f"{name}.npy"
        try:
            atomic_write_bytes(path, data.getvalue())
        except OSError as exc:
            raise RastercliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
        written.append(path)
    return written
