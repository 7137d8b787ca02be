"""The realistic probe-pipe contact: the pipe wall (thin-shell theory), the Hertz contact of the
probe tip and the probe holder's elastomer mount, in series (fmus/plant/README.md, "Contact").

Everything in SI: forces N, lengths m, stiffness N/m, damping N.s/m. The plant's C
(contact_stiffness.h) evaluates the same formulas at initialisation, for the specimen's wall
thickness; the tests compare the two through a press in the FMU.
"""

from __future__ import annotations

import math

import numpy as np

from .model import F_REF, PIPE_RADIUS, TIP_E, TIP_NU, TIP_RADIUS, hertz_stiffness

PIPE_LENGTH = 2.0  # m, the MJCF pipe (geom size 0.2 x 1.0 half-length); ends simply supported
SHELL_TERMS = (2000, 200)  # axial half-waves m (odd only), circumferential waves n: 3e-4 accurate


def shell_point_stiffness(e: float, nu: float, t: float, r: float = PIPE_RADIUS,
                          length: float = PIPE_LENGTH, terms=SHELL_TERMS) -> float:
    """Radial stiffness (N/m) of a thin cylindrical shell under a radial point load at mid-length.

    Morley's equation (Morley 1959, an improvement of Donnell's shell equation that keeps the
    ring-bending term exact, Q. J. Mech. Appl. Math. 12: 89-99),
        D grad^4 (grad^2 + 1/R^2)^2 w + (E t / R^2) d^4 w / dx^4 = grad^4 p,  D = E t^3 / 12(1 - nu^2),
    solved by a Navier double series for a shell of length L with simply supported (shear
    diaphragm) ends, as Timoshenko & Woinowsky-Krieger do for a concentrated load on a
    cylindrical shell (Theory of Plates and Shells, 2nd ed., ch. 15):
        w(L/2, 0) = P (2/L)(1/2 pi R) sum_{m odd} sum_n eps_n l^4 / (D l^4 (l^2 - 1/R^2)^2 + E t k^4 / R^2)
    with k = m pi / L, l^2 = k^2 + n^2 / R^2, eps_0 = 1, eps_n = 2. For our pipes it is close to
    k = E t (t/R)^(3/2) / c with c = 0.39..0.60 (the point-load scaling of long shells), 14 to 49
    times the ring formula of ``model.ring_stiffness``.
    """
    d = e * t**3 / (12.0 * (1.0 - nu**2))
    m = np.arange(1, terms[0] + 1, 2, dtype=float)[:, None]
    n = np.arange(0, terms[1] + 1, dtype=float)[None, :]
    k = m * math.pi / length
    lam2 = k**2 + (n / r) ** 2
    eps = np.where(n == 0, 1.0, 2.0)
    g = lam2**2 / (d * lam2**2 * (lam2 - 1.0 / r**2) ** 2 + e * t * k**4 / r**2)
    w = (2.0 / length) / (2.0 * math.pi * r) * float(np.sum(eps * g))
    return 1.0 / w


# ---- the probe holder: a bonded nitrile (NBR) ring between holder disk and transducer --------
# Why a ring: the MJCF probe is a 30 mm transducer in a 100 mm holder disk; the ring seats the
# transducer's shoulder in the disk (the common way to isolate and seal an underwater probe).
HOLDER_SHORE_A = 70.0  # NBR 70, the standard O-ring / seal compound for sea water
HOLDER_OUTER_D, HOLDER_INNER_D = 0.040, 0.030  # m, ring on the 30 mm transducer
HOLDER_THICKNESS = 0.003  # m
HOLDER_LOSS_FACTOR = 0.15  # NBR at room temperature and 10-100 Hz (Engineering with Rubber,
#                            Gent ed., 2nd ed., ch. 9: 0.1-0.3 for filled nitrile)


def youngs_modulus_from_shore_a(shore: float) -> float:
    """Gent's relation (Trans. Inst. Rubber Ind. 34 (1958) 46) between Shore A hardness and the
    small-strain Young's modulus, in Pa."""
    return 0.0981 * (56.0 + 7.62336 * shore) / (0.137505 * (254.0 - 2.54 * shore)) * 1e6


def holder_stiffness() -> float:
    """Axial stiffness (N/m) of the bonded ring in compression: k = E_c A / h with the
    compression modulus of a bonded pad E_c = E (1 + 2 S^2), S = loaded area / free area
    (Gent & Lindley, Proc. Inst. Mech. Eng. 173 (1959) 111; Engineering with Rubber, ch. 9)."""
    e = youngs_modulus_from_shore_a(HOLDER_SHORE_A)
    area = math.pi / 4.0 * (HOLDER_OUTER_D**2 - HOLDER_INNER_D**2)
    free = math.pi * (HOLDER_OUTER_D + HOLDER_INNER_D) * HOLDER_THICKNESS
    s = area / free
    return e * (1.0 + 2.0 * s**2) * area / HOLDER_THICKNESS


def series(*stiffnesses: float) -> float:
    return 1.0 / sum(1.0 / k for k in stiffnesses)


def realistic_contact(e: float, nu: float, t: float, wall_loss: float, k_holder: float,
                      holder_loss: float, m_ref: float, f_ref: float = F_REF) -> tuple[float, float]:
    """(k, c) of the realistic contact: wall, Hertz tip (linearised at f_ref) and holder in
    series. The wall and the holder damp by their loss factors eta: a hysteretic element of
    stiffness k_i is a dashpot eta_i k_i / omega at the contact's own frequency
    omega = sqrt(k / m_ref), and a dashpot in parallel with one spring of a series is seen as
    c_i (k / k_i)^2 (the low-frequency limit of the series impedance)."""
    k_wall = shell_point_stiffness(e, nu, t)
    k = series(k_wall, hertz_stiffness(e, nu, f_ref), k_holder)
    omega = math.sqrt(k / m_ref)
    c = sum(eta * k_i / omega * (k / k_i) ** 2
            for eta, k_i in ((holder_loss, k_holder), (wall_loss, k_wall)))
    return k, c


__all__ = ["PIPE_LENGTH", "shell_point_stiffness", "youngs_modulus_from_shore_a",
           "holder_stiffness", "series", "realistic_contact",
           "TIP_RADIUS", "TIP_E", "TIP_NU"]
