"""Lane and speed controllers of the discrete meta-actions (and of the rule-based baseline).

They act through the same vehicle model as any agent: they only produce ``[steer_cmd, pedal]``,
which then goes through the steering actuator and the powertrain. Scalar numba kernels, used by the
environment's compiled step, with numpy wrappers for agents.

Lateral (cascaded, after highway-env's controller, with the physics of a real car):

    v_lat = clip((d_target − d) / τ_lat, ±v_lat,max)          lateral speed wanted [m/s]
    ψ_ref = asin(v_lat / V)                                    heading wanted relative to the road
    r_ref = V κ_road + (ψ_ref − ψ_err) / τ_ψ                   yaw rate wanted [rad/s]
    δ     = atan(L r_ref / V) (1 + K V²)                       kinematic + understeer compensation
    |δ|  ≤ a_y,max L (1 + K V²) / V²                           lateral acceleration cap

Longitudinal: ``pedal = steady_pedal(V_target) + k_v (V_target − V)``, clipped to
[−``max_brake_pedal``, 1]: braking harder while changing lanes unloads the rear axle and spins the car.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from overtake_env.envs.config import ActionConfig
from overtake_env.envs.kernels import curvature_at
from overtake_env.vehicle.params import VehicleParams
from overtake_env.vehicle.powertrain import steady_pedal_p

__all__ = ["controller_kernel", "lane_steering", "lane_steering_scalar", "speed_pedal",
           "speed_pedal_scalar"]


@njit(cache=True, inline='always')
def lane_steering_scalar(d, d_target, heading_error, speed, curvature, L, K, max_steer, tau_lat,
                         v_lat_max, tau_psi, ay_max):
    """Road-wheel steering command δ [rad] toward the lateral offset ``d_target`` [m].

    :param d: lateral offset of the ego [m], left positive; ``heading_error`` ψ − ψ_road [rad];
        ``speed`` V [m/s]; ``curvature`` κ of the road [1/m]; ``L`` wheelbase [m]; ``K`` understeer
        gradient [s²/m²]; ``max_steer`` δ_max [rad]; the constants of :class:`ActionConfig`.
    """
    V = max(speed, 1.0)
    v_lat = min(max((d_target - d) / tau_lat, -v_lat_max), v_lat_max)
    psi_ref = math.asin(min(max(v_lat / V, -0.5), 0.5))
    r_ref = V * curvature + (psi_ref - heading_error) / tau_psi
    gain = 1.0 + K * V * V
    delta = math.atan(L * r_ref / V) * gain
    cap = min(ay_max * L * gain / (V * V), max_steer)
    return min(max(delta, -cap), cap)


@njit(cache=True, inline='always')
def speed_pedal_scalar(speed, target, p, gain, max_brake):
    """Pedal ∈ [−max_brake, 1] tracking ``target`` [m/s]: feed-forward plus ``gain`` × speed error."""
    return min(max(steady_pedal_p(target, p) + gain * (target - speed), -max_brake), 1.0)


@njit(cache=True)
def controller_kernel(x, fs, fd, fhe, d_target, v_target, seg, p, L, K, max_steer, c, commands):
    """Commands (E, 2) of the lane and speed controllers for every environment.

    ``c`` holds (τ_lat, v_lat,max, τ_ψ, a_y,max, k_v, max brake pedal) of :class:`ActionConfig`.
    """
    for e in range(x.shape[0]):
        commands[e, 0] = lane_steering_scalar(fd[e], d_target[e], fhe[e], x[e, 3], curvature_at(fs[e], seg),
                                              L, K, max_steer, c[0], c[1], c[2], c[3])
        commands[e, 1] = speed_pedal_scalar(x[e, 3], v_target[e], p, c[4], c[5])


def controller_constants(cfg: ActionConfig) -> np.ndarray:
    """The vector ``c`` of :func:`controller_kernel`."""
    return np.array([cfg.lateral_time_constant, cfg.max_lateral_speed, cfg.heading_time_constant,
                     cfg.max_lateral_accel, cfg.speed_gain, cfg.max_brake_pedal])


_lane_vec = np.vectorize(lane_steering_scalar, otypes=[np.float64])


def lane_steering(d, d_target, heading_error, speed, curvature, params: VehicleParams, cfg: ActionConfig,
                  K: float | None = None) -> np.ndarray:
    """:func:`lane_steering_scalar` over arrays (broadcast), for agents; δ [rad]."""
    K = params.understeer_gradient if K is None else K
    return _lane_vec(d, d_target, heading_error, speed, curvature, params.wheelbase, K, params.max_steer,
                     cfg.lateral_time_constant, cfg.max_lateral_speed, cfg.heading_time_constant,
                     cfg.max_lateral_accel)


def speed_pedal(speed, target, params: VehicleParams, cfg: ActionConfig) -> np.ndarray:
    """:func:`speed_pedal_scalar` over arrays (broadcast), for agents; pedal ∈ [−max_brake_pedal, 1]."""
    p = params.to_array()
    speed, target = np.broadcast_arrays(np.asarray(speed, dtype=np.float64),
                                        np.asarray(target, dtype=np.float64))
    out = np.empty(speed.shape)
    for i in np.ndindex(speed.shape):
        out[i] = speed_pedal_scalar(float(speed[i]), float(target[i]), p, cfg.speed_gain, cfg.max_brake_pedal)
    return out
