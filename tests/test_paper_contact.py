"""The paper's point-inspection experiment (Sec. V-D, Fig. 12) as a scenario file (issue 5):
the traditional admittance (eq. 3) against the proposed variable admittance (eqs. 21-24), both
on the CTC-USDE-ST inner loop, in the full co-simulation. Two variants through
``cosim.runner.run_one``; the shape asserted is the one the issue asks (docs/paper/contact.md)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.runner import run_one
from fmus.paths import project_root

SCENARIO = project_root() / "scenarios" / "paper" / "point_inspection.yaml"
FMUS = ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant", "flow", "gauge")

#: full co-simulations of the paper's scenarios: several seconds each on a shared machine
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs(built_fmus, tmp_path_factory):
    for name in FMUS:
        built_fmus[name]
    root = tmp_path_factory.mktemp("paper_contact")
    out = {}
    for variant in ("traditional_flow0.0", "proposed_flow0.5"):
        o = run_one(SCENARIO, variant, out_dir=root / variant)
        assert o.stats.error is None, o.stats.error
        assert (root / variant / "recording.npz").is_file()
        out[variant] = o
    return out


def test_point_inspection_has_the_shape_of_fig_12(runs):
    trad = runs["traditional_flow0.0"].metrics
    prop = runs["proposed_flow0.5"].metrics
    # Fig. 12a: the traditional law's peak at least 1.3x the proposed one's
    assert trad["peak_force_N"] >= 1.3 * prop["peak_force_N"]
    # Fig. 12b: the proposed law settles within +-1 N of 10 N within 5 s of first contact,
    # without leaving the surface, and stays there
    assert prop["settle_time_s"] is not None and prop["settle_time_s"] <= 5.0
    assert prop["contact_losses"] == 0
    assert prop["steady_error_N"] < 1.0
    # the traditional law presses too: its force follows the 0.5 mm surface-position error
    # (k (Kd d + F_d) / (Kd + k) = 28 N on this pipe), far from F_d, but it does not bounce
    assert trad["contact_losses"] == 0
    assert trad["steady_error_N"] > 5.0


def test_point_inspection_records_what_the_figures_need(runs):
    rec = runs["proposed_flow0.5"].recording
    t = rec.time
    assert t[-1] == pytest.approx(14.0, abs=0.01)
    f = rec["plant.contact_normal_force"]
    touched = np.nonzero(rec["plant.in_contact"] > 0.5)[0]
    assert touched.size and t[touched[0]] > 3.0  # no contact during the approach
    # Fig. 13: the adaptive gain lambda = beta |F_e| (beta = 4e4 s/m) is (nearly) zero before
    # contact, where |F_e| is only the estimator's noise, and beta x 10 N in contact
    beta = 4e4
    lam = rec["adm.lambda[3]"]
    assert np.max(lam[: touched[0]]) / beta < 1.0
    assert np.mean(lam[t > t[-1] - 2.0]) / beta == pytest.approx(10.0, abs=0.5)
    # the estimate the controller tracks agrees with the true contact force in steady contact
    late = t > t[-1] - 2.0
    assert np.mean(rec["est.F_ext_B[3]"][late]) == pytest.approx(np.mean(f[late]), abs=0.3)
