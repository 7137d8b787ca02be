"""Excitation for plant identification: joint references that move every joint at once through
a band of frequencies, from rest to rest, for a servo drive in position mode (CSP).

Per joint i (rad, rad/s; joint order j1..j6 of fmus/plant/manipulator.xml):

    q_ref_i(t) = q_centre_i + a_i e(t) sum_{k=1..N} (1/k) sin(2 pi k f_base t' + phi_ik)
    qd_ref_i(t) = d q_ref_i / dt,    t' = t - t_start

a multi-sine of N = 4 harmonics of ``f_base`` whose k-th amplitude falls as 1/k (each harmonic
then asks for the same peak velocity), with Schroeder phases phi_ik = pi k^2 / N plus a joint
offset 2 pi i / 6 and ``phase_shift`` (i + 1) (another value gives another motion of the same
spectrum: the held-out runs). The envelope e(t) is the rest-to-rest quintic of the task block:
0 before ``t_start``, rising to 1 over ``T_ramp``, held, falling to 0 over the last ``T_ramp``
of ``duration``; so the references start and end at ``q_centre`` at rest, with continuous
velocity and acceleration. The peak excursion is at most 2.08 a_i (sum of 1/k): the defaults
(0.2 rad for j1-j3, 0.3 rad for j4-j6) stay more than 0.5 rad inside every joint's range from
the home pose.
"""

from __future__ import annotations

import math

import casadi as ca

from .block import Block, BlockBuilder
from .task import min_jerk

N_HARMONICS = 4
N_JOINTS = 6
DEFAULT_AMPLITUDE = [0.2, 0.2, 0.2, 0.3, 0.3, 0.3]  # rad; assumed, see the module docstring


def envelope(t, t_start, t_ramp, duration):
    """e(t): 0 -> 1 over t_ramp from t_start, 1, 1 -> 0 over the last t_ramp of duration."""
    up = ca.fmin(ca.fmax((t - t_start) / t_ramp, 0.0), 1.0)
    down = ca.fmin(ca.fmax((t_start + duration - t) / t_ramp, 0.0), 1.0)
    return min_jerk(up)[0] * min_jerk(down)[0]


def excitation() -> Block:
    from .plant_data import plant_model

    home_q0 = plant_model().home_q0
    b = BlockBuilder("excitation", "Identification excitation: a multi-sine of 4 harmonics per "
                     "joint under a rest-to-rest envelope, as drive position and velocity "
                     "references (rad, rad/s)")
    q_c = b.parameter("q_centre", N_JOINTS, start=[float(x) for x in home_q0()], unit="rad",
                      description="joint positions the motion is centred on (home pose)")
    amp = b.parameter("amplitude", N_JOINTS, start=DEFAULT_AMPLITUDE, unit="rad",
                      description="amplitude a of the first harmonic; the k-th has a / k")
    f0 = b.parameter("f_base", start=0.2, unit="Hz", min=1e-3,
                     description="frequency of the first harmonic")
    shift = b.parameter("phase_shift", start=0.0, unit="rad",
                        description="added to joint i's phases times (i + 1): another motion "
                                    "with the same spectrum")
    t_start = b.parameter("t_start", start=0.5, unit="s", description="start of the motion")
    t_ramp = b.parameter("T_ramp", start=1.0, unit="s", min=1e-3,
                         description="duration of the envelope's rise and of its fall")
    duration = b.parameter("duration", start=18.0, unit="s",
                           description="from t_start to the end of the fall")
    t = b.t
    e = envelope(t, t_start, t_ramp, duration)
    q = []
    for i in range(N_JOINTS):
        s = 0
        for k in range(1, N_HARMONICS + 1):
            phi = math.pi * k * k / N_HARMONICS + 2 * math.pi * i / N_JOINTS + shift * (i + 1)
            s += ca.sin(2 * math.pi * k * f0 * (t - t_start) + phi) / k
        q.append(q_c[i] + amp[i] * e * s)
    q = ca.vertcat(*q)
    b.output("q_ref", q, unit="rad", description="joint position references")
    b.output("qd_ref", ca.jacobian(q, t), unit="rad/s",
             description="joint velocity references, the time derivative of q_ref")
    return b.build()
