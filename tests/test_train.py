"""train.py and agents.factory: every algorithm trains, saves, loads and evaluates; resume; bad configs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

import train
from agents import factory
from agents.evaluate import evaluate_agent
from overtake_env.config import CONFIG_DIR, ConfigError

TINY_ENV = {"episode": {"duration": 5.0}}
TINY_ALGO = {
    "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1},
    "sac": {"learning_starts": 50, "buffer_size": 1000, "batch_size": 32},
    "td3": {"learning_starts": 50, "buffer_size": 1000, "batch_size": 32},
    "dqn": {"learning_starts": 50, "buffer_size": 1000, "batch_size": 32, "target_update_interval": 50},
}


def tiny_config(algo: str, steps: int = 256, **extra) -> dict:
    env_config = dict(TINY_ENV)
    if algo == "dqn":
        env_config["action"] = {"type": "discrete"}
    cfg = {"algo": algo, "env_id": "overtake/Rural-v0", "env_config": env_config, "total_timesteps": steps,
           "n_envs": 1, "vec_env": "dummy",
           "eval_freq": 128, "eval_episodes": 1, "checkpoint_freq": 128, "progress_bar": False,
           "policy_kwargs": {"net_arch": [16]}, "algo_kwargs": TINY_ALGO[algo]}
    if algo == "td3":
        cfg["action_noise"] = 0.1
    cfg.update(extra)
    return cfg


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3", "dqn"])
def test_each_algorithm_trains_saves_loads_and_evaluates(algo, tmp_path):
    run = train.train(tiny_config(algo), source="<test>", out=tmp_path, run_name=algo)
    for name in ("model.zip", "config.yaml", "metrics.json", "best_model.zip", "learning_curve.csv",
                 "learning_curve.png", "logs/progress.csv", "diagnostics.png"):
        assert (run / name).is_file(), name
    assert list((run / "checkpoints").glob("*.zip"))
    assert list((run / "logs").glob("events.out.tfevents.*"))  # TensorBoard
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["num_timesteps"] >= 256 and metrics["algo"] == algo
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    assert resolved["algo"] == algo and resolved["total_timesteps"] == 256 and "eval_seed" in resolved
    result = evaluate_agent(str(run / "model.zip"), episodes=2, seed=5_000_000, out=tmp_path / "eval",
                            plots=1, verbose=False)
    assert len(result["episodes"]) == 2
    assert (tmp_path / "eval" / "episodes.csv").read_text().count("\n") == 3
    assert (tmp_path / "eval" / "plots" / "episode_5000000.png").is_file()
    assert result["summary"]["duration"]["mean"] <= 5.0 + 1e-6  # the run's env config was used


def test_batched_vec_env_trains_through_the_sb3_adapter(tmp_path):
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    cfg_data = tiny_config("ppo", steps=256, n_envs=4, vec_env="batched")
    venv = factory.make_vec_env(factory.resolve_train_config(cfg_data))
    assert isinstance(venv.unwrapped, OvertakeSB3VecEnv) and venv.num_envs == 4
    venv.close()
    run = train.train(cfg_data, source="<test>", out=tmp_path, run_name="batched")
    assert json.loads((run / "metrics.json").read_text())["num_timesteps"] >= 256


def test_resume_continues_the_step_count(tmp_path):
    run = train.train(tiny_config("ppo", steps=128), source="<test>", out=tmp_path, run_name="r")
    checkpoint = run / "checkpoints" / "ppo_128_steps.zip"
    assert checkpoint.is_file()
    train.train(tiny_config("ppo", steps=256), source="<test>", out=tmp_path, resume=checkpoint)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["num_timesteps"] == 256 and metrics["trained_steps"] == 128
    assert metrics["resumed_from"] == str(checkpoint)


@pytest.mark.parametrize(("change", "key"), [
    ({"total_timestep": 10}, "total_timestep"),
    ({"algo_kwargs": {"learnig_rate": 1e-3}}, "algo_kwargs.learnig_rate"),
    ({"algo_kwargs": {"seed": 3}}, "algo_kwargs.seed"),
    ({"env_config": {"reward": {"K_overtake": "lots"}}}, "env_config.reward.K_overtake"),
    ({"env_config": {"episode": {"durashun": 3}}}, "env_config.episode.durashun"),
    ({"algo": "dqn"}, "env_config.action.type"),
    ({"n_envs": 0}, "n_envs"),
    ({"vec_env": "ray"}, "vec_env"),
    ({"policy_kwargs": {"net_arch": [16, -3]}}, "policy_kwargs.net_arch[1]"),
    ({"algo_kwargs": {"gamma": float("nan")}}, "algo_kwargs.gamma"),        # not minutes later in torch
    ({"algo_kwargs": {"clip_range": float("nan")}}, "algo_kwargs.clip_range"),  # would train to the end
    ({"algo_kwargs": {"n_epochs": -1}}, "algo_kwargs.n_epochs"),
    ({"algo_kwargs": {"learning_rate": "abc"}}, "algo_kwargs.learning_rate"),
])
def test_bad_config_fails_with_config_error_before_training(change, key, tmp_path, monkeypatch):
    def no_env(*args, **kwargs):
        raise AssertionError("an env was built before the config was validated")

    import agents.training

    monkeypatch.setattr(agents.training, "make_vec_env", no_env)
    cfg = {**tiny_config("ppo"), **change}
    with pytest.raises(ConfigError) as err:
        train.train(cfg, source="<test>", out=tmp_path)
    assert err.value.key == key, str(err.value)
    assert not list(tmp_path.iterdir())  # no run directory either


def test_unknown_sb3_kwarg_suggests_the_close_name():
    with pytest.raises(ConfigError, match="did you mean 'learning_rate'"):
        factory.resolve_train_config({**tiny_config("ppo"), "algo_kwargs": {"learnig_rate": 1e-3}})


def test_a_train_config_names_its_run_and_takes_the_rest_from_the_base(tmp_path):
    """Every key has its value in configs/train/base.yaml and nowhere in the code: an empty file is
    refused (it names no algorithm), a file anywhere that names the three run keys gets the rest from
    the packaged base, and ``extends: null`` takes nothing from it."""
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing here\n")
    with pytest.raises(ConfigError, match="missing required key") as err:
        factory.load_train_config(empty)
    assert err.value.key == "algo"
    mine = tmp_path / "mine.yaml"
    mine.write_text("algo: ppo\nenv_id: overtake/Rural-v0\ntotal_timesteps: 1000\nn_envs: 3\n")
    cfg = factory.load_train_config(mine)
    base = yaml.safe_load((CONFIG_DIR / "train" / "base.yaml").read_text())
    assert cfg.n_envs == 3 and cfg.eval_episodes == base["eval_episodes"]
    assert cfg.pretrain.demo_steps == base["pretrain"]["demo_steps"]
    alone = tmp_path / "alone.yaml"
    alone.write_text("extends: null\nalgo: ppo\nenv_id: overtake/Rural-v0\ntotal_timesteps: 1000\n")
    with pytest.raises(ConfigError, match="missing required key"):
        factory.load_train_config(alone)


def test_cli_reports_config_errors_and_shipped_configs_validate(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("algo: ppo\nenv_id: overtake/Rural-v0\ntotal_timesteps: 100\nalgo_kwargs: {n_step: 5}\n")
    assert train.main(["--config", str(bad), "--out", str(tmp_path)]) == 2
    assert "algo_kwargs.n_step" in capsys.readouterr().err
    shipped = sorted(Path(factory.__file__).resolve().parents[1].glob("configs/train/*.yaml"))
    assert {p.stem for p in shipped} >= {"ppo_rural", "ppo_rural_meta", "ppo_rural_bc", "sac_rural",
                                        "td3_rural", "dqn_rural", "ppo_highway"}
    for path in shipped:
        if path.stem == "base":  # the values of every key, not a run of its own (no algo)
            continue
        cfg = factory.load_train_config(path)
        assert cfg.total_timesteps >= 1
    assert factory.load_train_config("ppo_rural_meta").total_timesteps <= 1_000_000  # make run: minutes


def test_documented_experiment_arms_resolve_to_their_base_config_and_their_change():
    """The arms of docs/learning.md (docs/learning/arms/*.yaml) each extend KH (ppo_rural_kh) and still load;
    SS differs from it in the start speeds of levels 10-15 alone, KHT in the near-miss cost there, SR
    in the starts through a pass there, GS in the lane features' gap scale alone, RB9 in the recycling
    distance of level 9, and GL, NS512, LR1, NET and KO10 in the one setting each names; NH is NET with
    the headway cost doubled (NH is ppo_rural itself, so these checks hold the default config to it),
    NSR is SR with NET's networks, and NH512 and NHE10 change one setting of NH."""
    root = Path(factory.__file__).resolve().parents[1]
    arms = sorted((root / "docs" / "learning" / "arms").glob("*.yaml"))
    assert {p.stem for p in arms} >= {"kht", "ss", "kts", "sk", "l60", "khl", "khg", "gs", "sr", "gl", "rb9",
                                      "net", "ko10", "ns512", "lr1", "nh", "nsr", "nh512", "nhe10"}
    base = factory.train_config_to_dict(factory.load_train_config("ppo_rural_kh"))
    for path in arms:
        assert factory.load_train_config(path).total_timesteps == base["total_timesteps"]
    levels = factory.train_config_to_dict(factory.load_train_config(root / "docs/learning/arms/ss.yaml"))[
        "curriculum"]["levels"]
    for i, (arm, ref) in enumerate(zip(levels, base["curriculum"]["levels"], strict=True)):
        expected = dict(ref, **({"episode.initial_speed": [12.0, 24.0]} if 10 <= i <= 15 else {}))
        assert arm == expected, i
    kht = factory.train_config_to_dict(factory.load_train_config(root / "docs/learning/arms/kht.yaml"))
    assert [lv.get("reward.K_ttc", 0.0) for lv in kht["curriculum"]["levels"]] == [0.0] * 10 + [1.0] * 7

    def arm(name: str) -> dict:
        path = root / "docs" / "learning" / "arms" / f"{name}.yaml"
        return factory.train_config_to_dict(factory.load_train_config(path))

    sr = arm("sr")
    through_a_pass = {"episode.start_in_passing_lane": 0.25, "episode.start_pass_progress": [0.9, 0.95]}
    assert sr["curriculum"]["levels"] == [dict(ref, **(through_a_pass if 10 <= i <= 15 else {}))
                                          for i, ref in enumerate(base["curriculum"]["levels"])]
    assert dict(sr, curriculum=dict(sr["curriculum"], levels=base["curriculum"]["levels"])) == base
    gs = arm("gs")
    assert gs["env_config"]["observation"] == dict(base["env_config"].get("observation", {}), gap_scale=120.0)
    gs["env_config"]["observation"] = base["env_config"].get("observation", {})
    assert gs == base
    rb9 = arm("rb9")
    nearer = {"traffic.oncoming_density": 1.8, "traffic.range_behind": 100.0}
    assert rb9["curriculum"]["levels"] == [dict(ref, **(nearer if i == 9 else {}))
                                           for i, ref in enumerate(base["curriculum"]["levels"])]
    for name, key, change in [("gl", "algo_kwargs", {"gae_lambda": 0.98}),
                              ("ns512", "algo_kwargs", {"n_steps": 512, "batch_size": 2048}),
                              ("lr1", "algo_kwargs", {"learning_rate": 1e-4}),
                              ("net", "policy_kwargs", {"net_arch": [256, 256]})]:
        cfg = arm(name)
        assert cfg[key] == dict(base[key], **change), name
        assert dict(cfg, **{key: base[key]}) == base, name
    ko10 = arm("ko10")
    assert ko10["env_config"]["reward"] == dict(base["env_config"]["reward"], K_overtake=10.0)
    ko10["env_config"]["reward"] = base["env_config"]["reward"]
    assert ko10 == base
    net = arm("net")
    nh = arm("nh")  # NET with the headway cost doubled wherever KH has it
    doubled = {"reward.K_headway": 1.0}
    assert nh["curriculum"]["levels"] == [dict(ref, **(doubled if "reward.K_headway" in ref else {}))
                                          for ref in base["curriculum"]["levels"]]
    assert sum("reward.K_headway" in ref for ref in base["curriculum"]["levels"]) == 7
    assert dict(nh, curriculum=net["curriculum"]) == net
    nsr = arm("nsr")  # SR with NET's networks
    assert nsr == dict(sr, policy_kwargs=net["policy_kwargs"])
    for name, key, change in [("nh512", "policy_kwargs", {"net_arch": [512, 512]}),
                              ("nhe10", "algo_kwargs", {"n_epochs": 10})]:
        cfg = arm(name)  # NH with one setting changed
        assert cfg[key] == dict(nh[key], **change), name
        assert dict(cfg, **{key: nh[key]}) == nh, name


def test_batched_vec_env_trains_when_available(tmp_path):
    if not factory._batched_available():
        pytest.skip("no batched env yet")
    run = train.train(tiny_config("ppo", steps=128, n_envs=2, vec_env="batched"), source="<test>",
                      out=tmp_path, run_name="b")
    assert json.loads((run / "metrics.json").read_text())["num_timesteps"] >= 128


def test_curriculum_advances_through_its_levels_and_validation_uses_the_full_task(tmp_path):
    """Levels advance once the training success rate reaches advance_at (0 here: at every rollout end);
    the run records them; the validation ran on the full task (its config has no level override)."""
    cfg = tiny_config("ppo", steps=512, n_envs=2, vec_env="batched", eval_freq=256,
                      curriculum={"levels": [{"traffic.oncoming_density": 0.0}, {"episode.duration": 4.0},
                                             {}], "advance_at": 0.0, "window": 1, "min_steps": 0})
    run = train.train(cfg, source="<test>", out=tmp_path, run_name="cur")
    metrics = json.loads((run / "metrics.json").read_text())
    assert [level for _, level in metrics["curriculum"]] == [0, 1, 2]
    progress = (run / "logs" / "progress.csv").read_text().splitlines()
    assert "curriculum/level" in progress[0]


@pytest.mark.parametrize("max_failures", [0.0, 1.0])
def test_curriculum_waits_for_few_enough_failures(tmp_path, max_failures):
    """A level whose episodes all end in a head-on collision (starting in a dense oncoming lane) is
    left at once when only success counts (advance_at 0) and never with max_failures 0."""
    crash = {"episode.start_in_passing_lane": 1.0, "traffic.oncoming_density": 40.0}
    cfg = tiny_config("ppo", steps=384, n_envs=2, vec_env="batched", eval_freq=0,
                      env_config={**TINY_ENV, "episode": {"duration": 3.0}},
                      curriculum={"levels": [crash, {}], "advance_at": 0.0, "max_failures": max_failures,
                                  "window": 2, "min_steps": 0})
    run = train.train(cfg, source="<test>", out=tmp_path, run_name="col")
    rows = list(csv.DictReader((run / "logs" / "progress.csv").open()))
    assert float(rows[0]["curriculum/failures"]) == 1.0  # every episode of the level collided
    levels = [level for _, level in json.loads((run / "metrics.json").read_text())["curriculum"]]
    assert levels == ([0] if max_failures == 0.0 else [0, 1])


def test_curriculum_moves_back_a_level_when_success_falls_below_demote_below(tmp_path):
    """Level 1 crashes every episode (0 % success): with demote_below the run goes back to level 0
    (where advance_at 0 sends it forward again at once); without it, it stays."""
    crash = {"episode.start_in_passing_lane": 1.0, "traffic.oncoming_density": 40.0}
    for demote_below, expected in [(0.5, [0, 1, 0, 1]), (0.0, [0, 1])]:
        cfg = tiny_config("ppo", steps=640, n_envs=2, vec_env="batched", eval_freq=0,
                          env_config={**TINY_ENV, "episode": {"duration": 3.0}},
                          curriculum={"levels": [{}, crash], "advance_at": 0.0, "max_failures": 1.0,
                                      "window": 2, "min_steps": 0, "demote_below": demote_below})
        run = train.train(cfg, source="<test>", out=tmp_path, run_name=f"demote{demote_below}")
        levels = [level for _, level in json.loads((run / "metrics.json").read_text())["curriculum"]]
        assert levels[:4] == expected


def test_restart_after_goes_back_to_the_level_start_with_a_fresh_stream(tmp_path, capsys):
    """A level that never passes (every episode crashes, max_failures 0) with restart_after 256 (two
    rollouts of 2 x 64 steps): before the third rollout the policy weights and the optimiser state are
    those of the level's start, the observation and return statistics too (plus the one reset after
    it), and so again at the second restart (the snapshot was not trained on in between); the episodes
    come from a fresh seed, used by the reset of the restart, and torch draws from another fresh seed;
    the run records both restarts."""
    import copy

    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.factory import make_model, make_vec_env, resolve_train_config

    crash = {"episode.start_in_passing_lane": 1.0, "traffic.oncoming_density": 40.0}
    cfg = resolve_train_config(tiny_config(
        "ppo", steps=640, n_envs=2, vec_env="batched", eval_freq=0,
        env_config={**TINY_ENV, "episode": {"duration": 3.0}},
        curriculum={"levels": [crash, {}], "advance_at": 0.0, "max_failures": 0.0, "window": 2,
                    "min_steps": 0, "restart_after": 256}), None, source="<test>")
    venv = make_vec_env(cfg)
    adapter = venv.venv
    env = VecNormalize(venv, norm_obs=True, norm_reward=True)
    model = make_model(cfg, env)
    seen: list[dict] = []

    class Record(BaseCallback):
        def _on_rollout_start(self) -> None:
            seen.append({"t": self.num_timesteps, "policy": copy.deepcopy(self.model.policy.state_dict()),
                         "adam": copy.deepcopy(self.model.policy.optimizer.state_dict()["state"]),
                         "count": float(env.obs_rms.count), "ret": float(env.ret_rms.count),
                         "unused_seeds": list(adapter._seeds), "torch": torch.initial_seed()})

        def _on_step(self) -> bool:
            return True

    from agents.training import curriculum_callback

    cur = curriculum_callback(cfg, adapter, tmp_path)
    streams: list[int | None] = []
    reseed = adapter.seed
    adapter.seed = lambda seed=None: (streams.append(seed), reseed(seed))[1]  # type: ignore[method-assign]
    model.learn(768, callback=CallbackList([cur, Record()]))  # the restart at 512 has 256 steps left
    assert [r["t"] for r in seen] == [0, 128, 256, 384, 512, 640]
    first, before, restarted, again = seen[0], seen[2 - 1], seen[2], seen[4]
    for key, value in first["policy"].items():
        assert torch.equal(restarted["policy"][key], value), key  # back to the level's start
        assert torch.equal(again["policy"][key], value), key  # and again: the snapshot stayed as it was
        assert not torch.equal(before["policy"][key], value) or "log_std" in key  # it had trained
    assert not torch.equal(seen[3]["policy"]["action_net.weight"], first["policy"]["action_net.weight"])
    assert not first["adam"] and not restarted["adam"]  # Adam had not stepped at the level's start
    assert restarted["count"] == again["count"] == first["count"] + 2  # the snapshot's + one reset of 2 envs
    assert restarted["ret"] == again["ret"] == first["ret"] < seen[3]["ret"]  # returns: the snapshot's
    assert restarted["unused_seeds"] == [None, None]  # the fresh seeds were used by the restart's reset
    assert restarted["torch"] == streams[0] and again["torch"] == streams[1]  # torch drew from them too
    assert cur.restarts == 2 and len(streams) == 2  # at 256 and again at 512, each with its own seed
    assert len(set(streams)) == 2 and all(isinstance(x, int) and x != cfg.seed for x in streams)
    assert [level for _, level in cur.history] == [0, 0, 0]
    assert json.loads((tmp_path / "curriculum.json").read_text())["history"] == [[0, 0], [256, 0], [512, 0]]
    log = [line for line in capsys.readouterr().out.splitlines() if "restarted" in line]
    assert [line.split(" steps from the state of step ")[1].split()[0] for line in log] == ["0", "0"]  # both
    env.close()


@pytest.mark.parametrize(("budget", "history"), [(768, [[0, 0], [256, 0], [512, 0]]),
                                                  (640, [[0, 0], [256, 0]])])
def test_no_restart_once_less_than_restart_after_steps_of_the_budget_are_left(tmp_path, budget, history):
    """A level that never passes, restart_after 256: a restart is due at 256 and at 512. With a budget
    of 768 both happen; with 640 the second would leave 128 steps for its fresh try and does not."""
    crash = {"episode.start_in_passing_lane": 1.0, "traffic.oncoming_density": 40.0}
    cfg = tiny_config("ppo", steps=budget, n_envs=2, vec_env="batched", eval_freq=0,
                      env_config={**TINY_ENV, "episode": {"duration": 3.0}},
                      curriculum={"levels": [crash, {}], "advance_at": 0.0, "max_failures": 0.0,
                                  "window": 2, "min_steps": 0, "restart_after": 256})
    run = train.train(cfg, source="<test>", out=tmp_path, run_name=f"budget{budget}")
    assert json.loads((run / "metrics.json").read_text())["curriculum"] == history


def test_a_level_that_passes_moves_on_instead_of_restarting_and_the_last_level_never_restarts(tmp_path):
    """restart_after 128 with levels that pass at every rollout end (advance_at 0): moving on wins over
    a restart that is due at the same step, and the last level, reached at 256, stays without restarts."""
    cfg = tiny_config("ppo", steps=768, n_envs=2, vec_env="batched", eval_freq=0,
                      curriculum={"levels": [{"traffic.oncoming_density": 0.0}, {"episode.duration": 4.0},
                                             {}],
                                  "advance_at": 0.0, "window": 1, "min_steps": 0, "restart_after": 128})
    run = train.train(cfg, source="<test>", out=tmp_path, run_name="moves")
    history = json.loads((run / "metrics.json").read_text())["curriculum"]
    assert history == [[0, 0], [128, 1], [256, 2]]


#: three levels that pass at every rollout end: 128 steps each at 2 envs x 64, the last from 256
PASSING_LEVELS = {"levels": [{"traffic.oncoming_density": 0.0}, {"episode.duration": 4.0}, {}],
                  "advance_at": 0.0, "window": 1, "min_steps": 0}


def passing_levels_config(schedule: str) -> dict:
    """A 768-step PPO run (learning rate 1e-3) over :data:`PASSING_LEVELS` with ``lr_schedule``."""
    cfg = tiny_config("ppo", steps=768, n_envs=2, vec_env="batched", eval_freq=0, lr_schedule=schedule,
                      curriculum=PASSING_LEVELS)
    cfg["algo_kwargs"] = {**cfg["algo_kwargs"], "learning_rate": 1e-3}
    return cfg


@pytest.mark.parametrize(("schedule", "rates"), [("last_level_linear", [1.0, 1.0, 0.75, 0.5, 0.25]),
                                                  ("linear", [5 / 6, 4 / 6, 3 / 6, 2 / 6, 1 / 6])])
def test_last_level_linear_holds_the_rate_until_the_last_level_and_then_decays_to_zero(tmp_path, schedule,
                                                                                        rates):
    """Levels that pass at every rollout end: the last level begins at 256 of 768 steps. With
    last_level_linear the updates at 128 and 256 train at the full rate and the later ones at the
    remaining share of the steps left from 256 (384: 3/4, 512: 1/2, 640: 1/4); linear decays from the
    start. SB3 logs an update's rate in the next row of progress.csv."""
    cfg = passing_levels_config(schedule)
    run = train.train(cfg, source="<test>", out=tmp_path, run_name=schedule)
    assert json.loads((run / "metrics.json").read_text())["curriculum"] == [[0, 0], [128, 1], [256, 2]]
    with open(run / "logs" / "progress.csv") as f:
        logged = [float(r["train/learning_rate"]) for r in csv.DictReader(f) if r["train/learning_rate"]]
    assert logged == pytest.approx([1e-3 * r for r in rates])


def test_last_level_linear_resumed_on_the_last_level_decays_from_that_level_s_start(tmp_path):
    """The run of the test above, stopped at 512 (on the last level since 256) and resumed from that
    checkpoint to 768, takes up the decay from 256: its update at 640 trains at 1/4 of the rate
    (from the resume it would be 1/2, without the curriculum's history the full rate)."""
    from agents.factory import LastLevelSchedule

    cfg = passing_levels_config("last_level_linear")
    run = train.train({**cfg, "total_timesteps": 512}, source="<test>", out=tmp_path, run_name="r")
    train.train(cfg, source="<test>", out=tmp_path, resume=run / "checkpoints" / "ppo_512_steps.zip")
    with open(run / "logs" / "progress.csv") as f:
        rows = [row for row in csv.DictReader(f) if row["train/learning_rate"]]
    assert [int(r["time/total_timesteps"]) for r in rows][-1] == 768
    assert float(rows[-1]["train/learning_rate"]) == pytest.approx(0.25e-3)
    assert LastLevelSchedule(1e-3)(0.1) == 1e-3  # before the last level: constant


def test_restart_after_is_refused_where_it_cannot_work():
    """restart_after at most min_steps would restart every level before it could pass; SAC has no
    policy optimiser to restore."""
    from agents.factory import resolve_train_config

    base = {"levels": [{"traffic.oncoming_density": 0.0}, {}], "min_steps": 1000}
    for cfg, expected in [
        (tiny_config("ppo", n_envs=2, vec_env="batched", curriculum={**base, "restart_after": 1000}),
         "more than curriculum.min_steps"),
        (tiny_config("sac", n_envs=2, vec_env="batched", curriculum={**base, "restart_after": 5000}),
         "0 for sac")]:
        with pytest.raises(ConfigError, match=r"curriculum\.restart_after") as err:
            resolve_train_config(cfg, None, source="<test>")
        assert expected in str(err.value)


def test_observation_statistics_are_saved_and_applied_by_evaluate(tmp_path):
    from agents.base import normalization_file
    from agents.learned import SB3Agent

    cfg = tiny_config("ppo", steps=256, n_envs=2, vec_env="batched", normalize_observation=True,
                      normalize_reward=True, normalize_epsilon=0.01)
    run = train.train(cfg, source="<test>", out=tmp_path, run_name="norm")
    stats = normalization_file(run / "model.zip")
    assert stats == run / "obs_normalization.npz" and (run / "vecnormalize.pkl").is_file()
    agent = SB3Agent.load(run / "model.zip")
    assert agent.normalization is not None and np.any(agent.normalization["var"] != 1.0)
    assert agent.normalization["epsilon"] == 0.01  # normalize_epsilon, saved and applied
    obs = np.zeros((3, agent.normalization["mean"].size), dtype=np.float32)
    raw, _ = agent.model.predict(obs, deterministic=True)
    seen = np.clip((obs - agent.normalization["mean"]) / np.sqrt(agent.normalization["var"] + 0.01), -10, 10)
    expected, _ = agent.model.predict(seen.astype(np.float32), deterministic=True)
    np.testing.assert_array_equal(agent.act(obs), expected)
    assert not np.array_equal(raw, expected)  # the statistics change what the policy sees


def level_cfg_traffic(level: dict) -> dict:
    """The ``traffic:`` section of an env config from a curriculum level's ``traffic.*`` overrides."""
    return {key.split(".", 1)[1]: value for key, value in level.items() if key.startswith("traffic.")}


def test_warmup_statistics_come_from_the_full_task_and_stay_frozen(tmp_path):
    """normalize_warmup_steps takes the observation statistics from random actions on the train config's
    own env (the oncoming lane's features vary although the curriculum level has no oncoming traffic);
    normalize_freeze_observation keeps them through training, SB3's pickle included."""
    import pickle

    level = {"traffic.oncoming_density": 0.0}
    cfg = tiny_config("ppo", steps=256, n_envs=2, vec_env="batched", normalize_observation=True,
                      normalize_reward=True, normalize_warmup_steps=300, normalize_freeze_observation=True,
                      curriculum={"levels": [level], "advance_at": 1.0, "window": 2, "min_steps": 0})
    from agents.training import warmup_observation_statistics

    warm = warmup_observation_statistics(factory.resolve_train_config(cfg, [], source="<test>"), 300)
    assert warm[2] == 2 + 2 * 150 and np.all(np.isfinite(warm[0])) and np.all(warm[1] >= 0.0)
    run = train.train(cfg, source="<test>", out=tmp_path, run_name="warm")
    with np.load(run / "obs_normalization.npz") as z:
        np.testing.assert_array_equal(z["mean"], warm[0])  # frozen: training did not move them
        np.testing.assert_array_equal(z["var"], warm[1])
    with (run / "vecnormalize.pkl").open("rb") as f:
        np.testing.assert_array_equal(pickle.load(f).obs_rms.var, warm[1])
    # the "oncoming" column of each observed vehicle varied in the warm-up; on the level it never does
    level_cfg = dict(cfg, env_config={**TINY_ENV, "traffic": level_cfg_traffic(level)})
    resolved = factory.resolve_train_config(cfg, [], source="<test>")
    at_level = warmup_observation_statistics(
        factory.resolve_train_config(level_cfg, [], source="<test>"), 300)
    k = factory.env_config_of(resolved).observation.vehicles_count
    oncoming = [8 + 6 * j + 5 for j in range(k)]
    assert warm[1][oncoming].max() > 0.01 and at_level[1][oncoming].max() == 0.0
    with pytest.raises(ConfigError, match="normalize_warmup_steps"):
        factory.resolve_train_config(dict(cfg, normalize_observation=False), [], source="<test>")


def test_stochastic_evaluation_samples_repeatably(tmp_path):
    """--stochastic: the model samples its actions, torch seeded with the first episode seed, so the same
    seed gives the same episodes, and they differ from those of the policy's mean."""
    run = train.train(tiny_config("ppo", steps=128, eval_freq=0, checkpoint_freq=0), source="<test>",
                      out=tmp_path, run_name="sto")
    kw = dict(episodes=3, seed=2_000_000, verbose=False, overrides={"episode": {"duration": 5.0}})
    a = evaluate_agent(str(run / "model.zip"), stochastic=True, **kw)
    b = evaluate_agent(str(run / "model.zip"), stochastic=True, **kw)
    mean = evaluate_agent(str(run / "model.zip"), **kw)
    speeds = [[r["mean_speed"] for r in res["episodes"]] for res in (a, b, mean)]
    assert speeds[0] == speeds[1] and speeds[0] != speeds[2]
    assert a["stochastic"] and not mean["stochastic"]


def test_resume_continues_on_the_curriculum_level_it_was_on(tmp_path, capsys):
    """A resumed run (e.g. after Ctrl-C) continues on its curriculum level, not on level 0 or on the full
    task: the levels reached are kept in curriculum.json and read back at the checkpoint's step count."""
    levels = [{"traffic.oncoming_density": 0.0}, {"traffic.oncoming_density": 1.0}, {}]
    cfg = tiny_config("ppo", steps=512, n_envs=4, vec_env="batched", checkpoint_freq=256,
                      env_config={**TINY_ENV, "episode": {"duration": 3.0}},
                      curriculum={"levels": levels, "advance_at": 0.0, "window": 1, "min_steps": 0},
                      algo_kwargs={**TINY_ALGO["ppo"], "n_steps": 32, "batch_size": 32})
    run = train.train(cfg, source="<test>", out=tmp_path, run_name="c")
    history = json.loads((run / "curriculum.json").read_text())["history"]
    assert history[0] == [0, 0] and history[-1][1] == 2  # advanced to the last level
    at_256 = [lv for t, lv in history if t <= 256][-1]
    assert at_256 >= 1  # the checkpoint was taken on a level above 0
    capsys.readouterr()
    train.train({**cfg, "total_timesteps": 640}, source="<test>", out=tmp_path,
                resume=run / "checkpoints" / "ppo_256_steps.zip")
    resumed = json.loads((run / "curriculum.json").read_text())["history"]
    assert resumed[: len([h for h in history if h[0] <= 256])] == [h for h in history if h[0] <= 256]
    assert f"resumed on level {at_256}" in capsys.readouterr().out


def test_level_mix_steps_its_two_parts_as_their_own_envs_would():
    """LevelMixVecEnv's rows are bit for bit those of its two simulations stepped alone, seeded as one
    env's rows (row i from seed + i); the replayed rows are marked in their infos."""
    from agents.level_mix import LevelMixVecEnv
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    crowded = {**TINY_ENV, "traffic": {"oncoming_density": 3.0}}
    parts = lambda: (OvertakeSB3VecEnv("overtake/Rural-v0", 3, config=TINY_ENV),  # noqa: E731
                     OvertakeSB3VecEnv("overtake/Rural-v0", 2, config=crowded))
    mix = LevelMixVecEnv(*parts())
    main, replay = parts()
    mix.seed(7)
    main.seed(7)
    replay.seed(10)
    obs = mix.reset()
    np.testing.assert_array_equal(obs, np.concatenate([main.reset(), replay.reset()]))
    rng = np.random.default_rng(0)
    for _ in range(40):
        a = rng.uniform(-1, 1, (5, 2))
        mix.step_async(a)
        main.step_async(a[:3])
        replay.step_async(a[3:])
        o, r, d, infos = mix.step_wait()
        om, rm, dm, _ = main.step_wait()
        orr, rr, dr, _ = replay.step_wait()
        np.testing.assert_array_equal(o, np.concatenate([om, orr]))
        np.testing.assert_array_equal(r, np.concatenate([rm, rr]))
        np.testing.assert_array_equal(d, np.concatenate([dm, dr]))
        assert [bool(i.get("curriculum_replay")) for i in infos] == [False] * 3 + [True] * 2
    assert mix.env_steps == 5 * 40 and list(mix.replay_rows) == [3, 4]


def test_reset_rows_restarts_the_wrappers_sums_and_normalises_the_new_observations():
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from agents.level_mix import LevelMixVecEnv, reset_rows
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    mix = LevelMixVecEnv(OvertakeSB3VecEnv("overtake/Rural-v0", 2, config=TINY_ENV),
                         OvertakeSB3VecEnv("overtake/Rural-v0", 1, config=TINY_ENV))
    mix.seed(0)
    env = VecNormalize(VecMonitor(mix), gamma=0.99)
    last = env.reset()
    for _ in range(5):
        last, *_ = env.step(np.zeros((3, 2)))
    monitor = env.venv
    assert np.all(monitor.episode_lengths == 5) and np.all(env.returns != 0.0)

    class Model:  # the two fields of an SB3 algorithm that reset_rows sets
        _last_obs = last.copy()
        _last_episode_starts = np.zeros(3, dtype=bool)

    first = mix.reconfigure_replay({"traffic.oncoming_density": 0.0})
    reset_rows(env, Model, mix.replay_rows, first)
    assert list(monitor.episode_lengths) == [5, 5, 0] and monitor.episode_returns[2] == 0.0
    assert env.returns[2] == 0.0 and env.returns[0] != 0.0
    np.testing.assert_array_equal(Model._last_obs[2], env.normalize_obs(first)[0])
    np.testing.assert_array_equal(Model._last_obs[:2], last[:2])
    assert list(Model._last_episode_starts) == [False, False, True]
    assert mix.replay.config.traffic.oncoming_density == 0.0
    assert mix.main.config.traffic.oncoming_density > 0.0


def test_curriculum_replay_keeps_envs_on_an_earlier_level_and_leaves_their_episodes_out(tmp_path):
    """With replay, one env of two runs level 0 while the other reaches the crashing level 1: the
    level's failure share counts the crashing env's episodes alone, and so do the episode statistics."""
    crash = {"episode.start_in_passing_lane": 1.0, "traffic.oncoming_density": 40.0}
    cfg = tiny_config("ppo", steps=1280, n_envs=2, vec_env="batched", eval_freq=0,
                      env_config={**TINY_ENV, "episode": {"duration": 3.0}},
                      curriculum={"levels": [{}, crash], "advance_at": 0.0, "max_failures": 1.0,
                                  "window": 2, "min_steps": 0, "replay": 0.5})
    run = train.train(cfg, source="<test>", out=tmp_path, run_name="replay")
    with open(run / "logs" / "progress.csv") as f:
        rows = [r for r in csv.DictReader(f)
                if r.get("curriculum/level") == "1" and r.get("curriculum/replay_success")]
    assert rows, "no rollout on level 1 with replayed episodes"
    for r in rows:
        assert r["curriculum/replay_level"] == "0"
        assert float(r["curriculum/failures"]) == 1.0  # the replayed level-0 episodes do not crash
        if r.get("episodes/count"):
            collided = sum(float(r[f"episodes/end_{k}"] or 0) for k in ("rear_end", "head_on", "side"))
            assert collided == 1.0


def test_replay_is_refused_without_a_curriculum():
    with pytest.raises(ConfigError, match=r"curriculum\.replay"):
        factory.resolve_train_config(tiny_config("ppo", vec_env="batched", curriculum={"replay": 0.25}),
                                     [], source="<test>")
