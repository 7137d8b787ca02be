"""Run scenario files and write their results.

Output folder (``--out``, default ``results/<name>-<date>-<time>/``)::

    recording.csv, recording.npz, run.json      # a scenario without variants
    base/recording.csv, ..., run.json          # a file with variants: the scenario as written,
    <variant>/recording.csv, ..., run.json     # then one folder per variant
    metrics.json                               # metrics; {variant: {...}} when variants exist

Nothing is lost: the output folder is checked before anything runs; every variant is checked
against its FMUs before the first one runs; a run that fails, or is interrupted (Ctrl-C,
SIGTERM), writes what it recorded until then, and run.json says why it ended; a failed variant
does not stop the others. Metrics of a run that did not finish are null.

Nor by a crash: a run's recording lives in ``recording.stream.f64`` while it steps (a shared
memory map: the loops write each row straight into the page cache), and when its stepping
loop starts the run writes run.json with ``"complete": false`` and the file's columns
(``recording_stream``); a kill -9 leaves every row written until then
(``cosim.recording.read_stream``). A run that ends in any other way writes recording.csv/.npz
and run.json (``"complete": true``) and removes the file.

Signals: SIGINT and SIGTERM during a run are deferred (:class:`StopSignals`): noted by a
handler that raises nothing (so that no FMU callback or C loop is cut in the middle), acted on
between chunks; the run then ends as if Ctrl-C came between two steps, its FMUs terminated in
order. A second signal of either kind raises KeyboardInterrupt at once. Exit code 128 + the
signal (130, 143).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import signal
import sys
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

import cosim.metrics as metrics_mod
from .errors import ScenarioError
from .master import Master, RunStats, SignalReader
from .outputs import check_not_another_scenarios, check_out_dir
from .provenance import provenance
from .recording import STREAM_DTYPE, Recording
from .scenario import BASE, ResolvedScenario, load_scenario, resolve


@dataclass
class RunOutcome:
    variant: str | None
    out_dir: Path
    recording: Recording | None
    stats: RunStats
    metrics: dict
    interrupted: bool = False  # stopped by Ctrl-C; recording holds the rows until then


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM: ``signum``) during a run, after its partial results were written
    (``outcome``). A KeyboardInterrupt, so that every caller that stops on Ctrl-C still stops."""

    def __init__(self, outcome: RunOutcome, signum: int = signal.SIGINT):
        super().__init__()
        self.outcome = outcome
        self.outcomes = [outcome]  # run_file: every run so far, this one last
        self.signum = signum


#: wall time between two looks at the deferred signals (and the bench's progress): a run
#: stops this soon after Ctrl-C, and its chunks cost nothing measurable
CHUNK_WALL_S = 0.05
STREAM_FILE = "recording.stream.f64"


class Interrupted(KeyboardInterrupt):
    """A deferred SIGINT or SIGTERM, raised between two chunks of a run."""

    def __init__(self, signum: int):
        super().__init__()
        self.signum = signum


class StopSignals:
    """SIGINT and SIGTERM deferred while a ``with`` block runs (in the main thread; elsewhere
    it does nothing): the first is noted (``signum``) and ``check()`` raises it as
    :class:`Interrupted`; a second one raises KeyboardInterrupt at once. Nested blocks share
    the outer one's handlers; the previous handlers come back when the outermost ends."""

    _active: "StopSignals | None" = None  # the one whose handlers are installed

    def __init__(self):
        self.signum: int | None = None
        self._old: dict[int, object] = {}
        self._depth = 0

    def _note(self, signum, _frame) -> None:
        if self.signum is not None:
            raise Interrupted(self.signum)
        self.signum = signum

    def __enter__(self) -> "StopSignals":
        outer = StopSignals._active
        if outer is not None and outer is not self:  # one set of handlers: the outermost's
            outer._depth += 1
            return outer
        self._depth += 1
        if self._depth == 1 and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._note)
                signal.siginterrupt(sig, False)  # a read or write in progress is not cut short
            StopSignals._active = self
        return self

    def __exit__(self, *exc) -> None:
        active = StopSignals._active if StopSignals._active is not None else self
        active._depth -= 1
        if active._depth > 0 or active is not self:
            return
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old.clear()
        StopSignals._active = None

    def check(self) -> None:
        if self.signum is not None:
            raise Interrupted(self.signum)


def interrupt_signal(e: BaseException) -> int:
    """The signal a KeyboardInterrupt stands for (SIGINT unless it says otherwise)."""
    return getattr(e, "signum", None) or signal.SIGINT


ChunkHook = Callable[[SignalReader, float], None]


class _StreamingObserver:
    """The recording in a file while the run steps; at the start: run.json with
    ``"complete": false``; between chunks: the bench's hook, the deferred signals."""

    chunk_wall_s = CHUNK_WALL_S

    def __init__(self, out_dir: Path, status: dict, signals: StopSignals,
                 on_chunk: ChunkHook | None):
        self.out_dir, self.status, self.signals = out_dir, status, signals
        self.on_chunk = on_chunk
        self.recording_file = out_dir / STREAM_FILE
        self.recording: Recording | None = None
        self.read: SignalReader | None = None

    def started(self, recording: Recording, read: SignalReader) -> None:
        self.recording, self.read = recording, read
        _write_json(self.out_dir / "run.json", {
            **self.status, "complete": False,
            "recording_stream": {"file": STREAM_FILE, "dtype": STREAM_DTYPE,
                                 "columns": ["time", *recording.names],
                                 "rows": int(recording.data.shape[0])}})
        self.signals.check()

    def after_chunk(self, k_done: int, t: float) -> None:
        if self.on_chunk is not None:
            self.on_chunk(self.read, t)
        self.signals.check()

    def close(self, recording: Recording | None) -> None:
        """The file removed once the final files hold its rows."""
        if recording is not None:
            recording.detach()
        self.recording_file.unlink(missing_ok=True)  # a run that never reached its loop


def default_out_dir(name: str, root: Path | None = None) -> Path:
    from fmus.paths import project_root

    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return (root or project_root() / "results") / f"{name}-{stamp}"


def compute_metrics(metric_defs: dict, rec: Recording | None, finished: bool) -> dict:
    """The scenario's metrics of a finished run; null for every metric of a run that did not
    finish (a value over part of a run would read as a result). Empty windows give null, not
    a numpy RuntimeWarning on the terminal."""
    if not finished or rec is None or not rec.rows:
        return {name: None for name in metric_defs}
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        return metrics_mod.compute(metric_defs, rec)


def run_one(path, variant: str | None = None, sets: list[str] | None = None,
            out_dir: Path | None = None, progress: bool = False,
            signals: StopSignals | None = None, on_chunk: ChunkHook | None = None) -> RunOutcome:
    """Load, check, run and write one scenario (one variant)."""
    resolved = resolve(load_scenario(path, variant=variant, sets=sets))
    out_dir = Path(out_dir) if out_dir else default_out_dir(resolved.scenario.name)
    return run_resolved(resolved, out_dir, sets=sets, progress=progress, signals=signals,
                        on_chunk=on_chunk)


def run_resolved(resolved: ResolvedScenario, out_dir: Path, sets: list[str] | None = None,
                 progress: bool = False, signals: StopSignals | None = None,
                 on_chunk: ChunkHook | None = None) -> RunOutcome:
    """Run a checked scenario and write its results into ``out_dir``, streaming its rows while
    it steps. Ctrl-C or SIGTERM writes what was recorded and raises :class:`RunInterrupted`.
    ``on_chunk(read, t)`` is called between chunks (the HIL bench's progress report)."""
    scenario = resolved.scenario
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with StopSignals() if signals is None else signals as sig:
        observer = _StreamingObserver(out_dir, _run_info(resolved, sets), sig, on_chunk)
        master = Master(resolved, progress=progress, observer=observer)
        # Ctrl-C, SIGTERM and FMU errors end the run inside Master.run, which closes its FMUs
        # and returns what it recorded
        rec = None
        try:
            rec, stats = master.run()
            interrupted = stats.interrupted or sig.signum is not None
            stats.interrupted = interrupted
            finished = not interrupted and not stats.error
            outcome = RunOutcome(scenario.variant, out_dir, rec, stats,
                                 compute_metrics(scenario.metrics, rec, finished), interrupted)
            _write(outcome, resolved, sets)
        finally:
            observer.close(rec)
    if interrupted:
        raise RunInterrupted(outcome, sig.signum or signal.SIGINT)
    return outcome


def _write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)``, then renamed: a kill while writing leaves the previous file or none."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    write(tmp)
    os.replace(tmp, path)


def _write_json(path: Path, doc: dict) -> None:
    _write_atomic(path, lambda tmp: tmp.write_text(json.dumps(doc, indent=2) + "\n"))


def _run_info(resolved: ResolvedScenario, sets: list[str] | None) -> dict:
    """What run.json says of the run before it starts: the scenario, its FMUs, provenance."""
    scenario = resolved.scenario
    return {
        "scenario": scenario.name, "file": str(Path(scenario.path).resolve()),
        "variant": scenario.variant, "algorithm": scenario.algorithm, "step_s": scenario.step,
        "stop_time_s": scenario.stop_time,
        "components": {n: {"fmu": str(spec.fmu_path), "step_s": resolved.steps[n]}
                       for n, spec in scenario.components.items()},
        **provenance(scenario, resolved, sets),
        "host": platform.node(), "python": platform.python_version(),
    }


def _write(o: RunOutcome, resolved: ResolvedScenario, sets: list[str] | None) -> None:
    o.out_dir.mkdir(parents=True, exist_ok=True)
    if o.recording is not None:  # each whole or not at all: a kill leaves the stream instead
        _write_atomic(o.out_dir / "recording.csv", o.recording.write_csv)
        _write_atomic(o.out_dir / "recording.npz", o.recording.write_npz)
    info = _run_info(resolved, sets)
    head = {k: info.pop(k) for k in ("scenario", "file", "variant", "algorithm", "step_s",
                                     "stop_time_s", "components")}
    _write_json(o.out_dir / "run.json", {**head, **o.stats.as_dict(),
                                         "interrupted": o.interrupted, **info,
                                         "complete": True})


def variants_to_run(path, variant: str | None, sets: list[str] | None) -> list[str | None]:
    """The variant given; else the scenario as written (``base``, unless a variant is the same
    system) and then every variant; a file without variants is one run (None)."""
    if variant:
        return [variant]
    scenario = load_scenario(path, sets=sets)
    if not scenario.variants:
        return [None]
    # the scenario as written runs first, unless a variant is that very system (it would be
    # the same run twice, a row of the table repeated)
    base = _effective_values(scenario)
    same = [v for v in scenario.variants
            if _effective_values(load_scenario(path, variant=v, sets=sets)) == base]
    return ([] if same else [BASE]) + list(scenario.variants)


def base_twin(path, sets: list[str] | None) -> str | None:
    """The variant that is the scenario as written, if one is (then ``base`` is not run)."""
    scenario = load_scenario(path, sets=sets)
    base = _effective_values(scenario)
    return next((v for v in scenario.variants
                 if _effective_values(load_scenario(path, variant=v, sets=sets)) == base), None)


def _effective_values(sc) -> tuple:
    """What decides a run of a parsed scenario: each component's values (the last wins) and
    the time grid."""
    comps = {n: {v.variable: repr(v.value) for v in c.values} for n, c in sc.components.items()}
    return (sorted((n, sorted(d.items())) for n, d in comps.items()), sc.stop_time, sc.step,
            sc.algorithm)


def resolve_all(path, names: list[str | None], sets: list[str] | None) -> list[ResolvedScenario]:
    """Every run checked against its FMUs before the first one starts; the problems of all of
    them in one ScenarioError (each line once: the base's problems repeat in every variant)."""
    resolved, problems = [], []
    for v in names:
        try:
            resolved.append(resolve(load_scenario(path, variant=v, sets=sets)))
        except ScenarioError as e:
            problems += [line for line in e.problems if line not in problems]
    if problems:
        raise ScenarioError(problems)
    return resolved


def run_file(path, variant: str | None = None, sets: list[str] | None = None,
             out_dir: Path | None = None, progress: bool = False,
             force: bool = False) -> list[RunOutcome]:
    """Run a scenario file: one variant, or the scenario and all its variants.

    Stops at Ctrl-C (the outcomes so far are on the RunInterrupted's ``outcomes``)."""
    if out_dir is not None:
        check_out_dir(out_dir)
    names = variants_to_run(path, variant, sets)
    runs = resolve_all(path, names, sets)
    if out_dir is None:
        out_dir = check_out_dir(default_out_dir(runs[0].scenario.name))
    out_dir = Path(out_dir)
    check_not_another_scenarios(out_dir, runs[0].scenario.name, Path(path), force)
    single = names == [None]
    outcomes: list[RunOutcome] = []
    metrics_doc: dict = {}

    def keep(o: RunOutcome) -> None:
        nonlocal metrics_doc
        outcomes.append(o)
        if progress and not single and not sys.stderr.isatty():  # a pipe: a line per run
            rt = o.stats.as_dict()["real_time_factor"]
            print(f"{o.variant or BASE}: {'failed' if o.stats.error else 'done'} "
                  f"({len(outcomes)} of {len(names)}" + (f", {rt:.0f}x real time)" if rt else ")"),
                  file=sys.stderr, flush=True)
        metrics_doc = o.metrics if single else {**metrics_doc, o.variant or BASE: o.metrics}
        _write_metrics(out_dir, metrics_doc)

    for v, resolved in zip(names, runs):
        try:
            o = run_resolved(resolved, out_dir if single else out_dir / (v or BASE), sets,
                             progress)
        except RunInterrupted as e:
            keep(e.outcome)
            e.outcomes = outcomes
            raise
        keep(o)
    return outcomes


def _write_metrics(out_dir: Path, doc: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")
