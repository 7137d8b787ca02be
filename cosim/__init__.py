"""The co-simulation master, scenarios, results, metrics, sweeps, reports and the CLI.

From Python: :func:`simulate` runs a scenario and returns its recording as arrays (like
``fmpy.simulate_fmu``), :func:`load_study` reads a sweep's or tuning's runs as a table
(``cosim/api.py``)."""

import ctypes.util as _ctypes_util
import logging as _logging
import os as _os

# a library logs; the application decides what to show (without a handler of its own, Python
# would print every warning of a worker process bare on stderr)
_logging.getLogger("cosim").addHandler(_logging.NullHandler())

# MuJoCo picks its OpenGL platform when it is first imported: offscreen EGL (cosim replay, the
# report's stills) where the library exists, unless the user chose one
if "MUJOCO_GL" not in _os.environ and _ctypes_util.find_library("EGL"):
    _os.environ["MUJOCO_GL"] = "egl"

from .api import SimulationResult, StudyTable, load_study, simulate  # noqa: E402

__all__ = ["SimulationResult", "StudyTable", "load_study", "simulate"]
