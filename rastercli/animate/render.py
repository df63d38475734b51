"""Rendering frames on this machine, in order, each handed to a writer."""

from __future__ import annotations

import numpy as np

from rastercli.animate.plan import FramePlan
from rastercli.animate.writers import Writer
from rastercli.pipeline import Renderer



def render_frames(renderer: Renderer, plan: FramePlan, frames: list[int], writer: Writer) -> None:
    """Render frames in order on this machine; the writer encodes each while the next renders."""
    for frame in frames:
        writer.add_image(frame, render_one(renderer, plan.seconds_of(frame)))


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
