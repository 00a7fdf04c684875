"""The levers that make the task learnable: progress shaping, manoeuvre actions, start states,
batched evaluation, the success definition."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import overtake_env  # noqa: F401  (registers the ids)
from agents.baseline import RuleBasedAgent
from agents.evaluate import episode_record, make_batch_policy, rollout_batched, run_episode
from overtake_env.config import ConfigError
from overtake_env.envs.controllers import FOLLOW, PASS
from overtake_env.envs.reward import is_success
from overtake_env.traffic import TRUCK


def isolate(env, **state):
    """Only traffic vehicle 0 active, with ``state`` (s relative to the ego)."""
    return isolate_sim(env.unwrapped.sim, **state)


def isolate_sim(sim, **state):
    """:func:`isolate` on the simulation itself (e.g. an SB3 vector env's ``sim``)."""
    tr = sim.traffic
    tr.active[0, :] = False
    tr.spawn_end[0, :] = 0
    tr.active[0, 0] = True
    tr.lane_change_time[0, 0] = -1.0
    tr.d_dot[0, 0] = 0.0
    for name, value in state.items():
        getattr(tr, name)[0, 0] = sim.frenet_s[0] + value if name == "s" else value
    return sim


TRUCK_AHEAD = {"s": 40.0, "d": -1.75, "lane": 0, "target_lane": 0, "speed": 15.0, "desired_speed": 15.0,
               "direction": 1, "vehicle_class": TRUCK, "length": 12.0, "width": 2.5}


def test_progress_shaping_telescopes_to_the_potential_difference():
    """With γ = 1 the progress terms of an episode sum to Φ(end) − Φ(start) (Φ(terminal) = 0), and the
    potential is continuous through a counted pass (no jump when the pass event takes over)."""
    K = 2.0
    env = gym.make("overtake/Rural-v0", config={
        "action.type": "manoeuvre", "episode.initial_speed": [20.0, 20.0], "episode.duration": 30.0,
        "reward": {"K_progress": K, "progress_gamma": 1.0, "progress_distance": 60.0}})
    env.reset(seed=3)
    sim = isolate(env, **TRUCK_AHEAD)
    sim.potential[0] = K * sim._potential()[0]  # the scene was changed after the reset
    start = sim.potential[0]
    total, steps, jumps = 0.0, 0, []
    while True:
        _, _, term, trunc, info = env.step(PASS if steps < 60 else FOLLOW)
        total += info["rewards"]["progress"]
        jumps.append(abs(info["rewards"]["progress"]))
        steps += 1
        if term or trunc:
            break
    assert trunc and not term and info["overtakes"] == 1 and info["returns_home"] == 1
    assert total == pytest.approx(sim.potential[0] - start, abs=1e-9)
    assert sim.potential[0] == pytest.approx(K * 1.0)  # one pass counted, nothing left ahead
    assert max(jumps) < 0.5 * K  # no unit jump at the pass: Φ is continuous through it
    assert info["episode_rewards"]["progress"] == pytest.approx(total)


def test_lateral_terms_of_the_potential_pay_pulling_out_and_going_back_and_still_telescope():
    """``progress_pull_out`` / ``progress_go_back``: while PASS pulls out behind the truck the shaping
    is positive step by step, while FOLLOW goes back after the pass too; the episode still sums to
    Φ(end) − Φ(start) (γ = 1), and both terms are gone once the return is counted."""
    K = 1.0
    env = gym.make("overtake/Rural-v0", config={
        "action.type": "manoeuvre", "episode.initial_speed": [20.0, 20.0], "episode.duration": 30.0,
        "reward": {"K_progress": K, "progress_gamma": 1.0, "progress_distance": 60.0,
                   "progress_pull_out": 0.5, "progress_go_back": 0.5}})
    env.reset(seed=3)
    sim = isolate(env, **TRUCK_AHEAD)
    sim.potential[0] = K * sim._potential()[0]
    start = sim.potential[0]
    total, steps, pulling_out, going_back = 0.0, 0, [], []
    while True:
        d_before, passes_before = float(sim.frenet_d[0]), int(sim.overtakes[0])
        _, _, term, trunc, info = env.step(PASS if steps < 60 else FOLLOW)
        shaping = info["rewards"]["progress"]
        total += shaping
        moved = float(sim.frenet_d[0]) - d_before
        if info["overtakes"] == passes_before and 0 <= sim.lane[0] <= 1:
            if moved > 0.05 and passes_before == 0:
                pulling_out.append(shaping)
            elif moved < -0.05 and passes_before == 1 and info["returns_home"] == 0:
                going_back.append(shaping)
        steps += 1
        if term or trunc:
            break
    assert trunc and not term and info["overtakes"] == 1 and info["returns_home"] == 1
    assert len(pulling_out) >= 3 and min(pulling_out) > 0.0, pulling_out
    assert len(going_back) >= 3 and min(going_back) > 0.0, going_back
    assert total == pytest.approx(sim.potential[0] - start, abs=1e-9)
    assert sim.potential[0] == pytest.approx(K * 1.0)  # one pass, back home: only the pass is left


def test_progress_shaping_is_off_by_default_and_costs_nothing():
    env = gym.make("overtake/Rural-v0")
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([0.0, 0.3], dtype=np.float32))
        assert info["rewards"]["progress"] == 0.0


def test_progress_shaping_gives_back_its_potential_on_termination():
    """Driving into the road edge: the episode's shaping sums to −Φ(start) (γ = 1)."""
    K = 1.5
    env = gym.make("overtake/Rural-v0", config={"reward": {"K_progress": K, "progress_gamma": 1.0}})
    env.reset(seed=5)
    sim = isolate(env, **TRUCK_AHEAD)
    sim.potential[0] = K * sim._potential()[0]
    start = sim.potential[0]
    assert start > 0.0  # the truck is within D ahead
    total = 0.0
    for _ in range(300):
        _, _, term, _, info = env.step(np.array([-1.0, 0.2], dtype=np.float32))
        total += info["rewards"]["progress"]
        if term:
            break
    assert term and info["offroad"]
    assert total == pytest.approx(-start, abs=1e-9)


def test_training_config_refuses_a_shaping_discount_other_than_the_agent_s():
    from agents.factory import resolve_train_config
    from overtake_env import ConfigError

    data = {"algo": "ppo", "env_id": "overtake/Rural-v0", "total_timesteps": 1000,
            "env_config": {"reward": {"K_progress": 1.0, "progress_gamma": 0.99}},
            "algo_kwargs": {"gamma": 0.995}}
    with pytest.raises(ConfigError, match="progress_gamma"):
        resolve_train_config(data)
    data["env_config"]["reward"]["progress_gamma"] = 0.995
    resolve_train_config(data)


# ------------------------------------------------------------------------ manoeuvre actions
def test_manoeuvre_pass_then_follow_completes_a_pass_and_goes_back():
    env = gym.make("overtake/Rural-v0", config={"action.type": "manoeuvre",
                                                "episode.initial_speed": [20.0, 20.0]})
    assert env.action_space == gym.spaces.Discrete(2)
    env.reset(seed=1)
    isolate(env, **TRUCK_AHEAD)
    lanes = []
    for step in range(200):
        _, _, term, _, info = env.step(PASS if step < 70 else FOLLOW)
        lanes.append(info["lane"])
        assert not term, info
    assert 1 in lanes[:70] and lanes[-1] == 0
    assert info["overtakes"] == 1 and info["returns_home"] == 1 and info["success"]
    assert abs(info["d"] + 1.75) < 0.2 and info["speed"] > 20.0  # back in the lane centre, at speed


def test_manoeuvre_follow_from_the_passing_lane_behind_the_truck_aborts_behind_it():
    """Pulled out, then FOLLOW while still behind the truck: the controller falls back and merges behind."""
    env = gym.make("overtake/Rural-v0", config={"action.type": "manoeuvre",
                                                "episode.initial_speed": [16.0, 16.0]})
    env.reset(seed=2)
    sim = isolate(env, **{**TRUCK_AHEAD, "s": 20.0})
    for _ in range(40):  # a flying start: closing up in the home lane first, then out
        env.step(PASS)
        if sim.frenet_d[0] > 0.5:
            break
    assert sim.frenet_d[0] > 0.5 and sim.traffic.s[0, 0] > sim.frenet_s[0]
    for _ in range(150):
        _, _, term, _, info = env.step(FOLLOW)
        assert not term, info
    assert info["lane"] == 0 and sim.traffic.s[0, 0] > sim.frenet_s[0] + 10.0  # behind it, home
    assert info["overtakes"] == 0 and not info["collision"]


def test_manoeuvre_following_keeps_a_safe_gap():
    env = gym.make("overtake/Rural-v0", config={"action.type": "manoeuvre",
                                                "episode.initial_speed": [24.0, 24.0]})
    env.reset(seed=4)
    sim = isolate(env, **{**TRUCK_AHEAD, "s": 30.0})
    gaps = []
    for _ in range(300):
        _, _, term, _, info = env.step(FOLLOW)
        gaps.append(sim.traffic.s[0, 0] - sim.frenet_s[0] - 0.5 * (12.0 + sim.params.length))
        assert not term
    assert min(gaps) > 4.0 and info["lane"] == 0
    assert abs(info["speed"] - 15.0) < 0.5  # settled behind the truck


def test_rule_based_agent_drives_the_manoeuvre_actions():
    records, _ = rollout_batched(make_batch_policy("baseline", _config("manoeuvre"), 10), "overtake/Rural-v0",
                                 {"action.type": "manoeuvre"}, range(4_000_000, 4_000_020), n_envs=10)
    assert sum(r["success"] for r in records) >= 16 and sum(r["collision"] for r in records) == 0


# ------------------------------------------------------------------------ lateral targets
def test_lateral_action_changes_lane_on_one_command_and_keeps_it():
    """|a₀| ≤ ½ keeps the lane; one a₀ > ½ starts a change into the oncoming lane that completes
    within a few seconds without losing control, however a₀ goes on (|a₀| ≤ ½); a₀ < −½ brings it
    back; out-of-range actions are clipped, and the pedal is the agent's."""
    env = gym.make("overtake/Rural-v0", config={"action.type": "lateral", "traffic_vehicles": 0,
                                                "traffic.oncoming_density": 0.0,
                                                "episode.initial_speed": [22.0, 22.0]})
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    rng = np.random.default_rng(0)
    for _ in range(50):  # 5 s at 10 Hz of |a0| <= 1/2
        _, _, term, _, info = env.step(np.array([rng.uniform(-0.5, 0.5), 0.3], np.float32))
        assert not term
    assert abs(info["d"] + 1.75) < 0.1 and info["lane"] == 0
    assert sim.commands[0, 1] == pytest.approx(0.3)
    env.step(np.array([5.0, 0.3], np.float32))  # one command (clipped to 1)
    steps = 1
    while abs(info["d"] - 1.75) >= 0.1 and steps < 40:
        _, _, term, _, info = env.step(np.array([rng.uniform(-0.5, 0.5), 0.3], np.float32))
        steps += 1
        assert not term, info
    assert steps < 35 and info["lane"] == 1 and not info["lost_control"]
    for _ in range(30):  # the target stays
        _, _, term, _, info = env.step(np.array([0.4, 0.3], np.float32))
    assert abs(info["d"] - 1.75) < 0.1 and not term
    env.step(np.array([-1.0, 0.3], np.float32))
    for _ in range(40):
        _, _, term, _, info = env.step(np.array([0.0, 0.3], np.float32))
    assert abs(info["d"] + 1.75) < 0.1 and info["lane"] == 0 and not term


def test_rule_based_agent_drives_the_lateral_actions():
    records, _ = rollout_batched(make_batch_policy("baseline", _config("lateral"), 10), "overtake/Rural-v0",
                                 {"action.type": "lateral"}, range(4_000_000, 4_000_020), n_envs=10)
    assert sum(r["success"] for r in records) >= 16 and sum(r["collision"] for r in records) == 0


@pytest.mark.parametrize("action_type", ["continuous", "lateral"])
def test_a_car_braked_to_standstill_does_not_lose_control(action_type):
    """At standstill the sideslip atan2(v, u) of two vanishing velocities is any angle: β is taken over
    at least SIDESLIP_MIN_SPEED, so a stopped car (steering wobbling) ends neither lost nor with a
    non-finite observation."""
    env = gym.make("overtake/Rural-v0", config={"action.type": action_type, "traffic_vehicles": 0,
                                                "traffic.oncoming_density": 0.0,
                                                "episode.initial_speed": [8.0, 8.0]})
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    speeds = []
    for _ in range(200):
        a = np.array([rng.uniform(-1.0, 1.0) if action_type == "continuous" else rng.uniform(-0.3, 0.3),
                      -0.3], np.float32)
        obs, reward, term, _, info = env.step(a)
        speeds.append(info["speed"])
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert not info["lost_control"], info
    assert min(speeds[-50:]) < 0.05 and not term  # stopped, still running


def _config(action_type: str):
    from overtake_env.envs.config import load_env_config

    return load_env_config("rural", {"action.type": action_type})


# ------------------------------------------------------------------------ start states
def test_start_in_the_passing_lane_puts_the_passes_of_the_vehicles_ahead_under_way():
    env = gym.make("overtake/Rural-v0", config={"action.type": "manoeuvre", "traffic.oncoming_density": 0.0,
                                                "episode.start_in_passing_lane": 1.0})
    _, info = env.reset(seed=7)
    sim = env.unwrapped.sim
    assert info["lane"] == 1 and abs(info["d"] - 1.75) < 1e-9
    ahead = (sim.traffic.s[0] > sim.frenet_s[0]) & sim.traffic.active[0] & (
        sim.traffic.s[0] - sim.frenet_s[0] < 120.0)
    assert ahead.any() and np.all(sim.passing[0][ahead])
    passes = 0
    while True:
        _, _, term, trunc, info = env.step(PASS if info["overtakes"] == 0 else FOLLOW)
        if term or trunc:
            break
    assert info["overtakes"] >= 1 and info["returns_home"] >= 1 and not term
    passes += info["overtakes"]
    # the default start draws nothing more: the same episode as before the option existed
    a, b = gym.make("overtake/Rural-v0"), gym.make("overtake/Rural-v0", config={
        "episode.start_in_passing_lane": 0.0})
    np.testing.assert_array_equal(a.reset(seed=3)[0], b.reset(seed=3)[0])


@pytest.mark.parametrize("vector", [False, True])
def test_start_pass_progress_places_the_ego_that_far_through_the_pass(vector):
    """p of ``episode.start_pass_progress``: the centre distance to the nearest vehicle ahead in the
    home lane is (1 − p) Δs₀ + p Δs₁ (Δs₀ the usual start, Δs₁ a completed pass); the pass is under
    way and completes while the ego drives on; in both the single and the batched env."""
    base = {"traffic.oncoming_density": 0.0, "episode.start_in_passing_lane": 1.0,
            "episode.initial_speed": [28.0, 28.0]}

    def start(p, seed=5):
        cfg = {**base, "episode.start_pass_progress": [p, p]}
        if vector:
            env = gym.make_vec("overtake/Rural-v0", num_envs=2, config=cfg)
            env.reset(seed=[seed, seed + 1])
        else:
            env = gym.make("overtake/Rural-v0", config=cfg)
            env.reset(seed=seed)
        sim = env.unwrapped.sim
        tr = sim.traffic
        ahead = tr.active[0] & (np.abs(tr.d[0] + 1.75) < 1e-6)
        return env, sim, tr.s[0] - sim.frenet_s[0], ahead

    _, sim0, ds_start, ahead = start(1e-12)  # the same draws as any p, the usual placement
    j = int(np.flatnonzero(ahead & (ds_start > 0))[np.argmin(ds_start[ahead & (ds_start > 0)])])
    done_ds = -0.5 * (sim0.traffic.length[0, j] + sim0.params.length) - sim0.cfg.reward.overtake_margin
    for p in (0.3, 0.9):
        env, sim, ds, _ = start(p)
        np.testing.assert_allclose(ds[j], (1 - p) * ds_start[j] + p * done_ds, atol=1e-6)
        assert abs(sim.frenet_d[0] - 1.75) < 1e-6 and sim.passing[0, j]
    # p = 0.9: the pass completes within a second of driving on at 28 m/s, in the passing lane
    for _ in range(10):
        out = env.step(np.array([[0.0, 0.3]] * 2) if vector else np.array([0.0, 0.3]))
    overtakes = out[4]["overtakes"][0] if vector else out[4]["overtakes"]
    assert overtakes >= 1
    with pytest.raises(ConfigError, match="start_pass_progress"):
        gym.make("overtake/Rural-v0", config={"episode.start_pass_progress": [0.5, 0.2]})


def test_start_pass_progress_is_the_same_in_the_batched_env_and_never_lands_on_a_vehicle():
    """Sub-env i of the batched env starts where the single env with seed i starts, also after a
    partial reset; on the highway, whose passing lane has traffic of its own, no moved start overlaps
    a vehicle (those starts are kept where they were)."""
    cfg = {"episode.start_in_passing_lane": 1.0, "episode.start_pass_progress": [0.2, 0.9],
           "traffic.oncoming_density": 0.0}
    vec = gym.make_vec("overtake/Rural-v0", num_envs=3, config=cfg)
    vec.reset(seed=[11, 12, 13])
    vec.unwrapped.sim.reset(np.array([False, True, False]), seeds=[40])
    for e, seed in enumerate((11, 40, 13)):
        single = gym.make("overtake/Rural-v0", config=cfg)
        single.reset(seed=seed)
        assert single.unwrapped.sim.frenet_s[0] == vec.unwrapped.sim.frenet_s[e]
        np.testing.assert_array_equal(single.unwrapped.sim.x[0], vec.unwrapped.sim.x[e])
    hw = gym.make_vec("overtake/Highway-v0", num_envs=50, config={
        "episode.start_in_passing_lane": 1.0, "episode.start_pass_progress": [0.9, 0.9]})
    hw.reset(seed=list(range(50)))
    sim = hw.unwrapped.sim
    tr = sim.traffic
    same_lane = tr.active & (np.abs(tr.d - sim.frenet_d[:, None]) < 0.5 * sim.road.lane_width)
    gap = np.abs(tr.s - sim.frenet_s[:, None]) - 0.5 * (tr.length + sim.params.length)
    assert not np.any(same_lane & (gap < 0.0))


# ------------------------------------------------------------------------ evaluation
@pytest.mark.parametrize("action_type", ["continuous", "manoeuvre"])
def test_batched_evaluation_equals_single_env_episodes(action_type):
    seeds = list(range(6_000_000, 6_000_005))
    env = gym.make("overtake/Rural-v0", config={"action.type": action_type, "episode.duration": 20.0})
    single = [run_episode(env, RuleBasedAgent(env), s)[0] for s in seeds]
    batched, _ = rollout_batched(make_batch_policy("baseline", env.unwrapped.config, 2), "overtake/Rural-v0",
                                 {"action.type": action_type, "episode.duration": 20.0}, seeds, n_envs=2)
    for a, b in zip(single, batched, strict=True):
        assert a.keys() == b.keys()
        for k in a:
            assert a[k] == b[k] or (np.isnan(a[k]) and np.isnan(b[k])), (k, a[k], b[k])


def test_success_needs_a_pass_a_return_and_a_clean_end():
    base = {"overtakes": 1, "returns_home": 1, "collision": False, "offroad": False, "lost_control": False}
    assert is_success(base)
    assert not is_success({**base, "returns_home": 0})  # passed, stayed out
    assert not is_success({**base, "offroad": True})  # passed, went back, then left the road
    assert not is_success({**base, "lost_control": True})
    assert not is_success({**base, "collision": True})
    rec = episode_record({**base, "offroad": True, "manoeuvres": 1, "distance": 900.0, "time": 40.0},
                         1.0, 400)
    assert rec["success"] == 0.0 and rec["went_back"] == 1.0


def test_reconfigure_applies_each_level_over_the_base_config_not_over_the_last_level():
    """A curriculum's levels do not accumulate: {} after {oncoming_density: 0} is the full task again."""
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    venv = OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=2, config={"reward.K_overtake": 2.0}, seed=0)
    full = venv.config.traffic.oncoming_density
    venv.reconfigure({"traffic.oncoming_density": 0.0, "episode.start_in_passing_lane": 0.5})
    assert venv.config.traffic.oncoming_density == 0.0 and venv.config.episode.start_in_passing_lane == 0.5
    venv.reconfigure({"traffic.oncoming_density": 1.5})
    assert venv.config.traffic.oncoming_density == 1.5 and venv.config.episode.start_in_passing_lane == 0.0
    venv.reconfigure({})
    assert venv.config.traffic.oncoming_density == full and venv.config.reward.K_overtake == 2.0
    venv.reset()


def test_a_level_s_reward_weight_is_paid_on_that_level_only():
    """A reward key in a curriculum level (``ppo_rural_reverse``: ``reward.K_headway`` 0.5 on the
    full task only) reaches the reward: following a truck 10 m ahead at 20 m/s (h = 0.5 s, half
    the 1 s threshold) costs K_headway x 0.5 x dt on that level, nothing on a level without it."""
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    venv = OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=1, seed=0,
                             config={"traffic.oncoming_density": 0.0, "episode.initial_speed": [20.0, 20.0]})
    paid = {}
    for level in ({"reward.K_headway": 0.5}, {}):
        venv.reconfigure(level)
        venv.reset()
        front_gap = 0.5 * (venv.sim.ego.length[0] + 12.0) + 10.0  # centre distance of a 10 m bumper gap
        isolate_sim(venv.sim, **{**TRUCK_AHEAD, "s": front_gap, "speed": 20.0, "desired_speed": 20.0})
        hold = np.zeros((1, 2), dtype=np.float32)
        _, _, _, infos = venv.step(hold)
        paid[level.get("reward.K_headway", 0.0)] = infos[0]["rewards"]["headway"]
    dt = 1.0 / venv.config.simulation.policy_frequency
    assert paid[0.5] == pytest.approx(-0.5 * 0.5 * dt, rel=0.05)  # h measured as the step ends
    assert paid[0.0] == 0.0
    venv.close()


def test_a_level_sets_the_episode_duration_and_its_time_out_is_bootstrapped():
    """``episode.duration`` in a curriculum level (``ppo_rural_reverse``: 20 and 30 s before the 60 s
    full task): the episodes of that level end by time-out after duration x policy_frequency steps,
    flagged ``TimeLimit.truncated`` with the ``terminal_observation`` SB3 bootstraps from; ``{}``
    goes back to the full task's duration."""
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    venv = OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=2, seed=0,
                             config={"traffic.oncoming_density": 0.0, "traffic.density": 0.0})
    venv.reconfigure({"episode.duration": 1.5})
    venv.reset()
    hold = np.zeros((2, 2), dtype=np.float32)
    hold[:, 1] = 0.2  # keep driving in lane: nothing ends the episode but the clock
    for step in range(1, 16):
        _, _, done, infos = venv.step(hold)
        if step < 15:
            assert not done.any(), step
    assert done.all()
    assert all(info["TimeLimit.truncated"] for info in infos)
    assert all(info["terminal_observation"].shape == venv.observation_space.shape for info in infos)
    venv.reconfigure({})
    assert venv.config.episode.duration == 60.0
    venv.close()


def test_steering_noise_floor_is_restored_before_every_rollout(tmp_path):
    """``policy_kwargs.min_action_log_std``: a log std pushed below the floor (here set by hand, as PPO's
    updates do on the continuous task) is raised back to it at the next rollout; dimensions above their
    floor are left alone. Refused where there is no diagonal Gaussian, and with the wrong length."""
    import torch

    from agents.factory import make_model, make_vec_env, resolve_train_config
    from agents.training import StdFloor
    from overtake_env import ConfigError

    data = {"algo": "ppo", "env_id": "overtake/Rural-v0", "total_timesteps": 64, "n_envs": 2,
            "vec_env": "batched", "policy_kwargs": {"net_arch": [8], "min_action_log_std": [-2.0, -5.0]},
            "algo_kwargs": {"n_steps": 32, "batch_size": 32, "n_epochs": 1}}
    cfg = resolve_train_config(data)
    model = make_model(cfg, make_vec_env(cfg))
    with torch.no_grad():
        model.policy.log_std.copy_(torch.tensor([-3.0, -1.0]))
    floor = StdFloor(cfg.policy_kwargs.min_action_log_std)
    floor.init_callback(model)
    floor.on_rollout_start()
    assert model.policy.log_std.tolist() == [-2.0, -1.0]
    with pytest.raises(ConfigError, match="min_action_log_std"):
        resolve_train_config({**data, "env_config": {"action": {"type": "manoeuvre"}}})
    with pytest.raises(ConfigError, match="min_action_log_std"):
        make_model(resolve_train_config({**data, "policy_kwargs": {"min_action_log_std": [-2.0]}}),
                   make_vec_env(cfg))


def test_start_lateral_starts_part_way_through_the_pull_out():
    """f of ``episode.start_lateral``: the ego starts the fraction f of the way from the home lane's
    centre to the passing lane's, behind its leader at the usual start gap with no vehicle beside it;
    past the lane line its passes are under way, before it they start as it crosses, and the pass
    completes and pays as from any pull-out. The default [1, 1] draws nothing."""
    base = {"traffic.oncoming_density": 0.0, "episode.start_in_passing_lane": 1.0,
            "episode.initial_speed": [24.0, 24.0]}
    home_d, passing_d = -1.75, 1.75
    for f in (0.0, 0.3, 0.7):
        vec = gym.make_vec("overtake/Rural-v0", num_envs=20,
                           config={**base, "episode.start_lateral": [f, f]})
        vec.reset(seed=list(range(100, 120)))
        sim = vec.unwrapped.sim
        np.testing.assert_allclose(sim.frenet_d, home_d + f * (passing_d - home_d), atol=1e-9)
        tr = sim.traffic
        home = tr.active & (np.abs(tr.d - home_d) < 1e-6)
        gap = np.abs(tr.s - sim.frenet_s[:, None]) - 0.5 * (tr.length + sim.params.length)
        assert np.all(gap[home] > 5.0), "a home-lane vehicle placed on or beside the ego"
        assert np.any(sim.passing) == (f > 0.5)  # under way only once past the lane line
    # f = 0.3: drive on into the passing lane, past the leader and back: the pass pays K_overtake
    cfg = {**base, "episode.start_lateral": [0.3, 0.3], "episode.initial_speed": [26.0, 26.0]}
    env = gym.make("overtake/Rural-v0", config=cfg)
    env.reset(seed=7)
    sim = env.unwrapped.sim
    paid = 0.0
    for _ in range(150):
        steer = float(np.clip(0.8 * (passing_d - sim.frenet_d[0]) - 8.0 * sim.heading_error[0], -1, 1))
        _, _, terminated, _, info = env.step(np.array([steer, 0.6]))
        paid += info["rewards"]["overtake"]
        assert not terminated
        if info["overtakes"]:
            break
    assert info["overtakes"] >= 1 and paid > 0.0
    # the default start draws nothing: the same episode as with the option unset
    a = gym.make("overtake/Rural-v0", config={**base, "episode.start_lateral": [1.0, 1.0]})
    b = gym.make("overtake/Rural-v0", config=base)
    np.testing.assert_array_equal(a.reset(seed=3)[0], b.reset(seed=3)[0])
    with pytest.raises(ConfigError, match="start_lateral"):
        gym.make("overtake/Rural-v0", config={"episode.start_lateral": [0.8, 0.2]})
    with pytest.raises(ConfigError, match="start_lateral"):
        gym.make("overtake/Rural-v0", config={"episode.start_lateral": [0.0, 1.5]})
    with pytest.raises(ConfigError, match=r"start_lateral.*start_pass_progress"):
        gym.make("overtake/Rural-v0", config={"episode.start_lateral": [0.0, 0.5],
                                              "episode.start_pass_progress": [0.2, 0.9]})
