"""Every vehicle inside the declared parameter ranges either is refused when loaded, naming the key,
or drives with finite observations and rewards (issue 15: values inside the old ranges such as
``mass: 1e-300`` or ``drag_area: 1e308`` gave NaN rewards)."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import overtake_env  # noqa: F401  (registers the ids)
from overtake_env.config import ConfigError
from overtake_env.vehicle import load_vehicle
from overtake_env.vehicle.params import VehicleParams

#: The float parameters with a declared range.
RANGED = [f for f in dataclasses.fields(VehicleParams)
          if f.type in ("float", "float | None") and f.metadata.get("hi") is not None]


def _corner_values() -> list[tuple[str, float]]:
    out = []
    for f in RANGED:
        lo, hi = f.metadata["lo"], f.metadata["hi"]
        for v in (lo, hi):
            if v is None:
                continue
            if v == lo and f.metadata.get("lo_open"):
                v = lo * 1.001 + 1e-9
            out.append((f.name, float(v)))
    return out


def _drive(overrides: dict[str, float], model: str, steps: int, seed: int) -> str | None:
    """None if the vehicle is refused (ConfigError) or drives finitely; else what went wrong."""
    try:
        env = gym.make("overtake/Rural-v0", config={"vehicle_overrides": overrides, "vehicle_model": model})
    except ConfigError:
        return None
    rng = np.random.default_rng(seed)
    for episode in range(2):  # random actions, then full pedal straight ahead
        env.reset(seed=seed + episode)
        for k in range(steps):
            a = rng.uniform(-1, 1, 2) if episode == 0 else np.array([0.0, 1.0])
            obs, reward, term, trunc, _ = env.step(a.astype(np.float32))
            if not (np.all(np.isfinite(obs)) and math.isfinite(reward)):
                return f"non-finite at step {k} of episode {episode}"
            if term or trunc:
                break
    return None


@pytest.mark.parametrize("model", ["dstp", "full"])
def test_every_corner_of_the_ranges_is_refused_or_drives_finitely(model):
    failures = {}
    driven = 0
    for name, value in _corner_values():
        problem = _drive({name: value}, model, steps=60, seed=0)
        if problem:
            failures[f"{name}={value:g}"] = problem
        driven += 1
    assert driven >= 80 and not failures, failures


@pytest.mark.slow
@pytest.mark.parametrize("model", ["dstp", "full"])
def test_random_vehicles_inside_the_ranges_are_refused_or_drive_finitely(model):
    """300 vehicles with 6 parameters drawn at random inside their ranges (log-uniform over wide ones)."""
    rng = np.random.default_rng(11)
    failures = []
    for i in range(300):
        overrides = {}
        for f in rng.choice(RANGED, size=6, replace=False):
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            lo = -hi if lo is None else lo
            v = float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if lo > 0 and hi / lo > 100 else \
                float(rng.uniform(lo, hi))
            overrides[f.name] = max(v, lo + 1e-6) if f.metadata.get("lo_open") else v
        problem = _drive(overrides, model, steps=100, seed=i)
        if problem:
            failures.append((overrides, problem))
    assert not failures, failures[:3]


@pytest.mark.parametrize(("override", "key"), [
    ({"mass": 1e308}, "mass"), ({"mass": 1e-300}, "mass"), ({"drag_area": 1e308}, "drag_area"),
    ({"dstp_mu_front": 1e-320}, "dstp_mu_front"), ({"relaxation_lat": 0.01}, "relaxation_lat"),
    ({"roll_damping_front": 9e5}, "roll_damping_front"),
    ({"roll_inertia": 1.0, "mass": 100.0}, "roll_inertia"), ({"motor_max_torque": 9e4}, "motor_max_torque"),
])
def test_an_implausible_vehicle_is_refused_naming_the_key_at_fault(override, key):
    with pytest.raises(ConfigError) as err:
        load_vehicle("compact_ev", override)
    assert err.value.key == key, str(err.value)


def test_the_shipped_vehicles_are_inside_the_ranges():
    for name in ("compact_ev", "compact_ev_published_tyre", "commonroad_ford_escort"):
        v = load_vehicle(name)
        assert math.isfinite(v.understeer_gradient) and v.understeer_gradient > 0
