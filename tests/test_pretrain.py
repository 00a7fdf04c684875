"""Behaviour cloning of the baseline (agents.pretrain) and its use by train.py."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from test_train import tiny_config

import train
from agents import factory, pretrain
from overtake_env import ConfigError


def test_demonstrations_are_reproducible_and_labels_are_the_clean_baseline_actions():
    a = pretrain.collect_demonstrations("overtake/Rural-v0", {}, 300, 0.2, seed=500_000, progress=False)
    b = pretrain.collect_demonstrations("overtake/Rural-v0", {}, 300, 0.2, seed=500_000, progress=False)
    np.testing.assert_array_equal(a["obs"], b["obs"])
    np.testing.assert_array_equal(a["actions"], b["actions"])
    assert a["obs"].shape == (300, 71) and a["actions"].shape == (300, 2)
    assert np.all(np.isfinite(a["obs"])) and np.all(np.abs(a["actions"]) <= 1.0)
    # the first label is the baseline's action on the first observation (noise only in execution)
    import gymnasium as gym

    from agents.baseline import RuleBasedAgent

    env = gym.make("overtake/Rural-v0")
    obs, _ = env.reset(seed=500_000)
    np.testing.assert_array_equal(a["obs"][0], obs)
    np.testing.assert_allclose(a["actions"][0], np.clip(RuleBasedAgent(env).act(obs), -1, 1))
    noiseless = pretrain.collect_demonstrations("overtake/Rural-v0", {}, 300, 0.0, seed=500_000,
                                                progress=False)
    assert not np.array_equal(noiseless["obs"][1:], a["obs"][1:])  # the noise changes the visited states


def test_cloning_fits_the_demonstrations(tmp_path):
    cfg = factory.resolve_train_config(tiny_config("ppo"))
    env = factory.make_vec_env(cfg, n_envs=1, kind="dummy")
    model = factory.make_model(cfg, env)
    demos = pretrain.collect_demonstrations("overtake/Rural-v0", dict(cfg.env_config), 1000, 0.1, seed=7,
                                            progress=False)
    critic_before = [p.detach().clone() for p in model.policy.mlp_extractor.value_net.parameters()]

    @torch.no_grad()
    def mse() -> float:
        mean, _, _ = model.policy(torch.as_tensor(demos["obs"]), deterministic=True)
        return float(((torch.clamp(mean, -1, 1) - torch.as_tensor(demos["actions"])) ** 2).mean())

    before = mse()
    losses = pretrain.clone(model, demos["obs"], demos["actions"], epochs=20, batch_size=64,
                            learning_rate=3e-3, progress=False)
    assert losses[-1] < losses[0]
    assert mse() < 0.5 * before
    for before, after in zip(critic_before, model.policy.mlp_extractor.value_net.parameters(), strict=True):
        assert np.array_equal(before.numpy(), after.detach().numpy())  # only the actor is fitted


def test_train_with_pretraining_records_it_and_freezes_the_actor_during_warmup(tmp_path):
    data = tiny_config("ppo", steps=128, eval_freq=0,
                       pretrain={"demo_steps": 400, "epochs": 3, "value_warmup": 64})
    run = train.train(data, source="<test>", out=tmp_path, run_name="bc")
    metrics = json.loads((run / "metrics.json").read_text())
    info = metrics["pretrain"]
    assert info["demo_steps"] == 400 and info["clone_loss_last"] < info["clone_loss_first"]
    assert 0.0 <= info["eval_after_cloning"]["success"] <= 1.0
    assert metrics["num_timesteps"] >= 128
    assert (run / "cloned_model.zip").is_file() and not info["demo_cached"]
    again = json.loads((train.train(data, source="<test>", out=tmp_path, run_name="bc2") / "metrics.json")
                       .read_text())["pretrain"]
    assert again["demo_cached"] and again["demo_cache"] == info["demo_cache"]
    assert again["clone_loss_last"] == info["clone_loss_last"]  # same demonstrations, same cloning


def test_demonstration_cache_key_ignores_the_reward_only():
    key = pretrain.demo_key("overtake/Rural-v0", {}, 100, 0.1, 0)
    assert pretrain.demo_key("overtake/Rural-v0", {"reward": {"K_overtake": 7.0}}, 100, 0.1, 0) == key
    assert pretrain.demo_key("overtake/Rural-v0", {"traffic": {"oncoming_density": 5.0}}, 100, 0.1, 0) != key
    assert pretrain.demo_key("overtake/Rural-v0", {}, 100, 0.2, 0) != key
    assert pretrain.demo_key("overtake/Rural-v0", {}, 101, 0.1, 0) != key


def test_warmup_callback_freezes_then_releases_the_actor():
    cfg = factory.resolve_train_config(tiny_config("ppo"))
    model = factory.make_model(cfg, factory.make_vec_env(cfg, n_envs=1, kind="dummy"))
    actor = [p.detach().clone() for p in pretrain.actor_parameters(model)]
    critic = [p.detach().clone() for p in model.policy.value_net.parameters()]
    model.learn(64, callback=pretrain.ActorWarmup(model, 10_000))
    assert all(np.array_equal(a.numpy(), b.detach().numpy())
               for a, b in zip(actor, pretrain.actor_parameters(model), strict=True))
    assert not all(np.array_equal(a.numpy(), b.detach().numpy())
                   for a, b in zip(critic, model.policy.value_net.parameters(), strict=True))
    assert all(p.requires_grad for p in pretrain.actor_parameters(model))  # released at the end


@pytest.mark.parametrize(("change", "key"), [
    ({"algo": "sac", "pretrain": {"demo_steps": 100}}, "pretrain.demo_steps"),
    ({"pretrain": {"demo_steps": -1}}, "pretrain.demo_steps"),
    ({"pretrain": {"demo_nosie": 0.1}}, "pretrain.demo_nosie"),
])
def test_bad_pretrain_config_fails_before_training(change, key):
    data = tiny_config(change.get("algo", "ppo"))
    data.update(change)
    with pytest.raises(ConfigError) as err:
        factory.resolve_train_config(data)
    assert key in str(err.value)


def test_bc_term_during_rl_pulls_the_actor_toward_the_demonstrations(tmp_path):
    """pretrain.bc_weight keeps a cloning term after every PPO update; with epochs 0 it is guidance alone
    (no initial cloning) and its loss falls as λ decays."""
    data = tiny_config("ppo", steps=512, eval_freq=0,
                       algo_kwargs={"n_steps": 128, "batch_size": 64, "n_epochs": 1},
                       pretrain={"demo_steps": 400, "epochs": 0, "value_warmup": 128, "bc_weight": 5.0,
                                 "bc_decay_steps": 1000, "bc_batches": 20})  # waits for the warm-up
    run = train.train(data, source="<test>", out=tmp_path, run_name="guided")
    rows = [line.split(",") for line in (run / "logs" / "progress.csv").read_text().splitlines()]
    head, body = rows[0], rows[1:]
    loss = [float(r[head.index("train/bc_loss")]) for r in body if r[head.index("train/bc_loss")]]
    weight = [float(r[head.index("train/bc_weight")]) for r in body if r[head.index("train/bc_weight")]]
    assert len(loss) >= 2 and loss[-1] < loss[0]
    assert weight == sorted(weight, reverse=True) and weight[0] < 5.0
    info = json.loads((run / "metrics.json").read_text())["pretrain"]
    assert math.isnan(info["clone_loss_last"])  # no initial cloning
