"""Open-loop simulation of one vehicle or a batch: :func:`simulate`.

Example::

    from overtake_env.vehicle import load_vehicle, simulate
    params = load_vehicle("compact_ev")
    traj = simulate("dstp", params, lambda t: (0.02 if t > 1 else 0.0, 0.1), duration=5.0)
    traj.lateral_accel[-1]
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from overtake_env.vehicle.models import get_model
from overtake_env.vehicle.params import VehicleParams, as_params

__all__ = ["Trajectory", "simulate"]

Controls = np.ndarray | Callable[[float], Any]


@dataclass
class Trajectory:
    """Time histories of a simulation, SI units, conventions of ``vehicle-models.md``.

    Every signal has shape (T + 1,) for one vehicle or (T + 1, N) for a batch; sample k is the state
    at ``t[k] = k dt``; accelerations at sample k are those with the controls of step k applied.
    Attributes: ``t, x, y, yaw, speed, vx, vy, yaw_rate, sideslip, lateral_accel,
    longitudinal_accel, steer, pedal`` (and per-wheel extras of the full model).
    """

    model: str
    dt: float
    signals: dict[str, np.ndarray] = field(repr=False)

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(f"Trajectory has no signal {name!r}; it has {', '.join(signals)}")

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    def keys(self) -> list[str]:
        return list(self.signals)

    def as_dict(self) -> dict[str, np.ndarray]:
        return dict(self.signals)


def _controls_array(controls: Controls, n_steps: int | None, dt: float, batch: int | None
                    ) -> np.ndarray:
    if callable(controls):
        if n_steps is None:
            raise ValueError("simulate: a callable `controls` needs `duration` [s]")
        # Sampled at the end of each step: the actuator ramps toward that target over the step, so
        # a smooth steering signal is followed without a one-step lag.
        rows = [np.asarray(controls((k + 1) * dt), dtype=np.float64) for k in range(n_steps)]
        arr = np.stack(rows)
    else:
        arr = np.asarray(controls, dtype=np.float64)
    if arr.ndim == 2 and arr.shape[-1] == 2:
        arr = arr[:, None, :]
    if arr.ndim != 3 or arr.shape[-1] != 2:
        raise ValueError(f"simulate: controls must have shape (T, 2) or (T, N, 2) of [steer_rad, pedal]"
                         f", got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"simulate: controls must be finite; step {bad[0]} holds {arr[tuple(bad)]}")
    if batch is not None and arr.shape[1] == 1 and batch > 1:
        arr = np.repeat(arr, batch, axis=1)
    return arr


def simulate(
    model: str,
    params: VehicleParams | str | Mapping[str, Any],
    controls: Controls,
    dt: float = 0.01,
    initial_speed: float | np.ndarray = 25.0,
    *,
    duration: float | None = None,
    substeps: int | None = None,
    initial_state: np.ndarray | None = None,
) -> Trajectory:
    """Simulate ``model`` under open-loop controls.

    :param model: ``"dstp"`` or ``"full"``.
    :param params: a :class:`VehicleParams`, a vehicle name or a mapping of keys.
    :param controls: array (T, 2) of ``[steer_rad, pedal]`` per step (steer is the road-wheel angle
        command; pedal ∈ [-1, 1], +1 full traction, -1 full braking), (T, N, 2) for N vehicles, or a
        callable ``t -> (steer, pedal)`` sampled at the end of each step (needs ``duration``).
    :param dt: control interval [s].
    :param initial_speed: initial forward speed [m/s], scalar or (N,).
    :param duration: simulated time [s] for callable controls.
    :param substeps: integration steps per interval (default: the model's ``ceil(dt / max_step)``).
    :param initial_state: (N, n_states) start state instead of straight running at ``initial_speed``.
    :return: :class:`Trajectory`; signals are (T + 1,) for one vehicle, (T + 1, N) for a batch.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"simulate: dt must be a positive number of seconds, got {dt!r}")
    vm = get_model(model)
    vp = as_params(params)
    speeds = np.atleast_1d(np.asarray(initial_speed, dtype=np.float64))
    if not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError(f"simulate: initial_speed must be finite and >= 0 m/s, got {initial_speed!r}")
    n_steps = None if duration is None else round(duration / dt)
    batch_hint = len(speeds) if speeds.size > 1 else None
    u = _controls_array(controls, n_steps, dt, batch_hint)
    T, N = u.shape[0], u.shape[1]
    single = N == 1 and speeds.size == 1 and (initial_state is None or np.ndim(initial_state) == 1)
    if initial_state is not None:
        x = np.array(np.atleast_2d(initial_state), dtype=np.float64)
        if x.shape != (N, vm.n_states):
            raise ValueError(f"simulate: initial_state must have shape ({N}, {vm.n_states})")
    else:
        x = vm.initial_state(vp, np.broadcast_to(speeds, (N,)).copy(), np.zeros(N))
    p = vp.to_array()
    nsub = substeps or vm.substeps(dt)
    states = np.empty((T + 1, N, vm.n_states))
    derivs = np.empty((T + 1, N, vm.n_states))
    states[0] = x
    for k in range(T):
        vm.step(x, u[k], p, dt, nsub, derivs[k])
        states[k + 1] = x
    # Derivative at the last sample with the last controls (the state itself is not advanced).
    vm.step(x.copy(), u[T - 1] if T else np.zeros((N, 2)), p, dt, nsub, derivs[T])
    signals = vm.signals_fn(states, derivs, vp)
    pedal = np.concatenate([u[:, :, 1], u[-1:, :, 1]], axis=0) if T else np.zeros((1, N))
    signals = {"t": np.arange(T + 1) * dt, **signals, "pedal": np.clip(pedal, -1.0, 1.0)}
    if single:
        signals = {k: (v[:, 0] if k != "t" and v.ndim >= 2 else v) for k, v in signals.items()}
    return Trajectory(model=vm.name, dt=dt, signals={k: np.ascontiguousarray(v) for k, v in signals.items()})
