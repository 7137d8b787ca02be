"""The paper tests' shared part: run a paper scenario as the report does, and hold each of its
shape checks to its expected verdict.

Every shape check of every paper scenario has a test. Its expected verdict is PASS, unless the
check is listed, with its cause, in ``cosim.apps.paper.reference.KNOWN_FAILS``: then FAIL. The
test asserts exactly that verdict, so a documented failure that starts passing fails its test
until the note is removed, and a check that cannot be judged (a run stopped on an error, a
variant missing) fails either way. No test is an expected failure.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.apps.paper import checks, experiments
from cosim.apps.paper.reference import KNOWN_FAILS
from cosim.scenario import load_scenario
from fmus.paths import project_root

PAPER = project_root() / "scenarios" / "paper"
FMUS = ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant", "flow", "gauge")


def planned(name: str) -> experiments.ScenarioResult:
    """The scenario as the report would plan it: its variants, nothing run."""
    path = PAPER / f"{name}.yaml"
    return experiments.ScenarioResult(name, path, "run",
                               variant_names=list(load_scenario(path).variants) or [None])


def expected_verdict(key: str) -> str:
    """FAIL for a check whose failure is documented in KNOWN_FAILS, else PASS."""
    return "FAIL" if key in KNOWN_FAILS else "PASS"


def shape_params(name: str) -> list:
    """One pytest parameter per shape check of a scenario: (key, expected verdict)."""
    return [pytest.param(c.key, expected_verdict(c.key), id=f"{c.key}-{expected_verdict(c.key)}")
            for c in checks.scenario_checks(name, planned(name))]


def run_scenario(name: str, built_fmus, out_dir: Path,
                 sets: list[str] | None = None) -> experiments.ScenarioResult:
    """Every variant of a paper scenario, through the report's runner (cosim.studies.batch);
    ``sets`` overrides values of every variant (e.g. ``plant.preset=ideal``)."""
    for fmu in FMUS:
        built_fmus[fmu]
    results, errors = experiments.run_scenarios(PAPER, out_dir, workers=2, progress=False,
                                         sets=sets, names=(name,))
    assert not errors, errors
    return results[name]


def assert_shape(name: str, sr: experiments.ScenarioResult, key: str, expected: str) -> None:
    """The check ``key`` of ``name`` is judged, and judged ``expected``."""
    found = {c.key: c for c in checks.scenario_checks(name, sr)}
    assert key in found, f"no check {key} of {name}"
    c = found[key]
    assert c.verdict in ("PASS", "FAIL"), f"{c.requirement}: {c.verdict}: {c.detail}"
    why = KNOWN_FAILS.get(key, "not in KNOWN_FAILS")
    assert c.verdict == expected, (f"{c.requirement}: expected {expected}, judged {c.verdict} "
                                   f"({c.detail}); documented cause: {why}")
