"""The batched vector env equals N single envs, step for step, through resets; the SB3 adapter."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import overtake_env  # noqa: F401
from overtake_env.envs.vector import OvertakeVectorEnv

N = 4
STEPS = 160
# Short episodes and wild actions: terminations and truncations both happen within the run.
CONFIG = {"episode.duration": 4.0}


def single_rollouts(env_id, config, actions, seed):
    """Each single env driven with NEXT_STEP semantics: the step after the end resets it."""
    out = []
    for i in range(N):
        env = gym.make(env_id, config=config)
        obs, info = env.reset(seed=seed + i)
        rows = [(obs, 0.0, False, False, info)]
        done = False
        for t in range(STEPS):
            if done:
                obs, info = env.reset()
                rows.append((obs, 0.0, False, False, info))
                done = False
                continue
            obs, r, term, trunc, info = env.step(actions[t, i])
            rows.append((obs, r, term, trunc, info))
            done = term or trunc
        out.append(rows)
    return out


def random_actions(space, seed):
    rng = np.random.default_rng(seed)
    if isinstance(space, gym.spaces.Discrete):
        return rng.integers(0, 5, size=(STEPS, N))
    return rng.uniform(-1.0, 1.0, size=(STEPS, N, 2)).astype(np.float32)


@pytest.mark.parametrize(("env_id", "action_type", "seed"), [
    ("overtake/Rural-v0", "continuous", 0), ("overtake/Rural-v0", "continuous", 100),
    ("overtake/Rural-v0", "discrete", 7), ("overtake/Highway-v0", "continuous", 3),
    ("overtake/Highway-v0", "discrete", 11)])
def test_every_sub_env_equals_the_single_env_with_the_same_seed(env_id, action_type, seed):
    config = {**CONFIG, "action.type": action_type}
    venv = gym.make_vec(env_id, num_envs=N, config=config)
    assert isinstance(venv, OvertakeVectorEnv)
    actions = random_actions(venv.single_action_space, seed)
    singles = single_rollouts(env_id, config, actions, seed)
    obs, info = venv.reset(seed=seed)
    vec_rows = [(obs, np.zeros(N), np.zeros(N, bool), np.zeros(N, bool), info)]
    for t in range(STEPS):
        vec_rows.append(venv.step(actions[t]))
    ends = 0
    for t, (v_obs, v_r, v_term, v_trunc, v_info) in enumerate(vec_rows):
        for i in range(N):
            s_obs, s_r, s_term, s_trunc, s_info = singles[i][t]
            np.testing.assert_array_equal(v_obs[i], s_obs, err_msg=f"t={t} env={i}")
            assert v_r[i] == s_r and v_term[i] == s_term and v_trunc[i] == s_trunc, (t, i)
            for key, value in s_info.items():
                if key in ("rewards", "episode_rewards"):
                    for term, x in value.items():
                        assert v_info[key][term][i] == x, (t, i, key, term)
                else:
                    got = v_info[key][i]
                    assert (list(got) if key == "pass_durations" else got) == value, (t, i, key)
            ends += bool(s_term or s_trunc)
    assert ends >= 2  # the run really went through resets


def test_vector_env_rejects_bad_input():
    venv = gym.make_vec("overtake/Rural-v0", num_envs=2)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 2)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="2 seeds"):
        venv.reset(seed=[1, 2, 3])


def test_gymnasium_vector_checks():
    from gymnasium.utils.env_checker import data_equivalence

    venv = gym.make_vec("overtake/Rural-v0", num_envs=3)
    obs, _ = venv.reset(seed=5)
    assert venv.observation_space.contains(obs)
    obs2, _ = gym.make_vec("overtake/Rural-v0", num_envs=3).reset(seed=5)
    assert data_equivalence(obs, obs2)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_sb3_adapter_learns_a_few_hundred_steps(algo, tmp_path):
    import stable_baselines3 as sb3
    from stable_baselines3.common.env_checker import check_env  # noqa: F401  (import cost only)
    from stable_baselines3.common.vec_env import VecMonitor

    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    venv = VecMonitor(OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=4, config={"episode.duration": 3.0},
                                        seed=0))
    kwargs = {"n_steps": 64, "batch_size": 64} if algo == "PPO" else {"learning_starts": 50, "batch_size": 32}
    model = getattr(sb3, algo)("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs={"net_arch": [32]},
                               **kwargs)
    model.learn(300)
    assert model.num_timesteps >= 300
    path = tmp_path / "model.zip"
    model.save(path)
    loaded = getattr(sb3, algo).load(path, device="cpu")
    obs = venv.reset()
    action, _ = loaded.predict(obs, deterministic=True)
    assert action.shape == (4, 2)


def test_sb3_adapter_same_step_semantics():
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    venv = OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=2, config={"episode.duration": 1.0}, seed=3)
    venv.reset()
    dones_seen = 0
    for _ in range(25):
        obs, rewards, dones, infos = venv.step(np.tile([0.0, 0.3], (2, 1)))
        assert obs.shape == (2, venv.observation_space.shape[0]) and np.all(np.isfinite(rewards))
        for i in np.flatnonzero(dones):
            dones_seen += 1
            assert "terminal_observation" in infos[i]
            assert infos[i]["TimeLimit.truncated"] is True  # 1 s episodes end by the time limit
            assert not np.array_equal(infos[i]["terminal_observation"], obs[i])  # obs is the new episode's
    assert dones_seen >= 2


@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
def test_step_leaves_skipped_environments_exactly_as_they_were(action_type):
    """``OvertakeSim.step(skip=...)`` (used on the rows a vector env has just reset) changes no row of
    any per-environment array of the skipped environments, and draws none of their random numbers."""
    from overtake_env.envs import load_env_config
    from overtake_env.envs.core import OvertakeSim

    cfg = load_env_config("rural", {"action": {"type": action_type}})
    sim = OvertakeSim(cfg, n_envs=6)
    sim.reset(seeds=list(range(6)))
    rng = np.random.default_rng(0)
    skip = np.array([False, True, False, False, True, False])
    idx = np.flatnonzero(skip)
    for _ in range(30):
        actions = rng.uniform(-1, 1, (6, 2)) if action_type == "continuous" else rng.integers(0, 5, 6)
        before = sim.snapshot(idx)
        states = [sim.rngs[e].bit_generator.state for e in idx]
        sim.step(actions, skip=skip)
        for saved, now in zip(before, sim.snapshot(idx), strict=True):
            np.testing.assert_array_equal(saved, now)
        assert [sim.rngs[e].bit_generator.state for e in idx] == states
        done = np.flatnonzero(sim.done & ~skip)
        if len(done):
            sim.reset(np.isin(np.arange(6), done), seeds=[100 + int(e) for e in done])


def test_sb3_adapter_infos_ids_and_images_are_those_of_sb3s_own_vec_envs():
    """Every step gives each sub-environment the single env's info (as DummyVecEnv does); a user's
    registration and the module syntax are accepted; get_images() draws every sub-environment."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    if "test/ShortRural-v0" not in gym.registry:
        gym.register("test/ShortRural-v0", entry_point="overtake_env.envs:OvertakeEnv",
                     kwargs={"scenario": "rural", "config": {"episode": {"duration": 4.0}}})
    venv = OvertakeSB3VecEnv("test/ShortRural-v0", 2, seed=0, render_mode="rgb_array")
    assert venv.config.episode.duration == 4.0
    assert OvertakeSB3VecEnv("overtake_env:overtake/Rural-v0", 1).config.episode.duration == 60.0
    with pytest.raises(ValueError, match="not the overtaking env"):
        OvertakeSB3VecEnv("CartPole-v1", 1)
    venv.reset()
    _, _, _, infos = venv.step(np.zeros((2, 2)))
    dummy = DummyVecEnv([lambda: gym.make("overtake/Rural-v0")])
    dummy.reset()
    _, _, _, dummy_infos = dummy.step(np.zeros((1, 2)))
    assert set(infos[0]) == set(dummy_infos[0])  # the same keys, at a step that ends nothing
    assert venv.sim.infos() == [venv.sim.info(e) for e in range(2)]
    frames = venv.get_images()
    assert len(frames) == 2 and frames[0].shape[2] == 3 and frames[0].dtype == np.uint8
    venv.close()


def test_batched_env_renders_and_takes_max_episode_steps():
    """render_mode="rgb_array" gives one frame per sub-environment (vector RecordVideo works on it);
    max_episode_steps truncates as gymnasium.make's TimeLimit would."""
    env = gym.make_vec("overtake/Rural-v0", num_envs=2, render_mode="rgb_array", max_episode_steps=12,
                       config={"traffic_vehicles": 0})
    env.reset(seed=0)
    frames = env.render()
    assert len(frames) == 2 and frames[1].ndim == 3
    truncated_at = []
    for k in range(1, 14):
        _, _, terminated, truncated, _ = env.step(np.tile([0.0, 0.1], (2, 1)))
        assert not terminated.any()
        if truncated.any():
            truncated_at.append(k)
    assert truncated_at == [12]
    with pytest.raises(ValueError, match="max_episode_steps"):
        gym.make_vec("overtake/Rural-v0", num_envs=1, max_episode_steps=3)
    env.close()


def test_numpy_integers_are_integers():
    env = gym.make_vec("overtake/Rural-v0", num_envs=np.int64(2))
    a, _ = env.reset(seed=np.int64(5))
    b, _ = env.reset(seed=5)
    assert env.num_envs == 2 and np.array_equal(a, b)


def _frames_of(video) -> int:
    from moviepy import VideoFileClip

    with VideoFileClip(str(video)) as clip:
        return sum(1 for _ in clip.iter_frames())


def test_videos_of_the_batched_env_through_gymnasium_and_sb3(tmp_path):
    """The two video recorders users reach for write real videos of the batched env: gymnasium's
    vector ``RecordVideo`` over ``gym.make_vec``, and SB3's ``VecVideoRecorder`` over
    ``OvertakeSB3VecEnv`` inside ``VecNormalize`` while PPO learns."""
    from gymnasium.wrappers.vector import RecordVideo
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize, VecVideoRecorder

    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    env = RecordVideo(gym.make_vec("overtake/Rural-v0", num_envs=2, render_mode="rgb_array"),
                      str(tmp_path / "gym"), episode_trigger=lambda e: e == 0, video_length=12,
                      fps=10)
    env.reset(seed=0)
    for _ in range(12):
        env.step(np.tile([0.0, 0.2], (2, 1)))
    env.close()
    (video,) = (tmp_path / "gym").glob("*.mp4")
    assert _frames_of(video) == 13  # the reset frame and the 12 steps'

    venv = VecNormalize(OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=2, seed=0, render_mode="rgb_array"))
    venv = VecVideoRecorder(venv, str(tmp_path / "sb3"), record_video_trigger=lambda step: step == 0,
                            video_length=10)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(32)
    venv.close()
    (video,) = (tmp_path / "sb3").glob("*.mp4")
    assert _frames_of(video) == 11  # the reset frame and 10 steps
