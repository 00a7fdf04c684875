"""Tyre force laws (vehicle-models.md sections 1, 2.3, 2.4), as pure vectorised functions.

Every function is compiled with numba and accepts scalars or numpy arrays (broadcast elementwise),
so the same code serves the compiled vehicle kernels (scalars) and users (arrays).

Sign convention: the slip angle α is the direction of the wheel-centre velocity minus the wheel
heading, and a tyre pushes **against** its slip angle: ``F_y = -f(α)`` with ``f`` odd and increasing
near 0. In a steady left turn α_f < 0 and F_yf > 0.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "DEG_PER_RAD",
    "EPS_D",
    "friction_ellipse_scale",
    "pacejka89_lateral",
    "pacejka89_longitudinal",
    "pacejka89_longitudinal_slope",
    "simplified_pacejka",
]

DEG_PER_RAD = 180.0 / np.pi
#: ε of seed Eq. 2.21 ("in case of nil adherence"): keeps B = BCD / (C D + ε) finite when D → 0 [N].
EPS_D = 1e-3


@njit(cache=True, inline='always')
def simplified_pacejka(alpha, p1, p2, p3, p4):
    """Lateral axle force of the DSTP, simplified Pacejka (seed Eq. 2.12).

    ``F_y = -p1 sin(p2 atan(p3 α - p4 (p3 α - atan(p3 α))))``

    :param alpha: slip angle α [rad].
    :param p1: peak force D = λ_μ μ_i F_zi [N].
    :param p2: shape factor C [-].
    :param p3: stiffness factor B [1/rad].
    :param p4: curvature factor E [-] (≤ 1).
    :return: lateral force F_y [N]; the slope at α = 0 is -p1 p2 p3 (cornering stiffness).
    """
    x = p3 * alpha
    return -p1 * np.sin(p2 * np.arctan(x - p4 * (x - np.arctan(x))))


@njit(cache=True)
def pacejka89_lateral(alpha, Fz, a, lam):
    """Pure-slip lateral force of one wheel, Pacejka '89 (section 2.3), camber γ = 0.

    Formula units: F_z in kN, α in degrees. With ``x = α_deg + S_h``:
    ``F_y0 = -(D sin(C atan(B x - E (B x - atan(B x)))) + S_v)``, C = a0, D = λ_μ (a1 F_z + a2) F_z,
    BCD = a3 sin(2 atan(F_z / a4)), B = BCD / (C D + ε), E = a6 F_z + a7, S_h = a9 F_z + a10,
    S_v = a12 F_z + a13.

    :param alpha: slip angle α [rad].
    :param Fz: vertical load F_z [N] (≥ 0; a lifted wheel gives 0).
    :param a: the 14 coefficients a0..a13 (array).
    :param lam: road adherence λ_μ [-].
    :return: ``(F_y0, D_y)``: force [N] and its peak D_y [N] (the friction-ellipse semi-axis).
    """
    fz = np.maximum(Fz, 0.0) * 1e-3  # [kN]
    C = a[0]
    D = lam * (a[1] * fz + a[2]) * fz
    D = np.maximum(D, 0.0)
    BCD = a[3] * np.sin(2.0 * np.arctan(fz / a[4]))
    B = BCD / (C * D + EPS_D)
    E = np.minimum(a[6] * fz + a[7], 1.0)
    Sh = a[9] * fz + a[10]
    Sv = (a[12] * fz + a[13]) * (D > 0.0)
    x = alpha * DEG_PER_RAD + Sh
    Bx = B * x
    return -(D * np.sin(C * np.arctan(Bx - E * (Bx - np.arctan(Bx)))) + Sv), D


@njit(cache=True, inline='always')
def _longitudinal_factors(Fz, b, lam):
    """C, D [N], BCD [N per %], B, E, S_h [%] of the Pacejka '89 longitudinal set at load F_z [N]."""
    fz = np.maximum(Fz, 0.0) * 1e-3
    C = b[0]
    D = np.maximum(lam * (b[1] * fz + b[2]) * fz, 0.0)
    BCD = (b[3] * fz * fz + b[4] * fz) * np.exp(-b[5] * fz)
    B = BCD / (C * D + EPS_D)
    E = np.minimum(b[6] * fz * fz + b[7] * fz + b[8], 1.0)
    Sh = b[9] * fz + b[10]
    return C, D, BCD, B, E, Sh


@njit(cache=True)
def pacejka89_longitudinal(sigma, Fz, b, lam):
    """Pure-slip longitudinal force of one wheel, Pacejka '89 (section 2.3).

    Formula units: F_z in kN, σ in percent. With ``x = 100 σ + S_h``:
    ``F_x0 = D sin(C atan(B x - E (B x - atan(B x))))``, C = b0, D = λ_μ (b1 F_z + b2) F_z,
    BCD = (b3 F_z² + b4 F_z) exp(-b5 F_z), B = BCD / (C D + ε), E = b6 F_z² + b7 F_z + b8,
    S_h = b9 F_z + b10.

    :param sigma: longitudinal slip σ [-] in [-1, 1] (> 0 traction).
    :param Fz: vertical load F_z [N].
    :param b: the 11 coefficients b0..b10 (array).
    :param lam: road adherence λ_μ [-].
    :return: ``(F_x0, D_x)``: force [N] and its peak D_x [N].
    """
    C, D, _BCD, B, E, Sh = _longitudinal_factors(Fz, b, lam)
    x = 100.0 * sigma + Sh
    Bx = B * x
    return D * np.sin(C * np.arctan(Bx - E * (Bx - np.arctan(Bx)))), D


@njit(cache=True)
def pacejka89_longitudinal_slope(sigma, Fz, b, lam):
    """Local slope ∂F_x0/∂σ of :func:`pacejka89_longitudinal` and its slope at σ = 0 (same units).

    With ψ = B x − E (B x − atan(B x)): ∂F_x0/∂σ = 100 D C cos(C atan ψ) / (1 + ψ²)
    · (B − E (B − B / (1 + (B x)²))); at x = 0 this is 100 BCD, the longitudinal slip stiffness C_κ.

    :return: ``(∂F_x0/∂σ, C_κ)`` [N per unit slip]; the first is negative past the peak.
    """
    C, D, BCD, B, E, Sh = _longitudinal_factors(Fz, b, lam)
    x = 100.0 * sigma + Sh
    Bx = B * x
    psi = Bx - E * (Bx - np.arctan(Bx))
    dpsi = B - E * (B - B / (1.0 + Bx * Bx))
    return 100.0 * D * C * np.cos(C * np.arctan(psi)) / (1.0 + psi * psi) * dpsi, 100.0 * BCD


@njit(cache=True)
def friction_ellipse_scale(Fx0, Fy0, Dx, Dy):
    """Factor that brings a pure-slip pair back onto the friction ellipse (seed Eq. 2.25).

    Rule: when ``(F_x0/D_x)² + (F_y0/D_y)² > 1`` both components are scaled by the same factor
    ``1 / sqrt((F_x0/D_x)² + (F_y0/D_y)²)``, which keeps the direction of the force and puts it on
    the ellipse; inside the ellipse the factor is 1. A wheel without grip (D = 0) gets 0.

    :return: scale factor in [0, 1].
    """
    ex = Fx0 / np.maximum(Dx, EPS_D)
    ey = Fy0 / np.maximum(Dy, EPS_D)
    n2 = ex * ex + ey * ey
    return np.where(n2 > 1.0, 1.0 / np.sqrt(np.maximum(n2, 1.0)), 1.0)
