"""The scenario as plain data: what a loader produces and what resolution checks and expands.

A loader (the YAML files of :mod:`.parse`, an SSP package in :mod:`.ssp`) builds a
:class:`Scenario`; :func:`.resolve.resolve` checks it against its FMUs and returns a
:class:`ResolvedScenario`, which the master runs.

Every item may carry the place it was written (``pos``) so that a problem can be reported as
``file:line:col: what is wrong``. A position is a :class:`Pos`, any other text that names a
place (``--set k=v``, a file name), or ``None`` when the loader knows no place; then the
problem is reported without one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # only for annotations: the data model itself loads no FMU
    from ..fmu_instance import ModelInfo


@dataclass(frozen=True)
class Pos:
    """A place in a text file (1-based line and column)."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


#: Where an item was written: a Pos, a free-form place, or None (unknown).
SourcePos = Pos | str | Path | None


def located(pos: SourcePos, message: str) -> str:
    """One problem line: ``pos: message``, or the bare message when the place is unknown."""
    return message if pos is None else f"{pos}: {message}"


@dataclass
class Value:
    """A value set on ``component.variable`` (a scalar or a vector name, as written)."""

    component: str
    variable: str
    value: object
    pos: SourcePos = None


@dataclass
class ComponentSpec:
    """One component: which FMU, its communication step and the values given to it."""

    name: str
    fmu: str  # a project FMU name or a path to a .fmu file (relative to the scenario file)
    pos: SourcePos = None
    step: float | None = None  # s; None: the base step
    step_pos: SourcePos = None  # where ``step`` was written
    logging: bool = False
    values: list[Value] = field(default_factory=list)  # in order: later values win
    fmu_path: Path | None = None  # set by resolution
    project_fmu: str | None = None  # set by resolution when ``fmu`` names a project FMU


@dataclass
class Connection:
    """src.var -> dst.var: as written (vector names allowed) or, once resolved, scalar."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    pos: SourcePos = None
    conversion: str | None = None  # a named conversion ("rounded"), written "a.y -> b.u (rounded)"


@dataclass
class EventSpec:
    """At ``time`` (s), set these values."""

    time: float
    values: list[Value]
    pos: SourcePos = None


@dataclass
class Scenario:
    """A scenario as written, before it is checked against its FMUs."""

    path: Path  # the file it came from: relative FMU paths start from its folder
    name: str
    stop_time: float  # s
    step: float  # base communication step, s
    components: dict[str, ComponentSpec]
    description: str = ""
    algorithm: str = "gauss-seidel"  # or "jacobi"
    realtime: bool = False  # pace the loop to the wall clock
    connections: list[Connection] = field(default_factory=list)
    events: list[EventSpec] = field(default_factory=list)  # sorted by time
    record_interval: float | None = None  # s; None: every base step
    record_variables: list[tuple[str, SourcePos]] = field(default_factory=list)  # "c.v", "c.*"
    metrics: dict[str, dict] = field(default_factory=dict)  # name -> {type: ..., ...}
    metrics_pos: dict[str, SourcePos] = field(default_factory=dict)
    # what each variant should give: [{variants: [globs], check: expr, paper, known, pos}]
    expect: list[dict] = field(default_factory=list)
    # name -> overrides, in the loader's own form; only the loader applies them
    # (for YAML: parse.apply_variant)
    variants: dict[str, dict] = field(default_factory=dict)
    variant: str | None = None  # the variant applied, if any
    # where top-level settings were written: "stop_time", "step", "algorithm",
    # "record.interval" (a variant or --set that changes one moves its place)
    pos: dict[str, SourcePos] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)  # every file read (for run.json's hashes)

    def where(self, key: str) -> SourcePos:
        """The place of a top-level setting, or the scenario file when it is not known."""
        return self.pos.get(key) or self.path


@dataclass
class ResolvedScenario:
    """A scenario checked against its FMUs: everything scalar, every name known."""

    scenario: Scenario
    models: dict[str, ModelInfo]
    steps: dict[str, float]  # component -> communication step
    ratios: dict[str, int]  # component -> step / base step
    values: dict[str, dict[str, object]]  # component -> scalar var -> value
    connections: list[Connection]
    events: list[tuple[float, list[tuple[str, str, object]]]]
    record: list[tuple[str, str]]  # (component, scalar variable)
    record_every: int  # record each n base steps
