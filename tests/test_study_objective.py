"""A tuning's scoring: per-window metrics named by element, and cases scored by their own
objectives (a study over the point and the path inspection at once)."""

from __future__ import annotations

import pytest

from cosim.studies.objective import CaseObjectives, Objective


def _run(label, **metrics):
    return {"label": label, "status": "ok", "metrics": metrics}


def test_an_element_of_a_per_window_metric_is_its_window_counted_from_one():
    o = Objective("rms_N[2] + 0 * rms_N[1]", ["rms_N[3] <= 5"])
    s = o.score([_run("t/path/r0", rms_N=[1.0, 4.0, 7.0])])
    assert s.value == 4.0 and s.violations == [2.0]
    # a window that does not exist is a null metric: the candidate cannot be scored
    assert Objective("rms_N[4]").score([_run("t/path/r0", rms_N=[1.0, 2.0, 3.0])]).failed
    o.check_metrics({"rms_N"})
    with pytest.raises(Exception, match="rms_M"):
        Objective("rms_M[2]").check_metrics({"rms_N"})


def test_cases_with_their_own_objectives_aggregate_over_every_run():
    point = Objective("settle_s", ["losses <= 2"])
    path = Objective("seg_N[2]", ["losses_sensor <= 10", "losses <= 2"])
    both = CaseObjectives({"point": point, "path": path}, "worst")
    assert both.constraint_texts == ["losses <= 2", "losses_sensor <= 10"]
    assert not both.uniform
    runs = [_run("trial0001/point/r0", settle_s=2.0, losses=3),
            _run("trial0001/path/r0", seg_N=[0.5, 4.5, 1.0], losses=0, losses_sensor=14)]
    s = both.score(runs)
    assert s.value == 4.5  # the worst run's own objective
    assert s.violations == [1.0, 4.0]  # the point run's losses, the path run's sensor losses
    assert both.metric_names == {"settle_s", "losses", "seg_N[2]", "losses_sensor"}
    # one Objective shared by every case scores as that Objective alone
    same = CaseObjectives({"a": point, "b": point}, "mean")
    two = [_run("t/a/r0", settle_s=1.0, losses=0), _run("t/b/r0", settle_s=3.0, losses=5)]
    assert same.uniform
    assert same.score(two).value == point.score(two).value == 2.0
    assert same.score(two).violations == point.score(two).violations == [3.0]


def test_the_report_shows_a_window_element_and_a_dash_for_another_scenario_s_metric():
    from cosim.studies.tune_report import _cell

    m = {"rms_N": [1.0, 4.25, 7.0], "losses": 3}
    assert _cell(m, "rms_N[2]") == "4.25" and _cell(m, "losses") == "3"
    assert _cell(m, "settle_s") == "-" and _cell(m, "rms_N[4]") == "null"
