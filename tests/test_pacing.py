"""The execution layer (cosim/pacing.py): a pacing strategy sees every chunk, chunking does
not change a run, Ctrl-C reaches its hook."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.pacing import Execution
from cosim.master import Master
from cosim.scenario import load_scenario, resolve

from cosim_helpers import write_scenario

MULTIRATE = """
stop_time: 0.05
step: 0.001
components:
  src: {fmu: ramp, parameters: {rate: 1.0}}
  slow: {fmu: gain, step: 0.005, parameters: {k: 2.0, T_s: 0.005}}
  g: {fmu: gain3, step: 0.002, parameters: {T_s: 0.002}}
connections: [src.y -> slow.u, "slow.y -> g.u[1]", "src.y -> g.u[2]", "src.y -> g.u[3]"]
events: [{at: 0.02, set: {src.rate: -3.0}}, {at: 0.031, set: {src.rate: 0.5}}]
"""


class ChunkLog:
    """A pacing that does not wait: it only notes where each chunk ended."""

    def __init__(self, max_chunk: int):
        self.max_chunk = max_chunk
        self.base = None
        self.ends: list[int] = []

    def start(self, base: float) -> None:
        self.base = base

    def after_chunk(self, k_next: int) -> None:
        self.ends.append(k_next)


@pytest.mark.parametrize("use_c_loop", [True, False], ids=["C_loop", "Python_loop"])
def test_chunked_paced_run_equals_one_chunk_and_the_pacing_sees_each_chunk(
        built_fmus, tmp_path, use_c_loop):
    path = write_scenario(tmp_path, MULTIRATE)
    whole, st_whole = Master(resolve(load_scenario(path)), use_c_loop=use_c_loop).run()
    pacing = ChunkLog(7)  # 7 does not divide the event steps 20 and 31
    master = Master(resolve(load_scenario(path)), use_c_loop=use_c_loop,
                    execution=Execution(pacing=pacing))
    chunked, st_chunked = master.run()
    assert master.used_c_loop == use_c_loop
    assert st_whole.error is None and st_chunked.error is None
    assert pacing.base == 0.001
    assert pacing.ends == [7, 14, 21, 28, 35, 42, 49, 50]
    assert chunked.rows == whole.rows == 51
    np.testing.assert_array_equal(chunked.data[:chunked.rows], whole.data[:whole.rows])
    assert st_chunked.steps == 50 and st_chunked.component_steps == st_whole.component_steps


class InterruptAt:
    """A pacing that stands in for the user pressing Ctrl-C after step k - 1."""

    max_chunk = 5

    def __init__(self, k: int):
        self.k = k

    def start(self, base: float) -> None:
        pass

    def after_chunk(self, k_next: int) -> None:
        if k_next == self.k:
            raise KeyboardInterrupt


def test_ctrl_c_calls_the_hook_and_returns_the_run_so_far_as_interrupted(built_fmus, tmp_path):
    path = write_scenario(tmp_path, MULTIRATE)
    seen = []
    master = Master(resolve(load_scenario(path)),
                    execution=Execution(pacing=InterruptAt(15), on_interrupt=seen.append))
    rec, stats = master.run()
    assert seen == [15]  # interrupted while pacing, after the chunk [10, 15) was stepped
    assert stats.interrupted and stats.error is None
    assert stats.steps == 15 and rec.rows > 0
