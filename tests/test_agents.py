"""agents: the baseline, the random agent, the metrics and the evaluation CLI."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
import yaml

import overtake_env  # noqa: F401
from agents import Agent, RandomAgent
from agents.baseline import RuleBasedAgent, _Vehicle
from agents.evaluate import episode_record, main, plot_episode, run_episode, summarise, wilson
from overtake_env.config import CONFIG_DIR


def info(**kw):
    base = {"overtakes": 0, "returns_home": 0, "collision": False, "collision_kind": "none", "offroad": False,
            "lost_control": False, "time_in_oncoming": 0.0, "time_out_of_home": 0.0, "distance": 1000.0,
            "time": 50.0, "min_ttc": 100.0, "peak_lateral_accel": 1.0, "peak_jerk": 2.0, "pass_durations": []}
    base.update(kw)
    return base


def test_metrics_of_synthetic_episodes():
    records = [
        # two manoeuvres with a pass, one back home (the episode ended in the oncoming lane after the second)
        episode_record(info(overtakes=2, returns_home=1, manoeuvres=2, time_out_of_home=9.0,
                            pass_durations=[6.0, 8.0], distance=1500.0, time=60.0), 5.0, 600, seed=0),
        episode_record(info(overtakes=1, returns_home=1, manoeuvres=1, collision=True,
                            collision_kind="head-on", time_out_of_home=4.0, pass_durations=[5.0]), -8.0, 300,
                       seed=1),
        episode_record(info(time_out_of_home=3.0), 2.0, 600, seed=2),        # pulled out, aborted
        episode_record(info(offroad=True, distance=100.0, time=5.0), -10.0, 50, seed=3),  # never left home
    ]
    assert records[0]["passes_per_km"] == pytest.approx(2 / 1.5)
    assert records[0]["pass_time"] == 7.0 and records[0]["mean_speed"] == 25.0
    assert records[1]["success"] == 0.0 and records[1]["collision_head_on"] == 1.0
    assert math.isnan(records[3]["went_back"]) and math.isnan(records[3]["pass_time"])
    s = summarise(records)
    assert s["success"]["mean"] == 0.25 and s["collision"]["mean"] == 0.25 and s["offroad"]["mean"] == 0.25
    assert s["collision_head_on"]["mean"] == 0.25 and s["collision_rear_end"]["mean"] == 0.0
    # go-back rate pooled over the manoeuvres with a pass: 2 returns of 3 manoeuvres (Wilson over 3)
    assert records[0]["went_back"] == 0.5 and math.isnan(records[2]["went_back"])
    assert s["went_back"]["mean"] == pytest.approx(2 / 3) and s["went_back"]["n"] == 3
    assert s["went_back"]["interval"] == "wilson over manoeuvres"
    assert s["pass_time"]["mean"] == pytest.approx(6.0) and s["return"]["mean"] == pytest.approx(-11 / 4)
    lo, hi = s["success"]["ci95"]
    assert s["success"]["interval"] == "wilson" and 0.0 < lo < 0.25 < hi < 1.0
    lo, hi = s["return"]["ci95"]
    assert s["return"]["interval"] == "bootstrap" and lo <= -11 / 4 <= hi
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == pytest.approx(1.0)


class SteerRight(Agent):
    """Drives straight into the right road edge."""

    def act(self, obs):
        return np.array([-1.0, 0.0], dtype=np.float32)


def test_scripted_agent_into_the_road_edge_is_off_road_without_collision():
    env = gym.make("overtake/Rural-v0", config={"episode.duration": 20.0})
    records = [run_episode(env, SteerRight(env), seed)[0] for seed in (7_000_000, 7_000_001)]
    s = summarise(records)
    assert s["offroad"]["mean"] == 1.0 and s["collision"]["mean"] == 0.0 and s["success"]["mean"] == 0.0
    assert s["duration"]["mean"] < 10.0


def test_baseline_overtakes_without_collisions_in_light_oncoming_traffic():
    # In the default rural traffic (8 oncoming veh/km, 200 m sight) safe gaps are rare: see the report.
    env = gym.make("overtake/Rural-v0", config={"traffic.oncoming_density": 2.0})
    agent = RuleBasedAgent(env)
    records = [run_episode(env, agent, seed)[0] for seed in range(1_000_000, 1_000_004)]
    s = summarise(records)
    assert s["collision"]["mean"] == 0.0 and s["offroad"]["mean"] == 0.0 and s["lost_control"]["mean"] == 0.0
    assert s["success"]["mean"] >= 0.75, records
    assert s["went_back"]["mean"] == 1.0


def test_would_pull_out_answers_the_drivers_gap_check_and_leaves_its_state_alone():
    env = gym.make("overtake/Rural-v0")
    driver = RuleBasedAgent(env)
    home_d = float(driver.lane_centers[0])
    ego = {"V": 17.0, "lane": 0, "d": home_d, "heading_error": 0.0}

    def truck(gap: float) -> _Vehicle:  # a slow truck ahead in the home lane, `gap` [m] bumper to bumper
        return _Vehicle(gap + 0.5 * (12.0 + driver.ego_length), home_d, 15.0, 12.0, 0, False)

    oncoming = _Vehicle(80.0, float(driver.lane_centers[1]), -22.0, 4.5, 1, True)
    answers = {}
    for name, vehicles in {"close, clear": [truck(5.0)], "close, oncoming at 80 m": [truck(5.0), oncoming],
                           "50 m back, clear": [truck(50.0)], "no leader": [oncoming]}.items():
        driver.decode = lambda obs, vehicles=vehicles: (dict(ego), list(vehicles))  # type: ignore[method-assign]
        answers[name] = (driver.would_pull_out(np.zeros(1)), driver.gap_verdict(np.zeros(1)))
        assert driver.state == "follow"
    # close behind with a clear oncoming lane it steers out now; with an oncoming car 80 m ahead it
    # does not; 50 m back it would first close up in its lane (a flying start), so not now
    assert answers == {"close, clear": (True, "now"), "close, oncoming at 80 m": (False, "no gap"),
                       "50 m back, clear": (False, "approach"), "no leader": (False, "no")}
    assert driver.plan(dict(ego), [truck(50.0)])[0] == 0 and driver.state == "pass"  # ... yet it passes

    # asked at every decision of its own episodes, the driver then drives exactly as unasked
    asked, plain = RuleBasedAgent(env), RuleBasedAgent(env)
    obs, _ = env.reset(seed=1_000_000)
    yes = 0
    for _ in range(600):
        before = asked.state
        yes += asked.would_pull_out(obs)
        assert asked.state == before
        action = asked.act(obs)
        np.testing.assert_array_equal(action, plain.act(obs))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert yes > 0


@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
def test_baseline_and_random_agents_drive_both_action_spaces(action_type):
    env = gym.make("overtake/Rural-v0", config={"action.type": action_type, "episode.duration": 8.0})
    for agent in (RuleBasedAgent(env), RandomAgent(env, seed=1)):
        obs, _ = env.reset(seed=3)
        agent.reset()
        for _ in range(20):
            action = agent.act(obs)
            assert env.action_space.contains(np.asarray(action, dtype=env.action_space.dtype)
                                             if action_type == "continuous" else int(action))
            obs, *_ = env.step(action)
    rec, _ = run_episode(env, RuleBasedAgent(env), seed=3)
    assert rec["collision"] == 0.0 and rec["offroad"] == 0.0 and rec["duration"] == pytest.approx(8.0)


def test_trajectory_plot_is_written(tmp_path):
    env = gym.make("overtake/Rural-v0", config={"episode.duration": 5.0})
    _, traj = run_episode(env, RuleBasedAgent(env), seed=11, record=True)
    assert traj is not None and len(traj.t) == 51 and len(traj.traffic_s) == 51
    path = plot_episode(traj, tmp_path / "p.png", title="test", road=env.unwrapped.config.road)
    assert path.stat().st_size > 10_000


def test_evaluate_cli_writes_csv_summary_and_the_sim_to_sim_gap(tmp_path, capsys):
    out = tmp_path / "eval"
    code = main(["--agent", "baseline", "--agent", "random", "--episodes", "2", "--seed", "8000000",
                 "--set", "episode.duration=4", "--vehicle-model", "full", "--plots", "1", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "| baseline |" in printed and "full − dstp" in printed
    summary = json.loads((out / "baseline" / "summary.json").read_text())
    assert summary["summary"]["success"]["n"] == 2 and summary["first_seed"] == 8_000_000
    assert (out / "baseline_full" / "summary.json").is_file()
    gap = json.loads((out / "baseline_sim_to_sim_gap.json").read_text())
    assert set(gap["mean_speed"]) >= {"dstp", "full", "full_minus_dstp", "ci95"}
    assert (out / "random" / "episodes.csv").is_file() and (out / "comparison.md").is_file()
    assert main(["--agent", "nope.zip", "--out", str(out)]) == 2


def test_agent_labels_tell_the_models_of_one_run_apart():
    from agents.evaluate import agent_label

    assert agent_label("baseline") == "baseline"
    assert agent_label("runs/a/model.zip") == "a"
    assert agent_label("runs/a/cloned_model.zip") == "a/cloned_model"
    assert agent_label("runs/a/best_model.zip") == "a/best_model"
    assert agent_label("runs/a/checkpoints/ppo_1000_steps.zip") == "a/ppo_1000_steps"
    assert agent_label("model.zip") == "model"


def test_evaluate_refuses_zero_episodes_and_titles_say_how_the_episode_ended(tmp_path, capsys):
    from agents.evaluate import outcome_text

    assert main(["--agent", "baseline", "--episodes", "0", "--out", str(tmp_path)]) == 2
    assert "--episodes = 0" in capsys.readouterr().err
    off = episode_record(info(offroad=True, distance=100.0, time=5.0), -10.0, 50)
    assert outcome_text(off) == "0 pass(es), 0 return(s), left the road"
    won = episode_record(info(overtakes=1, returns_home=1, manoeuvres=1), 3.0, 600)
    assert outcome_text(won) == "1 pass(es), 1 return(s), time-out, success"
    hit = episode_record(info(collision=True, collision_kind="head-on"), -100.0, 60)
    assert outcome_text(hit).endswith("head-on collision")


def test_baseline_constants_come_from_its_yaml_and_the_env_action_block(tmp_path):
    """One tuning: the rule-based driver's IDM and pass constants are the env's (action block), its
    own are in configs/baseline/default.yaml; a file that sets a shared one is refused by name."""
    from agents.baseline import SHARED_WITH_ACTION, load_baseline_params
    from overtake_env import ConfigError

    env = gym.make("overtake/Rural-v0", config={"action": {"follow_min_gap": 5.5, "pass_overspeed": 4.0}})
    params = RuleBasedAgent(env).p
    assert params.min_gap == 5.5 and params.pass_overspeed == 4.0
    own = yaml.safe_load((CONFIG_DIR / "baseline" / "default.yaml").read_text())
    assert params.time_headway == own["time_headway"]
    assert not set(own) & set(SHARED_WITH_ACTION)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**own, "min_gap": 2.0}))
    with pytest.raises(ConfigError, match="follow_min_gap") as err:
        load_baseline_params(env.unwrapped.config.action, bad)
    assert err.value.key == "min_gap"
    env.close()


@pytest.mark.parametrize("args", [
    ["--agent", "baseline", "--episodes", "0"],
    ["--agent", "baseline", "--episodes", "-1"],
    ["--agent", "baseline", "--env", "overtake/Nope-v0", "--episodes", "1"],
    ["--agent", "{bad}", "--episodes", "1"],
])
def test_evaluate_cli_refuses_bad_input_with_a_message_not_a_traceback(args, tmp_path, capsys):
    """No episodes, an unknown env id, a model.zip that is no zip: exit 2 and one line that says
    what is wrong (not NaN summaries with exit 0, not a traceback)."""
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"not a zip file")
    argv = [a.replace("{bad}", str(bad)) for a in args] + ["--out", str(tmp_path / "eval")]
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse refuses the value
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.strip()
