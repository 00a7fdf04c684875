"""Lane and speed controllers of the discrete meta-actions (and of the rule-based baseline).

Pure functions over (E,) arrays. They act through the same vehicle model as any agent: they only
produce ``[steer_cmd, pedal]``, which then goes through the steering actuator and the powertrain.

Lateral (cascaded, after highway-env's controller, with the physics of a real car):

    v_lat = clip((d_target − d) / τ_lat, ±v_lat,max)          lateral speed wanted [m/s]
    ψ_ref = asin(v_lat / V)                                    heading wanted relative to the road
    r_ref = V κ_road + (ψ_ref − ψ_err) / τ_ψ                   yaw rate wanted [rad/s]
    δ     = atan(L r_ref / V) (1 + K V²)                       kinematic + understeer compensation
    |δ|  ≤ a_y,max L (1 + K V²) / V²                           lateral acceleration cap

Longitudinal: ``pedal = steady_pedal(V_target) + k_v (V_target − V)``, clipped to [−1, 1].
"""

from __future__ import annotations

import numpy as np

from overtake_env.envs.config import ActionConfig
from overtake_env.vehicle.params import VehicleParams
from overtake_env.vehicle.powertrain import steady_pedal

__all__ = ["lane_steering", "speed_pedal"]


def lane_steering(d: np.ndarray, d_target: np.ndarray, heading_error: np.ndarray, speed: np.ndarray,
                  curvature: np.ndarray, params: VehicleParams, cfg: ActionConfig,
                  K: float | None = None) -> np.ndarray:
    """Road-wheel steering command [rad] that brings the ego to the lateral offset ``d_target``.

    :param d: lateral offset of the ego [m], left positive.
    :param d_target: wanted offset (a lane centre) [m].
    :param heading_error: ψ − ψ_road [rad].
    :param speed: forward speed V [m/s].
    :param curvature: road curvature κ at the ego [1/m].
    :param params: the ego vehicle (wheelbase, understeer gradient).
    :param cfg: controller constants (``lateral_time_constant``, ...).
    :param K: understeer gradient [s²/m²] (computed from ``params`` if not given).
    """
    K = params.understeer_gradient if K is None else K
    V = np.maximum(speed, 1.0)
    L = params.wheelbase
    v_lat = np.clip((d_target - d) / cfg.lateral_time_constant, -cfg.max_lateral_speed,
                    cfg.max_lateral_speed)
    psi_ref = np.arcsin(np.clip(v_lat / V, -0.5, 0.5))
    r_ref = V * curvature + (psi_ref - heading_error) / cfg.heading_time_constant
    gain = 1.0 + K * V * V
    delta = np.arctan(L * r_ref / V) * gain
    cap = np.minimum(cfg.max_lateral_accel * L * gain / (V * V), params.max_steer)
    return np.clip(delta, -cap, cap)


def speed_pedal(speed: np.ndarray, target: np.ndarray, params: VehicleParams, cfg: ActionConfig
                ) -> np.ndarray:
    """Pedal ∈ [−1, 1] that tracks the target speed [m/s]: feed-forward plus proportional."""
    return np.clip(steady_pedal(params, target) + cfg.speed_gain * (target - speed), -1.0, 1.0)
