"""The project's FMUs, registered with the workbench: one table.

Adding an FMU is one row here plus the module that defines it. Two kinds of module define
FMUs, each with one factory of a fixed shape:

- a CasADi block (``controllers/``): a function named after the FMU, ``NAME() -> Block``,
  turned into sources by :func:`controllers.block_export.block_sources`;
- a hand-written C FMU (``fmus/NAME/build.py``): ``fmu_sources(workdir) -> (FmuSources, extra
  keys)``.

A row names its module as a string, imported only when that FMU is built.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from fmus.paths import PACKAGE_DIR

from ..applications import Application, FmuEntry


def _block_sources(module: str):
    def make(name: str, workdir: Path):
        from controllers.block_export import block_sources

        block = getattr(importlib.import_module(module), name)()
        if block.name != name:
            raise ValueError(f"{module}.{name}() builds block {block.name!r}, not {name!r}")
        return block_sources(block, workdir)

    return make


def _c_sources(module: str):
    def make(name: str, workdir: Path):
        return importlib.import_module(module).fmu_sources(workdir)

    return make


def _block(module: str, summary: str) -> FmuEntry:
    return FmuEntry(module, summary, _block_sources(module))


def _c(module: str, summary: str) -> FmuEntry:
    return FmuEntry(module, summary, _c_sources(module))


def _hil(module: str, summary: str) -> FmuEntry:
    """A hand-written C FMU that is the DCP master of a slave: it runs against the slave."""
    return FmuEntry(module, summary, _c_sources(module), standalone=False)


FMUS: dict[str, FmuEntry] = {
    # small CasADi blocks for the toolchain, the master's tests, benchmarks and examples
    "msd_plant": _block("controllers.examples", "mass-spring-damper, exact zero-order hold"),
    "pid": _block("controllers.examples", "discrete PID controller"),
    "gain": _block("controllers.examples", "y = k u (direct feedthrough)"),
    "ramp": _block("controllers.examples", "ramp source (no feedthrough)"),
    "gain3": _block("controllers.examples", "y = k u for 3-vectors"),
    # the underwater plant and its environment (hand-written C)
    "plant": _c("fmus.plant.build", "6-DoF underwater manipulator in MuJoCo, F/T sensor, pipe"),
    "flow": _c("fmus.flow.build", "water-current disturbance"),
    "gauge": _c("fmus.gauge.build", "ultrasonic wall-thickness gauge"),
    # the paper's controllers (CasADi blocks)
    "ft_estimator": _block("controllers.ft_estimator", "F/T estimator, eq. (13)"),
    "position_controller": _block("controllers.position_controller",
                                  "inner loop: CTC, CTC-USDE, CTC-USDE-ST"),
    "admittance": _block("controllers.admittance", "outer loop: traditional / variable admittance"),
    "ik": _block("controllers.ik", "damped least-squares differential IK of the tool tip"),
    "task": _block("controllers.task", "point / path inspection trajectories, desired force"),
    "excitation": _block("controllers.excitation", "identification motion: joint multi-sines"),
    # hardware in the loop: the plant's interface, served by a DCP slave over UDP
    "hil_plant": _hil("hardware.hil.build",
                      "the plant over DCP 1.0: master of one slave (a robot or the emulator)"),
}

APPLICATION = Application(
    "project_fmus", FMUS,
    # the builders' files: fmus/ (its C and the MJCF), controllers/, hardware/, this table
    source_dirs=(PACKAGE_DIR, PACKAGE_DIR.parent / "controllers", PACKAGE_DIR.parent / "hardware",
                 Path(__file__).resolve().parent))
