"""A driver model for closed-loop manoeuvres, the same for every vehicle model.

Steering: pure pursuit (Coulter 1992) on a polyline path. The reference point is the rear axle,
(X, Y) − b (cos ψ, sin ψ); the look-ahead point lies ``L_d = max(L_min, t_p V)`` further along the
path than the rear axle's closest point, and with α the angle between the heading and the line to
it the road-wheel command is ``δ = atan(2 L sin α / L_d)`` (the kinematic steer of the arc through
that point; understeer is corrected by the path error that builds up, as a human driver does).

Speed: a PI controller on the forward speed u with a resistance feed-forward, written as a force
and turned into the shared pedal ∈ [-1, 1] of vehicle-models.md section 3:

    F_cmd = m (k_p e + k_i ∫ e dt) + F_aero(u) + F_roll(u),   e = u_ref(t) − u
    pedal = F_cmd / F_drive,max(u)  if F_cmd ≥ 0,   F_cmd R_0 / C_b,max  otherwise

(F_drive,max = η i_g T_em,max(u) / R_0), with the integral frozen while the pedal saturates.

The driver reads only ``x, y, yaw, vx`` of a state (columns of the same names in every model), so
the DSTP and the full model are driven by the same law. :func:`simulate_closed_loop` steps a model
with :meth:`VehicleModel.step` and returns a :class:`~overtake_env.vehicle.simulate.Trajectory`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from overtake_env.vehicle.models import get_model
from overtake_env.vehicle.params import GRAVITY, VehicleParams, as_params
from overtake_env.vehicle.powertrain import max_drive_force_p
from overtake_env.vehicle.simulate import Trajectory

__all__ = ["DriverParams", "Path", "PurePursuitDriver", "pedal_for_force",
           "resistance_force", "simulate_closed_loop"]

SpeedProfile = float | Callable[[float], float]


@dataclass(frozen=True)
class DriverParams:
    """Gains of the driver model.

    :param preview_time: t_p, look-ahead time of pure pursuit [s].
    :param min_preview: L_min, shortest look-ahead distance [m].
    :param speed_kp: k_p, proportional gain of the speed loop [1/s] (1 m/s error → k_p m/s²).
    :param speed_ki: k_i, integral gain of the speed loop [1/s²].
    """

    preview_time: float = 0.45
    min_preview: float = 4.0
    speed_kp: float = 1.0
    speed_ki: float = 0.3


def pedal_for_force(params: VehicleParams, force: float, u: float) -> float:
    """Pedal (unclipped) that asks for the longitudinal force ``force`` [N] at speed u [m/s].

    Traction: force / F_drive,max(u) with F_drive,max = η i_g T_em,max(u) / R_0 (the DSTP map);
    braking: force R_0 / C_b,max.
    """
    drive_max = max_drive_force_p(max(u, 0.0), params.to_array())
    if force >= 0.0:
        return force / max(drive_max, 1e-9)
    return force * params.wheel_radius / max(params.brake_max_torque, 1e-9)


def resistance_force(params: VehicleParams, u: float) -> float:
    """F_aero + F_roll at speed u [m/s] [N] (rolling term faded in over 0.2 m/s)."""
    return (0.5 * params.air_density * params.drag_area * u * abs(u)
            + params.mass * GRAVITY * (params.rolling_f0 + params.rolling_f2 * u * u)
            * math.tanh(u / 0.2))


class Path:
    """A planar reference path: a polyline of points (X, Y) [m] with its arc length s [m].

    :param xy: (M, 2) points, M ≥ 2, in driving order.
    """

    def __init__(self, xy: np.ndarray) -> None:
        xy = np.asarray(xy, dtype=np.float64)
        if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 2:
            raise ValueError(f"Path: expected (M, 2) points with M >= 2, got shape {xy.shape}")
        seg = np.diff(xy, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        keep = np.concatenate([[True], length > 1e-9])
        self.xy = xy[keep]
        seg = np.diff(self.xy, axis=0)
        self._seg = seg
        self._seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self.s = np.concatenate([[0.0], np.cumsum(self._seg_len)])

    @classmethod
    def from_lateral(cls, x: np.ndarray, y: np.ndarray) -> Path:
        """A path Y = y(X) sampled at ``x`` (increasing)."""
        return cls(np.column_stack([x, y]))

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def start_heading(self) -> float:
        """Heading of the first segment [rad]."""
        return float(math.atan2(self._seg[0, 1], self._seg[0, 0]))

    def project(self, x: float, y: float, hint: int = 0, window: int = 200) -> tuple[int, float, float]:
        """Closest point of the path to (x, y), searched from segment ``hint`` on.

        :return: ``(segment index, station s [m], signed lateral error [m], left of the path > 0)``.
        """
        lo = max(hint - 5, 0)
        hi = min(hint + window, len(self._seg))
        seg = self._seg[lo:hi]
        p0 = self.xy[lo:hi]
        rel = np.array([x, y]) - p0
        seg_len2 = np.maximum(self._seg_len[lo:hi] ** 2, 1e-18)
        t = np.clip((rel * seg).sum(axis=1) / seg_len2, 0.0, 1.0)
        d = rel - t[:, None] * seg
        k = int(np.argmin((d * d).sum(axis=1)))
        i = lo + k
        cross = seg[k, 0] * rel[k, 1] - seg[k, 1] * rel[k, 0]
        dist = float(math.hypot(d[k, 0], d[k, 1]))
        return i, float(self.s[i] + t[k] * self._seg_len[i]), math.copysign(dist, cross)

    def point_at(self, s: float) -> tuple[float, float]:
        """Point at station ``s`` [m] (clamped to the path; extrapolated along the last segment)."""
        if s >= self.s[-1]:
            d = self._seg[-1] / max(self._seg_len[-1], 1e-12)
            extra = s - self.s[-1]
            return float(self.xy[-1, 0] + extra * d[0]), float(self.xy[-1, 1] + extra * d[1])
        s = max(s, 0.0)
        return float(np.interp(s, self.s, self.xy[:, 0])), float(np.interp(s, self.s, self.xy[:, 1]))


class PurePursuitDriver:
    """Pure-pursuit steering and PI speed control (see the module docstring).

    :param path: the reference path.
    :param speed_profile: u_ref [m/s], constant or a function of time t [s].
    :param params: vehicle parameters (wheelbase, CG position, powertrain for the pedal map).
    :param gains: :class:`DriverParams`.
    """

    def __init__(self, path: Path, speed_profile: SpeedProfile, params: VehicleParams,
                 gains: DriverParams | None = None) -> None:
        self.path = path
        self.speed_profile = speed_profile
        self.params = params
        self.gains = gains or DriverParams()
        self.reset()

    def reset(self) -> None:
        """Forget the integral of the speed loop and the path search position."""
        self._integral = 0.0
        self._hint = 0
        self.last_error = 0.0

    def speed_ref(self, t: float) -> float:
        """u_ref(t) [m/s]."""
        sp = self.speed_profile
        return float(sp(t)) if callable(sp) else float(sp)

    def __call__(self, t: float, signals: Mapping[str, float], dt: float) -> tuple[float, float]:
        """Commands ``(steer [rad], pedal)`` for the state ``signals`` (x, y, yaw, vx) at time t.

        :param dt: control interval [s] (integration of the speed error).
        """
        vp = self.params
        g = self.gains
        x, y, psi, u = (float(signals["x"]), float(signals["y"]), float(signals["yaw"]),
                        float(signals["vx"]))
        b = vp.cg_to_rear
        L = vp.wheelbase
        xr, yr = x - b * math.cos(psi), y - b * math.sin(psi)
        i, s, _ = self.path.project(xr, yr, self._hint)
        self._hint = i
        _, _, self.last_error = self.path.project(x, y, self._hint)
        Ld = max(g.min_preview, g.preview_time * max(u, 0.0))
        tx, ty = self.path.point_at(s + Ld)
        alpha = math.atan2(ty - yr, tx - xr) - psi
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        steer = math.atan(2.0 * L * math.sin(alpha) / Ld)

        e = self.speed_ref(t) - u
        force = vp.mass * (g.speed_kp * e + g.speed_ki * self._integral) + resistance_force(vp, u)
        pedal = pedal_for_force(vp, force, u)
        if -1.0 < pedal < 1.0 or (pedal >= 1.0 and e < 0) or (pedal <= -1.0 and e > 0):
            self._integral += e * dt
        return steer, min(max(pedal, -1.0), 1.0)


def simulate_closed_loop(model: str, params: VehicleParams | str | Mapping[str, Any], path: Path,
                         speed_profile: SpeedProfile, dt: float = 0.01, duration: float = 10.0, *,
                         initial_speed: float | None = None, gains: DriverParams | None = None,
                         substeps: int | None = None) -> Trajectory:
    """Drive ``model`` along ``path`` with :class:`PurePursuitDriver`.

    The car starts at the path's first point, heading along its first segment, in straight running
    at ``initial_speed`` (default: the speed profile at t = 0).

    :param model: registered model name (``"dstp"``, ``"full"``).
    :param params: vehicle parameters or a vehicle name.
    :param path: reference path.
    :param speed_profile: u_ref [m/s], constant or a function of time.
    :param dt: control interval [s].
    :param duration: simulated time [s].
    :return: :class:`Trajectory` of one vehicle with the model's signals plus ``steer_cmd``
        [rad], ``pedal``, ``speed_ref`` [m/s] and ``path_error`` (signed distance of the CG from the
        path, left > 0) [m].
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"simulate_closed_loop: dt must be a positive number of seconds, got {dt!r}")
    vm = get_model(model)
    vp = as_params(params)
    driver = PurePursuitDriver(path, speed_profile, vp, gains)
    v0 = driver.speed_ref(0.0) if initial_speed is None else float(initial_speed)
    x = vm.initial_state(vp, np.array([v0]), np.array([path.start_heading]))
    names = vm.state_names
    ix, iy, iyaw, iu = (names.index("x"), names.index("y"), names.index("yaw"), names.index("vx"))
    x[0, ix], x[0, iy] = path.xy[0]
    p = vp.to_array()
    n_steps = round(duration / dt)
    nsub = substeps or vm.substeps(dt)
    states = np.empty((n_steps + 1, 1, vm.n_states))
    derivs = np.empty_like(states)
    cmds = np.empty((n_steps + 1, 2))
    speed_ref = np.empty(n_steps + 1)
    error = np.empty(n_steps + 1)
    states[0] = x
    for k in range(n_steps + 1):
        t = k * dt
        row = x[0]
        cmd = driver(t, {"x": row[ix], "y": row[iy], "yaw": row[iyaw], "vx": row[iu]}, dt)
        cmds[k] = cmd
        speed_ref[k] = driver.speed_ref(t)
        error[k] = driver.last_error
        if k == n_steps:  # derivative at the last sample, the state itself is not advanced
            vm.step(x.copy(), cmds[k][None, :], p, dt, nsub, derivs[k])
            break
        vm.step(x, cmds[k][None, :], p, dt, nsub, derivs[k])
        states[k + 1] = x
    signals = vm.signals_fn(states, derivs, vp)
    signals = {k: v[:, 0] for k, v in signals.items()}
    signals = {"t": np.arange(n_steps + 1) * dt, **signals, "steer_cmd": cmds[:, 0],
               "pedal": np.clip(cmds[:, 1], -1.0, 1.0), "speed_ref": speed_ref, "path_error": error}
    return Trajectory(model=vm.name, dt=dt,
                      signals={k: np.ascontiguousarray(v) for k, v in signals.items()})
