"""Rendering frames on a Dask cluster: chunks of frames out, PNG bytes back, in order to the
writer."""

from __future__ import annotations

import collections
import math
import threading
import uuid

from rastercli.animate.plan import FramePlan
from rastercli.animate.render import render_one
from rastercli.animate.writers import Writer
from rastercli.errors import RastercliError
from rastercli.output import encode_png_fast
from rastercli.pipeline import Renderer
from rastercli.provenance import KEYWORD, first_difference, frame_text, making_digest, \
    scene_making
from rastercli.scene import Scene

_MAX_CHUNK_FRAMES = 8  # frames per Dask task, at most

# Dask workers keep one Renderer per scene and process (a few scenes at most), built on first use,
# with the making of the scene as the worker's own files give it. One lock serialises rendering in
# a process: a Renderer's buffers are reused by every frame, and numba's parallel kernels are not
# meant to be entered by several threads at once. PNG encoding runs outside the lock, so a worker
# with two threads encodes one frame while it renders the next.
_WORKER_RENDERERS: collections.OrderedDict[Scene, tuple[Renderer, dict]] = \
    collections.OrderedDict()
_WORKER_RENDERERS_KEPT = 2
_WORKER_LOCK = threading.Lock()


def _worker_renderer(scene: Scene, making: dict) -> Renderer:
    """The worker's Renderer of the scene; raises RastercliError when the worker's files (or its
    rastercli) would make other frames than the client's."""
    kept = _WORKER_RENDERERS.get(scene)
    if kept is None:
        kept = Renderer(scene), scene_making(scene)
        _WORKER_RENDERERS[scene] = kept
        while len(_WORKER_RENDERERS) > _WORKER_RENDERERS_KEPT:
            _WORKER_RENDERERS.popitem(last=False)
    _WORKER_RENDERERS.move_to_end(scene)
    renderer, own_making = kept
    if own_making != making:
        where = first_difference(making, own_making)
        raise RastercliError(f"a worker would make other frames than this machine: its {where} "
                             f"differs (workers must see the same files and run the same "
                             f"rastercli)")
    return renderer


def render_png_chunk(scene: Scene, making: dict, seconds: list[float]) -> list[bytes]:
    """A Dask task: the frames of the scene at these times, as PNG bytes that carry the making's
    digest and their time (rastercli.provenance)."""
    digest = making_digest(making)
    encoded = []
    for t in seconds:
        with _WORKER_LOCK:
            image = render_one(_worker_renderer(scene, making), t)
        encoded.append(encode_png_fast(image, {KEYWORD: frame_text(digest, t)}))
    return encoded


def render_frames_on_cluster(scene: Scene, making: dict, plan: FramePlan, frames: list[int],
                             writer: Writer, address: str) -> None:
    """Render frames on the Dask cluster at `address`, handing them to the writer in order.

    Frames go out in chunks, a bounded number at a time; a chunk whose worker is lost is computed
    again by the scheduler on another worker.
    """
    try:
        from distributed import Client, KilledWorker, as_completed
    except ImportError:
        raise RastercliError("--scheduler needs Dask's distributed package: "
                             "pip install 'rastercli[distributed]'") from None
    try:
        client = Client(address, timeout="20s", set_as_default=False)
    except (OSError, ValueError) as exc:
        raise RastercliError(f"cannot connect to the Dask scheduler at {address!r}: "
                             f"{exc}") from None
    futures: dict = {}  # distributed futures in flight → their chunk's index
    try:
        threads = max(1, sum(client.nthreads().values()))
        size = max(1, min(_MAX_CHUNK_FRAMES, math.ceil(len(frames) / (4 * threads))))
        chunks = [frames[i:i + size] for i in range(0, len(frames), size)]
        in_flight = 2 * threads + 2
        run = uuid.uuid4().hex[:12]
        completed = as_completed(loop=client.loop)
        submitted = 0

        def submit_more(next_wanted: int) -> None:
            nonlocal submitted
            while submitted < len(chunks) and submitted < next_wanted + in_flight:
                chunk = chunks[submitted]
                future = client.submit(render_png_chunk, scene, making,
                                       [plan.seconds_of(f) for f in chunk],
                                       key=f"rastercli-frames-{run}-{chunk[0]}")
                futures[future] = submitted
                completed.add(future)
                submitted += 1

        ready: dict[int, list[bytes]] = {}
        next_wanted = 0
        submit_more(next_wanted)
        for future in completed:
            index = futures.pop(future)
            try:
                ready[index] = future.result()
            except KilledWorker:
                chunk = chunks[index]
                raise RastercliError(f"frames {chunk[0]}…{chunk[-1]} killed every worker that "
                                     f"tried them") from None
            future.release()
            while next_wanted in ready:
                for frame, data in zip(chunks[next_wanted], ready.pop(next_wanted)):
                    writer.add_png(frame, data)
                next_wanted += 1
            submit_more(next_wanted)
    finally:
        if futures:
            client.cancel(list(futures))
        client.close()

