"""The Gymnasium environment: API checks, determinism, scripted events, robustness, rendering."""

from __future__ import annotations

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest

import overtake_env  # noqa: F401  (registers the ids)
from overtake_env import ConfigError
from overtake_env.envs.core import FASTER, IDLE, LANE_LEFT, LANE_RIGHT, REWARD_TERMS
from overtake_env.traffic import CAR, TRUCK

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

IDS = ["overtake/Rural-v0", "overtake/Highway-v0"]
ACTION_TYPES = ["continuous", "discrete"]


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("action_type", ACTION_TYPES)
def test_gymnasium_and_sb3_env_checkers_pass_without_warnings(env_id, action_type):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id, config={"action.type": action_type})
        gym_check(env.unwrapped)
        sb3_check(env.unwrapped, warn=True)
        env.close()
    messages = [str(w.message) for w in caught if "overtake_env" in (w.filename or "") or
                issubclass(w.category, UserWarning)]
    assert messages == [], messages


def rollout(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [(obs.copy(), 0.0, False, False, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs.copy(), r, term, trunc, info))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode_bit_for_bit(env_id):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 1.0, size=(150, 2)).astype(np.float32)
    a = rollout(gym.make(env_id), actions, seed=7)
    b = rollout(gym.make(env_id), actions, seed=7)
    c = rollout(gym.make(env_id), actions, seed=8)
    assert len(a) == len(b)
    for (o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and t1 == t2 and u1 == u2
        assert i1 == i2
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(a, c, strict=False))


def test_unseeded_resets_follow_the_first_seed():
    env1, env2 = gym.make("overtake/Rural-v0"), gym.make("overtake/Rural-v0")
    env1.reset(seed=3)
    env2.reset(seed=3)
    o1, _ = env1.reset()
    o2, _ = env2.reset()
    np.testing.assert_array_equal(o1, o2)


# ---------------------------------------------------------------------- scripted scenarios
def isolate(env, keep: int = 0, **state):
    """Deactivate every traffic vehicle but ``keep`` and set that one's state (s relative to ego)."""
    sim = env.unwrapped.sim
    tr = sim.traffic
    tr.active[0, :] = False
    tr.spawn_end[0, :] = 0
    tr.active[0, keep] = True
    tr.lane_change_time[0, keep] = -1.0
    tr.d_dot[0, keep] = 0.0
    for name, value in state.items():
        if name == "s":
            value = sim.frenet_s[0] + value
        getattr(tr, name)[0, keep] = value
    return sim


def test_scripted_overtake_pays_the_pass_and_the_return_each_at_its_own_step():
    """A pass pays K_overtake when the ego's rear clears the truck's front by the margin, still in the
    oncoming lane; going back pays K_goback later, on reaching the home lane; each exactly once."""
    K_o, K_g = 3.0, 0.5
    env = gym.make("overtake/Rural-v0", config={
        "action.type": "discrete", "episode.initial_speed": [20.0, 20.0],
        "reward": {"K_overtake": K_o, "K_goback": K_g}})
    env.reset(seed=1)
    sim = isolate(env, s=40.0, d=-1.75, lane=0, target_lane=0, speed=14.0, desired_speed=14.0,
                  direction=1, vehicle_class=TRUCK, length=12.0, width=2.5)
    ego_length = sim.params.length
    margin = env.unwrapped.config.reward.overtake_margin
    totals = dict.fromkeys(REWARD_TERMS, 0.0)
    paid: dict[str, list[tuple[int, int, float]]] = {"overtake": [], "goback": []}
    phase = "follow"
    for step in range(330):
        ds = sim.traffic.s[0, 0] - sim.frenet_s[0]
        if phase == "follow" and ds < 30.0:
            action, phase = LANE_LEFT, "pull_out"
        elif phase == "pull_out":
            action, phase = FASTER, "pass"
        elif phase == "pass" and ds < -(12.0 + ego_length) / 2 - margin - 12.0:
            action, phase = LANE_RIGHT, "return"
        else:
            action = IDLE
        _, _, term, _trunc, info = env.step(action)
        for k, v in info["rewards"].items():
            totals[k] += v
            if k in paid and v != 0.0:
                paid[k].append((step, info["lane"], sim.traffic.s[0, 0] - sim.frenet_s[0]))
        assert not term, info
    assert phase == "return" and info["lane"] == 0
    assert info["overtakes"] == 1 and info["returns_home"] == 1 and info["manoeuvres"] == 1
    assert info["success"]
    assert totals["overtake"] == K_o and totals["goback"] == K_g
    (pass_step, pass_lane, pass_ds), = paid["overtake"]
    (back_step, back_lane, _), = paid["goback"]
    assert pass_lane == 1  # paid in the oncoming lane, before the return began
    # at the margin: the rear bumper just past margin ahead of the truck's front (within one traffic step)
    clearance = -pass_ds - 0.5 * (12.0 + ego_length)
    assert margin < clearance < margin + 2.0
    assert back_lane == 0 and back_step > pass_step + 5
    assert info["time_in_oncoming"] > 1.0
    assert len(info["pass_durations"]) == 1 and info["pass_durations"][0] > 1.0
    assert info["episode_rewards"]["overtake"] == K_o and info["episode_rewards"]["goback"] == K_g


def test_a_pass_without_going_back_earns_only_K_overtake():
    """Passed and stayed in the oncoming lane: K_overtake, no K_goback, not a success."""
    env = gym.make("overtake/Rural-v0", config={
        "action.type": "discrete", "episode.initial_speed": [20.0, 20.0], "episode.duration": 20.0,
        "reward": {"K_overtake": 2.0, "K_goback": 1.0}})
    env.reset(seed=1)
    sim = isolate(env, s=40.0, d=-1.75, lane=0, target_lane=0, speed=14.0, desired_speed=14.0,
                  direction=1, vehicle_class=TRUCK, length=12.0, width=2.5)
    env.step(LANE_LEFT)
    env.step(FASTER)
    goback = 0.0
    while True:
        _, _, term, trunc, info = env.step(IDLE)
        goback += info["rewards"]["goback"]
        if term or trunc:
            break
    assert trunc and not term
    assert sim.traffic.s[0, 0] < sim.frenet_s[0] and info["lane"] == 1
    assert info["overtakes"] == 1 and info["manoeuvres"] == 1 and info["returns_home"] == 0
    assert goback == 0.0 and info["episode_rewards"]["overtake"] == 2.0
    assert not info["success"]


def test_aborted_pass_is_not_counted():
    env = gym.make("overtake/Rural-v0", config={"action.type": "discrete",
                                                "episode.initial_speed": [20.0, 20.0]})
    env.reset(seed=2)
    sim = isolate(env, s=40.0, d=-1.75, lane=0, target_lane=0, speed=14.0, desired_speed=14.0,
                  direction=1, vehicle_class=TRUCK, length=12.0, width=2.5)
    env.step(LANE_LEFT)
    for _ in range(20):
        env.step(IDLE)
    env.step(LANE_RIGHT)  # back behind the truck
    for _ in range(3):
        env.step(4)  # SLOWER
    total = 0.0
    for _ in range(40):
        _, _, term, _, info = env.step(IDLE)
        total += info["rewards"]["overtake"] + info["rewards"]["goback"]
        if term:
            break
    assert sim.traffic.s[0, 0] > sim.frenet_s[0]  # still behind
    assert info["overtakes"] == 0 and info["returns_home"] == 0 and total == 0.0


def test_head_on_collision_terminates_with_the_collision_term():
    K_c = 7.0
    env = gym.make("overtake/Rural-v0", config={"action.type": "discrete", "reward.K_collision": K_c,
                                                "episode.initial_speed": [22.0, 22.0]})
    env.reset(seed=4)
    isolate(env, s=120.0, d=1.75, lane=1, target_lane=1, speed=22.0, desired_speed=22.0,
            direction=-1, vehicle_class=CAR, length=4.5, width=1.8)
    env.step(LANE_LEFT)
    for _ in range(200):
        _, reward, term, trunc, info = env.step(IDLE)
        if term or trunc:
            break
    assert term and not trunc
    assert info["collision"] and info["collision_kind"] == "head-on"
    assert info["rewards"]["collision"] == -K_c
    assert reward <= -K_c + 1.0


def test_leaving_the_road_terminates_with_the_offroad_term():
    env = gym.make("overtake/Rural-v0", config={"reward.K_offroad": 4.0})
    env.reset(seed=5)
    isolate(env, s=-200.0)  # nobody near
    for _ in range(200):
        _, _, term, _trunc, info = env.step(np.array([-1.0, 0.2], dtype=np.float32))
        if term:
            break
    assert term and info["offroad"] and not info["collision"]
    assert info["rewards"]["offroad"] == -4.0


def test_truncates_at_the_configured_duration():
    env = gym.make("overtake/Highway-v0", config={"episode.duration": 3.0, "action.type": "discrete"})
    env.reset(seed=0)
    isolate(env, s=-200.0)
    steps = 0
    while True:
        _, _, term, trunc, info = env.step(IDLE)
        steps += 1
        if term or trunc:
            break
    assert trunc and not term and steps == 30 and info["time"] == pytest.approx(3.0)


# ---------------------------------------------------------------------- robustness
def random_steps(env_id, n_steps, seed, model="dstp", action_type="continuous"):
    env = gym.make(env_id, config={"vehicle_model": model, "action.type": action_type})
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for i in range(n_steps):
        if action_type == "continuous" and i % 3 == 0:
            action = np.array([np.sign(np.sin(i)) * 5.0, -3.0 if i % 7 else 4.0], dtype=np.float32)
        else:
            action = env.action_space.sample()
        obs, reward, term, trunc, info = env.step(action)
        assert np.all(np.isfinite(obs)) and np.isfinite(reward), (i, obs, reward)
        assert env.observation_space.contains(obs)
        assert all(np.isfinite(v) for v in info["rewards"].values())
        if term or trunc:
            obs, _ = env.reset()
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_random_and_extreme_actions_never_give_nan_dstp(env_id):
    random_steps(env_id, 3000, seed=11)
    random_steps(env_id, 1000, seed=12, action_type="discrete")


@pytest.mark.parametrize("env_id", IDS)
def test_random_actions_never_give_nan_full_model(env_id):
    random_steps(env_id, 500, seed=13, model="full")


def random_steps_batched(env_id, num_envs, n_steps, seed, model="dstp", duration=60.0):
    """``random_steps`` on the batched env (every sub-env is the single env with its seed, tested in
    test_vector.py): ``num_envs`` × ``n_steps`` random and extreme steps, through NEXT_STEP resets
    (episodes of ``duration`` [s] at most)."""
    env = gym.make_vec(env_id, num_envs=num_envs,
                       config={"vehicle_model": model, "episode.duration": duration})
    space = env.single_observation_space
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    ended = np.zeros(num_envs, dtype=bool)
    for i in range(n_steps):
        action = rng.uniform(-1.0, 1.0, (num_envs, 2))
        extreme = rng.random(num_envs) < 1 / 3  # a third of the actions far outside the box
        action[extreme] = rng.choice([-5.0, -3.0, 4.0, 5.0], (int(extreme.sum()), 2))
        obs, reward, term, trunc, info = env.step(action.astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward)), (i, obs, reward)
        assert all(space.contains(o) for o in obs), i
        assert all(np.all(np.isfinite(v)) for v in info["rewards"].values())
        ended |= term | trunc
    assert ended.all()  # every sub-env went through at least one reset on the way
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_1e5_random_steps_dstp_and_1e4_full_model(env_id):
    random_steps_batched(env_id, 50, 1_000, seed=21)  # 10⁵ over the two scenarios
    random_steps_batched(env_id, 10, 500, seed=22, model="full", duration=20.0)  # 10⁴ over the two


def test_bad_actions_raise_clear_errors():
    env = gym.make("overtake/Rural-v0")
    env.reset(seed=0)
    for bad in ([np.nan, 0.0], [0.0, np.inf]):
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array(bad, dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    denv = gym.make("overtake/Rural-v0", config={"action.type": "discrete"})
    denv.reset(seed=0)
    with pytest.raises(ValueError, match=r"0\.\.4"):
        denv.step(7)


def test_out_of_range_continuous_actions_are_clipped():
    e1 = gym.make("overtake/Rural-v0")
    e2 = gym.make("overtake/Rural-v0")
    e1.reset(seed=9)
    e2.reset(seed=9)
    for _ in range(5):
        o1, r1, *_ = e1.step(np.array([3.0, -8.0], dtype=np.float32))
        o2, r2, *_ = e2.step(np.array([1.0, -1.0], dtype=np.float32))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


# ---------------------------------------------------------------------- configuration
def test_config_from_make_and_reset_options():
    env = gym.make("overtake/Rural-v0", config={"reward": {"K_overtake": 2.5}, "vehicle_model": "full"})
    assert env.unwrapped.config.reward.K_overtake == 2.5
    assert env.unwrapped.sim.model.name == "full"
    env.reset(seed=0, options={"config": {"reward.K_goback": 4.0}})
    assert env.unwrapped.config.reward.K_goback == 4.0 and env.unwrapped.config.reward.K_overtake == 2.5
    with pytest.raises(ValueError, match="space"):
        env.reset(options={"config": {"action.type": "discrete"}})
    with pytest.raises(ConfigError, match=r"reward\.K_overtake"):
        gym.make("overtake/Rural-v0", config={"reward": {"K_overtake": "lots"}})
    with pytest.raises(ConfigError, match="did you mean 'reward'"):
        gym.make("overtake/Rural-v0", config={"rewards": {}})
    with pytest.raises(ConfigError, match="physics_frequency"):
        gym.make("overtake/Rural-v0", config={"simulation.policy_frequency": 7})


def test_make_with_module_prefix_for_subprocess_workers():
    env = gym.make("overtake_env:overtake/Rural-v0")
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape


def test_vehicle_model_swap_changes_nothing_else():
    a = gym.make("overtake/Rural-v0")
    b = gym.make("overtake/Rural-v0", config={"vehicle_model": "full"})
    assert a.observation_space == b.observation_space and a.action_space == b.action_space
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    np.testing.assert_allclose(oa, ob, atol=1e-6)  # same start, same traffic
    for _ in range(20):
        oa, *_ = a.step(np.array([0.0, 0.1], dtype=np.float32))
        ob, *_ = b.step(np.array([0.0, 0.1], dtype=np.float32))
    # The two models agree closely on a gentle straight-line drive.
    assert abs(oa[0] - ob[0]) < 0.02


# ---------------------------------------------------------------------- rendering
def test_rendered_frame_has_shape_and_content():
    env = gym.make("overtake/Rural-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (300, 800, 3) and frame.dtype == np.uint8
    colours = np.unique(frame.reshape(-1, 3), axis=0)
    assert len(colours) > 10
    env.close()


def test_record_video_wrapper(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make("overtake/Rural-v0", render_mode="rgb_array",
                               config={"episode.duration": 2.0}), str(tmp_path),
                      episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_bad_reset_options_change_nothing_and_a_finished_episode_stays_finished():
    """A reset whose config is refused leaves the env as it was (the next resets work); stepping
    after the end changes nothing: same observation, reward 0, the same flags; step before reset
    says so."""
    from overtake_env.envs import OvertakeEnv

    with pytest.raises(RuntimeError, match="reset"):
        OvertakeEnv().step([0.0, 0.0])
    env = gym.make("overtake/Rural-v0")
    env.reset(seed=0)
    with pytest.raises(ConfigError):
        env.reset(options={"config": {"vehicle": "no_such_car"}})
    assert env.unwrapped.config.vehicle == "compact_ev"
    env.reset(seed=0, options={"config": {"reward.K_overtake": 2.0}})
    assert env.unwrapped.config.reward.K_overtake == 2.0
    with pytest.raises(ValueError, match="two numbers"):
        env.unwrapped.step("ab")
    for _ in range(600):  # full steer and pedal: off the road within seconds
        obs, _, terminated, truncated, _ = env.step(np.array([1.0, 1.0], dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated
    again, reward, terminated2, truncated2, _ = env.unwrapped.step(np.zeros(2, dtype=np.float32))
    assert reward == 0.0 and terminated2 and not truncated2 and np.array_equal(again, obs)
    env.close()


def test_oncoming_vehicles_behind_the_ego_can_be_left_out_of_the_observation():
    """observation.oncoming_behind false: an oncoming vehicle whose front bumper is behind the ego's rear
    is neither among the observed vehicles nor in the lane features; one beside or ahead still is."""
    from overtake_env.envs.observation import observation_dim

    seen = {}
    for behind in (True, False):
        env = gym.make("overtake/Rural-v0", config={"observation": {"oncoming_behind": behind}})
        env.reset(seed=0)
        sim = env.unwrapped.sim
        tr = sim.traffic
        counts, checked = [], 0
        for _ in range(300):
            obs, *_, term, trunc, _ = env.step(np.array([0.0, 0.3], dtype=np.float32))
            rows = obs[8:8 + 6 * 8].reshape(8, 6)
            ds = tr.s[0] - sim.frenet_s[0]
            passed = tr.active[0] & (tr.direction[0] < 0) & (ds + 0.5 * tr.length[0] < -0.5 * sim.ego.length)
            ahead = tr.active[0] & (tr.direction[0] < 0) & ~passed & (np.abs(ds) <= 400.0)
            shown = (rows[:, 0] > 0.5) & (rows[:, 5] > 0.5)
            behind_left = tr.active[0] & (tr.direction[0] < 0) & (ds < 0) & (np.abs(ds) <= 400.0)
            left_rear_gap = obs[8 + 6 * 8 + 5 + 3]  # the lane to the ego's left (the oncoming lane)
            if not behind and sim.lane[0] == 0 and np.all(passed[behind_left]):
                assert left_rear_gap == 1.0  # nothing behind in the oncoming lane: passed ones are not seen
                checked += int(passed.any())
            counts.append((int(passed.sum()), int(shown.sum()), int(ahead.sum())))
            if term or trunc:
                break
        assert obs.shape == (observation_dim(sim.cfg),)
        seen[behind] = np.array(counts)
        assert behind or checked > 0  # the lane features were checked with a passed vehicle behind
    passed, shown, ahead = seen[False].T
    assert passed.sum() > 0, "no oncoming vehicle went past the ego in the episode"
    np.testing.assert_array_equal(shown, ahead)  # only those ahead or beside are seen
    passed, shown, ahead = seen[True].T
    assert np.all(shown >= ahead) and np.any(shown > ahead)  # with the default, the passed ones too
