"""benchmarks/reward_margin.py scores scripted episodes under any reward weights after the fact: the
recombined return must be the one the env pays with those weights."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import gymnasium as gym
import pytest

from agents.baseline import RuleBasedAgent

ROOT = Path(__file__).resolve().parents[1]


def load_benchmark():
    spec = importlib.util.spec_from_file_location("reward_margin", ROOT / "benchmarks" / "reward_margin.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("follow", [False, True])
def test_rescored_returns_equal_the_env_paid_with_those_weights(follow):
    bench = load_benchmark()
    weights = {"K_overtake": 5.0, "K_goback": 3.0, "K_collision": 100.0, "K_offroad": 100.0,
               "K_lost_control": 100.0, "K_speed": 0.3, "K_oncoming": 0.2, "K_comfort": 0.05,
               "K_progress": 0.0, "K_headway": 0.4,  # the baseline follows closer than 1 s at times
               "K_ttc": 0.3}  # and closes to under 3 s of TTC on some vehicles
    env_config = {"episode": {"duration": 20.0}, "traffic": {"oncoming_density": 0.0}}
    run = bench.drive(env_config, follow, episodes=2, seed=11)
    gamma = 0.99
    scored = bench.score(run, weights, gamma)
    # The same episodes, paid by the env itself.
    import dataclasses

    from agents.baseline import load_baseline_params

    env = gym.make("overtake/Rural-v0", config={**env_config, "reward": weights})
    params = load_baseline_params(env.unwrapped.config.action)
    agent = RuleBasedAgent(env, dataclasses.replace(params, **bench.FOLLOW) if follow else params)
    returns, discounted, passes = [], [], []
    for i in range(2):
        obs, _ = env.reset(seed=11 + i)
        agent.reset()
        ret = dret = 0.0
        k, done = 0, False
        while not done:
            obs, r, terminated, truncated, info = env.step(agent.act(obs))
            ret += float(r)
            dret += gamma ** k * float(r)
            k += 1
            done = terminated or truncated
        returns.append(ret)
        discounted.append(dret)
        passes.append(info["overtakes"])
    assert scored["return"] == pytest.approx(sum(returns) / 2, rel=1e-9, abs=1e-9)
    assert scored["discounted_return"] == pytest.approx(sum(discounted) / 2, rel=1e-9, abs=1e-9)
    assert scored["passes"] == sum(passes) / 2
    assert (scored["passes"] == 0) == follow  # the baseline passes in 20 s without oncoming traffic
