"""build/fmus/task.fmu: minimum-jerk point / path inspection trajectories and the F_d ramp."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_driver import FmuDriver

T_S = 1e-3
POINT, PATH = 0, 1  # the items of the task's inspection Enumeration
OUT = {"p_d_B": 3, "R_d_B": 9, "v_d_B": 6, "a_d_B": 6, "F_d_B": 6, "phase": 1, "segment": 1}


class Task(FmuDriver):
    """The FMU, stepped to chosen sample times (multiples of T_s)."""

    def __init__(self, path, params=None):
        super().__init__(path, params, step=T_S)
        self.k = 0

    def at(self, k):
        """Outputs at sample k (t = k T_s, exactly); k must not decrease."""
        if k > self.k:
            self.fmu.doStep(currentCommunicationPoint=self.k * T_S,
                            communicationStepSize=(k - self.k) * T_S)
            self.k = k
            self.t = k * T_S
        return {name: np.atleast_1d(self.get(name)) for name in OUT}


def defaults(path):
    md = read_model_description(str(path))
    d = {}
    for v in md.modelVariables:
        if v.causality != "parameter":
            continue
        base = v.name.split("[")[0]
        d.setdefault(base, []).append(int(v.start) if v.type in ("Integer", "Enumeration")
                                      else float(v.start))
    return {k: (v[0] if len(v) == 1 and k not in ("T_wp",) else np.array(v)) for k, v in d.items()}


def quintic(tau):
    tau = np.clip(tau, 0.0, 1.0)
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 * (1 - tau) ** 2,
            60 * tau * (1 - tau) * (1 - 2 * tau))


def _rot(axis, phi):
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(phi) * k + (1 - np.cos(phi)) * k @ k


def reference(P, t):
    """Independent numpy timeline of the task generator. With follow_pipe the path's points
    are found by interpolating (angle, axial, radius) about the pipe axis and mapping back."""
    n = np.asarray(P["n_surf"], float)
    wp = np.asarray(P["p_wp"], float).reshape(-1, 3)
    above = wp[0] + P["d_standoff"] * n
    contact = wp[0] - P["depth"] * n
    t_c0 = P["t_start"] + P["T_approach"]
    t_h0 = t_c0 + P["T_contact"]
    t_p0 = t_h0 + P["T_dwell"]
    segs = [(P["t_start"], P["T_approach"], P["p_home"], above),
            (t_c0, P["T_contact"], above, contact)]
    t0 = t_p0
    if P["inspection"] == PATH:
        for j in range(P["n_wp"] - 1):
            segs.append((t0, P["T_wp"][j], wp[j], wp[j + 1]))
            t0 += P["T_wp"][j]
    follow = P["inspection"] == PATH and P["follow_pipe"] == 1
    axis = np.asarray(P["pipe_axis_B"], float)
    axis = axis / np.linalg.norm(axis)
    centre = np.asarray(P["pipe_centre_B"], float)

    def radial(x):
        d = x - centre
        return d - (d @ axis) * axis

    e1 = radial(wp[0]) / np.linalg.norm(radial(wp[0]))
    e2 = np.cross(axis, e1)

    def cyl(x):
        r = radial(x)
        return np.array([np.arctan2(r @ e2, r @ e1), (x - centre) @ axis, np.linalg.norm(r)])

    p, v, a = np.array(P["p_home"], float), np.zeros(3), np.zeros(3)
    segment = 0
    c_off = [np.zeros(3), np.zeros(3), np.zeros(3)]  # (phi, axial, radius), rates, accelerations
    for j, (ts, dur, p0, p1) in enumerate(segs):
        s, ds, dds = quintic((t - ts) / dur)
        if j >= 2 and ts <= t < ts + dur:
            segment = j - 1
        if j >= 2 and follow:
            d = cyl(p1) - cyl(p0)
            d[0] = np.arctan2(np.sin(d[0]), np.cos(d[0]))
            c_off = [c_off[0] + d * s, c_off[1] + d * ds / dur, c_off[2] + d * dds / dur**2]
            continue
        p, v, a = p + (p1 - p0) * s, v + (p1 - p0) * ds / dur, a + (p1 - p0) * dds / dur**2
    r_d = np.asarray(P["R_d"], float).reshape(3, 3)
    omega, alpha = np.zeros(3), np.zeros(3)
    if follow:
        (phi, ax, dr), (phid, axd, rd), (phidd, axdd, rdd) = c_off
        r0 = np.linalg.norm(radial(contact))
        r = r0 + dr
        u = np.cos(phi) * e1 + np.sin(phi) * e2
        w = -np.sin(phi) * e1 + np.cos(phi) * e2
        p = p + r * u + ax * axis - r0 * e1
        v = v + axd * axis + rd * u + r * phid * w
        a = a + axdd * axis + rdd * u + (2 * rd * phid + r * phidd) * w - r * phid**2 * u
        omega, alpha = phid * axis, phidd * axis
        r_d = _rot(axis, phi) @ r_d
    if t < t_c0:
        phase = 0
    elif t < t_h0:
        phase = 1
    elif P["inspection"] == POINT or t < t_p0:
        phase = 2
    else:
        phase = 3 if t < t0 else 4
    f = -P["F_d"] * quintic((t - t_h0 - P["Fd_delay"]) / P["T_Fd"])[0] * n
    return {"p_d_B": p, "R_d_B": r_d.ravel(), "v_d_B": np.r_[v, omega],
            "a_d_B": np.r_[a, alpha], "F_d_B": np.r_[f, 0, 0, 0], "phase": np.array([phase]),
            "segment": np.array([segment])}


@pytest.fixture(scope="module")
def fmu(built_fmus):
    return built_fmus["task"]


def test_has_no_inputs_and_no_feedthrough(fmu):
    md = read_model_description(str(fmu))
    assert not [v for v in md.modelVariables if v.causality == "input"]
    assert all(not o.dependencies for o in md.outputs)


def test_defaults_match_the_plant(fmu):
    P = defaults(fmu)
    wp = P["p_wp"].reshape(-1, 3)
    assert P["n_wp"] == 4 and P["inspection"] == POINT
    # contact point on top of the 40 cm pipe (centre 0.6, 0, -0.3), home 10 cm above it
    assert np.allclose(wp[0], [0.6, 0.0, -0.1], atol=1e-9)
    assert P["p_home"][2] - wp[0][2] == pytest.approx(0.1, abs=1e-3)
    r = P["R_d"].reshape(3, 3)
    assert r[:, 2] @ [0, 0, -1] > 0.9999          # probe points down
    # path waypoints lie on the pipe surface (axis along y_B)
    for w in wp[:4]:
        assert np.hypot(w[0] - 0.6, w[2] + 0.3) == pytest.approx(0.2, abs=1e-9)


@pytest.mark.parametrize("inspection,follow", [(POINT, 1), (PATH, 0), (PATH, 1)])
def test_matches_numpy_reference(fmu, inspection, follow):
    rng = np.random.default_rng(3 + inspection + 5 * follow)
    P = defaults(fmu)
    n = rng.normal(size=3)
    P.update(follow_pipe=follow, pipe_axis_B=rng.normal(size=3),
             pipe_centre_B=rng.normal(size=3) * 0.1)
    P.update(inspection=inspection, n_wp=int(rng.integers(2, 9)), p_home=rng.normal(size=3),
             p_wp=rng.normal(size=24) * 0.2, T_wp=np.round(rng.uniform(0.2, 1.5, 7), 3),
             n_surf=n / np.linalg.norm(n), d_standoff=0.04, depth=0.005, t_start=0.3005,
             T_approach=0.8, T_contact=0.6, T_dwell=0.4, F_d=7.0, Fd_delay=-0.2, T_Fd=0.5)
    task = Task(fmu, P)
    worst, phases = 0.0, set()
    for k in sorted(set(rng.integers(0, 13000, 400)) | {0, 300, 1100, 1101, 1700, 1701, 2100}):
        got, want = task.at(k), reference(P, k * T_S)
        assert got["phase"][0] == want["phase"][0] and got["segment"][0] == want["segment"][0]
        phases.add(int(got["phase"][0]))
        for name in OUT:
            worst = max(worst, np.max(np.abs(got[name] - want[name])))
    task.close()
    assert worst < 1e-9, worst
    assert phases == ({0, 1, 2} if inspection == POINT else {0, 1, 2, 3, 4})


def test_min_jerk_boundary_conditions_at_waypoints(fmu):
    P = defaults(fmu)
    P["inspection"] = PATH
    P["follow_pipe"] = 0  # straight chords: half-way is the chord's midpoint
    task = Task(fmu, P)
    wp = P["p_wp"].reshape(-1, 3)
    t = P["t_start"]
    above = wp[0] + P["d_standoff"] * np.array([0, 0, 1.0])
    stops = [(t, P["p_home"])]
    t += P["T_approach"]; stops.append((t, above))
    t += P["T_contact"]; stops.append((t, wp[0]))
    t += P["T_dwell"]; stops.append((t, wp[0]))
    for j in range(P["n_wp"] - 1):
        t += P["T_wp"][j]
        stops.append((t, wp[j + 1]))
    seen_segments = set()
    for (ta, pa), (tb, pb) in zip(stops, stops[1:]):
        out = task.at(int(round(ta / T_S)))
        assert np.allclose(out["p_d_B"], pa, atol=1e-12)
        assert np.allclose(out["v_d_B"], 0, atol=1e-12) and np.allclose(out["a_d_B"], 0, atol=1e-9)
        mid = task.at(int(round((ta + tb) / 2 / T_S)))     # half-way: moving, unless a dwell
        seen_segments.add(int(mid["segment"][0]))
        assert np.allclose(mid["p_d_B"], (pa + pb) / 2, atol=1e-12)   # quintic is symmetric
        if np.linalg.norm(pb - pa) > 0:
            assert np.linalg.norm(mid["v_d_B"][:3]) == pytest.approx(
                1.875 * np.linalg.norm(pb - pa) / (tb - ta))           # peak speed 15/8 D/T
    out = task.at(int(round(stops[-1][0] / T_S)) + 1000)
    assert np.allclose(out["p_d_B"], stops[-1][1], atol=1e-12) and out["phase"][0] == 4
    task.close()
    assert {1, 2, 3} <= seen_segments


def test_trajectory_is_smooth(fmu):
    """Consecutive samples: the velocity is the derivative of the position, no jumps."""
    P = defaults(fmu)
    P["inspection"] = PATH
    task = Task(fmu, P)
    prev = task.at(0)
    worst = 0.0
    for k in range(1, 28000, 1):
        if k % 5:
            continue
        out = task.at(k)
        dp = out["p_d_B"] - prev["p_d_B"]
        v_mean = (out["v_d_B"][:3] + prev["v_d_B"][:3]) / 2
        worst = max(worst, np.max(np.abs(dp - 5 * T_S * v_mean)))
        prev = out
    task.close()
    assert worst < 1e-7


def test_force_ramp_shape(fmu):
    P = defaults(fmu)
    task = Task(fmu, P)
    t_f = P["t_start"] + P["T_approach"] + P["T_contact"] + P["Fd_delay"]
    k0, k1 = int(round(t_f / T_S)), int(round((t_f + P["T_Fd"]) / T_S))
    fz = {k: task.at(k)["F_d_B"] for k in [0, k0 - 1, k0, k0 + 1, (k0 + k1) // 2, k1 - 1, k1,
                                         k1 + 1, k1 + 5000]}
    task.close()
    assert all(np.all(fz[k] == 0) for k in (0, k0 - 1))
    assert np.all(np.abs(fz[k0]) < 1e-12)   # t_k carries the master's rounding
    assert fz[(k0 + k1) // 2][2] == pytest.approx(-5.0, abs=1e-9)     # half-way, symmetric
    assert -1e-6 < fz[k0 + 1][2] < 0 and abs(fz[k1 - 1][2] + 10) < 1e-6  # zero slope at the ends
    assert fz[k1][2] == pytest.approx(-10.0) and fz[k1 + 5000][2] == pytest.approx(-10.0)
    assert np.all(fz[k1][[0, 1, 3, 4, 5]] == 0)


def test_path_follows_the_pipe_with_the_probe_normal_to_it(fmu):
    """Default path (waypoints on the 40 cm pipe, axis along y_B): X_d stays on the surface
    between the waypoints, the probe axis z_T stays along the inward normal (no tilt for the
    echo), and the angular rate and acceleration are the derivatives of R_d."""
    P = defaults(fmu)
    P["inspection"] = PATH
    task = Task(fmu, P)
    centre, axis = np.asarray(P["pipe_centre_B"]), np.asarray(P["pipe_axis_B"])
    prev, worst_rate, worst_acc, turned = None, 0.0, 0.0, 0.0
    for k in range(10_500, 28_000, 10):
        out = task.at(k)
        d = out["p_d_B"] - centre
        radial = d - (d @ axis) * axis
        assert np.linalg.norm(radial) == pytest.approx(0.2, abs=1e-9)   # on the surface
        r = out["R_d_B"].reshape(3, 3)
        # square to the wall, as the home orientation is to the top (within 1e-4 rad)
        assert r[:, 2] @ (-radial / np.linalg.norm(radial)) > np.cos(1.2e-4)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)
        turned = max(turned, np.arccos(min(1.0, -r[2, 2])))
        if prev is not None:
            # R_k = exp(omega dt) R_{k-1}: the mean rate over the 10 ms against the outputs
            dr = r @ prev["R_d_B"].reshape(3, 3).T
            w = np.array([dr[2, 1] - dr[1, 2], dr[0, 2] - dr[2, 0], dr[1, 0] - dr[0, 1]]) / 2
            w_mean = (out["v_d_B"][3:] + prev["v_d_B"][3:]) / 2
            worst_rate = max(worst_rate, np.max(np.abs(w / 0.01 - w_mean)))
            a_mean = (out["a_d_B"][3:] + prev["a_d_B"][3:]) / 2
            dw = out["v_d_B"][3:] - prev["v_d_B"][3:]
            worst_acc = max(worst_acc, np.max(np.abs(dw / 0.01 - a_mean)))
            assert np.allclose(np.cross(out["v_d_B"][3:], axis), 0, atol=1e-12)  # about the axis
        prev = out
    task.close()
    assert turned == pytest.approx(0.25, abs=1.2e-4)  # the circumferential segment's 0.25 rad
    assert worst_rate < 2e-5 and worst_acc < 2e-4, (worst_rate, worst_acc)
