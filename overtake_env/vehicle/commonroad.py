"""The DSTP against CommonRoad's single-track model, on CommonRoad's vehicle 1 (Ford Escort).

CommonRoad's vehicle models (``commonroad-vehicle-models`` 3.0.2, a dev/test dependency: the
``dev`` extra) are an outside reference: their single-track model ``vehicle_dynamics_st`` with
``parameters_vehicle1`` is integrated here with a fixed-step classic RK4 at the same control interval
and with the same steering actuator as the DSTP, and :func:`run_commonroad_comparison` drives both
through the same manoeuvres at 10, 20 and 30 m/s on ``configs/vehicles/commonroad_ford_escort.yaml``:

* steady-state yaw gain r/δ and curvature gain κ/δ = r/(V δ) (a step steer held 6 s, a_y ≈ 1 m/s²,
  the linear range of vehicle-models.md section 5);
* yaw-rate response time of that step steer: from 50 % of the steering step to 90 % of the steady yaw
  rate (ISO 7401's definition, as in the report's step steer);
* a sine steer (0.5 Hz, 3 periods, peak a_y ≈ 2 m/s²): RMS and peak of the differences of yaw rate
  and lateral acceleration, DSTP − CommonRoad, on the same time base.

How CommonRoad's model is driven (the same inputs as the DSTP, nothing of its equations changed):

* steering: CommonRoad's input is the steering rate; each control interval it gets the rate of the
  DSTP's actuator (:func:`~overtake_env.vehicle.powertrain.steer_rate`: the rate that reaches the
  command at the end of the interval, limited to ``max_steer_rate``), which its own
  ``steering_constraints`` then clips to ``steering.v_min/v_max``: both models see the same δ(t);
* longitudinal: input acceleration 0 (constant speed), the DSTP holds its speed with the
  straight-line cruise pedal (its longitudinal motion is decoupled from the lateral);
* the parameters are CommonRoad's own (``parameters_vehicle1()``), untouched.

The package is optional: :func:`available` says whether it imports, and why not.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from overtake_env.vehicle.params import VehicleParams, load_vehicle
from overtake_env.vehicle.powertrain import steady_pedal
from overtake_env.vehicle.simulate import simulate

__all__ = [
    "COMMONROAD_VERSION",
    "ESCORT",
    "CommonRoadComparison",
    "available",
    "commonroad_vehicle1",
    "run_commonroad_comparison",
    "simulate_commonroad_st",
    "steady_yaw_gain",
]

#: The version compared against (pinned in the ``dev`` extra of pyproject.toml).
COMMONROAD_VERSION = "3.0.2"
#: Our copy of CommonRoad's vehicle 1.
ESCORT = "commonroad_ford_escort"
SPEEDS = (10.0, 20.0, 30.0)


def available() -> tuple[bool, str]:
    """``(True, version)`` if CommonRoad's vehicle models import, else ``(False, reason)``."""
    try:
        from importlib.metadata import PackageNotFoundError, version

        import vehiclemodels.vehicle_dynamics_st  # noqa: F401
        from vehiclemodels.parameters_vehicle1 import parameters_vehicle1  # noqa: F401
    except ImportError as err:
        return False, (f"commonroad-vehicle-models is not installed ({err}); install the dev extra: "
                       f"pip install -e '.[dev]' (or commonroad-vehicle-models=={COMMONROAD_VERSION})")
    try:
        found = version("commonroad-vehicle-models")
    except PackageNotFoundError:
        found = "unknown"
    return True, found


def commonroad_vehicle1() -> Any:
    """CommonRoad's ``parameters_vehicle1()`` (Ford Escort): its ``VehicleParameters`` dataclass."""
    from vehiclemodels.parameters_vehicle1 import parameters_vehicle1

    return parameters_vehicle1()


def simulate_commonroad_st(p_cr: Any, steer_cmd: np.ndarray, speed: float, dt: float = 0.01,
                           max_steer: float | None = None, max_steer_rate: float | None = None,
                           substeps: int = 1) -> dict[str, np.ndarray]:
    """CommonRoad's single-track model under a steering command, at constant speed, classic RK4.

    :param p_cr: CommonRoad parameters (:func:`commonroad_vehicle1`).
    :param steer_cmd: (T,) road-wheel angle command of each control interval [rad].
    :param speed: speed of the CG [m/s] (held: acceleration input 0).
    :param dt: control interval [s]; the steering rate is held over it.
    :param max_steer: saturation of the command [rad] (default CommonRoad's ``steering.max``).
    :param max_steer_rate: actuator rate limit [rad/s] (default CommonRoad's ``steering.v_max``).
    :param substeps: RK4 steps per interval.
    :return: signals of T + 1 samples: ``t, steer, yaw_rate, sideslip, lateral_accel`` (body frame,
        a_y = V cos β (β̇ + r), from the derivative at the sample with the interval's input applied).
    """
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

    dmax = p_cr.steering.max if max_steer is None else max_steer
    rmax = p_cr.steering.v_max if max_steer_rate is None else max_steer_rate
    steer_cmd = np.asarray(steer_cmd, dtype=np.float64)
    T = len(steer_cmd)
    x = np.array([0.0, 0.0, 0.0, float(speed), 0.0, 0.0, 0.0])  # X, Y, δ, V, ψ, r, β

    def f(state: np.ndarray, u: list[float]) -> np.ndarray:
        return np.asarray(vehicle_dynamics_st(state, u, p_cr), dtype=np.float64)

    h = dt / substeps
    out = np.empty((T + 1, 7))
    deriv = np.empty((T + 1, 7))
    out[0] = x
    for k in range(T + 1):
        target = min(max(float(steer_cmd[min(k, T - 1)]), -dmax), dmax)
        u = [min(max((target - x[2]) / dt, -rmax), rmax), 0.0]
        deriv[k] = f(x, u)
        if k == T:
            break
        for _ in range(substeps):
            k1 = f(x, u)
            k2 = f(x + 0.5 * h * k1, u)
            k3 = f(x + 0.5 * h * k2, u)
            k4 = f(x + h * k3, u)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[k + 1] = x
    V, r, beta = out[:, 3], out[:, 5], out[:, 6]
    return {"t": np.arange(T + 1) * dt, "steer": out[:, 2], "yaw_rate": r, "sideslip": beta,
            "lateral_accel": V * np.cos(beta) * (deriv[:, 6] + r), "speed": V}


# ------------------------------------------------------------------ manoeuvres
def _linear_steer(params: VehicleParams, speed: float, a_y: float) -> float:
    """Road-wheel angle of the neutral-steer bicycle at ``a_y`` [m/s²]: δ = a_y L / V²."""
    return a_y * params.wheelbase / speed**2


def _dstp(params: VehicleParams, steer: np.ndarray, speed: float, dt: float) -> dict[str, np.ndarray]:
    pedal = min(float(steady_pedal(params, speed)), 1.0)
    u = np.column_stack([steer, np.full(len(steer), pedal)])
    tr = simulate("dstp", params, u, dt=dt, initial_speed=speed)
    return {k: tr[k] for k in ("t", "steer", "yaw_rate", "sideslip", "lateral_accel", "speed")}


def _step(n: int, dt: float, t_step: float, steer: float) -> np.ndarray:
    t = (np.arange(n) + 1) * dt
    return np.where(t >= t_step, steer, 0.0)


def _sine(n: int, dt: float, t0: float, freq: float, amplitude: float, periods: float) -> np.ndarray:
    t = (np.arange(n) + 1) * dt - t0
    on = (t >= 0.0) & (t <= periods / freq)
    return np.where(on, amplitude * np.sin(2.0 * np.pi * freq * t), 0.0)


def steady_yaw_gain(sig: dict[str, np.ndarray], steer: float, average: float = 1.0) -> float:
    """Mean yaw rate over the last ``average`` [s] divided by the steering angle [1/s]."""
    dt = float(sig["t"][1] - sig["t"][0])
    n = max(round(average / dt), 1)
    return float(np.mean(sig["yaw_rate"][-n:])) / steer


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First time at which ``y`` reaches ``level`` (rising), linearly interpolated between samples."""
    idx = np.flatnonzero(y >= level)
    if not idx.size:
        return float("nan")
    i = int(idx[0])
    if i == 0 or y[i] == y[i - 1]:
        return float(t[i])
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


def _response_time(sig: dict[str, np.ndarray], steer: float) -> float:
    """ISO 7401 response time: from 50 % of the steering step to 90 % of the steady yaw rate [s]."""
    t = sig["t"]
    r_ss = float(np.mean(sig["yaw_rate"][-100:]))
    return _crossing(t, sig["yaw_rate"], 0.9 * r_ss) - _crossing(t, sig["steer"], 0.5 * steer)


@dataclass
class CommonRoadComparison:
    """Result of :func:`run_commonroad_comparison`.

    :param rows: one per speed: ``speed``, the steady ``yaw_gain_*`` [1/s] and ``curvature_gain_*``
        [1/m] of each model, ``response_time_*`` [s], the ``sine_*`` RMS / peak differences.
    :param traces: per speed, per test (``"step"``, ``"sine"``), per model (``"dstp"``,
        ``"commonroad_st"``): the signals.
    :param setup: the inputs (steering angles, frequency, ...) and the DSTP's linear tyre, for the
        report.
    :param commonroad: CommonRoad's ST model in numbers: ``mu``, ``C_Sf``, ``C_Sr``, the axle
        cornering stiffnesses [N/rad], the understeer gradient [s²/m²], h_s, h_cg and its limits.
    """

    rows: list[dict[str, float]]
    traces: dict[float, dict[str, dict[str, dict[str, np.ndarray]]]] = field(default_factory=dict)
    setup: dict[str, Any] = field(default_factory=dict)
    commonroad: dict[str, float] = field(default_factory=dict)


def run_commonroad_comparison(params: VehicleParams | str = ESCORT, speeds: Sequence[float] = SPEEDS,
                              dt: float = 0.01, step_accel: float = 1.0, sine_accel: float = 2.0,
                              sine_freq: float = 0.5, sine_periods: float = 3.0,
                              progress: Callable[[str], None] | None = None) -> CommonRoadComparison:
    """DSTP (on ``params``) against CommonRoad's ST model (vehicle 1) at each of ``speeds`` [m/s].

    Step steer: at t = 0.5 s to δ = ``step_accel`` L / V² (a_y ≈ ``step_accel`` m/s² on a neutral
    car), held to 6 s; the steady values are the means of the last second. Sine steer: amplitude
    δ = ``sine_accel`` L / V², ``sine_freq`` [Hz], ``sine_periods`` periods from t = 0.5 s, then 2 s
    of straight running.

    :raises ImportError: when commonroad-vehicle-models is missing (see :func:`available`).
    """
    ok, why = available()
    if not ok:
        raise ImportError(why)
    vp = load_vehicle(params) if isinstance(params, str) else params
    p_cr = commonroad_vehicle1()
    rows = []
    traces: dict[float, dict] = {}
    t_step = 0.5
    n_step = round(6.0 / dt)
    n_sine = round((t_step + sine_periods / sine_freq + 2.0) / dt)
    for V in speeds:
        if progress is not None:
            progress(f"CommonRoad ST, {V:g} m/s")
        d_step = _linear_steer(vp, V, step_accel)
        cmd = _step(n_step, dt, t_step, d_step)
        ours = _dstp(vp, cmd, V, dt)
        theirs = simulate_commonroad_st(p_cr, cmd, V, dt, max_steer=vp.max_steer,
                                        max_steer_rate=vp.max_steer_rate)
        d_sine = _linear_steer(vp, V, sine_accel)
        cmd_s = _sine(n_sine, dt, t_step, sine_freq, d_sine, sine_periods)
        ours_s = _dstp(vp, cmd_s, V, dt)
        theirs_s = simulate_commonroad_st(p_cr, cmd_s, V, dt, max_steer=vp.max_steer,
                                          max_steer_rate=vp.max_steer_rate)
        traces[V] = {"step": {"dstp": ours, "commonroad_st": theirs},
                     "sine": {"dstp": ours_s, "commonroad_st": theirs_s}}
        g_ours, g_cr = steady_yaw_gain(ours, d_step), steady_yaw_gain(theirs, d_step)
        row = {"speed": V, "step_steer_rad": d_step, "sine_amplitude_rad": d_sine,
               "yaw_gain_dstp": g_ours, "yaw_gain_commonroad_st": g_cr,
               "yaw_gain_difference_%": 100.0 * (g_ours / g_cr - 1.0),
               "curvature_gain_dstp": g_ours / V, "curvature_gain_commonroad_st": g_cr / V,
               "response_time_dstp": _response_time(ours, d_step),
               "response_time_commonroad_st": _response_time(theirs, d_step)}
        for key, label in (("yaw_rate", "yaw_rate"), ("lateral_accel", "a_y")):
            a, b = theirs_s[key], ours_s[key]
            d = b - a
            row[f"sine_{label}_rms_difference"] = float(np.sqrt(np.mean(d * d)))
            row[f"sine_{label}_peak_difference"] = float(np.max(np.abs(d)))
            row[f"sine_{label}_rms_commonroad_st"] = float(np.sqrt(np.mean(a * a)))
        rows.append(row)
    L = p_cr.a + p_cr.b
    mu = p_cr.tire.p_dy1
    C_S = -p_cr.tire.p_ky1 / p_cr.tire.p_dy1
    cr = {"mu": mu, "C_Sf": C_S, "C_Sr": C_S,
          "axle_cornering_stiffness_front": mu * C_S * p_cr.m * 9.81 * p_cr.b / L,
          "axle_cornering_stiffness_rear": mu * C_S * p_cr.m * 9.81 * p_cr.a / L,
          "wheelbase": L, "h_s": p_cr.h_s, "h_cg": p_cr.h_cg, "a_max": p_cr.longitudinal.a_max,
          "v_switch": p_cr.longitudinal.v_switch, "v_min": p_cr.longitudinal.v_min,
          "v_max": p_cr.longitudinal.v_max}
    Cf, Cr = cr["axle_cornering_stiffness_front"], cr["axle_cornering_stiffness_rear"]
    cr["understeer_gradient"] = p_cr.m * (p_cr.b * Cr - p_cr.a * Cf) / (L**2 * Cf * Cr)
    setup = {"dt": dt, "t_step": t_step, "step_accel": step_accel, "sine_accel": sine_accel,
             "sine_freq": sine_freq, "sine_periods": sine_periods, "vehicle": vp.name,
             "commonroad_version": why, "max_steer": vp.max_steer, "max_steer_rate": vp.max_steer_rate,
             "dstp_cornering_stiffness": list(vp.cornering_stiffness),
             "dstp_understeer_gradient": vp.understeer_gradient,
             "dstp_mu": [vp.dstp_mu_front, vp.dstp_mu_rear]}
    return CommonRoadComparison(rows=rows, traces=traces, setup=setup, commonroad=cr)


def _main() -> None:  # pragma: no cover - a quick look from the shell
    res = run_commonroad_comparison()
    for row in res.rows:
        print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in row.items()})
    print(res.commonroad)
    print(res.setup)


if __name__ == "__main__":  # pragma: no cover
    _main()
