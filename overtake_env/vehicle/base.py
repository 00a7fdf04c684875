"""What every ego vehicle model shares: the :class:`VehicleModel` interface and the body signals.

Kept apart from the registry (:mod:`overtake_env.vehicle.models`) so that a model's module imports
this and nothing imports back.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from overtake_env.arrays import broadcast_call
from overtake_env.vehicle.params import VehicleParams

__all__ = ["PARALLEL_MIN_BATCH", "SIDESLIP_MIN_SPEED", "VehicleModel", "body_signals", "lateral_accel",
           "lateral_accel_scalar", "sideslip", "sideslip_scalar", "speed_scalar"]

#: [m/s] below it the body sideslip is taken over this speed: a car at standstill has no sideslip
#: (atan2 of two vanishing velocities is any angle, and a stopped car would "lose control").
SIDESLIP_MIN_SPEED = 1.0


@njit(cache=True, inline='always')
def lateral_accel_scalar(v_dot, r, u):
    """Lateral acceleration of the body a_y = v̇ + r u [m/s²] from the lateral velocity's derivative
    v̇ [m/s²], the yaw rate r [rad/s] and the longitudinal velocity u [m/s] (the compiled kernels'
    form; :func:`lateral_accel` takes arrays)."""
    return v_dot + r * u


@njit(cache=True)
def speed_scalar(u, v):
    """Speed V = √(u² + v²) [m/s] from the body velocities u, v [m/s], by the C library's ``hypot``: the
    same number as ``np.hypot`` (a Python float's ``math.hypot`` differs from it in the last bit now
    and then), at a tenth of its cost on one pair of Python floats."""
    return math.hypot(u, v)


def lateral_accel(v_dot: Any, r: Any, u: Any) -> Any:
    """:func:`lateral_accel_scalar` over arrays broadcast together (scalars give a scalar) [m/s²]: its
    Python form applied to numpy arrays (two ufuncs, the same IEEE operations as the compiled one)."""
    f64 = np.float64
    return lateral_accel_scalar.py_func(np.asarray(v_dot, f64), np.asarray(r, f64), np.asarray(u, f64))[()]


@njit(cache=True, inline='always')
def sideslip_scalar(u, v):
    """Body sideslip as the env reads it, β = atan2(v, max(u, ``SIDESLIP_MIN_SPEED``)) [rad], from the
    longitudinal and lateral velocities u, v [m/s] of the body frame (the kernels' form; :func:`sideslip`
    takes arrays): the observation and the loss-of-control test (|β| > ``max_sideslip``). Faded below
    1 m/s, where a stopped car's β is noise; :func:`body_signals` reports the exact atan2(v, u)."""
    return math.atan2(v, max(u, SIDESLIP_MIN_SPEED))


@njit(cache=True)
def _sideslip_loop(u, v, out):
    for i in range(out.size):
        out[i] = sideslip_scalar(u[i], v[i])


def sideslip(u: Any, v: Any) -> Any:
    """:func:`sideslip_scalar` over arrays broadcast together (scalars give a scalar) [rad]."""
    return broadcast_call(_sideslip_loop, np.float64, u, v)


#: Batches at least this large are stepped by the threaded kernel when the model has one. Off by
#: default (None): measured in the batched env on this 2-core machine, the threaded DSTP is 3.4x
#: faster on an idle machine but 17x slower when another process holds a core (its threads wait for
#: the busy one at every one of the ten parallel regions of a step). Opt in with the environment
#: variable OVERTAKE_ENV_PARALLEL_MIN_BATCH=256 on a machine with cores to spare.
PARALLEL_MIN_BATCH: int | None = int(os.environ.get("OVERTAKE_ENV_PARALLEL_MIN_BATCH", "0")) or None


@dataclass(frozen=True)
class VehicleModel:
    """One ego vehicle model.

    :param name: registry name (``"dstp"``, ``"full"``).
    :param state_names: name of each state column.
    :param max_step: largest integration step the model is accurate and stable with [s];
        a control interval ``dt`` is split into ``ceil(dt / max_step)`` substeps.
    :param initial_state: ``(params, speed (N,), yaw (N,)) -> (N, n_states)`` straight-line state.
    :param step_fn: compiled ``(states, commands, p, dt, substeps, deriv) -> None`` (in place).
    :param parallel_step_fn: the same step with the batch shared among numba's threads, used for
        batches of at least ``PARALLEL_MIN_BATCH`` vehicles (results are identical).
    :param repeat_fn: compiled ``(states, commands, p, dt, substeps, deriv, n)``: ``n`` intervals of
        ``step_fn`` in one call (identical results; saves the call overhead of small batches).
    :param signals_fn: ``(states, deriv, params) -> dict`` of per-vehicle signals: ``x, y, yaw,
        speed, vx, vy, yaw_rate, sideslip, lateral_accel, longitudinal_accel, steer`` plus extras.
    """

    name: str
    state_names: tuple[str, ...]
    max_step: float
    initial_state: Callable[[VehicleParams, np.ndarray, np.ndarray], np.ndarray]
    step_fn: Callable[..., None]
    signals_fn: Callable[[np.ndarray, np.ndarray, VehicleParams], dict[str, np.ndarray]]
    parallel_step_fn: Callable[..., None] | None = None
    repeat_fn: Callable[..., None] | None = None

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def substeps(self, dt: float) -> int:
        """Number of integration steps per control interval ``dt``."""
        return max(1, int(np.ceil(dt / self.max_step - 1e-9)))

    def _threaded(self, states: np.ndarray) -> bool:
        return (self.parallel_step_fn is not None and PARALLEL_MIN_BATCH is not None
                and states.shape[0] >= PARALLEL_MIN_BATCH)

    def step_many(self, states: np.ndarray, commands: np.ndarray, p: np.ndarray, dt: float, n: int,
                  deriv: np.ndarray, substeps: int | None = None) -> None:
        """``n`` control intervals of ``dt`` with the same commands, in one compiled call."""
        nsub = int(substeps or self.substeps(dt))
        if self.repeat_fn is None or self._threaded(states):
            for _ in range(n):
                self.step(states, commands, p, dt, nsub, deriv)
        else:
            self.repeat_fn(states, commands, p, float(dt), nsub, deriv, int(n))

    def step(self, states: np.ndarray, commands: np.ndarray, p: np.ndarray, dt: float,
             substeps: int | None = None, deriv: np.ndarray | None = None) -> np.ndarray:
        """Advance ``states`` (N, n_states) in place by ``dt`` under ``commands`` (N, 2); returns deriv."""
        if deriv is None:
            deriv = np.empty_like(states)
        parallel = self.parallel_step_fn
        fn = parallel if parallel is not None and self._threaded(states) else self.step_fn
        fn(states, commands, p, float(dt), int(substeps or self.substeps(dt)), deriv)
        return deriv


def body_signals(states: np.ndarray, deriv: np.ndarray, steer_index: int, coupled: bool
                 ) -> dict[str, np.ndarray]:
    """Signals every model shares, from the common layout of its first six states (X, Y, ψ, u, v, r).

    :param states: (..., n_states) states; ``deriv`` their derivatives.
    :param steer_index: column of the road-wheel angle δ.
    :param coupled: the longitudinal acceleration is u̇ − r v (full model); False: the DSTP's
        decoupled m V̇ = F_x, for which a_x = V̇.
    """
    u = states[..., 3]
    v = states[..., 4]
    r = states[..., 5]
    return {
        "x": states[..., 0],
        "y": states[..., 1],
        "yaw": states[..., 2],
        "vx": u,
        "vy": v,
        "speed": np.hypot(u, v),
        "yaw_rate": r,
        "sideslip": np.arctan2(v, np.maximum(u, 1e-9)),  # exact (kinematic β at a crawl); not faded
        "lateral_accel": lateral_accel(deriv[..., 4], r, u),
        "longitudinal_accel": deriv[..., 3] - r * v if coupled else deriv[..., 3],
        "steer": states[..., steer_index],
    }


