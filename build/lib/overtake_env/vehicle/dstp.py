"""DSTP: dynamic single track with simplified Pacejka tyres, 3 DOF (vehicle-models.md section 1).

State vector (one row per vehicle, index :class:`S`):

====  ========  ======  ===============================================================
 i    symbol    unit    meaning
====  ========  ======  ===============================================================
 0    X         m       CG position, global frame
 1    Y         m       CG position, global frame
 2    ψ         rad     yaw angle, counter-clockwise
 3    V         m/s     longitudinal velocity of the CG in the vehicle frame (≥ 0)
 4    v         m/s     lateral velocity of the CG in the vehicle frame (y left)
 5    r         rad/s   yaw rate ψ̇
 6    δ         rad     road-wheel steering angle of the front axle (actuator state)
====  ========  ======  ===============================================================

Inputs of the derivative: the actuator rate δ̇ [rad/s] and ``pedal`` ∈ [-1, 1].

Equations (seed Eq. 2.11, 2.12, 2.13), with β = atan(v / V):

    m V̇ = F_x,   m (v̇ + r V) = F_yf cos δ + F_yr,   J_z ṙ = a F_yf cos δ − b F_yr
    α_f = β + a r / V − δ,   α_r = β − b r / V,   F_yi = simplified_pacejka(α_i, λ_μ μ_i F_zi, ...)
    F_zf = m (g b − a_x h_g) / L − F_aero h_a / L,   F_zr = m (g a + a_x h_g) / L + F_aero h_a / L
    Ẋ = V cos ψ − v sin ψ,   Ẏ = V sin ψ + v cos ψ   (= |V| cos(ψ + β), |V| sin(ψ + β))

Longitudinal force: F_x = F_drive − (F_brake + F_roll) tanh(V / V_s) − F_aero, with
F_aero = ½ ρ C_x A_f V², F_roll = m g (f0 + f2 V²) and V_s = ``standstill_speed``: brakes and rolling
resistance oppose motion and fade in over V_s, so a braked car comes to rest instead of reversing
(the car has no reverse gear; V ≥ 0). Choices not in the seed, as a vehicle dynamicist would make
them: the traction force of the front-wheel drive is limited to the grip of the front axle,
F_drive ≤ λ_μ μ_f m g b / (L + λ_μ μ_f h_g) (the front load with its own load transfer), and the
brake force to the grip of both axles at rest, λ_μ (μ_f F_zf,st + μ_r F_zr,st).

Low speed: below V_blend (``low_speed_blend``) the derivatives of v and r blend smoothly
(w = 3 x² − 2 x³, x = V / V_blend) into those of the kinematic bicycle, v = V b tan δ / L,
r = V tan δ / L (i.e. β = atan(b tan δ / L)), plus a pull onto these values with time constant
``TAU_KINEMATIC``; at V = 0 the car stands still whatever the controls, without division by V.
"""

from __future__ import annotations

import enum
import math

import numpy as np
from numba import njit, prange

from overtake_env.vehicle.params import GRAVITY, P
from overtake_env.vehicle.powertrain import brake_torque_total, drive_force_dstp, steer_rate
from overtake_env.vehicle.tyres import simplified_pacejka

__all__ = ["N_STATES", "TAU_KINEMATIC", "S", "dstp_derivatives", "dstp_step", "dstp_step_parallel"]

#: Time constant of the pull onto the kinematic bicycle at low speed [s].
TAU_KINEMATIC = 0.1
#: Speed below which the dynamic slip angles use this value instead of V (w < 1e-4 there) [m/s].
V_MIN_DYNAMIC = 0.01


class S(enum.IntEnum):
    """Index of each DSTP state."""

    X = 0
    Y = 1
    YAW = 2
    VX = 3
    VY = 4
    YAW_RATE = 5
    STEER = 6


N_STATES = 7


@njit(cache=True, inline='always')
def _brake_force(pedal, p):
    """Brake force F_brake [N] of a pedal in [-1, 1], capped by the static axle loads' grip."""
    m = p[P.MASS]
    a = p[P.CG_TO_FRONT]
    b = p[P.CG_TO_REAR]
    F_zf_st = m * GRAVITY * b / (a + b)
    F_zr_st = m * GRAVITY * a / (a + b)
    return min(brake_torque_total(pedal, p) / p[P.WHEEL_RADIUS],
               p[P.ROAD_FRICTION] * (p[P.DSTP_MU_FRONT] * F_zf_st + p[P.DSTP_MU_REAR] * F_zr_st))


@njit(cache=True)
def _rhs(x, rate, pedal, p, dx):
    """State derivative of one vehicle into ``dx``; returns the longitudinal acceleration a_x.
    The equations are those of :func:`_rhs_scalar`."""
    delta = x[S.STEER]
    d0, d1, d2, d3, d4, d5 = _rhs_scalar(x[S.YAW], x[S.VX], x[S.VY], x[S.YAW_RATE], delta, math.cos(delta),
                                         rate, pedal, _brake_force(pedal, p), p)
    dx[S.X] = d0
    dx[S.Y] = d1
    dx[S.YAW] = d2
    dx[S.VX] = d3
    dx[S.VY] = d4
    dx[S.YAW_RATE] = d5
    dx[S.STEER] = rate
    return d3


@njit(cache=True)
def dstp_derivatives(states, inputs, p):
    """Batched state derivative ẋ = f(x, u, p).

    :param states: (N, 7) DSTP states (see :class:`S`).
    :param inputs: (N, 2) of ``[δ̇ rad/s, pedal]``.
    :param p: parameter vector of :meth:`VehicleParams.to_array`.
    :return: (N, 7) derivatives.
    """
    out = np.empty_like(states)
    for i in range(states.shape[0]):
        _rhs(states[i], inputs[i, 0], min(max(inputs[i, 1], -1.0), 1.0), p, out[i])
    return out


@njit(cache=True, inline='always')
def _rhs_scalar(psi, vx, v, r, delta, cos_d, rate, pedal, F_brake, p):
    """The DSTP equations on scalars, with cos δ and the pedal's brake force F_brake
    (:func:`_brake_force`) given; returns the derivative of (X, Y, ψ, V, v, r) (δ̇ is ``rate``).

    Longitudinal: powertrain, brakes, aero and rolling resistance; axle loads with longitudinal and
    aerodynamic load transfer; lateral: simplified Pacejka per axle, blended below
    ``LOW_SPEED_BLEND`` into the kinematic bicycle. Everything that depends on the parameters alone
    has no array stores around it, so the compiler hoists it out of the integration loops."""
    m = p[P.MASS]
    Jz = p[P.YAW_INERTIA]
    a = p[P.CG_TO_FRONT]
    b = p[P.CG_TO_REAR]
    L = a + b
    hg = p[P.CG_HEIGHT]
    lam = p[P.ROAD_FRICTION]
    mu_f = p[P.DSTP_MU_FRONT]
    mu_r = p[P.DSTP_MU_REAR]
    V = max(vx, 0.0)

    F_aero = 0.5 * p[P.AIR_DENSITY] * p[P.DRAG_AREA] * V * V
    F_roll = m * GRAVITY * (p[P.ROLLING_F0] + p[P.ROLLING_F2] * V * V)
    F_drive = min(drive_force_dstp(pedal, V, p), lam * mu_f * m * GRAVITY * b / (L + lam * mu_f * hg))
    vs = V / p[P.STANDSTILL_SPEED]
    fade = 1.0 if vs > 20.0 else math.tanh(vs)
    F_x = F_drive - (F_brake + F_roll) * fade - F_aero
    a_x = F_x / m

    dF_aero = F_aero * p[P.AERO_CENTRE_HEIGHT] / L
    F_zf = max(m * (GRAVITY * b - a_x * hg) / L - dF_aero, 0.0)
    F_zr = max(m * (GRAVITY * a + a_x * hg) / L + dF_aero, 0.0)

    xb = min(V / p[P.LOW_SPEED_BLEND], 1.0)
    w = xb * xb * (3.0 - 2.0 * xb)

    vdot = 0.0
    rdot = 0.0
    if w > 0.0:
        Vs = max(V, V_MIN_DYNAMIC)
        beta = math.atan(v / Vs)
        alpha_f = beta + a * r / Vs - delta
        alpha_r = beta - b * r / Vs
        F_yf = simplified_pacejka(alpha_f, lam * mu_f * F_zf, p[P.DSTP_P2], p[P.DSTP_P3_FRONT],
                                  p[P.DSTP_P4])
        F_yr = simplified_pacejka(alpha_r, lam * mu_r * F_zr, p[P.DSTP_P2], p[P.DSTP_P3_REAR],
                                  p[P.DSTP_P4])
        vdot = w * ((F_yf * cos_d + F_yr) / m - r * V)
        rdot = w * ((a * F_yf * cos_d - b * F_yr) / Jz)
    if w < 1.0:
        tan_d = math.tan(delta)
        dcurv = (a_x * tan_d + V * rate / (cos_d * cos_d)) / L
        vdot += (1.0 - w) * (b * dcurv + (V * b * tan_d / L - v) / TAU_KINEMATIC)
        rdot += (1.0 - w) * (dcurv + (V * tan_d / L - r) / TAU_KINEMATIC)

    s, c = math.sin(psi), math.cos(psi)
    return V * c - v * s, V * s + v * c, r, a_x, vdot, rdot


@njit(cache=True, inline='always')
def _integrate_row(x, steer_cmd, pedal_cmd, p, dt, substeps, deriv, n):
    """``n`` control intervals of RK4 for one vehicle (row ``x``), the state held in registers.

    The same arithmetic as the textbook form (k1 .. k4 over all seven states, the steering angle
    included); only repeated work is skipped: the brake force depends on the pedal alone, and the
    two midpoint stages share the steering angle (x_δ + h/2 δ̇ both times), hence cos δ.
    ``deriv`` receives k1 of the first substep of the last interval."""
    h = dt / substeps
    hh = 0.5 * h
    h6 = h / 6.0
    pedal = min(max(pedal_cmd, -1.0), 1.0)
    F_brake = _brake_force(pedal, p)
    X, Y, psi, vx, vy, r, dl = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0
    rate = 0.0
    for _ in range(n):
        rate = steer_rate(dl, steer_cmd, dt, p)
        for sub in range(substeps):
            c1 = math.cos(dl)
            a0, a1, a2, a3, a4, a5 = _rhs_scalar(psi, vx, vy, r, dl, c1, rate, pedal, F_brake, p)
            if sub == 0:
                d0, d1, d2, d3, d4, d5 = a0, a1, a2, a3, a4, a5
            dm = dl + hh * rate
            cm = math.cos(dm)
            b0, b1, b2, b3, b4, b5 = _rhs_scalar(psi + hh * a2, vx + hh * a3, vy + hh * a4, r + hh * a5,
                                                 dm, cm, rate, pedal, F_brake, p)
            c0, cc1, c2, c3, c4, c5 = _rhs_scalar(psi + hh * b2, vx + hh * b3, vy + hh * b4, r + hh * b5,
                                                  dm, cm, rate, pedal, F_brake, p)
            de = dl + h * rate
            e0, e1, e2, e3, e4, e5 = _rhs_scalar(psi + h * c2, vx + h * c3, vy + h * c4, r + h * c5,
                                                 de, math.cos(de), rate, pedal, F_brake, p)
            X += h6 * (a0 + 2.0 * b0 + 2.0 * c0 + e0)
            Y += h6 * (a1 + 2.0 * b1 + 2.0 * cc1 + e1)
            psi += h6 * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
            vx += h6 * (a3 + 2.0 * b3 + 2.0 * c3 + e3)
            vy += h6 * (a4 + 2.0 * b4 + 2.0 * c4 + e4)
            r += h6 * (a5 + 2.0 * b5 + 2.0 * c5 + e5)
            dl += h6 * (rate + 2.0 * rate + 2.0 * rate + rate)
            vx = max(vx, 0.0)
    x[0], x[1], x[2], x[3], x[4], x[5], x[6] = X, Y, psi, vx, vy, r, dl
    if n > 0:
        deriv[0], deriv[1], deriv[2], deriv[3], deriv[4], deriv[5], deriv[6] = d0, d1, d2, d3, d4, d5, rate


@njit(cache=True)
def dstp_step(states, commands, p, dt, substeps, deriv):
    """Advance every vehicle by one control interval ``dt`` in place (classic RK4).

    The steering command is turned into an actuator rate once per interval
    (:func:`~overtake_env.vehicle.powertrain.steer_rate`) and the pedal is clipped to [-1, 1]; both are
    held over the ``substeps`` RK4 steps of size ``dt / substeps``. RK4 was chosen by measured
    convergence (``benchmarks/vehicle.py``): at h = 10 ms its error on a 10 s double lane change is
    about 1e-8 m (observed order 4), and the stiffest DSTP mode (low speed, λ h ≈ 1.4) stays inside
    its stability region (λ h < 2.78).

    :param states: (N, 7) states, modified in place.
    :param commands: (N, 2) of ``[steer_cmd rad, pedal]``.
    :param p: parameter vector.
    :param dt: control interval [s].
    :param substeps: RK4 steps per interval (≥ 1).
    :param deriv: (N, 7) output: the derivative at the start of the interval with the applied inputs
        (from it, a_x = V̇ and a_y = v̇ + r V at the sample).
    """
    for i in range(states.shape[0]):
        _integrate_row(states[i], commands[i, 0], commands[i, 1], p, dt, substeps, deriv[i], 1)


@njit(cache=True, parallel=True)
def dstp_step_parallel(states, commands, p, dt, substeps, deriv):
    """:func:`dstp_step` with the vehicles shared among numba's threads (same results, bit for bit)."""
    for i in prange(states.shape[0]):
        _integrate_row(states[i], commands[i, 0], commands[i, 1], p, dt, substeps, deriv[i], 1)


@njit(cache=True)
def dstp_repeat(states, commands, p, dt, substeps, deriv, n):
    """``n`` consecutive :func:`dstp_step` intervals in one call (identical results): each vehicle
    runs its ``n`` intervals in turn, in registers."""
    for i in range(states.shape[0]):
        _integrate_row(states[i], commands[i, 0], commands[i, 1], p, dt, substeps, deriv[i], n)
