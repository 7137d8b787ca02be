"""The paper tests' shared part: run a paper scenario as the report does, and hold each of its
shape checks to what is documented.

A shape check that passes must pass; one that fails must be listed, with its cause, in
``cosim.apps.paper.reference.KNOWN_FAILS``: its test is then an expected failure (strict, so a
check that starts passing fails the test until the note is removed). A check that cannot be
judged (a run stopped on an error, a variant missing) fails the test either way.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.apps.paper import checks, runs
from cosim.apps.paper.reference import KNOWN_FAILS
from cosim.scenario import load_scenario
from fmus.paths import project_root

PAPER = project_root() / "scenarios" / "paper"
FMUS = ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant", "flow", "gauge")


class ShapeNotReproduced(Exception):
    """A shape check judged FAIL: the simulation does not show what the paper shows."""


def planned(name: str) -> runs.ScenarioResult:
    """The scenario as the report would plan it: its variants, nothing run."""
    path = PAPER / f"{name}.yaml"
    return runs.ScenarioResult(name, path, "run",
                               variant_names=list(load_scenario(path).variants) or [None])


def shape_params(name: str) -> list:
    """One pytest parameter per shape check of a scenario; documented failures are strict
    expected failures."""
    out = []
    for c in checks.scenario_checks(name, planned(name)):
        marks = ([pytest.mark.xfail(strict=True, raises=ShapeNotReproduced,
                                    reason=KNOWN_FAILS[c.key])]
                 if c.key in KNOWN_FAILS else [])
        out.append(pytest.param(c.key, marks=marks, id=c.key))
    return out


def run_scenario(name: str, built_fmus, out_dir: Path) -> runs.ScenarioResult:
    """Every variant of a paper scenario, through the report's runner (cosim.studies.batch)."""
    for fmu in FMUS:
        built_fmus[fmu]
    results, errors = runs.run_scenarios(PAPER, out_dir, workers=2, progress=False,
                                         names=(name,))
    assert not errors, errors
    return results[name]


def assert_shape(name: str, sr: runs.ScenarioResult, key: str) -> None:
    found = {c.key: c for c in checks.scenario_checks(name, sr)}
    assert key in found, f"no check {key} of {name}"
    c = found[key]
    assert c.verdict in ("PASS", "FAIL"), f"{c.requirement}: {c.verdict}: {c.detail}"
    if c.verdict == "FAIL":
        raise ShapeNotReproduced(f"{c.requirement}: {c.detail}")
