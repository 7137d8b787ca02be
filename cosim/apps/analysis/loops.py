"""The loops closed from the blocks: the inner loop per joint and the force loop along the
surface normal, their margins (gain, phase, delay), stability and the verdict; the numbers as
a dict and as the lines ``cosim analyze`` prints."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .blocks import (actuator, admittance_block, controller_block, ik_block, ik_difference,
                     joint_plant, joint_sensor, joint_terms, python_control, references,
                     sensor_block, tip_block, tip_controller)
from .parameters import scenario_parameters


DEFAULT_ST_AMPLITUDE = 1e-3  # rad/s, amplitude of S at which the ST terms are linearised
PM_LIMIT_DEG = 30.0  # default phase-margin limit of the tuner's pre-check


@dataclass
class JointLoop:
    joint: int  # 1..6
    weight: float  # w_j = J_zj (J^-1)_jz: share of the tip's z motion
    inertia: float  # M_jj (kg.m2)
    loop: object = None  # discrete L_j (python-control)
    closed: object = None  # q_c -> q
    stable: bool = False
    gm: float = math.nan
    pm_deg: float = math.nan
    delay_margin_s: float = math.nan
    crossover_rad_s: float = math.nan
    bandwidth_rad_s: float = math.nan
    chatter_amplitude: float | None = None  # mode 2: smallest stable A of S (rad/s)


@dataclass
class LoopAnalysis:
    scenario: str
    variant: str | None
    T_s: float
    params: dict  # every number the model used, by name
    joints: list[JointLoop] = field(default_factory=list)
    force_loop: object = None  # discrete L (python-control), broken at X_c
    force_closed: object = None  # F_d -> f_e (closed loop)
    force_stable: bool = False
    force_gm: float = math.nan
    force_pm_deg: float = math.nan
    force_delay_margin_s: float = math.nan
    force_crossover_rad_s: float = math.nan
    force_poles_max: float = math.nan  # largest |pole| of the closed force loop

    def ok(self, pm_limit_deg: float = PM_LIMIT_DEG) -> tuple[bool, str]:
        """Whether every loop is stable with at least ``pm_limit_deg`` of phase margin; why not."""
        if not self.force_stable:
            return False, f"force loop unstable (largest closed-loop |pole| " \
                          f"{self.force_poles_max:.4f})"
        if not math.isnan(self.force_pm_deg) and self.force_pm_deg < pm_limit_deg:
            return False, f"force-loop phase margin {self.force_pm_deg:.1f} deg < " \
                          f"{pm_limit_deg:g} deg"
        for j in self.joints:
            # in mode 2 an unstable describing-function loop at the chosen amplitude is the
            # ST's chatter (reported with its amplitude), which the force loop already sees
            if not j.stable and self.params.get("pos_mode") != 2:
                return False, f"joint {j.joint} inner loop unstable"
        return True, "stable"


def joint_loop(p: dict, j: int, amplitude: float = DEFAULT_ST_AMPLITUDE) -> JointLoop:
    """Inner loop of joint j (0-based): L broken at the plant input; closed q_c -> q."""
    ct = python_control()
    T_s = p["T_s"]
    plant = joint_plant(p, j)
    sense = joint_sensor(p)
    sense = ct.ss(sense, inputs=["x_link", "v_link"], outputs=["q", "qd"], name="jsense")
    terms = joint_terms(p, j, amplitude)
    blocks = [plant, actuator(p, "act", j), controller_block(terms, T_s, "ctrl"),
              ik_difference(T_s, "q_c", "qd_c", "ik"), references(p),
              ct.summing_junction(["q_c", "-q"], "e", name="se", dt=T_s),
              ct.summing_junction(["qd_c", "-qd"], "de", name="sde", dt=T_s), sense]
    # open loop at the plant input (reference 0): a_cmd -> -(a of the controller)
    opened = ct.interconnect(blocks[:2] + [blocks[2], sense] + [
        ct.summing_junction(["-q"], "e", name="se", dt=T_s),
        ct.summing_junction(["-qd"], "de", name="sde", dt=T_s)],
        inplist=["act.a_cmd"], outlist=["ctrl.a"], dt=T_s, check_unused=False)
    loop = -opened  # positive a_cmd -> q up -> e down -> a down: L = -(a / a_cmd)
    closed = ct.interconnect(blocks + [ct.summing_junction(["a"], "a_cmd", name="sa",
                                                           dt=T_s)],
                             inplist=["q_c"], outlist=["q"], dt=T_s, check_unused=False)
    jl = JointLoop(j + 1, p["weights"][j], p["inertias"][j], loop, closed)
    _margins_into(jl, loop, "joint")
    jl.bandwidth_rad_s = _bandwidth(closed) if jl.stable else math.nan
    if p["pos_mode"] == 2:
        jl.chatter_amplitude = _smallest_stable_amplitude(p, j)
    return jl


def _smallest_stable_amplitude(p: dict, j: int) -> float | None:
    """Smallest amplitude A of S (log bisection over 1e-9 .. 1e2 rad/s) at which the
    describing-function loop of joint j is stable: the ST terms chatter below it. The loop is
    joint_loop's (the joint's plant, drive and encoders as the scenario has them), closed
    with the describing-function law at each A."""
    ct = python_control()
    T_s = p["T_s"]
    sense = ct.ss(joint_sensor(p), inputs=["x_link", "v_link"], outputs=["q", "qd"],
                  name="jsense")
    chain = ct.interconnect([joint_plant(p, j), actuator(p, "act", j), sense],
                            inplist=["act.a_cmd"], outlist=["jsense.q", "jsense.qd"], dt=T_s,
                            check_unused=False)
    a0, b0, c0 = (np.asarray(m, float) for m in (chain.A, chain.B, chain.C))
    n = a0.shape[0]
    q = dict(p, pos_mode=2)

    def stable(a):
        pe, pde, ie, ide = joint_terms(q, j, a)
        # closed loop: a_cmd = -(pe q + pde qd) + xi, xi+ = xi - T_s (ie q + ide qd)
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = a0 - b0 @ (np.array([[pe, pde]]) @ c0)
        big[:n, n:] = b0
        big[n, :n] = -T_s * (np.array([ie, ide]) @ c0)
        big[n, n] = 1.0
        return bool(np.all(np.abs(np.linalg.eigvals(big)) < 1.0))

    grid = np.logspace(-9, 2, 67)  # 6 per decade: the first stable one, then bisection
    flags = [stable(a) for a in grid]
    if flags[0]:
        return float(grid[0])
    if not any(flags):
        return None
    i = flags.index(True)
    lo, hi = grid[i - 1], grid[i]
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if stable(mid) else (mid, hi)
    return float(hi)


def _bandwidth(sys) -> float:
    """-3 dB frequency of a closed loop (rad/s), up to Nyquist."""
    ct = python_control()
    T_s = sys.dt
    w = np.logspace(-2, math.log10(math.pi / T_s) - 1e-3, 600)
    mag = np.abs(ct.frequency_response(sys, w).frdata[0, 0])
    below = np.flatnonzero(mag < mag[0] / math.sqrt(2))
    return float(w[below[0]]) if below.size else float(w[-1])


def _margins_into(obj, loop, prefix: str) -> None:
    import warnings

    ct = python_control()
    cl = ct.feedback(loop, 1.0)
    poles = np.abs(ct.poles(cl))
    stable = bool(np.all(poles < 1.0 - 1e-12))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, _, wgc, _ = ct.stability_margins(ct.tf(loop), method="frd")
    dm = (pm * math.pi / 180.0) / wgc if wgc and math.isfinite(wgc) and wgc > 0 else math.nan
    if prefix == "joint":
        obj.stable, obj.gm, obj.pm_deg, obj.crossover_rad_s = stable, gm, pm, wgc
        obj.delay_margin_s = dm
    else:
        obj.force_stable, obj.force_gm, obj.force_pm_deg = stable, gm, pm
        obj.force_crossover_rad_s, obj.force_delay_margin_s = wgc, dm
        obj.force_poles_max = float(poles.max()) if poles.size else 0.0


def force_loop(p: dict, amplitude: float = DEFAULT_ST_AMPLITUDE):
    """(L, closed) of the force loop: L broken at X_c, closed F_d -> f_e (both discrete)."""
    ct = python_control()
    T_s = p["T_s"]
    tip = tip_block(p)
    # the servo's encoders (x, v: the links', or the rotors' when collocated); the
    # admittance reads the tool's velocity from the links' encoders (plant.v_ee_B) either way
    side = p.get("servo_sensing", "link")
    servo = joint_sensor(p, side)
    tool = [] if side == "link" else [joint_sensor(p, "link", ("x_tool", "v_tool"), "tsense")]
    refs = [references(p)] if p.get("drive_tip") else []
    blocks = [tip, servo, *tool, sensor_block(p), actuator(p, "act"),
              tip_controller(p, amplitude), ik_block(p), *refs,
              ct.summing_junction(["q_c", "-x"], "e", name="se", dt=T_s),
              ct.summing_junction(["qd_c", "-v"], "de", name="sde", dt=T_s),
              ct.summing_junction(["a", "qdd_c"], "a_cmd", name="sa", dt=T_s),
              admittance_block(p, "v" if side == "link" else "v_tool")]
    # x_c in -> ... -> admittance -> x_c_out; the loop closes x_c = x_c_out: 1 + L = 0, L = -H
    h = ct.interconnect(blocks, inplist=["x_c", "F_d"], outlist=["x_c_out"], dt=T_s,
                        check_unused=False)
    loop = -h[0, 0]
    closed = ct.interconnect(
        blocks + [ct.summing_junction(["x_c_out"], "x_c", name="close", dt=T_s)],
        inplist=["F_d"], outlist=["f_e"], dt=T_s, check_unused=False)
    return loop, closed


def analyze_resolved(resolved, st_amplitude: float = DEFAULT_ST_AMPLITUDE,
                     joints: bool = True) -> LoopAnalysis:
    p = scenario_parameters(resolved)
    sc = resolved.scenario
    res = LoopAnalysis(sc.name, sc.variant, p["T_s"], p)
    if joints:
        res.joints = [joint_loop(p, j, st_amplitude) for j in range(6)]
    if p.get("adm_mode") is not None:
        loop, closed = force_loop(p, st_amplitude)
        res.force_loop, res.force_closed = loop, closed
        _margins_into(res, loop, "force")
    return res


def as_dict(res: LoopAnalysis) -> dict:
    """The numbers of an analysis (for analysis.json and the tuner's records)."""
    def num(x):
        return None if x is None or (isinstance(x, float) and not math.isfinite(x)) \
            else float(x)

    return {
        "scenario": res.scenario, "variant": res.variant, "T_s": res.T_s,
        "parameters": {k: v for k, v in res.params.items()},
        "force_loop": None if res.force_loop is None else {
            "stable": res.force_stable, "gain_margin": num(res.force_gm),
            "phase_margin_deg": num(res.force_pm_deg),
            "delay_margin_s": num(res.force_delay_margin_s),
            "crossover_rad_s": num(res.force_crossover_rad_s),
            "largest_pole": num(res.force_poles_max)},
        "joints": [{"joint": j.joint, "weight": j.weight, "inertia": j.inertia,
                    "stable": j.stable, "gain_margin": num(j.gm),
                    "phase_margin_deg": num(j.pm_deg), "delay_margin_s": num(j.delay_margin_s),
                    "crossover_rad_s": num(j.crossover_rad_s),
                    "bandwidth_rad_s": num(j.bandwidth_rad_s),
                    "st_chatter_amplitude": j.chatter_amplitude} for j in res.joints],
    }


def summary_lines(res: LoopAnalysis) -> list[str]:
    p = res.params
    out = [f"{res.scenario}{' variant ' + res.variant if res.variant else ''}: T_s = "
           f"{res.T_s * 1e3:g} ms, pipe {p['pipe_material']} ({p['pipe_name']}, k = "
           f"{p['k_contact']:.4g} N/m, c = {p['c_contact']:.4g} N.s/m), tip mass "
           f"{p['m_tip']:.3g} kg, F/T low-pass {p['ft_cutoff_hz']:g} Hz, delays torque "
           f"{p['torque_delay_s'] * 1e3:g} ms / sensor {p['sensor_delay_s'] * 1e3:g} ms"]
    if res.force_loop is not None:
        law = "eq. 21-24 (Kp %g, Kv %g s, beta %g s/m)" % (p["Kp"], p["Kv"], p["beta"]) \
            if p["adm_mode"] == 1 else "eq. 3 (Kd %g N/m)" % p["Kd"]
        out.append(f"force loop, {law}, Md {p['Md']:g} kg, Bd {p['Bd']:g} N.s/m: "
                   f"{'STABLE' if res.force_stable else 'UNSTABLE'}; " + _margin_text(
                       res.force_gm, res.force_pm_deg, res.force_delay_margin_s,
                       res.force_crossover_rad_s) +
                   f"; largest closed-loop |pole| {res.force_poles_max:.4f}")
    for j in res.joints:
        extra = f"; ST chatters below |S| = {j.chatter_amplitude:.3g} rad/s" \
            if j.chatter_amplitude else ""
        out.append(f"joint {j.joint} (w = {j.weight:+.3f}, M_jj = {j.inertia:.3g} kg.m2): "
                   f"{'STABLE' if j.stable else 'UNSTABLE'}; " + _margin_text(
                       j.gm, j.pm_deg, j.delay_margin_s, j.crossover_rad_s) +
                   f"; bandwidth {j.bandwidth_rad_s:.3g} rad/s{extra}")
    return out


def _margin_text(gm, pm, dm, wc) -> str:
    def f(x, fmt):
        return "inf" if x is None or (isinstance(x, float) and math.isinf(x)) else \
            ("-" if isinstance(x, float) and math.isnan(x) else fmt % x)

    return (f"gain margin {f(gm, '%.3g')}x, phase margin {f(pm, '%.1f')} deg, delay margin "
            f"{f(dm * 1e3 if isinstance(dm, float) and math.isfinite(dm) else dm, '%.3g')} ms"
            f" (crossover {f(wc, '%.3g')} rad/s)")
