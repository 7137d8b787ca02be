"""How a run is executed, outside the stepping loops: in chunks of base steps, with a progress
bar, paced against the wall clock or not, with a hook for Ctrl-C.

The master hands ``Execution.run`` a function that advances the co-simulation over base steps
[k0, k1); between chunks the pacing may sleep, the progress bar moves. A chunk is as long as
the pacing and the progress bar allow: without either, the whole run is one chunk (the C loop
then runs uninterrupted except at event steps).

Pacing is a strategy object, so that the HIL bench can pace from its own clock:

    class Pacing:
        max_chunk: int | None        # most base steps between two calls of after_chunk
        def start(self, base): ...   # right before the first step; base step in s
        def after_chunk(self, k_next): ...  # steps < k_next are done: wait here if early
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Protocol


class Pacing(Protocol):
    max_chunk: int | None

    def start(self, base: float) -> None: ...

    def after_chunk(self, k_next: int) -> None: ...


class Unpaced:
    """As fast as the loop goes."""

    max_chunk = None

    def start(self, base: float) -> None:
        pass

    def after_chunk(self, k_next: int) -> None:
        pass


class WallClockPacing:
    """Real time: after each base step k, sleeps until the wall clock has gone (k + 1) base
    steps since the start. A late step does not sleep, so a loop that fell behind catches up
    (the simulated time never runs ahead of the wall clock)."""

    max_chunk = 1

    def __init__(self, clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep):
        self.clock, self.sleep = clock, sleep
        self.t0 = 0.0
        self.base = 0.0

    def start(self, base: float) -> None:
        self.t0, self.base = self.clock(), base

    def after_chunk(self, k_next: int) -> None:
        lag = self.t0 + k_next * self.base - self.clock()
        if lag > 0:
            self.sleep(lag)


class ProgressBar:
    """Progress of a run in base steps: a tqdm bar on a terminal (shown after 2 s, moving about
    200 times over a run); when stderr is a pipe or a file, a plain line every
    ``LINE_EVERY_S`` of wall time instead (a bar's carriage returns would show nothing until the
    run ends)."""

    LINE_EVERY_S = 5.0

    def __init__(self, desc: str = ""):
        self.desc = desc
        self.bar = None
        self._lines = None  # [n_steps, done, t0, next line at] without a terminal

    def chunk(self, n_steps: int) -> int:
        return max(1, n_steps // 200)

    def open(self, n_steps: int) -> None:
        if not sys.stderr.isatty():
            now = time.perf_counter()
            self._lines = [n_steps, 0, now, now + self.LINE_EVERY_S]
            return
        from tqdm import tqdm

        self.bar = tqdm(total=n_steps, unit="step", delay=2.0, leave=False, mininterval=0.5,
                        desc=self.desc)

    def update(self, n: int) -> None:
        if self._lines is None:
            self.bar.update(n)
            return
        st = self._lines
        st[1] += n
        now = time.perf_counter()
        if now >= st[3]:
            st[3] = now + self.LINE_EVERY_S
            print(f"{self.desc}: {100.0 * st[1] / max(st[0], 1):.0f} % of the steps, "
                  f"{now - st[2]:.0f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        self._lines = None


class Execution:
    """Runs ``advance(k0, k1)`` over base steps 0 .. n_steps-1 in chunks. ``advance`` may end
    the run early by raising (the master's way to stop at a stop condition or when an FMU asks
    to terminate); the exception goes on up.

    ``on_interrupt(k_done)`` is called when Ctrl-C (KeyboardInterrupt) stops the loop, with
    the number of base steps completed (a chunk it hit while stepping does not count); the
    interrupt then goes on up (the master closes the FMUs on its way out)."""

    def __init__(self, pacing: Pacing | None = None, progress: ProgressBar | None = None,
                 on_interrupt: Callable[[int], None] | None = None):
        self.pacing = pacing or Unpaced()
        self.progress = progress
        self.on_interrupt = on_interrupt
        # wall time of the last run's chunks (stepping, pacing, bar updates), s; opening and
        # closing the bar are not in it
        self.loop_time_s = 0.0

    def chunk_steps(self, n_steps: int) -> int:
        chunk = max(1, n_steps)
        if self.progress is not None:
            chunk = min(chunk, self.progress.chunk(n_steps))
        if self.pacing.max_chunk is not None:
            chunk = min(chunk, self.pacing.max_chunk)
        return chunk

    def run(self, advance: Callable[[int, int], None], n_steps: int, base: float) -> None:
        chunk = self.chunk_steps(n_steps)
        pacing, bar = self.pacing, self.progress
        if bar is not None:
            bar.open(n_steps)
        k = done = 0
        t0 = time.perf_counter()
        try:
            pacing.start(base)
            while k < n_steps:
                k_next = min(n_steps, k + chunk)
                advance(k, k_next)
                done = k_next
                pacing.after_chunk(k_next)
                if bar is not None:
                    bar.update(k_next - k)
                k = k_next
        except KeyboardInterrupt:
            if self.on_interrupt is not None:
                self.on_interrupt(done)
            raise
        finally:
            self.loop_time_s = time.perf_counter() - t0
            if bar is not None:
                bar.close()


def for_scenario(realtime: bool, progress: bool, name: str) -> Execution:
    """Today's default: wall-clock pacing when the scenario says ``realtime: true``, a
    progress bar when asked for."""
    return Execution(WallClockPacing() if realtime else None,
                     ProgressBar(name) if progress else None)
