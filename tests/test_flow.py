"""The water-current FMU (build/fmus/flow.fmu), driven with fmpy directly.

Checks: the deterministic shape (ramp, step, gust) to rounding, the Gauss-Markov turbulence's
standard deviation and correlation time for two sample periods, the measured-series reader
(interpolation, path lookup, errors naming file and line), refusal of invalid parameters. The
FMI contract (validation, determinism, FMU state, Reset, non-finite values, step multiples, a
run in plain fmpy) is tests/test_fmu_contract.py's.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_driver import FmuDriver

V = ["v_current_B[1]", "v_current_B[2]", "v_current_B[3]"]


@pytest.fixture(scope="module")
def flow(built_fmus):
    return built_fmus["flow"]


def run_flow(flow, h, n, **params):
    """n communication steps of h from t = 0; the (n, 3) current after each step."""
    s = FmuDriver(flow, params)
    out = s.run(n, V, h=h)
    s.close()
    return out


def direction(d):
    d = np.asarray(d, float)
    return d / np.linalg.norm(d)


# ---- interface -----------------------------------------------------------------------------

def test_has_no_inputs(flow):
    md = FmuDriver(flow, initialize=False).md
    assert not [v for v in md.modelVariables if v.causality == "input"]
    outs = {u.variable.name: u for u in md.outputs}
    assert set(outs) == set(V) | {f"v_turbulence_B[{i}]" for i in (1, 2, 3)} | {
        "turbulence_std", "turbulence_correlation_time", "turbulence_length_scale"}
    assert all(not u.dependencies for u in outs.values())
    assert all(md.modelVariables[[v.name for v in md.modelVariables].index(n)].unit == "m/s"
               for n in V)


# ---- deterministic shape -------------------------------------------------------------------

def test_ramp_step_and_gust_shape_exact(flow):
    d = direction([1.0, -2.0, 0.5])
    T_s, ramp, t_step, u0, u1, A, P = 0.01, 2.0, 3.0, 0.5, 1.0, 0.1, 4.0
    out = run_flow(flow, T_s, 600, T_s=T_s, mean_speed=u0, ramp_time=ramp, step_time=t_step,
                   step_speed=u1, gust_amplitude=A, gust_period=P,
                   direction_B=[1.0, -2.0, 0.5])
    t = T_s * np.arange(1, 601)
    r = np.minimum(1.0, t / ramp)
    u = np.where(t >= t_step - 1e-9, u1, u0)
    expected = (r * (u + A * np.sin(2 * np.pi * t / P)))[:, None] * d
    assert np.max(np.abs(out - expected)) < 1e-12
    # the step falls exactly on the sample at t_step, the ramp ends exactly at ramp_time
    k = int(round(t_step / T_s)) - 1
    assert np.dot(out[k - 1], d) == pytest.approx(u0 + A * math.sin(2 * math.pi * (t_step - T_s) / P))
    assert np.dot(out[k], d) == pytest.approx(u1 + A * math.sin(2 * math.pi * t_step / P))


def test_ramp_counts_from_the_start_time_and_output_at_start(flow):
    s = FmuDriver(flow, {"mean_speed": 0.8, "ramp_time": 1.0}, start_time=10.0)
    assert np.allclose(s.get("v_current_B"), 0.0)  # at the start time the ramp is at 0
    out = s.run(100, V, h=0.01)
    assert np.dot(out[49], [0, -1, 0]) == pytest.approx(0.4, abs=1e-12)  # default direction -y
    assert np.allclose(out[-1], [0.0, -0.8, 0.0], atol=1e-12)
    s.close()


def test_sub_steps_do_not_change_the_result(flow):
    """A 50 ms communication step runs five 10 ms samples: same values as 10 ms steps."""
    params = dict(T_s=0.01, mean_speed=0.5, turbulence_intensity=0.2,
                  turbulence_time_constant=0.5, gust_amplitude=0.05, gust_period=2.0, seed=7)
    fine = run_flow(flow, 0.01, 500, **params)
    coarse = run_flow(flow, 0.05, 100, **params)
    # same random stream; the times k*0.05 and 5k*0.01 differ in the last bit only
    assert np.max(np.abs(fine[4::5] - coarse)) < 1e-13


# ---- turbulence statistics -----------------------------------------------------------------

# T_s / tau from 0.5 to 0.01; 2 10^5 samples at the smallest
@pytest.mark.parametrize("T_s", [0.1, 0.01, pytest.param(0.002, marks=pytest.mark.slow)])
def test_gauss_markov_std_and_correlation_time(flow, T_s):
    """sigma = 0.3 m/s, tau = 0.2 s over 400 s (1000 correlation times per axis, 3 axes).

    Expected sampling errors (1 sd, pooled over the axes): std 1.3 %, tau 2 %, mean 0.006 m/s;
    the tolerances are about 4 sd."""
    sigma, tau, duration = 0.3, 0.2, 400.0
    n = int(round(duration / T_s))
    x = run_flow(flow, T_s, n, T_s=T_s, turbulence_intensity=sigma,
                 turbulence_time_constant=tau, seed=11)
    assert np.all(np.abs(x.mean(axis=0)) < 0.04)
    std = np.sqrt(np.mean(x.var(axis=0)))
    assert std == pytest.approx(sigma, rel=0.05)
    xc = x - x.mean(axis=0)
    lag1 = np.mean(np.sum(xc[1:] * xc[:-1], axis=0) / np.sum(xc * xc, axis=0))
    assert -T_s / math.log(lag1) == pytest.approx(tau, rel=0.08)
    m = int(round(tau / T_s))  # autocorrelation one time constant apart: 1/e
    rho_tau = np.mean(np.sum(xc[m:] * xc[:-m], axis=0) / np.sum(xc * xc, axis=0))
    assert rho_tau == pytest.approx(math.exp(-1.0), abs=0.06)
    cross = np.corrcoef(xc.T)[np.triu_indices(3, 1)]
    assert np.all(np.abs(cross) < 0.12)  # independent axes


def test_turbulence_adds_to_the_mean_flow(flow):
    out = run_flow(flow, 0.01, 20000, mean_speed=0.5, turbulence_intensity=0.1,
                   turbulence_time_constant=0.5, seed=3)
    assert out.mean(axis=0) == pytest.approx([0.0, -0.5, 0.0], abs=0.03)
    assert out.std(axis=0) == pytest.approx([0.1] * 3, rel=0.15)


# ---- measured series -----------------------------------------------------------------------

def write_csv(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text).lstrip())
    return path


def test_series_two_columns_interpolated_along_direction(flow, tmp_path):
    f = write_csv(tmp_path / "meter.csv", """
        # flow meter log
        time_s, speed_mps
        0.0, 0.0
        1.0, 1.0

        2.0, 0.5
        """)
    out = run_flow(flow, 0.01, 300, series_file=str(f), mean_speed=9.0,  # mean ignored
                   direction_B=[0.0, 0.0, -2.0])
    t = 0.01 * np.arange(1, 301)
    speed = np.interp(t, [0.0, 1.0, 2.0], [0.0, 1.0, 0.5])  # held after the last row
    assert np.max(np.abs(out - speed[:, None] * np.array([0, 0, -1.0]))) < 1e-12


def test_series_vectors_with_gust_on_top(flow, tmp_path):
    f = write_csv(tmp_path / "vec.csv", """
        1.0, 0.1, -0.2, 0.0
        3.0, 0.3, 0.2, 0.4
        """)
    out = run_flow(flow, 0.1, 40, series_file=str(f), gust_amplitude=0.05, gust_period=1.0,
                   direction_B=[1.0, 0.0, 0.0])
    t = 0.1 * np.arange(1, 41)
    rows_t, rows_v = [1.0, 3.0], np.array([[0.1, -0.2, 0.0], [0.3, 0.2, 0.4]])
    expected = np.column_stack([np.interp(t, rows_t, rows_v[:, k]) for k in range(3)])
    expected[:, 0] += 0.05 * np.sin(2 * np.pi * t)
    assert np.max(np.abs(out - expected)) < 1e-12


def test_series_relative_path_from_resources_then_working_folder(flow, tmp_path, monkeypatch):
    # the FMU ships scenarios/examples/flow_series.csv in its resources/
    sample = Path(__file__).resolve().parents[1] / "scenarios" / "examples" / "flow_series.csv"
    rows = np.array([[float(x) for x in line.split(",")] for line in sample.read_text().splitlines()
                     if line.strip() and not line.startswith("#") and line[0].isdigit()])
    out = run_flow(flow, 0.01, 1000, series_file="flow_series.csv")
    t = 0.01 * np.arange(1, 1001)
    assert np.allclose(-out[:, 1], np.interp(t, rows[:, 0], rows[:, 1]), atol=1e-12)
    # not in resources: found in the working folder
    write_csv(tmp_path / "local.csv", "0, 0.25\n")
    monkeypatch.chdir(tmp_path)
    out = run_flow(flow, 0.01, 3, series_file="local.csv")
    assert np.allclose(out, [0.0, -0.25, 0.0], atol=1e-15)


@pytest.mark.parametrize("content, line, words", [
    ("t, v\n0, 1\n1, x\n", 3, "expected 2"),
    ("0, 1\n1, 2, 3\n", 2, "expected 2"),
    ("0, 1\n1, 2, 3, 4\n", 2, "columns"),
    ("0, 1\n2, 1\n1, 1\n", 3, "does not increase"),
    ("0, nan\n", 1, "expected 2"),
    ("inf, 1\n1, 1\n", 1, "expected 2"),  # not mistaken for a header
    ("# only a comment\nt, speed\n", None, "no data rows"),
])
def test_malformed_series_is_an_error_naming_file_and_line(flow, tmp_path, content, line, words):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    s = FmuDriver(flow, {"series_file": str(f)}, initialize=False)
    with pytest.raises(FMICallException):
        s.start()
    text = " ".join(s.messages)
    assert str(f) in text and words in text
    if line is not None:
        assert f"line {line}" in text
    s.close()


def test_missing_series_file_is_an_error_naming_it(flow):
    s = FmuDriver(flow, {"series_file": "no_such_flow_file.csv"}, initialize=False)
    with pytest.raises(FMICallException):
        s.start()
    assert any("no_such_flow_file.csv" in m and "cannot open" in m for m in s.messages)
    s.close()


# ---- refusals ----------------------------------------------------------------------------

@pytest.mark.parametrize("name, value", [("T_s", 0.0), ("turbulence_time_constant", -1.0),
                                         ("gust_period", 0.0), ("direction_B[2]", 0.0)])
def test_invalid_parameters_refused_at_initialization(flow, name, value):
    s = FmuDriver(flow, {name: value}, initialize=False)
    with pytest.raises(FMICallException):
        s.start()
    assert any(name.split("[")[0] in m for m in s.messages)
    s.close()
