"""Small linear-algebra helpers shared by the controller blocks (CasADi SX, and numpy where a
numeric twin is needed).

Conventions: a 3x3 rotation R_X_B maps coordinates in {X} to {B} (its columns are the axes of
{X} in {B}); on an FMU interface it travels as 9 scalars in row-major order (R[0,0], R[0,1],
..., R[2,2]), as numpy's ``ravel`` writes a matrix. Rotation vectors are in rad.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def skew(v) -> ca.SX:
    """[v]x, the cross-product matrix of a 3-vector: skew(v) @ w = v x w (SX)."""
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))


def skew_np(v) -> np.ndarray:
    """skew() for a numeric 3-vector."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]], dtype=float)


def row_major(r: ca.SX) -> ca.SX:
    """The 9-vector of a 3x3 matrix, row after row (the FMU interface's layout)."""
    return ca.vec(r.T)


def from_row_major(v: ca.SX) -> ca.SX:
    """The 3x3 matrix of a row-major 9-vector (inverse of row_major)."""
    return ca.reshape(v, 3, 3).T


def rodrigues(w) -> ca.SX:
    """Rotation matrix Exp(w) of a rotation vector w (rad), safe at w = 0."""
    th2 = ca.dot(w, w)
    th = ca.sqrt(th2)
    ths = ca.fmax(th, 1e-12)
    small = th < 1e-12
    c1 = ca.if_else(small, 1.0, ca.sin(ths) / ths)
    c2 = ca.if_else(small, 0.0, (1 - ca.cos(ths)) / (ths * ths))
    k = skew(w)
    return ca.SX.eye(3) + c1 * k + c2 * ca.mtimes(k, k)


def expm_zoh(a: ca.SX, b: ca.SX, h, order: int = 14, squarings: int = 6):
    """(Ad, Bd) of x' = a x + b u under a zero-order hold of length h.

    exp([[a, b], [0, 0]] h) by a Taylor series after scaling by 2**-squarings, then squaring:
    exact to round-off for the |a h| << 1 of a sampled mechanical system.
    """
    n, m = a.shape[0], b.shape[1]
    big = ca.vertcat(ca.horzcat(a, b), ca.SX.zeros(m, n + m)) * (h / 2**squarings)
    term = ca.SX.eye(n + m)
    e = ca.SX.eye(n + m)
    for k in range(1, order + 1):
        term = ca.mtimes(term, big) / k
        e = e + term
    for _ in range(squarings):
        e = ca.mtimes(e, e)
    return e[:n, :n], e[:n, n:]
