"""Samplers and expressions of cosim.studies: seeded, covering, checked before any run."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.studies import samplers
from cosim.studies.errors import InputError
from cosim.studies.expressions import Expression
from cosim.studies.worker_run import format_value


def test_grid_is_the_cartesian_product_in_order():
    grid = samplers.parse_grid(["a.x=1,2", "b.y=[[1, 2], [3, 4]]"])
    pts = samplers.points(grid, [], None)
    assert pts == [{"a.x": 1, "b.y": [1, 2]}, {"a.x": 1, "b.y": [3, 4]},
                   {"a.x": 2, "b.y": [1, 2]}, {"a.x": 2, "b.y": [3, 4]}]


def test_a_repeated_or_malformed_key_is_one_line_error():
    with pytest.raises(InputError, match="given twice"):
        samplers.parse_grid(["a.x=1,2", "a.x=3"])
    with pytest.raises(InputError, match="expected component.variable"):
        samplers.parse_grid(["ax=1,2"])
    with pytest.raises(InputError, match="not a number"):
        samplers.parse_grid(["a.x=1,{b: 2}"])
    with pytest.raises(InputError, match="given both"):
        samplers.points(samplers.parse_grid(["a.x=1"]), samplers.parse_vary(["a.x=uniform(0,1)"]),
                        3)
    with pytest.raises(InputError, match="low < high"):
        samplers.parse_vary(["a.x=uniform(2,1)"])
    with pytest.raises(InputError, match="expected one of"):
        samplers.parse_vary(["a.x=gauss(0,1)"])


def test_samples_are_seeded_and_follow_their_distributions():
    vary = samplers.parse_vary(["a.u=uniform(10,20)", "a.n=normal(5,2)",
                                "a.l=lognormal(0,0.5)", "a.c=choice(1,2,3)",
                                "a.g=loguniform(1,100)"])
    p1 = samplers.points([], vary, 2000, "random", seed=3)
    p2 = samplers.points([], vary, 2000, "random", seed=3)
    assert p1 == p2 and p1 != samplers.points([], vary, 2000, "random", seed=4)
    u = np.array([p["a.u"] for p in p1])
    n = np.array([p["a.n"] for p in p1])
    lg = np.log([p["a.l"] for p in p1])
    assert u.min() >= 10 and u.max() <= 20 and abs(u.mean() - 15) < 0.3
    assert abs(n.mean() - 5) < 0.15 and abs(n.std() - 2) < 0.15
    assert abs(lg.mean()) < 0.05 and abs(lg.std() - 0.5) < 0.05
    assert {p["a.c"] for p in p1} == {1, 2, 3}
    g = np.log10([p["a.g"] for p in p1])
    assert g.min() >= 0 and g.max() <= 2 and abs(g.mean() - 1) < 0.05


def test_latin_hypercube_puts_one_point_in_every_bin_of_every_parameter():
    vary = samplers.parse_vary(["a.x=uniform(0,1)", "a.y=normal(0,1)"])
    pts = samplers.points([], vary, 50, "lhs", seed=1)
    x = np.array([p["a.x"] for p in pts])
    assert sorted(np.floor(x * 50).astype(int)) == list(range(50))
    from statistics import NormalDist

    y = np.array([NormalDist().cdf(p["a.y"]) for p in pts])
    assert sorted(np.floor(y * 50).astype(int)) == list(range(50))


def test_grid_times_samples():
    pts = samplers.points(samplers.parse_grid(["a.m=0,1"]),
                          samplers.parse_vary(["a.s=choice(7,8)"]), 3, seed=0)
    assert len(pts) == 6 and [p["a.m"] for p in pts] == [0, 0, 0, 1, 1, 1]


def test_set_values_read_back_exactly():
    import yaml

    for v in [0.1, 1e-05, 2.5e20, -3.0e-300, 7, True, [1.5e-7, 2.0]]:
        assert yaml.safe_load(format_value(v)) == v


def test_expressions_over_metrics_and_signals():
    e = Expression("settle_time_s + 0.05 * peak_force_N")
    assert e.names == ["settle_time_s", "peak_force_N"]
    assert e.evaluate({"settle_time_s": 1.0, "peak_force_N": 20.0}) == pytest.approx(2.0)
    c = Expression("contact_losses == 0")
    assert c.violation({"contact_losses": 0}) == 0 and c.violation({"contact_losses": 2}) == 2
    assert Expression("peak_force_N <= 13").violation({"peak_force_N": 15.0}) == 2.0
    s = Expression("abs(plant.F_contact_B[3]) > 50 or plant.in_contact < 0")
    assert s.names == ["plant.F_contact_B[3]", "plant.in_contact"]
    hit = s.evaluate({"plant.F_contact_B[3]": np.array([1.0, -60.0]),
                      "plant.in_contact": np.array([1.0, 1.0])})
    assert list(hit) == [False, True]
    with pytest.raises(InputError, match="not allowed"):
        Expression("__import__('os')")
    with pytest.raises(InputError, match="cannot read"):
        Expression("a +")
