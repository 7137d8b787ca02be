"""Task generator: desired tool pose X_d(t), twist, acceleration, and desired wrench F_d(t).

Frames and signs: everything in {B} (z up). Twists/accelerations are [linear; angular]
(m/s, rad/s; m/s2, rad/s2). F_d_B is the wrench the tool should apply ON the environment (the
admittance's convention): pressing into a surface of outward normal n with F N is
F_d_B = (-F n, 0, 0, 0).

Timeline (all times in s, t = the block's sample time):
  t < t_start                          hold at the home position p_home        phase 0
  approach  [t_start, +T_approach]      p_home -> p_above = c + d_standoff n     phase 0
  contact   [.., +T_contact]            p_above -> c - depth n (along -n)      phase 1
  hold      [.., +T_dwell] (path)       at c - depth n; F_d ramps             phase 2
            forever in a point inspection
  path      path inspection only: waypoints p_wp[1] = c -> p_wp[2] -> .. -> p_wp[n_wp], segment j
            lasting T_wp[j], every waypoint shifted by -depth n                 phase 3
  end       hold at the last waypoint                                          phase 4
where c = p_wp[1..3] is the contact point; ``inspection`` (an FMI Enumeration: point = 0,
path = 1) selects the kind. Every motion is a rest-to-rest minimum-jerk (quintic)
segment s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, so position, velocity and acceleration are
continuous and velocity and acceleration are zero at every waypoint. The force ramp
F(t) = F_d s((t - t_F) / T_Fd) starts Fd_delay after the end of the contact move.
Orientation: R_d (the home orientation, probe pointing down) until the path starts.

``follow_pipe`` (1, the default) makes the path follow the pipe (axis ``pipe_axis_B`` through
``pipe_centre_B``): each path segment is interpolated in cylindrical coordinates about that axis
(angle phi, axial position, radius, each by the same quintic s), so X_d stays on the surface
between waypoints on it, and the orientation turns with the circumferential angle,
R_d(t) = Rot(axis, phi(t) - phi_1) R_d, angular rate phi' axis and acceleration phi'' axis, so
the probe stays normal to the wall (an ultrasonic echo is lost beyond about 1 degree of tilt).
phi is measured about the axis from the radial direction of the first waypoint; each segment
turns by the shorter way. ``follow_pipe`` = 0: straight chords between the waypoints and R_d
held (free-space paths, e.g. the tracking experiment).

Defaults come from the plant's MJCF: p_home and R_d from the tool tip at the home pose q0, the
contact point on top of the pipe, a three-segment path on the pipe surface (along the axis,
around the circumference, back along the axis: the direction changes of Fig. 14).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from fmus.model_description import EnumerationType

from .block import TWIST_RATE_UNITS, TWIST_UNITS, WRENCH_UNITS, Block, BlockBuilder

N_WP = 8   # maximum number of waypoints

#: what the task inspects; the values are the FMU's former integer ``mode``
INSPECTION = EnumerationType.of("InspectionKind", [
    ("point", "approach, press at the contact point and hold there"),
    ("path", "approach, press, then follow the waypoints p_wp in contact")])


def min_jerk(tau):
    """s, ds/dtau, d2s/dtau2 of the rest-to-rest quintic, tau in [0, 1]."""
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return s, ds, dds


def plant_defaults() -> dict:
    """Home tool pose, contact point and path on the pipe of fmus/plant/manipulator.xml."""
    from .plant_data import plant_model
    pm = plant_model()

    m, d, tip = pm.at_home()
    p_home = d.site_xpos[tip].copy()
    r_home = d.site_xmat[tip].reshape(3, 3).copy()
    pipe = m.body(pm.PIPE_BODY).id
    centre = d.xpos[pipe].copy()
    axis = d.xmat[pipe].reshape(3, 3)[:, 2]          # pipe axis, horizontal
    radius = float(m.geom(pm.PIPE_BODY).size[0])
    # top line of the pipe, below the home position
    along = float(np.dot(p_home - centre, axis))
    top = centre + along * axis + np.array([0.0, 0.0, radius])
    across = np.cross(axis, [0.0, 0.0, 1.0])          # horizontal, normal to the axis
    arc = 0.25                                        # rad around the circumference (5 cm)
    up = np.array([0.0, 0.0, 1.0])
    side = centre + along * axis + radius * (np.sin(arc) * across + np.cos(arc) * up)
    wps = [top, top + 0.10 * axis, side + 0.10 * axis, side - 0.05 * axis]
    return {"p_home": p_home, "R_home": r_home, "waypoints": wps, "T_wp": [5.0, 5.0, 7.5],
            "pipe_axis": axis, "pipe_centre": centre}


def task(defaults: dict | None = None) -> Block:
    dflt = defaults or plant_defaults()
    wps = [np.asarray(w, float) for w in dflt["waypoints"]]
    n_default = len(wps)
    wps += [wps[-1]] * (N_WP - n_default)
    t_wp = list(dflt["T_wp"]) + [1.0] * (N_WP - 1 - len(dflt["T_wp"]))

    b = BlockBuilder("task", "Task generator: point or path inspection; "
                     "minimum-jerk X_d(t) in {B}, desired wrench F_d_B of the tool on the "
                     "environment (pressing down = negative z)")
    inspection = b.enumeration("inspection", INSPECTION, start="point",
                               description="point inspection, or path inspection along p_wp")
    n_wp = b.parameter("n_wp", type="Integer", start=n_default, min=1, max=N_WP,
                       description="number of waypoints of a path inspection (p_wp[1..3] = "
                       "contact)")
    p_home = b.parameter("p_home", 3, start=list(dflt["p_home"]), unit="m",
                         description="start (home) tool-tip position in {B}")
    r_hold = b.parameter("R_d", 9, start=list(np.ravel(dflt["R_home"])),
                         description="tool orientation R_T_B held throughout, row-major")
    p_wp = b.parameter("p_wp", 3 * N_WP, start=list(np.ravel(wps)), unit="m",
                       description="waypoints in {B}, 3 per waypoint; the first is the "
                       "contact point on the surface")
    t_seg = b.parameter("T_wp", N_WP - 1, start=t_wp, unit="s",
                        description="duration of path segment j (waypoint j to j+1)")
    n_surf = b.parameter("n_surf", 3, start=[0.0, 0.0, 1.0], unit="1",
                         description="outward surface normal at the contact point, unit, {B}")
    standoff = b.parameter("d_standoff", start=0.03, unit="m",
                           description="approach end point above the contact point along n")
    depth = b.parameter("depth", start=0.0, unit="m",
                        description="X_d is placed this far beyond the surface (along -n)")
    t_start = b.parameter("t_start", start=0.5, unit="s", description="start of the approach")
    t_app = b.parameter("T_approach", start=2.0, unit="s", description="approach duration")
    t_con = b.parameter("T_contact", start=3.0, unit="s",
                        description="duration of the move along -n onto the surface")
    t_dwell = b.parameter("T_dwell", start=5.0, unit="s",
                          description="hold at the contact point before the path (path "
                          "inspection)")
    f_mag = b.parameter("F_d", start=10.0, unit="N",
                        description="desired contact force magnitude (pressing along -n)")
    fd_delay = b.parameter("Fd_delay", start=0.0, unit="s",
                           description="start of the F_d ramp after the end of the contact move")
    t_ramp = b.parameter("T_Fd", start=1.0, unit="s", description="duration of the F_d ramp")
    follow = b.parameter("follow_pipe", type="Integer", start=1, min=0, max=1,
                         description="1: path segments follow the pipe about its axis (X_d on "
                         "the surface, probe kept normal); 0: straight chords, R_d held")
    axis_in = b.parameter("pipe_axis_B", 3, start=list(dflt["pipe_axis"]), unit="1",
                          description="direction of the pipe axis in {B} (normalised here)")
    centre = b.parameter("pipe_centre_B", 3, start=list(dflt["pipe_centre"]), unit="m",
                         description="a point of the pipe axis in {B}")
    t = b.t

    path_on = inspection == INSPECTION.value_of("path")
    c = p_wp[0:3] - depth * n_surf
    above = p_wp[0:3] + standoff * n_surf
    t_c0 = t_start + t_app
    t_h0 = t_c0 + t_con
    t_p0 = t_h0 + t_dwell
    segments = [(t_start, t_app, above - p_home, 1.0), (t_c0, t_con, c - above, 1.0)]
    t0 = t_p0
    for j in range(N_WP - 1):
        on = path_on * (n_wp >= j + 2)
        delta = p_wp[3 * j + 3:3 * j + 6] - p_wp[3 * j:3 * j + 3]
        segments.append((t0, t_seg[j], delta, on))
        t0 = t0 + on * t_seg[j]
    t_end = t0

    # cylindrical coordinates (phi, axial, radius) of every waypoint about the pipe axis
    axis = axis_in / ca.fmax(ca.norm_2(axis_in), 1e-12)

    def radial(pt):
        d = pt - centre
        return d - ca.dot(d, axis) * axis

    r1 = radial(p_wp[0:3])
    e1 = r1 / ca.fmax(ca.norm_2(r1), 1e-12)
    e2 = ca.cross(axis, e1)

    def cylinder(pt):
        rv = radial(pt)
        return (ca.atan2(ca.dot(rv, e2), ca.dot(rv, e1)), ca.dot(pt - centre, axis),
                ca.norm_2(rv))

    chord = 1 - follow
    p, v, a = p_home, ca.SX.zeros(3), ca.SX.zeros(3)
    cyl = [ca.SX.zeros(3) for _ in range(3)]  # (phi, axial, radius) offsets and their rates
    segment = 0
    for j, (ts0, dur, delta, on) in enumerate(segments):
        dur = ca.fmax(dur, 1e-9)
        tau = ca.fmin(ca.fmax((t - ts0) / dur, 0.0), 1.0)
        s, ds, dds = min_jerk(tau)
        weight = on if j < 2 else on * chord
        p = p + weight * delta * s
        v = v + weight * delta * ds / dur
        a = a + weight * delta * dds / dur**2
        if j >= 2:
            segment = segment + on * (t >= ts0) * (t < ts0 + dur) * (j - 1)
            k = j - 2
            (f0, x0, q0), (f1, x1, q1) = (cylinder(p_wp[3 * k:3 * k + 3]),
                                          cylinder(p_wp[3 * k + 3:3 * k + 6]))
            dphi = ca.atan2(ca.sin(f1 - f0), ca.cos(f1 - f0))  # the shorter way round
            d_cyl = on * follow * ca.vertcat(dphi, x1 - x0, q1 - q0)
            cyl = [cyl[0] + d_cyl * s, cyl[1] + d_cyl * ds / dur, cyl[2] + d_cyl * dds / dur**2]
    # along the pipe: the path's point relative to where it starts (c, depth included)
    (phi, ax, rad), (phid, axd, radd), (phidd, axdd, raddd) = (
        [c_[i] for i in range(3)] for c_ in cyl)
    r0 = ca.norm_2(radial(c))
    rad = r0 + rad
    u = ca.cos(phi) * e1 + ca.sin(phi) * e2       # outward radial at phi
    w = -ca.sin(phi) * e1 + ca.cos(phi) * e2      # d u / d phi
    p = p + (rad * u + ax * axis - r0 * e1) * follow
    v = v + (axd * axis + radd * u + rad * phid * w) * follow
    a = a + (axdd * axis + raddd * u + (2 * radd * phid + rad * phidd) * w
             - rad * phid**2 * u) * follow
    # the probe turns with the wall's normal: Rot(axis, phi) R_d (Rodrigues)
    k_x = ca.skew(axis)
    rot = ca.SX.eye(3) + ca.sin(phi) * k_x + (1 - ca.cos(phi)) * (k_x @ k_x)
    r_d = rot @ ca.reshape(r_hold, 3, 3).T   # r_hold is row-major; reshape fills by columns

    tau_f = ca.fmin(ca.fmax((t - t_h0 - fd_delay) / ca.fmax(t_ramp, 1e-9), 0.0), 1.0)
    force = -f_mag * min_jerk(tau_f)[0] * n_surf

    phase = ca.if_else(t < t_c0, 0, ca.if_else(t < t_h0, 1, ca.if_else(
        ca.logic_not(path_on) + (t < t_p0), 2, ca.if_else(t < t_end, 3, 4))))

    b.output("p_d_B", p, unit="m", description="desired tool-tip position in {B}")
    b.output("R_d_B", ca.reshape(r_d.T, 9, 1),
             description="desired tool orientation R_T_B, row-major")
    b.output("v_d_B", ca.vertcat(v, phid * axis), unit=TWIST_UNITS,
             description="desired tool twist in {B} (1..3 m/s, 4..6 rad/s)")
    b.output("a_d_B", ca.vertcat(a, phidd * axis), unit=TWIST_RATE_UNITS,
             description="desired tool acceleration in {B} (1..3 m/s2, 4..6 rad/s2)")
    b.output("F_d_B", ca.vertcat(force, ca.SX.zeros(3)), unit=WRENCH_UNITS,
             description="desired wrench of the tool ON the environment in {B} "
             "(1..3 N, 4..6 N.m); pressing down 10 N = (0,0,-10,0,0,0)")
    b.output("phase", phase, unit="1", description="0 approach, 1 contact move, 2 hold at "
             "contact, 3 path, 4 path finished")
    b.output("segment", segment, unit="1", description="path segment being run (1..n_wp-1), "
             "0 outside the path")
    return b.build()
