"""The wall time of one command, split into the stages it ran one after another.

The time starts when the process started (read from /proc where there is one), so that the
summary a command prints is what the user waited for: Python's start, the imports, loading,
compiling, rendering and writing. No numpy here: the CLI reads the clock before `--help`.
"""

from __future__ import annotations

import os
import time


def process_started() -> float:
    """The time.perf_counter() at which this process started (now, where /proc cannot say)."""
    now = time.perf_counter()
    try:
        with open("/proc/self/stat") as stat:
            # Field 22, start time in clock ticks after boot; the name in (…) may hold spaces.
            start_ticks = int(stat.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as uptime:
            seconds_since_boot = float(uptime.read().split()[0])
        age = seconds_since_boot - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return now
    return now - max(age, 0.0)


class CommandClock:
    """Stages begun one after another; each lasts until the next begins (the last until now)."""

    def __init__(self, started: float):
        self._started = started
        self._stages: list[tuple[str, float]] = []

    def begin(self, name: str) -> None:
        self._stages.append((name, time.perf_counter()))

    def seconds(self) -> float:
        """Wall seconds since the command started."""
        return time.perf_counter() - self._started

    def stage_seconds(self, name: str) -> float:
        """Seconds spent in the stages of this name so far."""
        return sum(seconds for stage, seconds in self._parts() if stage == name)

    def _parts(self) -> list[tuple[str, float]]:
        ends = [start for _, start in self._stages[1:]] + [time.perf_counter()]
        first = self._stages[0][1] if self._stages else time.perf_counter()
        return [("start-up", first - self._started)] + [
            (name, end - start) for (name, start), end in zip(self._stages, ends)]

    def breakdown(self) -> str:
        """The part each stage took, e.g. "start-up 0.41, load 2.10, render 0.52, write 0.03"."""
        return ", ".join(f"{name} {seconds:.2f}" for name, seconds in self._parts())
