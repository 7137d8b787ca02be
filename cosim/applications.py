"""The applications registered with the workbench, found through entry points.

The workbench core (``cosim/`` without ``cosim/apps/``) knows no project FMU and no controller:
whatever it can build by name or analyse before a run comes from an application that declares
itself in the entry-point group ``cosim.applications`` (``pyproject.toml``)::

    [project.entry-points."cosim.applications"]
    name = "package.module:APPLICATION"

``APPLICATION`` is an :class:`Application`. Run from a source checkout, the checkout's own
``pyproject.toml`` says which applications there are (an editable install's metadata is written
when it is installed and would miss one added since); installed, the distribution's metadata
does.
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from fmus.packing import FmuSources

GROUP = "cosim.applications"
_CHECKOUT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class FmuEntry:
    """One FMU an application can build by name.

    ``module`` is the module that defines the FMU (imported only when it is built, so that
    building one FMU needs none of the others' libraries); ``make(name, workdir)`` writes its
    sources into ``workdir`` and returns (sources, extra build-cache keys)."""

    module: str
    summary: str   # one line: what the FMU is
    make: Callable[[str, Path], tuple[FmuSources, tuple[str, ...]]]
    standalone: bool = True  # False: it runs only with its hardware (a HIL FMU needs a slave)

    def sources(self, name: str, workdir: Path) -> tuple[FmuSources, tuple[str, ...]]:
        return self.make(name, workdir)


@dataclass(frozen=True)
class LoopCheck:
    """A linear check of a candidate's loops before it is simulated (the tuner's pre-check).

    ``check(resolved, st_amplitude, pm_limit) -> (ok, why, margins)``; ``errors``: the
    exceptions that say the check does not apply to a scenario."""

    check: Callable
    errors: tuple[type[BaseException], ...] = ()


@dataclass(frozen=True)
class Application:
    """What one application adds to the workbench."""

    name: str
    fmus: Mapping[str, FmuEntry] = field(default_factory=dict)
    #: folders whose files an FMU's generated sources can depend on (the build's fast path)
    source_dirs: tuple[Path, ...] = ()
    loop_check: LoopCheck | None = None


def _declared() -> list[tuple[str, str]]:
    """(name, "module:attribute") of every registered application."""
    pyproject = _CHECKOUT / "pyproject.toml"
    if pyproject.exists():
        with pyproject.open("rb") as f:
            project = tomllib.load(f).get("project", {})
        group = project.get("entry-points", {}).get(GROUP)
        if group is not None:
            return list(group.items())
    return [(ep.name, ep.value) for ep in importlib.metadata.entry_points(group=GROUP)]


@functools.lru_cache(maxsize=None)
def applications() -> tuple[Application, ...]:
    out = []
    for name, target in _declared():
        module, _, attr = target.partition(":")
        app = getattr(importlib.import_module(module), attr or "APPLICATION")
        if not isinstance(app, Application):
            raise TypeError(f"entry point {name} = {target!r} is not a cosim Application")
        out.append(app)
    return tuple(out)


def registered_fmus() -> dict[str, FmuEntry]:
    """Every FMU the registered applications can build, by name."""
    out: dict[str, FmuEntry] = {}
    for app in applications():
        for name, entry in app.fmus.items():
            if name in out:
                raise ValueError(f"FMU {name!r} is registered twice (application {app.name})")
            out[name] = entry
    return out


def loop_check() -> LoopCheck | None:
    """The registered loop pre-check (the first application that has one), or None."""
    return next((a.loop_check for a in applications() if a.loop_check is not None), None)
