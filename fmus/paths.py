"""Where things are: the project root, the build folder, fmpy's FMI headers, MuJoCo's C library."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: the C shared by the project's FMUs: FMI boilerplate, slave support, resource URI, random
#: generator, and the CasADi block template
C_DIR = PACKAGE_DIR / "c"


def project_root() -> Path:
    """The source checkout when running from one (editable install), else the working folder."""
    root = PACKAGE_DIR.parent
    if (root / "pyproject.toml").exists():
        return root
    return Path.cwd()


def build_dir() -> Path:
    """Folder of built FMUs; ``COSIM_BUILD_DIR`` overrides ``<root>/build/fmus``."""
    env = os.environ.get("COSIM_BUILD_DIR")
    return Path(env) if env else project_root() / "build" / "fmus"


def fmi2_headers() -> Path:
    """fmpy ships the FMI 2.0 C headers in ``fmpy/c-code``."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def mujoco_dirs() -> tuple[Path, Path]:
    """(include folder, folder of libmujoco.so.*) of the installed mujoco wheel."""
    import importlib.util

    spec = importlib.util.find_spec("mujoco")
    if spec is None or spec.origin is None:
        raise RuntimeError("the mujoco package is needed to build the plant FMU (pip install mujoco)")
    pkg = Path(spec.origin).resolve().parent
    return pkg / "include", pkg
