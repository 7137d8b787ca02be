"""The loop analysis: linearised discrete loops of a scenario, for stability margins before
simulating. An application of the workbench: ``cosim analyze`` and the tuner's pre-check.

The modules: :mod:`.parameters` (every number, read from the resolved scenario),
:mod:`.blocks` (the LTI blocks: controllers, drives, sensors, plant), :mod:`.loops` (the
loops closed, their margins, the verdict) and :mod:`.plots` (Bode and step plots).

Both loops are sampled at the controllers' period T_s, with the master's Gauss-Seidel
schedule (the plant's outputs are state-only; est -> adm -> ik -> pos add no delay within a
sample) and the plant's own integrator: T_s / physics_dt steps of semi-implicit Euler with
the input held (which, unlike an exact ZOH discretisation, has no zero at z = -1: it decides
the loops near the Nyquist frequency, where this plant goes unstable first).

1. **Inner loop, per joint j** (``position_controller``). Computed torque cancels the arm's
   dynamics, so joint j is a double integrator in acceleration, times the controller's mass
   error (M_hat / M = 1 + mass_error_pct / 100); with the plant's ``realism_elasticity`` it is
   the harmonic drive's two-mass (rotor J_m, spring K, damper D, link J_link = M_jj - J_m): the
   torque M_hat a acts on the rotor, the link follows through the spring. The servo reads the
   encoders the scenario connects to ``pos.q``, ``pos.qd``: the output side (``plant.q``,
   ``plant.qd``: the link, the spring inside the loop) or the motor side (``plant.q_motor``,
   ``plant.qd_motor``: collocated with the torque; above the link's antiresonance
   sqrt(K / J_link) the rotor alone answers, so the loop gain is M_jj / J_m times the rigid
   one's). control_law ctc/ctc_usde: a = Kp_joint e + Kv_joint de. ctc_usde_st (CTC-USDE-ST,
   eq. 20): a = eta de + (T1 |S|^1/2 sign S + T2 int sign S) / M_jj, S = de + eta e, the two
   nonlinear terms replaced by their describing-function gains at an amplitude A of S
   (``st_amplitude``, rad/s): 1.1128 T1 / sqrt(A) and 4 T2 / (pi A) on a forward-Euler
   integral. The analysis also reports the smallest A at which that loop (the whole joint
   model: two-mass, drive, encoders) is stable: below it the ST terms chatter (a limit cycle of
   about that amplitude). USDE is left out: with an exact model it estimates zero. L_j is
   broken at the plant input.
2. **Force loop** along the surface normal (z of {B}; the ``admittance``'s force axis):
   admittance -> IK (closed-loop IK, K_ik, exact kinematics) -> the joints' laws combined at
   the tip with the weights w_j = J_zj (J^-1)_jz of the Jacobian at the contact pose
   (sum w_j = 1) -> tip of operational-space mass m_t (MuJoCo's mass matrix at that pose) ->
   pipe contact k, c (``fmus/plant/model.py``, the plant's ``pipe_material``) -> F/T sensor,
   which also measures the probe's own inertial force (mass + added mass), through the plant's
   first-order low-pass (``ft_cutoff``, one physics step late) -> estimator (static) -> back to
   the admittance and, fed forward (-J^T F_ext_B), to the arm. With elasticity the tip is the
   two-mass of the drives reflected to it (rotors, springs, links on the pipe); the servo
   closes on the links' or the rotors' encoders as in the inner loop, the admittance reads the
   tool's velocity from the links' (``plant.v_ee_B``) either way. Mode 1 (eqs. 21-24, division
   free): Md ddE + Bd dE = (1 + Kp) f_e - Kv dE_f + lambda v, lambda = beta |F_d|, dE_f the
   tau_f-filtered derivative; law traditional (eq. 3): Md ddE + Bd dE + Kd E = f_e; each the exact ZOH
   discretisation with X_c = X_d - E[k+1] fed through in the same sample, as in the FMU.
   L is broken at X_c.

Delays and actuator: a plant that declares ``tau_delay`` / ``command_delay`` (s, on the
torque) or ``sensor_delay`` / ``ft_delay`` (s, on the F/T reading) gets that many samples of
delay; ``torque_bandwidth`` (Hz) a first- or second-order lag on the torque; the joints'
sampling and filtered velocity, the F/T sensor's filter. Every number comes from the scenario
(its values, else the FMU's start values). Not modelled: dry friction (which holds small
oscillations of the links still, so the linear verdicts err on the safe side), encoder
quantisation, saturations, rate limits, the flow.

Margins: gain margin (factor), phase margin (deg), delay margin (s: phase margin / crossover
frequency: the extra delay the loop tolerates), from the loop's frequency response; stability
from the closed loop's poles (all inside the unit circle).

What it predicts, measured (tests/test_analysis.py): the inner loop's sampled-data limit on
Kv_joint (ctc_usde) within 10 % of the simulated one. With ctc_usde_st the force loop's first instability
is a period-2 (Nyquist) oscillation through the probe's inertia on the sensor, as simulated;
where it starts depends on A, so the Kv or Md at which it begins is predicted only roughly.
"""

from __future__ import annotations

from ...applications import Application, LoopCheck
from .loops import (DEFAULT_ST_AMPLITUDE, PM_LIMIT_DEG, JointLoop, LoopAnalysis,
                    analyze_resolved, as_dict, force_loop, joint_loop, summary_lines)
from .parameters import AnalysisError, contact_pose, scenario_parameters
from .plots import plots


def _finite(x):
    import math

    return None if x is None or not math.isfinite(float(x)) else float(x)


def precheck(resolved, st_amplitude: float, pm_limit: float) -> tuple[bool, str, dict]:
    """The tuner's check of a candidate: every loop stable with ``pm_limit`` degrees of phase
    margin (the joints' loops only where the inner loop is linear); (ok, why, margins)."""
    p = scenario_parameters(resolved)
    res = analyze_resolved(resolved, st_amplitude, joints=p["pos_mode"] != 2)
    ok, why = res.ok(pm_limit)
    return ok, why, {"force_stable": res.force_stable,
                     "force_pm_deg": _finite(res.force_pm_deg),
                     "force_largest_pole": _finite(res.force_poles_max)}


APPLICATION = Application("loop_analysis", loop_check=LoopCheck(precheck, (AnalysisError,)))

__all__ = ["APPLICATION", "AnalysisError", "DEFAULT_ST_AMPLITUDE", "JointLoop", "LoopAnalysis",
           "PM_LIMIT_DEG", "analyze_resolved", "as_dict", "contact_pose", "force_loop",
           "joint_loop", "plots", "precheck", "scenario_parameters", "summary_lines"]
