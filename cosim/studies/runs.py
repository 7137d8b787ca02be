"""One run of a study, as shipped to a worker and as executed there.

The client parses the scenario once (:func:`base_scenario`), hashes its FMUs once, and sends
each worker a :class:`RunSpec`: the parsed scenario (so the worker needs neither the scenario
file nor its ``parameters_file``s), the run's ``--set`` values, and the SHA-256 of each
component's FMU. The FMUs' bytes travel separately, once per worker, content-addressed by that
hash (:mod:`.fmu_cache`): a worker on another machine needs no shared file system and never
builds an FMU. :func:`execute` runs on the worker and returns a plain dict (the run's metrics,
status and timings, and the bytes of the files to keep), never raising for a failed run.
"""

from __future__ import annotations

import io
import json
import math
import os
import pickle
import platform
import socket
import time
from dataclasses import dataclass, field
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
    stop: str | None = None  # stop condition over recorded signals (see check_stop)


def package_version() -> str:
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
    return [] if not stop else Expression(stop, "--stop").names


def check_stop(stop: str, rec) -> tuple[int, float] | None:
    """The first recorded sample at which the stop condition holds: (row, time), else None.
    Evaluated on the recording after the run (the master has no stop hook yet), so a run that
    meets it is reported as stopped there, with its metrics over the samples up to it."""
    expr = Expression(stop, "--stop")
    env = {n: rec[n] for n in expr.names}
    import numpy as np

    hit = np.asarray(expr.evaluate(env), dtype=bool)
    if hit.ndim == 0:
        hit = np.full(rec.rows, bool(hit))
    idx = np.flatnonzero(hit)
    if idx.size == 0:
        return None
    return int(idx[0]), float(rec.time[idx[0]])


def execute(spec: RunSpec, blobs: dict[str, bytes] | None = None, fmu_paths: dict | None = None
            ) -> dict:
    """Run ``spec`` here (on a worker). FMUs come from ``fmu_paths`` (sha -> local file, same
    machine) or from ``blobs`` (sha -> bytes, written once into this worker's cache)."""
    from .. import fmu_instance
    from .. import metrics as metrics_mod
    from ..master import Master
    from ..scenario import apply_sets, resolve
    from . import fmu_cache

    t0 = time.perf_counter()
    fmu_instance.keep_loaded_fmus()  # this process runs many: reuse parsed/extracted FMUs
    out = {"key": spec.key, "label": spec.label, "metrics": None, "status": "failed",
           "error": None, "ended_by": None, "real_time_factor": None, "loop_time_s": None,
           "worker": f"{socket.gethostname()}:{os.getpid()}", "files": {}}
    try:
        sc = pickle.loads(pickle.dumps(spec.scenario))  # a private copy (faster than deepcopy)
        apply_sets(sc, spec.sets)
        for name, comp in sc.components.items():
            sha = spec.fmus[name]
            local = (fmu_paths or {}).get(sha)
            comp.fmu = str(local if local else fmu_cache.materialise(sha, (blobs or {})[sha]))
        recorded = {n for n, _ in sc.record_variables}
        for s in stop_signals(spec.stop):
            if s not in recorded:
                sc.record_variables.append((s, "--stop"))
        resolved = resolve(sc, build=False)
        rec, stats = Master(resolved).run()
        info = stats.as_dict()
        out.update(real_time_factor=info["real_time_factor"], loop_time_s=stats.wall_time_s,
                   error=stats.error, status="failed" if stats.error else "ok")
        if rec is not None and rec.rows:
            if spec.stop:
                hit = check_stop(spec.stop, rec)
                if hit is not None:
                    rec.rows = hit[0] + 1
                    out["status"] = "stopped"
                    out["ended_by"] = f"stop condition {spec.stop} at t = {hit[1]:g} s"
            out["metrics"] = metrics_mod.compute(sc.metrics, rec)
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
