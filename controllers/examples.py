"""Small CasADi blocks that exercise the toolchain and the master (tests, benchmarks, examples).

- ``msd_plant``: a mass-spring-damper, m x'' + c x' + k x = F, discretised exactly (zero-order
  hold on F) inside CasADi so that m, c, k stay live parameters;
- ``pid``: a discrete PID controller (forward-Euler integral, backward-difference derivative);
- ``gain``: y = k u, pure direct feedthrough;
- ``ramp``: y = x, x_next = x + rate T_s, a source with no feedthrough.
"""

from __future__ import annotations

import casadi as ca

from .block import Block, BlockBuilder
from .linalg import expm_zoh


def msd_plant() -> Block:
    b = BlockBuilder("msd_plant", "Mass-spring-damper m x'' + c x' + k x = F, exact ZOH "
                     "discretisation; x in m along the spring axis, positive stretching")
    force = b.input("F", unit="N", description="force on the mass, + along x")
    m = b.parameter("m", start=1.0, unit="kg", description="mass")
    c = b.parameter("c", start=2.0, unit="N.s/m", description="viscous damping")
    k = b.parameter("k", start=20.0, unit="N/m", description="spring stiffness")
    x = b.state("x", 2, start=[0.0, 0.0], description="position (m) and velocity (m/s)")
    a = ca.vertcat(ca.horzcat(0, 1), ca.horzcat(-k / m, -c / m))
    bb = ca.vertcat(0, 1 / m)
    ad, bd = expm_zoh(a, bb, b.T_s)
    b.next("x", ca.mtimes(ad, x) + bd * force)
    b.output("pos", x[0], unit="m", description="position of the mass")
    b.output("vel", x[1], unit="m/s", description="velocity of the mass")
    return b.build()


def pid() -> Block:
    b = BlockBuilder("pid", "Discrete PID: u = kp e + ki I + kd (e - e_prev) / T_s, "
                     "I[k+1] = I[k] + T_s e[k], e = r - y")
    r = b.input("r", unit="m", description="set point")
    y = b.input("y", unit="m", description="measurement")
    kp = b.parameter("kp", start=40.0, unit="N/m", description="proportional gain")
    ki = b.parameter("ki", start=20.0, unit="N/(m.s)", description="integral gain")
    kd = b.parameter("kd", start=5.0, unit="N.s/m", description="derivative gain")
    integ = b.state("I", unit="m", description="integral of the error, m s")
    e_prev = b.state("e_prev", unit="m", description="previous error")
    e = r - y
    b.next("I", integ + b.T_s * e)
    b.next("e_prev", e)
    b.output("u", kp * e + ki * integ + kd * (e - e_prev) / b.T_s, unit="N",
             description="control force")
    return b.build()


def gain() -> Block:
    b = BlockBuilder("gain", "y = k u (direct feedthrough)")
    u = b.input("u", description="input")
    k = b.parameter("k", start=1.0, description="gain")
    b.output("y", k * u, description="output")
    return b.build()


def ramp() -> Block:
    b = BlockBuilder("ramp", "y[k] = x[k], x[k+1] = x[k] + rate T_s (no feedthrough)")
    rate = b.parameter("rate", start=1.0, description="slope per second")
    x = b.state("x", description="ramp value")
    b.next("x", x + rate * b.T_s)
    b.output("y", x, description="ramp value")
    return b.build()


def gain3() -> Block:
    b = BlockBuilder("gain3", "y = k u for 3-vectors (direct feedthrough, element-wise)")
    u = b.input("u", 3, description="input vector")
    k = b.parameter("k", start=1.0, description="gain")
    b.output("y", k * u, description="output vector")
    return b.build()
