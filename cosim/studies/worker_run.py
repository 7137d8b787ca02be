"""One run of a study, as shipped to a worker and as executed there.

The client parses the scenario once (:func:`base_scenario`), hashes its FMUs once, and sends
each worker a :class:`RunSpec`: the parsed scenario (so the worker needs neither the scenario
file nor its ``parameters_file``s), the run's ``--set`` values, and the SHA-256 of each
component's FMU. The FMUs' bytes travel separately, once per worker, content-addressed by that
hash (:mod:`.fmu_shipping`): a worker on another machine needs no shared file system and never
builds an FMU. :func:`execute` runs on the worker and returns a plain dict (the run's metrics,
status and timings, and the bytes of the files to keep), never raising for a failed run.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import math
import os
import pickle
import platform
import socket
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import CosimError
from .expressions import Expression


@dataclass
class RunSpec:
    key: str  # store key (store.run_key)
    label: str  # name of the run in its study (point0007, trial3/flow0.5)
    scenario: object  # a parsed cosim.scenario.Scenario (variant applied)
    sets: list[str]  # --set values of this run, applied on the worker
    fmus: dict[str, str]  # component -> sha256 of its FMU
    params: dict = field(default_factory=dict)  # the swept values, for the store
    keep_files: bool = True  # return recording.npz and run.json for the client to write
    write_csv: bool = False  # also recording.csv (large; the sweep does not need it)
    stop: str | None = None  # stop condition over recorded signals (ExpressionStop)


@functools.lru_cache(maxsize=1)
def package_version() -> str:
    """The installed package's version (read once: importlib.metadata parses the package's
    metadata file on every call, about 7 ms, which a sweep of tiny runs paid per run)."""
    try:
        from importlib.metadata import version

        return version("underwater-cosim")
    except Exception:  # not installed (PYTHONPATH checkout): the version in pyproject.toml
        return "0.1.0+src"


def format_value(v) -> str:
    """A value as a ``--set`` right-hand side that YAML reads back to the same value (floats
    exactly: repr round-trips, and an exponent gets the '.0' YAML 1.1 needs, 1e-05 -> 1.0e-05)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        r = repr(v)
        if "e" in r and "." not in r.split("e")[0]:
            m, e = r.split("e")
            r = f"{m}.0e{e if e[0] in '+-' else '+' + e}"
        return r
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    return str(v)


def sets_of(point: dict) -> list[str]:
    return [f"{k}={format_value(v)}" for k, v in point.items()]


def stop_signals(stop: str | None) -> list[str]:
    return [] if not stop else [n for n in Expression(stop, "--stop").names if n != "time"]


@dataclass(frozen=True)
class ExpressionStop:
    """A study's stop condition (an expression over recorded signals, ``--stop``) as the
    master's stop condition (cosim/stop.py): the master checks it while it runs, so a run that
    diverges ends there instead of running on to its stop time. The name ``time`` is the
    record instant (s): ``time < 1.0 and abs(pos.e[2]) > 0.01`` watches only the first second."""

    expression: Expression

    @property
    def signals(self) -> tuple[str, ...]:
        return tuple(n for n in self.expression.names if n != "time")

    @property
    def text(self) -> str:
        return self.expression.text

    def first(self, time, values) -> int | None:
        import numpy as np

        env = {n: values[:, i] for i, n in enumerate(self.signals)}
        env["time"] = np.asarray(time)
        hit = np.asarray(self.expression.evaluate(env), dtype=bool)
        if hit.ndim == 0:
            hit = np.full(len(time), bool(hit))
        idx = np.flatnonzero(hit)
        return int(idx[0]) if idx.size else None


_POOL = []  # this worker process's InstancePool (cosim/pool.py), made on its first run


def _instance_pool():
    """FMU instances kept loaded between the runs of this process: a run takes them back
    with fmi2Reset instead of extracting and instantiating its FMUs again."""
    if not _POOL:
        import atexit

        from ..pool import InstancePool

        _POOL.append(InstancePool())
        atexit.register(_POOL[0].close)
    return _POOL[0]


#: resolved scenarios of this worker by what decides them but the component values
_RESOLVED: dict[tuple, object] = {}
_RESOLVED_MAX = 32


def _resolved(spec: RunSpec, blobs, fmu_paths):
    """(scenario, resolved scenario) of ``spec``. The sets that give components values (most
    of a sweep's) are laid over a resolution cached for everything else, as ``Master.rerun``
    does (:func:`..scenario.overrides.override_values`: the same checks and the same words as
    ``--set``); a set of anything else (``scenario.stop_time``) is part of what the cache is
    keyed by."""
    from ..scenario import apply_sets, resolve
    from ..scenario.overrides import override_values, read_sets
    from .fmu_shipping import materialise

    blob = pickle.dumps(spec.scenario)
    structural = [x for x in spec.sets if x.split("=", 1)[0].strip().startswith("scenario.")]
    value_sets = [x for x in spec.sets if x not in structural]
    fmus = tuple(sorted(spec.fmus.items()))
    key = (hashlib.sha1(blob).hexdigest(), tuple(structural), fmus)
    hit = _RESOLVED.get(key)
    if hit is None:
        sc = pickle.loads(blob)  # a private copy (faster than deepcopy)
        apply_sets(sc, structural)
        for name, comp in sc.components.items():
            sha = spec.fmus[name]
            local = (fmu_paths or {}).get(sha)
            comp.fmu = str(local if local else materialise(sha, (blobs or {})[sha]))
        hit = (sc, resolve(sc, build=False))
        if len(_RESOLVED) >= _RESOLVED_MAX:
            _RESOLVED.pop(next(iter(_RESOLVED)))
        _RESOLVED[key] = hit
    sc, base = hit
    if not value_sets:
        return sc, base
    return sc, replace(base, values=override_values(base, read_sets(value_sets)))


def execute(spec: RunSpec, blobs: dict[str, bytes] | None = None, fmu_paths: dict | None = None
            ) -> dict:
    """Run ``spec`` here (on a worker). FMUs come from ``fmu_paths`` (sha -> local file, same
    machine) or from ``blobs`` (sha -> bytes, written once into this worker's cache)."""
    from ..master import Master
    from ..run_files import compute_metrics

    t0 = time.perf_counter()
    out = {"key": spec.key, "label": spec.label, "metrics": None, "status": "failed",
           "error": None, "ended_by": None, "real_time_factor": None, "loop_time_s": None,
           "worker": f"{socket.gethostname()}:{os.getpid()}", "files": {}}
    try:
        sc, resolved = _resolved(spec, blobs, fmu_paths)
        stop = ExpressionStop(Expression(spec.stop, "--stop")) if spec.stop else None
        rec, stats = Master(resolved, stop_when=stop, pool=_instance_pool()).run()
        info = stats.as_dict()
        stopped = bool(stats.ended_by and stats.ended_by.startswith("stop condition"))
        out.update(real_time_factor=info["real_time_factor"], loop_time_s=stats.wall_time_s,
                   error=stats.error, ended_by=stats.ended_by,
                   status="failed" if stats.error else "stopped" if stopped else "ok")
        if rec is not None and rec.rows:
            # as cosim run computes them: null for a run that failed, no numpy warnings
            out["metrics"] = compute_metrics(sc.metrics, rec, stats.error is None)
        if spec.keep_files:
            out["files"] = _files(spec, sc, resolved, rec, info, out)
    except CosimError as e:
        out["error"] = "; ".join(getattr(e, "problems", None) or [str(e)])
    except Exception as e:  # a bug or a bad FMU file: still this run's result, not the batch's
        out["error"] = f"{type(e).__name__}: {e}"
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _files(spec, sc, resolved, rec, info: dict, out: dict) -> dict[str, bytes]:
    files = {}
    if rec is not None:
        buf = io.BytesIO()
        rec.write_npz(buf)
        files["recording.npz"] = buf.getvalue()
        if spec.write_csv:
            buf = io.StringIO()
            import numpy as np

            np.savetxt(buf, rec.data[: rec.rows], delimiter=",",
                       header=",".join(["time"] + rec.names), comments="", fmt="%.17g")
            files["recording.csv"] = buf.getvalue().encode()
    run_info = {
        "scenario": sc.name, "file": str(sc.path), "variant": sc.variant, "sets": spec.sets,
        "key": spec.key, "params": spec.params, "fmus_sha256": spec.fmus,
        "algorithm": sc.algorithm, "step_s": sc.step, "stop_time_s": sc.stop_time,
        "components": {n: {"fmu": str(c.fmu), "step_s": resolved.steps[n]}
                       for n, c in sc.components.items()},
        **info, "status": out["status"], "ended_by": out["ended_by"],
        "worker": out["worker"], "host": platform.node(), "python": platform.python_version(),
        "version": package_version(),
    }
    files["run.json"] = (json.dumps(run_info, indent=2) + "\n").encode()
    return files


def write_files(out_dir: Path, files: dict[str, bytes]) -> None:
    """On the client: the files a run sent back, into its result folder."""
    if not files:
        return
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        tmp = out_dir / f".{name}.part"
        tmp.write_bytes(data)
        tmp.replace(out_dir / name)
