"""Validation manoeuvres (vehicle-models.md section 5), run identically on any registered model.

Each ``run_*`` function drives every model of ``models`` through one manoeuvre and returns a
:class:`ManeuverResult` with the trajectories (same time base for all models) and key figures:

* :func:`run_step_steer` — ISO 7401 step steer at 80 km/h, open loop, constant pedal, the step size
  chosen on the first model so that its steady-state a_y is ≈ 4 m/s².
* :func:`run_circular` — ISO 4138 steady-state circular driving, constant radius (100 m), closed
  loop, speed raised so that a_y rises in 0.5 m/s² steps; each level is averaged over its last
  seconds to give the understeer curve δ vs a_y.
* :func:`run_double_lane_change` — ISO 3888-1 double lane change (sections 15, 30, 25, 25, 15 m;
  lane widths 1.1 w + 0.25, 1.2 w + 0.25, 1.3 w + 0.25 m; offset 3.5 m), closed loop at constant
  speed, with the cone check of the car body.
* :func:`run_acceleration` — straight full pedal from standstill (0–100 km/h time).
* :func:`run_braking` — straight full braking from 100 km/h, without ABS, on a given λ_μ.
* :func:`run_overtake` — a typical overtaking manoeuvre: 3.5 m lane change in 3 s at 25 m/s,
  75 m (3 s) in the left lane, and back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from overtake_env.vehicle.driver import Path, simulate_closed_loop
from overtake_env.vehicle.params import VehicleParams
from overtake_env.vehicle.powertrain import steady_pedal
from overtake_env.vehicle.simulate import Trajectory, simulate

__all__ = [
    "MODELS_COMPARED",
    "Lane",
    "ManeuverResult",
    "cone_violation",
    "double_lane_change_path",
    "run_acceleration",
    "run_braking",
    "run_circular",
    "run_double_lane_change",
    "run_overtake",
    "run_step_steer",
]

MODELS_COMPARED = ("dstp", "full")
KMH = 1.0 / 3.6


@dataclass(frozen=True)
class Lane:
    """A straight lane of cones: x ∈ [x0, x1] [m], centre y [m], width between the cones [m]."""

    x0: float
    x1: float
    centre: float
    width: float


@dataclass
class ManeuverResult:
    """Trajectories of one manoeuvre for every model, and its key figures.

    :param key: short identifier (file names).
    :param title: human-readable name.
    :param description: one paragraph on the set-up.
    :param trajectories: per model name.
    :param figures: per model name, key figures (name → value, SI units unless the name says).
    :param lanes: cone lanes (double lane change).
    :param closed_loop: driven by the driver model (else open loop).
    :param levels: ISO 4138 only: per model, arrays ``a_y, steer, speed, yaw_rate, sideslip, roll``
        averaged over each steady level.
    """

    key: str
    title: str
    description: str
    trajectories: dict[str, Trajectory]
    figures: dict[str, dict[str, float]] = field(default_factory=dict)
    lanes: list[Lane] = field(default_factory=list)
    closed_loop: bool = False
    levels: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)


def _cosine_step(x: np.ndarray, x0: float, x1: float, dy: float) -> np.ndarray:
    """dy (1 − cos(π ξ)) / 2 with ξ = (x − x0) / (x1 − x0) clipped to [0, 1]."""
    xi = np.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    return dy * 0.5 * (1.0 - np.cos(np.pi * xi))


# ------------------------------------------------------------------ ISO 7401 step steer
def _steady_lateral_accel(model: str, params: VehicleParams, steer: float, speed: float,
                          pedal: float, duration: float = 6.0, dt: float = 0.01) -> float:
    n = round(duration / dt)
    u = np.column_stack([np.full(n, steer), np.full(n, pedal)])
    traj = simulate(model, params, u, dt=dt, initial_speed=speed)
    return float(np.mean(traj.lateral_accel[-100:]))


def run_step_steer(params: VehicleParams, models: Sequence[str] = MODELS_COMPARED,
                   speed: float = 80.0 * KMH, target_accel: float = 4.0, t_step: float = 1.0,
                   duration: float = 6.0, dt: float = 0.01) -> ManeuverResult:
    """ISO 7401 step steer: steer held at 0 until ``t_step``, then a step (through the rate-limited
    actuator, 0.5 rad/s) to the angle that gives ``target_accel`` [m/s²] on ``models[0]``, pedal
    constant at the straight-line cruise value of ``speed`` [m/s]."""
    pedal = min(float(steady_pedal(params, speed)), 1.0)
    steer = 0.03
    for _ in range(3):
        ay = _steady_lateral_accel(models[0], params, steer, speed, pedal)
        steer *= target_accel / max(ay, 1e-3)
    n = round(duration / dt)
    t = (np.arange(n) + 1) * dt
    u = np.column_stack([np.where(t >= t_step, steer, 0.0), np.full(n, pedal)])
    trajs = {m: simulate(m, params, u, dt=dt, initial_speed=speed) for m in models}
    figures = {}
    for m, tr in trajs.items():
        ay_ss = float(np.mean(tr.lateral_accel[-100:]))
        r_ss = float(np.mean(tr.yaw_rate[-100:]))
        after = tr.t >= t_step
        r = tr.yaw_rate[after]
        t50 = _first_time(tr.t[after], tr.steer[after] >= 0.5 * steer) or 0.0
        t90 = _first_time(tr.t[after], r >= 0.9 * r_ss)
        peak = float(np.max(r))
        t_peak = float(tr.t[after][np.argmax(r)])
        figures[m] = {"steer_rad": steer, "a_y_ss": ay_ss, "yaw_rate_ss": r_ss,
                      "yaw_gain_1/s": r_ss / steer,
                      "yaw_rate_response_time_s": (t90 - t50) if t90 is not None else float("nan"),
                      "yaw_rate_peak_response_time_s": t_peak - t50,
                      "yaw_rate_overshoot_%": 100.0 * (peak / r_ss - 1.0) if r_ss else 0.0,
                      "sideslip_ss_deg": math.degrees(float(np.mean(tr.sideslip[-100:])))}
    return ManeuverResult(
        key="step_steer", title="ISO 7401 step steer, 80 km/h",
        description=(f"Open loop. Step of the road-wheel angle to {steer:.4f} rad "
                     f"({math.degrees(steer):.2f}°) at t = {t_step:g} s through the 0.5 rad/s actuator, "
                     f"chosen so that the {models[0]} reaches a_y ≈ {target_accel:g} m/s²; constant pedal "
                     f"{pedal:.3f} (straight-line cruise at {speed / KMH:.0f} km/h)."),
        trajectories=trajs, figures=figures)


def _first_time(t: np.ndarray, cond: np.ndarray) -> float | None:
    idx = np.flatnonzero(cond)
    return float(t[idx[0]]) if idx.size else None


# ------------------------------------------------------------------ ISO 4138 circular
def run_circular(params: VehicleParams, models: Sequence[str] = MODELS_COMPARED,
                 radius: float = 100.0, accel_step: float = 0.5, accel_max: float = 10.5,
                 hold: float = 8.0, average: float = 3.0, dt: float = 0.01) -> ManeuverResult:
    """ISO 4138 constant radius: closed loop on a circle of ``radius`` [m] (left turn), speed held at
    sqrt(a_y R) for a_y = accel_step, 2 accel_step, … accel_max, ``hold`` [s] per level (the first
    2 s of each level ramp the speed); each level is averaged over its last ``average`` [s]."""
    accels = np.arange(accel_step, accel_max + 1e-9, accel_step)
    speeds = np.sqrt(accels * radius)
    duration = hold * len(accels)

    def speed_profile(t: float) -> float:
        k = min(int(t // hold), len(speeds) - 1)
        prev = speeds[k - 1] if k > 0 else speeds[0]
        ramp = min((t - k * hold) / 2.0, 1.0)
        return float(prev + (speeds[k] - prev) * (3 * ramp ** 2 - 2 * ramp ** 3))

    laps = float(np.sum(speeds) * hold / (2 * np.pi * radius)) + 1.0
    theta = np.linspace(0.0, 2 * np.pi * laps, int(laps * 2 * np.pi * radius / 0.5))
    path = Path(np.column_stack([radius * np.sin(theta), radius * (1.0 - np.cos(theta))]))
    trajs = {m: simulate_closed_loop(m, params, path, speed_profile, dt=dt, duration=duration)
             for m in models}
    levels = {}
    figures = {}
    L = params.wheelbase
    for m, tr in trajs.items():
        rows: dict[str, list[float]] = {k: [] for k in ("a_y", "steer", "speed", "yaw_rate", "sideslip",
                                                        "roll", "path_error")}
        for k in range(len(accels)):
            sel = (tr.t >= (k + 1) * hold - average) & (tr.t < (k + 1) * hold)
            rows["a_y"].append(np.mean(tr.lateral_accel[sel]))
            rows["steer"].append(np.mean(tr.steer[sel]))
            rows["speed"].append(np.mean(tr.speed[sel]))
            rows["yaw_rate"].append(np.mean(tr.yaw_rate[sel]))
            rows["sideslip"].append(np.mean(tr.sideslip[sel]))
            rows["roll"].append(np.mean(tr["roll"][sel]) if "roll" in tr.signals else np.nan)
            rows["path_error"].append(np.max(np.abs(tr.path_error[sel])))
        lv = {k: np.asarray(v) for k, v in rows.items()}
        levels[m] = lv
        held = lv["path_error"] < 1.0
        lin = held & (lv["a_y"] <= 3.0)
        grad = (float(np.polyfit(lv["a_y"][lin], lv["steer"][lin], 1)[0])
                if lin.sum() >= 2 else float("nan"))
        figures[m] = {"understeer_gradient_deg_per_m/s2": math.degrees(grad),
                      "max_a_y_held": float(np.max(lv["a_y"][held])) if held.any() else float("nan"),
                      "steer_at_4_m/s2_deg": math.degrees(float(np.interp(4.0, lv["a_y"], lv["steer"]))),
                      "ackermann_steer_deg": math.degrees(L / radius)}
    return ManeuverResult(
        key="circular", title=f"ISO 4138 steady-state circular, R = {radius:g} m",
        description=(f"Closed loop on a {radius:g} m circle (left). Speed raised in {len(accels)} "
                     f"levels so that a_y = {accel_step:g} … {accel_max:g} m/s² in {accel_step:g} "
                     f"m/s² steps, {hold:g} s per level, averaged over the last {average:g} s. "
                     "Levels where the path error exceeds 1 m are not held."),
        trajectories=trajs, figures=figures, closed_loop=True, levels=levels)


# ------------------------------------------------------------------ ISO 3888-1 double lane change
def double_lane_change_path(params: VehicleParams, offset: float = 3.5, approach: float = 60.0,
                            run_out: float = 60.0) -> tuple[Path, list[Lane]]:
    """Reference path and cone lanes of ISO 3888-1 for a car of width w = ``params.width``.

    Sections (x from the first cone): 0–15 m entry lane (1.1 w + 0.25), 15–45 m transition,
    45–70 m side lane at ``offset`` [m] (1.2 w + 0.25), 70–95 m transition, 95–110 m exit lane
    (1.3 w + 0.25). The reference path runs along the lane centres with cosine transitions over
    the two transition sections (the lowest peak lateral acceleration for the given offset).
    """
    w = params.width
    lanes = [Lane(0.0, 15.0, 0.0, 1.1 * w + 0.25), Lane(45.0, 70.0, offset, 1.2 * w + 0.25),
             Lane(95.0, 110.0, 0.0, 1.3 * w + 0.25)]
    x = np.arange(-approach, 110.0 + run_out + 1e-9, 0.25)
    y = _cosine_step(x, 15.0, 45.0, offset) - _cosine_step(x, 70.0, 95.0, offset)
    return Path.from_lateral(x, y), lanes


def cone_violation(traj: Trajectory, params: VehicleParams, lanes: Sequence[Lane]) -> float:
    """Largest distance [m] by which the car body (length × width rectangle at the CG, heading ψ)
    crosses a cone line of ``lanes`` (0: clean run)."""
    half_w = 0.5 * params.width
    half_l = 0.5 * params.length
    worst = 0.0
    for lane in lanes:
        sel = (traj.x + half_l >= lane.x0) & (traj.x - half_l <= lane.x1)
        if not sel.any():
            continue
        psi = traj.yaw[sel]
        extent = half_w * np.abs(np.cos(psi)) + half_l * np.abs(np.sin(psi))
        excess = np.abs(traj.y[sel] - lane.centre) + extent - 0.5 * lane.width
        worst = max(worst, float(np.max(excess)))
    return max(worst, 0.0)


def run_double_lane_change(params: VehicleParams, speed_kmh: float,
                           models: Sequence[str] = MODELS_COMPARED, dt: float = 0.01
                           ) -> ManeuverResult:
    """ISO 3888-1 double lane change at ``speed_kmh``, closed loop (pure pursuit + PI speed)."""
    path, lanes = double_lane_change_path(params)
    speed = speed_kmh * KMH
    duration = (path.length - 20.0) / speed
    trajs = {m: simulate_closed_loop(m, params, path, speed, dt=dt, duration=duration)
             for m in models}
    figures = {}
    for m, tr in trajs.items():
        figures[m] = {"cone_violation_m": cone_violation(tr, params, lanes),
                      "max_abs_a_y": float(np.max(np.abs(tr.lateral_accel))),
                      "max_abs_yaw_rate": float(np.max(np.abs(tr.yaw_rate))),
                      "max_abs_sideslip_deg": math.degrees(float(np.max(np.abs(tr.sideslip)))),
                      "max_abs_path_error_m": float(np.max(np.abs(tr.path_error))),
                      "min_speed_kmh": float(np.min(tr.speed)) / KMH}
        if "roll" in tr.signals:
            figures[m]["max_abs_roll_deg"] = math.degrees(float(np.max(np.abs(tr["roll"]))))
    return ManeuverResult(
        key=f"dlc_{speed_kmh:.0f}", title=f"ISO 3888-1 double lane change, {speed_kmh:.0f} km/h",
        description=(f"Closed loop at {speed_kmh:.0f} km/h: pure pursuit on the lane centres "
                     "(cosine transitions over the 30 m and 25 m sections, offset 3.5 m), PI speed "
                     f"control; lanes {lanes[0].width:.2f}, {lanes[1].width:.2f}, "
                     f"{lanes[2].width:.2f} m wide for a car of width {params.width:g} m."),
        trajectories=trajs, figures=figures, lanes=lanes, closed_loop=True)


# ------------------------------------------------------------------ straight line
def run_acceleration(params: VehicleParams, models: Sequence[str] = MODELS_COMPARED,
                     duration: float = 15.0, dt: float = 0.01, *, road_friction: float = 1.0,
                     traction_control: bool | None = None) -> ManeuverResult:
    """Full pedal from standstill, steer 0, on λ_μ = ``road_friction``.

    :param traction_control: switch the full model's traction control on or off (``None``: as in
        ``params``); the DSTP caps its drive force at the grip either way.
    """
    params = params.replace(road_friction=road_friction, **(
        {} if traction_control is None else {"traction_control": traction_control}))
    n = round(duration / dt)
    u = np.column_stack([np.zeros(n), np.ones(n)])
    trajs = {m: simulate(m, params, u, dt=dt, initial_speed=0.0) for m in models}
    figures = {}
    for m, tr in trajs.items():
        t100 = _first_time(tr.t, tr.speed >= 100 * KMH)
        figures[m] = {"t_0_100_s": t100 if t100 is not None else float("nan"),
                      f"speed_at_{duration:g}s_kmh": float(tr.speed[-1]) / KMH,
                      "max_a_x": float(np.max(tr.longitudinal_accel))}
        if "slip_ratio" in tr.signals:
            figures[m]["max_slip_ratio_front"] = float(np.max(tr.slip_ratio[:, :2]))
    tc = params.traction_control
    mu = "" if road_friction == 1.0 else f"_mu{road_friction:g}".replace(".", "")
    return ManeuverResult(
        key="acceleration" + mu + ("_tc" if tc else ""),
        title=("Straight-line full-pedal acceleration from standstill"
               + ("" if road_friction == 1.0 else f", λ_μ = {road_friction:g}")
               + (", traction control" if tc else "")),
        description=(f"Open loop, pedal +1, steer 0, from 0 m/s, {duration:g} s, road adherence λ_μ = "
                     f"{road_friction:g}; traction control of the full model {'on' if tc else 'off'}."),
        trajectories=trajs, figures=figures)


def run_braking(params: VehicleParams, road_friction: float = 1.0,
                models: Sequence[str] = MODELS_COMPARED, speed_kmh: float = 100.0,
                dt: float = 0.01, *, anti_lock: bool | None = None) -> ManeuverResult:
    """Full braking (pedal −1) from ``speed_kmh`` on λ_μ = ``road_friction``.

    :param anti_lock: switch the full model's ABS (``abs``) on or off (``None``: as in ``params``, off
        by default); the DSTP caps its brake force at the grip either way.
    """
    vp = params.replace(road_friction=road_friction, **({} if anti_lock is None else {"abs": anti_lock}))
    speed = speed_kmh * KMH
    duration = speed / (0.5 * 9.81 * road_friction) + 3.0
    n = round(duration / dt)
    u = np.column_stack([np.zeros(n), -np.ones(n)])
    trajs = {m: simulate(m, vp, u, dt=dt, initial_speed=speed) for m in models}
    figures = {}
    for m, tr in trajs.items():
        stopped = np.flatnonzero(tr.speed < 0.1)
        k = int(stopped[0]) if stopped.size else len(tr.t) - 1
        figures[m] = {"stopping_time_s": float(tr.t[k]), "stopping_distance_m": float(tr.x[k]),
                      "mean_deceleration": speed / max(float(tr.t[k]), 1e-9),
                      "final_speed": float(tr.speed[-1]),
                      "min_vx_after_stop": float(np.min(tr.vx[k:]))}
        if "slip_ratio" in tr.signals:
            mid = max(k // 2, 1)
            figures[m]["slip_ratio_mid_stop_front"] = float(np.mean(tr.slip_ratio[mid, :2]))
            figures[m]["slip_ratio_mid_stop_rear"] = float(np.mean(tr.slip_ratio[mid, 2:]))
    tag = f"{road_friction:g}".replace(".", "") + ("_abs" if vp.abs else "")
    return ManeuverResult(
        key=f"braking_mu{tag}",
        title=(f"Full braking from {speed_kmh:.0f} km/h, λ_μ = {road_friction:g}"
               + (", ABS" if vp.abs else "")),
        description=(f"Open loop, pedal −1 (brake torque {params.brake_max_torque:g} N m, "
                     f"{100 * params.brake_balance_front:.0f} % front), ABS of the full model "
                     f"{'on' if vp.abs else 'off'}, steer 0, road adherence λ_μ = {road_friction:g}."),
        trajectories=trajs, figures=figures)


# ------------------------------------------------------------------ overtaking
def run_overtake(params: VehicleParams, models: Sequence[str] = MODELS_COMPARED,
                 speed: float = 25.0, offset: float = 3.5, change_time: float = 3.0,
                 pass_time: float = 3.0, dt: float = 0.01) -> ManeuverResult:
    """Closed loop: lane change of ``offset`` [m] in ``change_time`` [s] at ``speed`` [m/s], hold
    ``pass_time`` [s] in the left lane, and back; cosine transitions."""
    L_change = speed * change_time
    x1 = 50.0
    x2 = x1 + L_change
    x3 = x2 + speed * pass_time
    x4 = x3 + L_change
    x = np.arange(0.0, x4 + 80.0, 0.25)
    y = _cosine_step(x, x1, x2, offset) - _cosine_step(x, x3, x4, offset)
    path = Path.from_lateral(x, y)
    duration = (x4 + 50.0) / speed
    trajs = {m: simulate_closed_loop(m, params, path, speed, dt=dt, duration=duration)
             for m in models}
    figures = {m: {"max_abs_a_y": float(np.max(np.abs(tr.lateral_accel))),
                   "max_abs_yaw_rate": float(np.max(np.abs(tr.yaw_rate))),
                   "max_abs_path_error_m": float(np.max(np.abs(tr.path_error))),
                   "max_abs_sideslip_deg": math.degrees(float(np.max(np.abs(tr.sideslip))))}
               for m, tr in trajs.items()}
    return ManeuverResult(
        key="overtake", title=f"Overtaking lane change, {speed:g} m/s",
        description=(f"Closed loop at {speed:g} m/s ({speed / KMH:.0f} km/h): {offset:g} m to the left "
                     f"in {change_time:g} s ({L_change:g} m), {pass_time:g} s in the left lane, and "
                     "back, cosine transitions."),
        trajectories=trajs, figures=figures, closed_loop=True)
