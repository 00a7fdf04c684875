"""highway-env habits (issue 14, item 5): its config keys mapped onto ours with a one-time notice or
refused naming our nearest key; ``env.unwrapped.config`` readable as a mapping, ``config_dict()``;
``configure()`` and ``reset(options={"config": ...})`` changing the config for the next episodes."""

from __future__ import annotations

import dataclasses
import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import overtake_env  # noqa: F401  (registers the ids)
from overtake_env.config import ConfigError, config_to_dict
from overtake_env.envs import highway_compat
from overtake_env.envs.config import load_env_config
from overtake_env.envs.highway_compat import ACCEPTED, MAPPED, REFUSED, HighwayEnvKeyWarning

ROOT = Path(__file__).resolve().parents[1]
#: a value of each mapped key that our validation accepts, and what it becomes
MAPPED_VALUES = {"duration": 30, "policy_frequency": 5, "simulation_frequency": 50, "vehicles_count": 12,
                 "lanes_count": 2}
REFUSED_VALUES = {"collision_reward": -1, "high_speed_reward": 0.4, "reward_speed_range": [20, 30],
                  "vehicles_density": 1.5, "right_lane_reward": 0.1, "left_lane_reward": 0.2,
                  "left_lane_constraint": 1, "lane_change_reward": 0, "initial_lane_id": 1, "ego_spacing": 2,
                  "other_vehicles_type": "highway_env.vehicle.behavior.IDMVehicle",
                  "neighbour_vehicles_connected_lanes": False, "screen_width": 600, "screen_height": 150,
                  "centering_position": [0.3, 0.5], "scaling": 5.5, "show_trajectories": False,
                  "render_agent": True, "offscreen_rendering": None, "real_time_rendering": False,
                  "manual_control": False}


@pytest.fixture(autouse=True)
def fresh_notices(monkeypatch):
    """Every test starts as a new process would: no notice given yet."""
    monkeypatch.setattr(highway_compat, "_noticed", set())


def get(config, dotted: str):
    for part in dotted.split("."):
        config = config[part]
    return config


def notices(record) -> list[str]:
    return [str(w.message) for w in record if issubclass(w.category, HighwayEnvKeyWarning)]


@pytest.mark.parametrize("key", sorted(MAPPED))
def test_a_mapped_key_is_read_as_ours_with_one_notice_per_process(key):
    target = MAPPED[key][0]
    value = MAPPED_VALUES[key]
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        env = gym.make("overtake/Rural-v0", config={key: value})
        again = gym.make("overtake/Rural-v0", config={key: value})  # no second notice
    ours = gym.make("overtake/Rural-v0", config={target: value})
    assert get(env.unwrapped.config, target) == value
    assert env.unwrapped.config == ours.unwrapped.config == again.unwrapped.config
    said = notices(record)
    assert len(said) == 1 and f"`{key}`" in said[0] and f"`{target}`" in said[0]


def test_mapped_keys_work_in_every_place_that_takes_overrides():
    """make_vec (batched), the SB3 adapter, reset options, ``--set`` strings and a train config's
    ``env_config`` (through load_env_config) all read them."""
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HighwayEnvKeyWarning)
        vec = gym.make_vec("overtake/Rural-v0", num_envs=2, config={"duration": 12, "vehicles_count": 4})
        assert vec.config["episode"]["duration"] == 12.0 and vec.config.traffic_vehicles == 4
        assert vec.config_dict()["episode"]["duration"] == 12.0
        vec.close()
        sb3 = OvertakeSB3VecEnv("overtake/Highway-v0", n_envs=2, config={"lanes_count": 2})
        assert sb3.config.road.lanes_forward == 2
        assert load_env_config("rural", ["duration=15", "policy_frequency=2"]).episode.duration == 15.0
        env = gym.make("overtake/Rural-v0")
        env.reset(seed=0, options={"config": {"policy_frequency": 5}})
        assert env.unwrapped.config.simulation.policy_frequency == 5
        assert env.unwrapped.metadata["render_fps"] == 5


@pytest.mark.parametrize("key", sorted(ACCEPTED))
def test_a_key_that_is_always_so_here_is_accepted_with_that_value_only(key):
    value, _ = ACCEPTED[key]
    with pytest.warns(HighwayEnvKeyWarning, match=key):
        env = gym.make("overtake/Rural-v0", config={key: value})
    assert env.unwrapped.config == gym.make("overtake/Rural-v0").unwrapped.config
    other = 2 if isinstance(value, int) and not isinstance(value, bool) else not value
    with pytest.raises(ConfigError, match=f"highway-env key `{key}`: no equivalent") as err:
        gym.make("overtake/Rural-v0", config={key: other})
    assert err.value.key == key and err.value.value == other and repr(value) in err.value.expected


@pytest.mark.parametrize("key", sorted(REFUSED))
def test_a_key_without_the_same_meaning_is_refused_naming_our_nearest(key):
    target, _ = REFUSED[key]
    value = REFUSED_VALUES[key]
    with pytest.raises(ConfigError) as err:
        gym.make("overtake/Rural-v0", config={key: value})
    text = str(err.value)
    assert err.value.key == key and err.value.value == value
    if target is None:
        assert f"highway-env key `{key}`: no equivalent: " in text
    else:
        assert f"highway-env key `{key}`: did you mean `{target}`?" in text
        load_env_config("rural", {target: 25.0 if target == "road.speed_limit" else 1.0})  # a key of ours


def test_collision_reward_is_refused_because_the_conventions_differ():
    """highway-env's is a reward <= 0, rescaled by its normalize_reward; ours a penalty magnitude."""
    with pytest.raises(ConfigError, match=r"K_collision = -collision_reward"):
        gym.make("overtake/Rural-v0", config={"collision_reward": -1})
    assert load_env_config("rural").reward.K_collision > 0


def test_highway_env_observation_and_action_types():
    with pytest.warns(HighwayEnvKeyWarning):
        env = gym.make("overtake/Highway-v0", config={
            "observation": {"type": "Kinematics", "vehicles_count": 5},
            "action": {"type": "DiscreteMetaAction", "target_speeds": [20, 25, 30]}})
    cfg = env.unwrapped.config
    assert cfg.observation.vehicles_count == 5 and cfg.action.type == "discrete"
    assert cfg.action.target_speeds == (20.0, 25.0, 30.0)
    assert env.action_space == gym.spaces.Discrete(5)
    env.reset(seed=0)
    env.step(3)  # FASTER, as highway-env's index 3
    with pytest.raises(ConfigError, match=r"did you mean `action.type: continuous`\?.*\[steer, pedal\]"):
        gym.make("overtake/Rural-v0", config={"action": {"type": "ContinuousAction"}})
    with pytest.raises(ConfigError, match=r"observation\.type = 'OccupancyGrid'.*no equivalent"):
        gym.make("overtake/Rural-v0", config={"observation": {"type": "OccupancyGrid"}})
    with pytest.raises(ConfigError, match=r"observation.features = \['x', 'y'\].*no equivalent"):
        gym.make("overtake/Rural-v0", config={"observation": {"type": "Kinematics", "features": ["x", "y"]}})
    with pytest.raises(ConfigError, match="not a known choice"):  # a typo of ours is ours
        gym.make("overtake/Rural-v0", config={"action.type": "discrte"})


def test_every_top_level_key_of_highway_envs_defaults_is_mapped_or_refused():
    """The tables cover highway-env's HighwayEnv and TwoWayEnv defaults (observation and action are
    ours too, read by their ``type``)."""
    pytest.importorskip("highway_env")
    from highway_env.envs.highway_env import HighwayEnv
    from highway_env.envs.two_way_env import TwoWayEnv

    keys = set(HighwayEnv.default_config()) | set(TwoWayEnv.default_config())
    assert keys - {"observation", "action"} <= set(MAPPED) | set(ACCEPTED) | set(REFUSED)


def test_the_readme_table_lists_every_highway_env_key():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Coming from highway-env", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"^\| `([a-z_]+)`", section, re.M))
    assert set(MAPPED) | set(ACCEPTED) <= listed
    missing = set(REFUSED) - listed - {k for k in REFUSED if f"`{k}`" in section}
    assert not missing, missing


# ------------------------------------------------------------------------------- config as a mapping
def test_the_config_reads_as_a_nested_mapping_and_as_a_plain_dict():
    env = gym.make("overtake/Rural-v0", config={"episode.duration": 25.0})
    cfg = env.unwrapped.config
    assert cfg["episode"]["duration"] == cfg.episode.duration == 25.0
    assert cfg["road"]["speed_limit"] == cfg.road.speed_limit and cfg["traffic"]["density"] == 8.0
    assert "episode" in cfg and "duration" in cfg["episode"] and "duration" not in cfg
    assert cfg.get("nope") is None and next(iter(cfg)) == "scenario" and len(cfg) == len(dict(cfg))
    assert dict(cfg.episode)["initial_speed"] == (18.0, 24.0)
    with pytest.raises(KeyError, match=r"read config\['episode'\]\['duration'\]"):
        cfg["episode.duration"]
    with pytest.raises(KeyError, match=r"highway-env's `duration` is `episode\.duration` here"):
        cfg["duration"]
    with pytest.raises(KeyError, match="did you mean 'reward'"):
        cfg["rewards"]
    plain = env.unwrapped.config_dict()
    assert plain == config_to_dict(cfg) == cfg.to_dict()
    assert type(plain["episode"]) is dict and plain["episode"]["initial_speed"] == [18.0, 24.0]
    assert yaml.safe_load(yaml.safe_dump(plain)) == plain  # plain data all the way down
    # a config (or its dict) given back as overrides rebuilds the same config
    assert load_env_config("rural", plain) == cfg
    assert gym.make("overtake/Rural-v0", config=cfg).unwrapped.config == cfg
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.episode.duration = 3.0  # type: ignore[misc]


# -------------------------------------------------------------------------- changing the config
def test_reset_options_merge_over_the_config_so_far():
    env = gym.make("overtake/Rural-v0", config={"reward": {"K_overtake": 2.5}})
    env.reset(seed=0, options={"config": {"reward": {"K_goback": 4.0}}})  # nested: K_overtake stays
    assert env.unwrapped.config.reward.K_overtake == 2.5 and env.unwrapped.config.reward.K_goback == 4.0
    env.reset(seed=0, options={"config": {"reward.K_overtake": 1.5}})
    assert env.unwrapped.config.reward.K_overtake == 1.5 and env.unwrapped.config.reward.K_goback == 4.0
    env.reset(seed=0)  # no options: nothing changes
    assert env.unwrapped.config.reward.K_goback == 4.0


def test_configure_applies_at_the_next_reset_as_reset_options_would():
    env = gym.make("overtake/Rural-v0")
    obs, _ = env.reset(seed=3)
    with pytest.warns(HighwayEnvKeyWarning):
        env.unwrapped.configure({"duration": 20})
    env.unwrapped.configure({"reward.K_goback": 2.0})  # accumulates
    assert env.unwrapped.config.episode.duration == 60.0  # not before the reset
    first, _ = env.reset(seed=3)
    assert env.unwrapped.config.episode.duration == 20.0 and env.unwrapped.config.reward.K_goback == 2.0
    np.testing.assert_array_equal(first, obs)  # same seed, same start
    other = gym.make("overtake/Rural-v0")
    other.reset(seed=3, options={"config": {"episode.duration": 20.0, "reward.K_goback": 2.0}})
    assert other.unwrapped.config == env.unwrapped.config
    # a rejected configure raises at once and changes nothing; so does one that changes the spaces
    with pytest.raises(ConfigError, match=r"did you mean `reward\.K_collision`"):
        env.unwrapped.configure({"collision_reward": -1})
    with pytest.raises(ValueError, match="space"):
        env.unwrapped.configure({"action.type": "discrete"})
    env.unwrapped.configure({"reward.K_overtake": 3.0})
    env.reset(seed=0, options={"config": {"reward.K_goback": 5.0}})  # options merge over configure's
    assert env.unwrapped.config.reward.K_overtake == 3.0 and env.unwrapped.config.reward.K_goback == 5.0
    env.reset(seed=0)
    assert env.unwrapped.config.reward.K_overtake == 3.0  # applied once, kept
