"""Small helpers shared by the tests: write a scenario, run it, read a column."""

from __future__ import annotations

import textwrap
from pathlib import Path

from cosim.master import Master
from cosim.scenario import load_scenario, resolve


#: the tests' smallest closed loop: a mass-spring-damper under PID control, 10 steps of 1 ms
MSD_PID = """\
stop_time: 0.01
step: 0.001
components:
  plant: {fmu: msd_plant}
  ctrl: {fmu: pid, parameters: {r: 0.1}}
connections:
  - plant.pos -> ctrl.y
  - ctrl.u -> plant.F
"""


def write_scenario(tmp_path: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = Path(tmp_path) / name
    path.write_text(textwrap.dedent(text))
    return path


def run_text(tmp_path: Path, text: str, variant=None, sets=None, use_c_loop=True):
    """Run a scenario given as YAML text; returns (Recording, RunStats)."""
    path = write_scenario(tmp_path, text)
    resolved = resolve(load_scenario(path, variant=variant, sets=sets))
    return Master(resolved, use_c_loop=use_c_loop).run()
