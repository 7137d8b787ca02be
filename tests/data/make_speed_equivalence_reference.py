"""Make tests/data/speed_equivalence/reference.json: what the point inspection did before the
stepping-loop optimisations (docs/speed.md).

Run once, on the code of commit c81a17c (before any of those optimisations), and committed;
tests/test_speed_equivalence.py runs the same cases on today's code and compares. Re-running it
on later code would only record that code, so do not, unless the reference is meant to move.

Each case is a variant of the frozen scenario copy ``speed_equivalence/point_inspection.yaml``
(the paper's point inspection; the copy keeps the paper engineer's later edits out), on the
ideal or the realistic plant, run through the C stepping loop. Kept per case: every metric of
the scenario, and the SHA-256 of every recorded column (float64 values at every 1 ms step; -0.0
is hashed as +0.0, so that a zero's sign, which no metric or signal can see, does not count).

    PYTHONPATH=. python3 tests/data/make_speed_equivalence_reference.py
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SCENARIO = HERE / "speed_equivalence" / "point_inspection.yaml"
OUT = HERE / "speed_equivalence" / "reference.json"

#: case name -> (variant, --set overrides): both laws, explicit and implicit super-twisting,
#: the paper's printed gains, still water and current, ideal and realistic plant (the realistic
#: plant of then is today's preset torque_source)
CASES = {
    "ideal_proposed_flow0.5": ("proposed_flow0.5", []),
    "ideal_traditional_flow0.0": ("traditional_flow0.0", []),
    "ideal_proposed_implicit_flow1.0": ("proposed_implicit_flow1.0", []),
    "ideal_paper_gains_proposed_flow0.0": ("paper_gains_proposed_flow0.0", []),
    "realistic_proposed_flow0.5": ("proposed_flow0.5", ["plant.preset=torque_source"]),
    "realistic_traditional_implicit_flow0.0": ("traditional_implicit_flow0.0",
                                               ["plant.preset=torque_source"]),
}


def column_digest(values: np.ndarray) -> str:
    """SHA-256 of a column's float64 values, -0.0 taken as +0.0."""
    v = np.ascontiguousarray(np.asarray(values, dtype=np.float64) + 0.0)
    return hashlib.sha256(v.tobytes()).hexdigest()


def record(scenario_path: Path, variant: str, sets: list[str], label: str,
           c_loop: bool = False) -> dict:
    """Run a variant of a frozen scenario; its metrics and the digest of every recorded column
    (``c_loop``: refuse a run that did not step in the C loop)."""
    from cosim import metrics as metrics_mod
    from cosim.master import Master
    from cosim.scenario import load_scenario, resolve

    scenario = load_scenario(scenario_path, variant=variant, sets=sets)
    rec, stats = Master(resolve(scenario)).run()
    if stats.error is not None:
        raise RuntimeError(f"{label}: {stats.error}")
    if c_loop and stats.loop != "C":
        raise RuntimeError(f"{label}: ran the {stats.loop} loop, not the C one")
    columns = {"time": column_digest(rec.time)}
    columns.update({n: column_digest(rec[n]) for n in rec.names})
    return {"metrics": metrics_mod.compute(scenario.metrics, rec), "columns": columns,
            "rows": int(rec.rows)}


def run_case(name: str, sets_extra: list[str] | None = None) -> dict:
    """Run one case; its metrics and the digest of every recorded column."""
    variant, sets = CASES[name]
    return record(SCENARIO, variant, sets + list(sets_extra or []), name, c_loop=True)


def assert_as_before(name: str, ref: dict, got: dict) -> None:
    """A case's run against its reference: the same rows, columns, bits and metrics."""
    assert got["rows"] == ref["rows"]
    assert sorted(got["columns"]) == sorted(ref["columns"])
    differing = [c for c in ref["columns"] if got["columns"][c] != ref["columns"][c]]
    assert not differing, (f"{name}: {len(differing)} of {len(ref['columns'])} recorded columns "
                           f"differ from the reference, e.g. {differing[:6]}")
    assert got["metrics"] == ref["metrics"]


def write_reference(out: Path, made_by: str, names, run) -> None:
    """Record every case with ``run(name)`` into ``out``, with the revision and MuJoCo's
    version."""
    import mujoco

    revision = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, cwd=ROOT).stdout.strip()
    doc = {"made_by": made_by, "git_revision": revision, "mujoco": mujoco.__version__,
           "cases": {name: run(name) for name in names}}
    out.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    for name, case in doc["cases"].items():
        print(name, {k: v for k, v in case["metrics"].items()})


def main() -> None:
    write_reference(OUT, "tests/data/make_speed_equivalence_reference.py", CASES, run_case)


if __name__ == "__main__":
    main()
