"""The workbench from Python (a notebook, a script): run a scenario and get arrays back, as
``fmpy.simulate_fmu`` gives them for one FMU; read a study's results as a table.

    import cosim
    res = cosim.simulate("scenarios/examples/msd_pid.yaml", variant="soft",
                         set={"ctrl.kp": 300.0})
    res["plant.pos"], res.time, res.metrics["settle_time_2mm_s"]
    arr = res.as_structured()            # numpy structured array: arr["time"], arr["plant.pos"]
    df = res.to_pandas()                 # with pandas installed: one column per signal

    table = cosim.load_study("results/msd_pid-sweep-1a2b3c4d5e")
    table.column("ctrl.kp"), table.column("settle_time_2mm_s")   # numpy arrays
    df = table.to_pandas()               # with pandas installed

Nothing is written to disk by :func:`simulate` (``cosim run`` writes results folders). Errors
are the CLI's: :class:`cosim.errors.ScenarioError` (its ``problems`` are 'file:line:col: what'
lines) for a bad scenario or value, and a run that fails returns with ``error`` set and the
samples recorded until then.
"""

from __future__ import annotations

import json
import math
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class SimulationResult:
    """One run: the recorded signals (SI units, as the FMUs declare them), the scenario's
    metrics and how the run went."""

    time: np.ndarray  # s
    signals: dict[str, np.ndarray]  # "component.variable" -> samples at ``time``
    metrics: dict[str, object]  # the scenario's metrics (null: None)
    error: str | None = None  # why the run stopped early, else None
    ended_by: str | None = None  # an FMU's or the stop condition's early end, else None
    stats: dict = field(default_factory=dict)  # real-time factor, step counts, times

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.signals[name]
        except KeyError:
            from .scenario.problems import suggest

            raise KeyError(f"{name!r} was not recorded{suggest(name, self.signals)}; recorded: "
                           f"{', '.join(self.signals)}") from None

    @property
    def names(self) -> list[str]:
        return list(self.signals)

    def to_pandas(self):
        """The recording as a pandas DataFrame indexed by time (s); needs pandas."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("SimulationResult.to_pandas needs pandas (pip install pandas); "
                              ".as_structured() gives a numpy array without it") from None
        return pd.DataFrame(self.signals, index=pd.Index(self.time, name="time"))

    def as_structured(self) -> np.ndarray:
        """A numpy structured array with a ``time`` field and one field per signal (the layout
        of ``fmpy.simulate_fmu``'s result)."""
        dtype = [("time", np.float64)] + [(n, np.float64) for n in self.signals]
        out = np.empty(self.time.size, dtype=dtype)
        out["time"] = self.time
        for n, x in self.signals.items():
            out[n] = x
        return out


def _as_sets(sets) -> list[str]:
    """``{"ctrl.kp": 300}`` or ``["ctrl.kp=300"]`` -> the --set strings."""
    if sets is None:
        return []
    if isinstance(sets, dict):
        from .studies.worker_run import format_value

        return [f"{k}={format_value(v)}" for k, v in sets.items()]
    return [str(s) for s in sets]


def simulate(scenario, variant: str | None = None, set=None, stop_time: float | None = None,
             sets=None) -> SimulationResult:
    """Run ``scenario`` (a scenario YAML or an .ssp package) once and return its recording and
    metrics. ``set``: values to override, ``{"comp.var": value}`` or ``["comp.var=value"]``
    (as ``--set``; ``sets`` is the same); ``stop_time``: s, instead of the scenario's."""
    if set is not None and sets is not None:
        raise TypeError("simulate: give set= or sets=, not both")
    sets = set if set is not None else sets
    from .master import Master
    from .run_files import compute_metrics
    from .scenario import load_scenario, resolve

    values = _as_sets(sets)
    if stop_time is not None:
        values.append(f"scenario.stop_time={float(stop_time)!r}")
    sc = load_scenario(scenario, variant=variant, sets=values)
    rec, stats = Master(resolve(sc)).run()
    metrics = compute_metrics(sc.metrics, rec, stats.error is None)
    signals = {n: rec[n].copy() for n in rec.names} if rec is not None else {}
    time = rec.time.copy() if rec is not None else np.empty(0)
    return SimulationResult(time, signals, metrics, stats.error, stats.ended_by,
                            stats.as_dict())


@dataclass
class StudyTable:
    """The runs of a study folder (``runs.sqlite`` of ``cosim sweep`` / ``cosim tune``), one
    row per run: its label, status, the swept values and the metrics, flat."""

    rows: list[dict]

    @property
    def columns(self) -> list[str]:
        seen: dict[str, None] = {}
        for r in self.rows:
            seen.update(dict.fromkeys(r))
        return list(seen)

    def column(self, name: str) -> np.ndarray:
        """One column as an array: numbers as float (missing: nan), anything else as objects."""
        if name not in self.columns:
            from .scenario.problems import suggest

            raise KeyError(f"no column {name!r}{suggest(name, self.columns)}; columns: "
                           f"{', '.join(self.columns)}")
        values = [r.get(name) for r in self.rows]
        if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
               for v in values):
            return np.array([math.nan if v is None else float(v) for v in values])
        return np.array(values, dtype=object)

    def where(self, **equal) -> "StudyTable":
        """The rows whose columns equal the given values, e.g. ``where(status="ok")``."""
        return StudyTable([r for r in self.rows if all(r.get(k) == v for k, v in equal.items())])

    def to_pandas(self):
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("StudyTable.to_pandas needs pandas (pip install pandas); "
                              ".column(name) gives numpy arrays without it") from None
        return pd.DataFrame(self.rows, columns=self.columns)

    def __len__(self) -> int:
        return len(self.rows)


def load_study(folder, study: str | None = None) -> StudyTable:
    """The runs stored in a study folder (``study``: only 'sweep', 'tune' or 'validation'
    rows). Reads the store as it is, also while the study runs."""
    from .errors import UsageError

    db = Path(folder) / "runs.sqlite"
    if not db.is_file():
        raise UsageError(f"{folder}: no runs.sqlite (expected a folder of cosim sweep or "
                         "cosim tune)")
    # read-only: a running study keeps writing beside this reader (WAL)
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30) as c:
        c.row_factory = sqlite3.Row
        q = "SELECT * FROM runs" + (" WHERE study = ?" if study else "") + \
            " ORDER BY position, label"
        found = c.execute(q, (study,) if study else ()).fetchall()
    rows = []
    for r in found:
        row = {"label": r["label"], "study": r["study"], "status": r["status"]}
        row.update(json.loads(r["params"]))
        for k, v in (json.loads(r["metrics"]) if r["metrics"] else {}).items():
            if isinstance(v, list):  # per-window metrics: one column per window
                row.update({f"{k}[{i + 1}]": x for i, x in enumerate(v)})
            else:
                row[k] = v
        row.update(error=r["error"], real_time_factor=r["real_time_factor"],
                   wall_time_s=r["wall_time_s"], worker=r["worker"])
        rows.append(row)
    return StudyTable(rows)
