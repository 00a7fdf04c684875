"""Powertrain, brakes and steering actuator shared by both models (vehicle-models.md sections 1, 3).

Front-wheel drive, one electric motor, fixed reduction i_g, efficiency η, open differential:

    T_em = pedal⁺ · min(T_max, P_max / max(ω_em, ω_base)) · cut-off(ω_em)
    C_m (each front wheel) = ½ η i_g T_em,   C_b (total) = pedal⁻ · C_b,max

The motor is cut off above ``motor_max_speed``: its torque tapers linearly to 0 over the last 5 %
of that speed (a hard cut would chatter). All functions are scalar numba kernels that read the
parameter vector of :meth:`VehicleParams.to_array`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from overtake_env.vehicle.params import GRAVITY, P

__all__ = ["brake_torque_total", "drive_force_dstp", "driving_resistance", "driving_resistance_p",
           "max_drive_force_p", "motor_torque", "peak_motor_torque", "steady_pedal", "steady_pedal_p",
           "steer_rate"]

CUTOFF_BAND = 0.05  # share of motor_max_speed over which the torque tapers to 0


@njit(cache=True, inline='always')
def peak_motor_torque(omega_em, p):
    """The motor's torque map at full pedal: T_em,max(ω) = min(T_max, P_max / max(ω, ω_base)) [N m],
    ω_base = P_max / T_max, at motor speed ω_em [rad/s] (before the cut-off taper)."""
    omega_base = p[P.MOTOR_MAX_POWER] / p[P.MOTOR_MAX_TORQUE]
    return min(p[P.MOTOR_MAX_TORQUE], p[P.MOTOR_MAX_POWER] / max(omega_em, omega_base))


@njit(cache=True, inline='always')
def max_drive_force_p(V, p):
    """F_drive,max(V) = η i_g T_em,max(ω) / R_0 [N], ω = i_g V / R_0, at speed V [m/s] ≥ 0."""
    omega = p[P.GEAR_RATIO] * V / p[P.WHEEL_RADIUS]
    return p[P.DRIVELINE_EFFICIENCY] * p[P.GEAR_RATIO] * peak_motor_torque(omega, p) / p[P.WHEEL_RADIUS]


@njit(cache=True, inline='always')
def motor_torque(pedal, omega_em, p):
    """Motor torque T_em [N m] for ``pedal`` in [-1, 1] at motor speed ω_em [rad/s]."""
    pedal_pos = max(pedal, 0.0)
    torque = peak_motor_torque(omega_em, p)
    omega_max = p[P.MOTOR_MAX_SPEED]
    cut = min(max((omega_max - omega_em) / (CUTOFF_BAND * omega_max), 0.0), 1.0)
    return pedal_pos * torque * cut


@njit(cache=True, inline='always')
def brake_torque_total(pedal, p):
    """Total brake torque C_b [N m] of the four wheels: pedal⁻ C_b,max."""
    return max(-pedal, 0.0) * p[P.BRAKE_MAX_TORQUE]


@njit(cache=True, inline='always')
def drive_force_dstp(pedal, V, p):
    """DSTP traction force at the contact patch F_drive = η i_g T_em / R_0 [N], ω_em = i_g V / R_0."""
    R0 = p[P.WHEEL_RADIUS]
    ig = p[P.GEAR_RATIO]
    omega_em = ig * max(V, 0.0) / R0
    return p[P.DRIVELINE_EFFICIENCY] * ig * motor_torque(pedal, omega_em, p) / R0


@njit(cache=True, inline='always')
def steer_rate(delta, steer_cmd, interval, p):
    """Road-wheel steering rate δ̇ [rad/s] of the rate-limited, saturated actuator.

    The command is saturated to ±δ_max; the actuator then moves at the rate that reaches it at the
    end of ``interval`` [s], limited to ±``max_steer_rate``. The rate is held for the whole control
    interval, so δ(t) is piecewise linear and the same whatever integration step is used inside it.
    """
    dmax = p[P.MAX_STEER]
    target = min(max(steer_cmd, -dmax), dmax)
    rate_max = p[P.MAX_STEER_RATE]
    return min(max((target - delta) / interval, -rate_max), rate_max)




@njit(cache=True)
def driving_resistance_p(V, p):
    """F_aero + F_roll = ½ ρ C_x A_f V² + m g (f0 + f2 V²) [N] at speed V [m/s] (parameter vector)."""
    return 0.5 * p[P.AIR_DENSITY] * p[P.DRAG_AREA] * V * V + p[P.MASS] * GRAVITY * (
        p[P.ROLLING_F0] + p[P.ROLLING_F2] * V * V)


@njit(cache=True)
def steady_pedal_p(V, p):
    """Pedal whose DSTP traction balances the driving resistance at V [m/s] (> 1: not holdable).

    Feed-forward of the speed controllers (the motor cut-off taper is left out).
    """
    V = max(V, 0.0)
    return driving_resistance_p(V, p) / max_drive_force_p(V, p)


_resistance_vec = np.vectorize(driving_resistance_p, excluded={1}, otypes=[np.float64])
_steady_vec = np.vectorize(steady_pedal_p, excluded={1}, otypes=[np.float64])


def driving_resistance(params, V):
    """:func:`driving_resistance_p` for a :class:`VehicleParams` and any array of speeds [m/s]."""
    return _resistance_vec(np.asarray(V, dtype=np.float64), params.to_array())


def steady_pedal(params, V):
    """:func:`steady_pedal_p` for a :class:`VehicleParams` and any array of speeds [m/s]."""
    return _steady_vec(np.asarray(V, dtype=np.float64), params.to_array())
