"""Rendering frames on this machine, in order, each handed to a writer."""

from __future__ import annotations

import numpy as np

from rastercli.animate.plan import FramePlan
from rastercli.animate.writers import Writer
from rastercli.pipeline import Renderer


def render_frames(renderer: Renderer, plan: FramePlan, frames: list[int], writer: Writer,
                  rendered: dict[int, np.ndarray] | None = None) -> None:
    """Render frames in order on this machine; the writer encodes each while the next renders.
    `rendered`: frames rendered already (a GIF's palette sample), handed over as they are."""
    rendered = dict(rendered or {})
    for frame in frames:
        image = rendered.pop(frame, None)
        writer.add_image(frame, image if image is not None
                         else render_one(renderer, plan.seconds_of(frame)))


def render_one(renderer: Renderer, t: float) -> np.ndarray:
    try:
        return renderer.render(t)
    except SystemError as exc:
        # Ctrl-C while numba calls back into Python (unboxing arguments, unpickling constants)
        # surfaces as a chain of "returned a result with an exception set" caused by the
        # KeyboardInterrupt: raise that instead.
        cause: BaseException | None = exc
        while isinstance(cause, SystemError):
            cause = cause.__cause__
        if isinstance(cause, KeyboardInterrupt):
            raise KeyboardInterrupt from None
        raise
