"""Every FMU the project defines, in one table, and ``build()`` that makes ``build/fmus/NAME.fmu``.

Adding an FMU is one row of :data:`PROJECT_FMUS` plus the module that defines it. Two kinds of
module define FMUs, each with one factory of a fixed shape:

- a CasADi block (controllers/): a function named after the FMU, ``NAME() -> Block``, turned
  into sources by :func:`controllers.casadi_fmu.block_sources`;
- a hand-written C FMU (fmus/NAME/build.py): ``fmu_sources(workdir) -> (FmuSources, extra keys)``.

A row names its module as a string, imported only when that FMU is built, so that building the
controllers needs no MuJoCo and building the plant no CasADi. The registry lives in the
workbench (cosim/), the one layer that may know both the FMU toolchain (fmus/) and the
controllers; fmus/ does not know which FMUs exist.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.metadata
import importlib.util
from dataclasses import dataclass
from pathlib import Path

from fmus.cache import build_cached, compiler_version
from fmus.packing import CC, CFLAGS, FmuSources
from fmus.paths import PACKAGE_DIR, build_dir

_SOURCE_SUFFIXES = {".py", ".c", ".h", ".xml", ".csv"}


@dataclass(frozen=True)
class FmuEntry:
    """One project FMU: the module that defines it, which kind of factory, and what it is."""

    module: str
    kind: str      # "block" (CasADi: module.NAME() -> Block) or "c" (module.fmu_sources(workdir))
    summary: str   # one line: what the FMU is
    standalone: bool = True  # False: it runs only with its hardware (a HIL FMU needs a slave)

    def sources(self, name: str, workdir: Path) -> tuple[FmuSources, tuple[str, ...]]:
        """Generate the FMU's sources into ``workdir``; (sources, extra build-cache keys)."""
        mod = importlib.import_module(self.module)
        if self.kind == "c":
            return mod.fmu_sources(workdir)
        from controllers.casadi_fmu import block_sources

        block = getattr(mod, name)()
        if block.name != name:
            raise ValueError(f"{self.module}.{name}() builds block {block.name!r}, not {name!r}")
        return block_sources(block, workdir)


def _block(module: str, summary: str) -> FmuEntry:
    return FmuEntry(module, "block", summary)


def _c(module: str, summary: str) -> FmuEntry:
    return FmuEntry(module, "c", summary)


def _hil(module: str, summary: str) -> FmuEntry:
    """A hand-written C FMU that is the DCP master of a slave: it runs against the slave."""
    return FmuEntry(module, "c", summary, standalone=False)


PROJECT_FMUS: dict[str, FmuEntry] = {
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


def names() -> list[str]:
    return list(PROJECT_FMUS)


def available() -> list[str]:
    """Names whose defining module exists in this checkout."""

    def exists(module: str) -> bool:
        try:
            return importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:  # its parent package is missing
            return False

    return [n for n, e in PROJECT_FMUS.items() if exists(e.module)]


def standalone() -> list[str]:
    """Available names that run on their own (not a HIL FMU, which needs its slave)."""
    return [n for n in available() if PROJECT_FMUS[n].standalone]


def fmu_path(name: str) -> Path:
    return build_dir() / f"{name}.fmu"


@functools.lru_cache(maxsize=None)
def _project_inputs_key() -> str:
    """A hash of everything an FMU's generated sources can depend on: the builders' files
    (fmus/ incl. its C and the MJCF, controllers/, hardware/, this table), the versions of the libraries that
    generate or ship code, and the compiler. Unchanged, a built FMU needs no regeneration to be
    checked."""
    h = hashlib.sha256()
    for folder in (PACKAGE_DIR, PACKAGE_DIR.parent / "controllers", PACKAGE_DIR.parent / "hardware"):
        for f in sorted(folder.rglob("*")):
            if f.suffix in _SOURCE_SUFFIXES and "__pycache__" not in f.parts and f.is_file():
                h.update(str(f.relative_to(folder)).encode())
                h.update(f.read_bytes())
    h.update(Path(__file__).read_bytes())
    for dist in ("casadi", "mujoco", "fmpy", "numpy"):
        try:
            h.update(f"{dist} {importlib.metadata.version(dist)}".encode())
        except importlib.metadata.PackageNotFoundError:
            h.update(f"{dist} -".encode())
    h.update(" ".join([CC, *CFLAGS]).encode())
    h.update(compiler_version().encode())
    return h.hexdigest()


def build(name: str, force: bool = False) -> tuple[Path, bool]:
    """Build one project FMU if its inputs changed. Returns (path, rebuilt).

    Fast path: when the project's sources are the ones the FMU was last checked against, the
    FMU is taken as it is; otherwise its C is generated and the full build key decides."""
    if name not in PROJECT_FMUS:
        raise KeyError(name)
    path = fmu_path(name)
    stamp = path.with_name(path.name + ".inputs")
    key = _project_inputs_key()
    if not force and path.exists() and stamp.exists() and stamp.read_text().strip() == key:
        return path, False
    workdir = build_dir().parent / "src" / name
    sources, extra = PROJECT_FMUS[name].sources(name, workdir)
    result = build_cached(sources, path, extra, force=force)
    stamp.write_text(key + "\n")
    return result
