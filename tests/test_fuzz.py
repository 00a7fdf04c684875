"""Property-based fuzz of the env's inputs (issue 15): Hypothesis draws bad configs, vehicle
parameters and actions of every kind and checks that each gives a ``ConfigError`` naming the key it
is about (or a ``ValueError`` / ``TypeError`` naming the action), or an episode that stays finite:
no NaN or inf in any observation or reward, never another exception.

The default run draws a few dozen examples per property; ``make test-slow`` draws 1 500
(``-m slow``). ``pytest --hypothesis-show-statistics`` prints how the examples ended (the events
"ConfigError", "accepted, finite", ...).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import overtake_env  # noqa: F401  (registers the ids)
from overtake_env.config import ConfigError, read_layered
from overtake_env.vehicle import VehicleParams

ENV_IDS = ("overtake/Rural-v0", "overtake/Highway-v0")
STEPS = 30  # per accepted example: 3 s of driving at 10 Hz


def _leaves(data: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted keys of every leaf of a nested mapping."""
    out = []
    for k, v in data.items():
        if k == "extends":
            continue
        key = f"{prefix}{k}"
        out += _leaves(v, key + ".") if isinstance(v, dict) and v else [key]
    return out


#: Every key of the shipped scenario files (the fuzz mutates these, and invents a few).
ENV_KEYS = sorted({k for scenario in ("rural", "highway") for k in _leaves(read_layered("env", scenario)[0])})
VEHICLE_KEYS = [f.name for f in dataclasses.fields(VehicleParams) if f.name != "name"]

BAD_VALUES = st.one_of(
    st.none(), st.booleans(), st.text(max_size=6),
    st.integers(min_value=-(10 ** 15), max_value=10 ** 15),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 0.0, -0.0, 1e-300, 1e300, 1e308, -1e308, 2 ** 63, float("nan"), float("inf")]),
    st.lists(st.integers(min_value=-5, max_value=5), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


def _nested(key: str, value: Any) -> dict[str, Any]:
    """``{"a": {"b": value}}`` for ``"a.b"``."""
    out: dict[str, Any] = {}
    node = out
    parts = key.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return out


def _finite_episode(env: gym.Env, seed: int) -> None:
    obs, _ = env.reset(seed=seed)
    assert np.all(np.isfinite(obs))
    rng = np.random.default_rng(seed)
    for _ in range(STEPS):
        action = env.action_space.sample() if not isinstance(env.action_space, gym.spaces.Box) else \
            rng.uniform(env.action_space.low, env.action_space.high).astype(env.action_space.dtype)
        obs, reward, terminated, truncated, _ = env.step(action)
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        if terminated or truncated:
            obs, _ = env.reset()


def _check_config(env_id: str, config: dict[str, Any], names: tuple[str, ...], seed: int) -> None:
    """``gym.make`` refuses ``config`` with a ConfigError that names one of ``names``, or the env runs
    a finite episode."""
    try:
        env = gym.make(env_id, config=config)
    except ConfigError as err:
        event("ConfigError")
        assert any(n in str(err) for n in names), f"{err} does not name any of {names}"
        return
    event("accepted, finite")
    try:
        _finite_episode(env, seed)
    finally:
        env.close()


#: The default run is the same examples every time (CI must not depend on the draw); the long run
#: draws new ones.
FAST = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])
LONG = settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])

config_mutations = st.tuples(st.sampled_from(ENV_IDS), st.sampled_from(ENV_KEYS), BAD_VALUES,
                             st.integers(min_value=0, max_value=2 ** 31 - 1))
SEEDS = st.integers(min_value=0, max_value=2 ** 31 - 1)
MODELS = st.sampled_from(["dstp", "full"])
vehicle_mutations = st.tuples(st.sampled_from(VEHICLE_KEYS), BAD_VALUES, MODELS, SEEDS)
invented_keys = st.tuples(st.sampled_from(ENV_IDS), st.text(min_size=1, max_size=12), BAD_VALUES)


def _config_property(case: tuple[str, str, Any, int]) -> None:
    env_id, key, value, seed = case
    _check_config(env_id, _nested(key, value), tuple(key.split(".")), seed)


def _vehicle_property(case: tuple[str, Any, str, int]) -> None:
    key, value, model, seed = case
    _check_config("overtake/Rural-v0", {"vehicle_overrides": {key: value}, "vehicle_model": model},
                  (key, "vehicle_overrides"), seed)


def _invented_property(case: tuple[str, str, Any]) -> None:
    env_id, key, value = case
    try:
        gym.make(env_id, config={key: value})
    except ConfigError as err:  # a dotted key is a path: the error names its first unknown part
        event("ConfigError")
        assert key.split(".")[0] in str(err) or repr(key) in str(err), str(err)
        return
    raise AssertionError(f"unknown key {key!r} accepted")


@FAST
@given(config_mutations)
def test_bad_env_config_values(case: tuple[str, str, Any, int]) -> None:
    _config_property(case)


@FAST
@given(vehicle_mutations)
def test_bad_vehicle_parameters(case: tuple[str, Any, str, int]) -> None:
    _vehicle_property(case)


@FAST
@given(invented_keys.filter(lambda c: c[1] not in {k.split(".")[0] for k in ENV_KEYS}))
def test_unknown_env_keys_are_named(case: tuple[str, str, Any]) -> None:
    _invented_property(case)


ACTIONS = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4),
    st.lists(st.floats(min_value=-1e300, max_value=1e300), min_size=2, max_size=2),
    st.text(max_size=4), st.none(), st.integers(), st.booleans(),
)


@FAST
@given(ACTIONS)
def test_bad_continuous_actions(action: Any) -> None:
    """An action is refused with a ValueError / TypeError, or steps to a finite observation and
    reward (out-of-range but finite actions are clipped)."""
    env = gym.make("overtake/Rural-v0")
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.unwrapped.step(np.asarray(action, dtype=object) if isinstance(action, list)
                                             else action)
    except (ValueError, TypeError) as err:
        event("refused")
        assert "action" in str(err)
        return
    event("accepted, finite")
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


@pytest.mark.parametrize("vector", [False, True])
def test_a_non_finite_step_raises_naming_the_vehicle(vector: bool) -> None:
    """The last line of defence: a NaN anywhere in a step (here put into the ego's state by hand, which
    no vehicle inside the ranges produces) raises NonFiniteStepError naming the environment and the
    vehicle parameter set; it never reaches a reward."""
    from overtake_env.envs.core import NonFiniteStepError

    config = {"vehicle_overrides": {"road_friction": 0.8}}
    if vector:
        env = gym.make_vec("overtake/Rural-v0", num_envs=3, vectorization_mode="vector_entry_point",
                           config=config)
        env.reset(seed=0)
        env.unwrapped.sim.x[1, 4] = np.nan
        action = np.zeros((3, 2), dtype=np.float32)
    else:
        env = gym.make("overtake/Rural-v0", config=config)
        env.reset(seed=0)
        env.unwrapped.sim.x[0, 4] = np.nan
        action = np.zeros(2, dtype=np.float32)
    bad = "1" if vector else "0"
    with pytest.raises(NonFiniteStepError, match=rf"non-finite the vehicle state \(.*vy.*\) in environment "
                       rf"{bad}.*'compact_ev' with vehicle_overrides \{{'road_friction': 0.8\}}"):
        env.step(action)


def test_a_non_finite_start_state_raises_at_reset(monkeypatch) -> None:
    """reset checks its observation, state and potential as a step does: a NaN in the start state
    raises there (naming the environment), not one step later."""
    from overtake_env.envs.core import NonFiniteStepError

    env = gym.make("overtake/Rural-v0")
    env.reset(seed=0)
    sim = env.unwrapped.sim
    observe = sim.observe

    def observe_with_a_nan(rows=None):
        out = observe(rows)
        out[0, 3] = np.nan
        return out

    monkeypatch.setattr(sim, "observe", observe_with_a_nan)
    with pytest.raises(NonFiniteStepError, match=r"non-finite the observation in environment 0 at t = 0.00"):
        env.reset(seed=1)


@pytest.mark.slow
@LONG
@given(config_mutations)
def test_bad_env_config_values_long(case: tuple[str, str, Any, int]) -> None:
    _config_property(case)


@pytest.mark.slow
@LONG
@given(vehicle_mutations)
def test_bad_vehicle_parameters_long(case: tuple[str, Any, str, int]) -> None:
    _vehicle_property(case)
