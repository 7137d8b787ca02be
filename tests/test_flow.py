"""The water-current FMU (build/fmus/flow.fmu), driven with fmpy directly.

Checks: the deterministic shape (ramp, step, gust) to rounding, the Gauss-Markov turbulence's
standard deviation and correlation time for two sample periods, the measured-series reader
(interpolation, path lookup, errors naming file and line), determinism, FMU state
save/restore and Reset, refusal of bad values, fmpy validation, and a run in a Python that has
fmpy but neither casadi, mujoco nor this project.
"""

from __future__ import annotations

import math
import subprocess
import textwrap
from ctypes import c_double
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2True, fmi2ValueReference
from fmpy.validation import validate_fmu

from fmu_driver import LoggedSlave, fmpy_only_python

V = ["v_current_B[1]", "v_current_B[2]", "v_current_B[3]"]


@pytest.fixture(scope="module")
def flow(built_fmus, tmp_path_factory):
    path = built_fmus["flow"]
    md = read_model_description(str(path))
    unzipped = extract(str(path), unzipdir=str(tmp_path_factory.mktemp("flow")))
    return path, md, unzipped


class Slave(LoggedSlave):
    """One flow instance with its log messages collected in ``messages``."""

    def __init__(self, flow, start=0.0, **params):
        _, md, unzipped = flow
        self.t0, self.k = start, 0  # time = t0 + k h, from a step counter (no drift)
        super().__init__(md, unzipped, "flow", start, **params)

    def set(self, **params):
        for name, value in params.items():
            if name == "direction_B":  # a whole vector
                self.set(**{f"direction_B[{i + 1}]": x for i, x in enumerate(value)})
            else:
                super().set(**{name: value})

    def v(self) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in V]))

    def run(self, h: float, n: int) -> np.ndarray:
        """n communication steps of h; returns the (n, 3) outputs after each step (raw calls,
        so that 10^5 steps take about a second)."""
        f, c = self.fmu, self.fmu.component
        vrs = (fmi2ValueReference * 3)(*[self.vr[n_] for n_ in V])
        buf = (c_double * 3)()
        out = np.empty((n, 3))
        for j in range(n):
            f.fmi2DoStep(c, self.t0 + self.k * h, h, fmi2True)
            f.fmi2GetReal(c, vrs, 3, buf)
            out[j] = buf
            self.k += 1
        return out


def run_flow(flow, h, n, **params):
    s = Slave(flow, **params).start()
    out = s.run(h, n)
    s.close()
    return out


def direction(d):
    d = np.asarray(d, float)
    return d / np.linalg.norm(d)


# ---- interface -----------------------------------------------------------------------------

def test_validates_and_has_no_inputs(flow):
    path, md, _ = flow
    assert validate_fmu(str(path)) == []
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
    s = Slave(flow, start=10.0, mean_speed=0.8, ramp_time=1.0).start()
    assert np.allclose(s.v(), 0.0)  # at the start time the ramp is at 0
    out = s.run(0.01, 100)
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

@pytest.mark.parametrize("T_s", [0.1, 0.01, 0.002])  # T_s / tau from 0.5 to 0.01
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
    s = Slave(flow, series_file=str(f))
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    text = " ".join(s.messages)
    assert str(f) in text and words in text
    if line is not None:
        assert f"line {line}" in text
    s.fmu.freeInstance()


def test_missing_series_file_is_an_error_naming_it(flow):
    s = Slave(flow, series_file="no_such_flow_file.csv")
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert any("no_such_flow_file.csv" in m and "cannot open" in m for m in s.messages)
    s.fmu.freeInstance()


# ---- determinism, state, refusals ------------------------------------------------------------

TURBULENT = dict(mean_speed=0.5, turbulence_intensity=0.2, turbulence_time_constant=0.3)


def test_deterministic_for_a_seed(flow):
    a = run_flow(flow, 0.01, 300, seed=5, **TURBULENT)
    b = run_flow(flow, 0.01, 300, seed=5, **TURBULENT)
    c = run_flow(flow, 0.01, 300, seed=6, **TURBULENT)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_fmu_state_restore_and_reset_replay(flow, tmp_path):
    f = write_csv(tmp_path / "s.csv", "0, 0\n5, 1\n")
    s = Slave(flow, seed=9, series_file=str(f), **TURBULENT).start()
    s.run(0.01, 100)
    state = s.fmu.getFMUstate()
    first = s.run(0.01, 200)
    s.fmu.setFMUstate(state)
    s.k = 100
    again = s.run(0.01, 200)
    assert np.array_equal(first, again)
    s.fmu.freeFMUstate(state)
    # Reset: back to the defaults, then the same parameters give the same run
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.k = 0
    s.fmu.enterInitializationMode()
    s.set(seed=9, series_file=str(f), **TURBULENT)
    s.fmu.exitInitializationMode()
    replay = s.run(0.01, 300)
    assert np.array_equal(replay[100:], first)
    s.close()


def test_non_finite_parameter_refused_naming_it(flow):
    s = Slave(flow)
    with pytest.raises(FMICallException):
        s.fmu.setReal([s.vr["mean_speed"]], [float("nan")])
    with pytest.raises(FMICallException):
        s.fmu.setReal([s.vr["gust_amplitude"]], [float("inf")])
    assert any("mean_speed" in m and "non-finite" in m for m in s.messages)
    assert any("gust_amplitude" in m for m in s.messages)
    s.fmu.freeInstance()


@pytest.mark.parametrize("name, value", [("T_s", 0.0), ("turbulence_time_constant", -1.0),
                                         ("gust_period", 0.0), ("direction_B[2]", 0.0)])
def test_invalid_parameters_refused_at_initialization(flow, name, value):
    s = Slave(flow)
    s.fmu.setReal([s.vr[name]], [value])
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert any(name.split("[")[0] in m for m in s.messages)
    s.fmu.freeInstance()


def test_step_not_a_whole_multiple_is_refused(flow):
    s = Slave(flow, T_s=0.01).start()
    with pytest.raises(FMICallException):
        s.fmu.doStep(0.0, 0.015)
    assert any("whole multiple" in m for m in s.messages)
    s.fmu.doStep(0.0, 0.02)  # still usable
    with pytest.raises(FMICallException):  # parameters are fixed after initialization
        s.fmu.setReal([s.vr["mean_speed"]], [1.0])
    s.close()


# ---- runs without this project, casadi or mujoco -------------------------------------------

def test_runs_in_plain_fmpy_without_project_casadi_or_mujoco(flow, tmp_path):
    path = flow[0]
    cmd = fmpy_only_python(tmp_path)
    cmd[-1] += textwrap.dedent(f"""
        import fmpy
        r = fmpy.simulate_fmu({str(path)!r}, stop_time=10.0, step_size=0.01,
                              start_values={{"series_file": "flow_series.csv",
                                             "turbulence_intensity": 0.05, "seed": 2}})
        print(len(r), r["v_current_B[2]"][-1])
        """)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    n, vy = proc.stdout.split()
    assert int(n) == 1001
    assert -0.7 < float(vy) < -0.3  # 0.5 m/s along -y from the sample series plus turbulence
