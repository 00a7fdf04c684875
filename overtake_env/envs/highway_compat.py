"""highway-env's config keys in an overtaking env's ``config``: mapped where they mean the same, refused
with the nearest key of ours where they do not.

``gymnasium.make("overtake/Rural-v0", config={"duration": 30, "policy_frequency": 5})`` (and every other
place that takes env overrides: ``reset(options={"config": ...})``, ``configure()``, ``make_vec``,
``OvertakeSB3VecEnv``, a train config's ``env_config``) reads a top-level highway-env key as follows:

- **mapped** (:data:`MAPPED`): the same quantity in the same unit under another name, e.g. ``duration``
  [s] → ``episode.duration``; the value is passed on unchanged and validated as ours, and a
  :class:`HighwayEnvKeyWarning` says so, once per key per process;
- **accepted** (:data:`ACCEPTED`): a value that is how this env always behaves (``offroad_terminal:
  true``, ``normalize_reward: false``, ``controlled_vehicles: 1``): ignored, with the same notice; any
  other value is refused;
- **refused** (:data:`REFUSED`): a :class:`~overtake_env.config.ConfigError` that names the key, the
  value and our nearest key (``highway-env key `collision_reward`: did you mean `reward.K_collision`?
  ...``) or says there is none (``no equivalent: ...``).

``observation`` and ``action`` are ours too; a mapping of them with highway-env's ``type``
(``{"type": "Kinematics", "vehicles_count": 5}``, ``{"type": "DiscreteMetaAction"}``) is read the same
way. ``collision_reward`` is refused rather than mapped: highway-env's is a reward (≤ 0) that its
default ``normalize_reward`` rescales with the other terms into [0, 1]; ours, ``reward.K_collision``,
is a penalty magnitude (≥ 0, subtracted once) on a reward that is never rescaled, so the same number
would mean something else.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Mapping
from pathlib import Path
from types import FrameType
from typing import Any

from overtake_env.config import ConfigError

__all__ = ["ACCEPTED", "HIGHWAY_ACTION_TYPES", "HIGHWAY_OBSERVATION_TYPES", "MAPPED", "REFUSED",
           "HighwayEnvKeyWarning", "from_highway_env", "highway_key_hint"]


class HighwayEnvKeyWarning(UserWarning):
    """A highway-env config key was read as one of ours (or ignored as always true here)."""


#: highway-env key -> (our key, what it is): the same quantity, unit and convention.
MAPPED: dict[str, tuple[str, str]] = {
    "duration": ("episode.duration", "truncation time [s]"),
    "policy_frequency": ("simulation.policy_frequency", "agent decisions per second [Hz]"),
    "simulation_frequency": ("simulation.traffic_frequency",
                             "IDM/MOBIL steps per second [Hz]; the ego's vehicle model runs at "
                             "simulation.physics_frequency (100 Hz), which it must divide"),
    "vehicles_count": ("traffic_vehicles", "other vehicles per episode"),
    "lanes_count": ("road.lanes_forward", "lanes in the ego's direction"),
}

#: highway-env key -> (the value that is how this env always behaves, why).
ACCEPTED: dict[str, tuple[Any, str]] = {
    "offroad_terminal": (True, "leaving the paved road always terminates the episode here"),
    "normalize_reward": (False, "the reward is never rescaled here (normalise it with SB3's "
                                "VecNormalize(norm_reward=True) or gymnasium.wrappers.NormalizeReward)"),
    "controlled_vehicles": (1, "there is one ego vehicle"),
}

#: highway-env key -> (our nearest key or None, why it is not the same).
REFUSED: dict[str, tuple[str | None, str]] = {
    "collision_reward": ("reward.K_collision",
                         "It is a penalty >= 0 subtracted once (K_collision = -collision_reward) from a "
                         "reward that is never rescaled (default 10 against K_overtake 1), not a reward "
                         "<= 0 that normalize_reward maps into [0, 1] with the other terms"),
    "high_speed_reward": ("reward.K_speed",
                          "It weighs clip(1 − |V − v_lim| / v_lim, 0, 1) per second, not a term linear "
                          "over reward_speed_range per step"),
    "reward_speed_range": ("road.speed_limit", "The speed term peaks at the speed limit v_lim [m/s]"),
    "vehicles_density": ("traffic.density",
                         "It is an absolute density [veh/km/lane] (oncoming: traffic.oncoming_density), "
                         "not a factor"),
    "right_lane_reward": (None, "keeping right is not paid per step; the closest are reward.K_goback "
                                "(once per return to the home lane after a pass) and reward.K_oncoming "
                                "(− per second in the oncoming lane)"),
    "left_lane_reward": (None, "the closest is reward.K_oncoming (− per second in the oncoming lane)"),
    "left_lane_constraint": (None, "the closest is reward.K_oncoming (− per second in the oncoming lane)"),
    "lane_change_reward": (None, "lane changes are not paid; the closest is reward.K_comfort (− excess "
                                 "lateral acceleration and jerk)"),
    "initial_lane_id": (None, "the ego starts in the home lane (the rightmost); "
                              "episode.start_in_passing_lane is the probability of starting in the passing "
                              "lane instead"),
    "ego_spacing": (None, "traffic starts at IDM equilibrium gaps around the ego (traffic.time_headway, "
                          "traffic.min_gap)"),
    "other_vehicles_type": (None, "traffic is IDM + MOBIL; its constants are under traffic.*"),
    "neighbour_vehicles_connected_lanes": (None, "the observation takes the K nearest vehicles on the road"),
    **{key: (None, "the view is not part of the env config: "
                   f"gymnasium.make(..., render_view={{{view!r}: ...}})")
       for key, view in (("screen_width", "width"), ("screen_height", "height"), ("scaling", "scale"),
                         ("centering_position", "look_ahead"))},
    **{key: (None, "the view is not part of the env config (render_mode 'rgb_array' or 'human', and "
                   "render_view={...} of gymnasium.make)")
       for key in ("show_trajectories", "render_agent", "offscreen_rendering", "real_time_rendering")},
    "manual_control": (None, "there is no keyboard control"),
}

#: highway-env's observation / action types (``type`` of its ``observation`` / ``action`` config).
HIGHWAY_OBSERVATION_TYPES = ("Kinematics", "KinematicsGoal", "KinematicFlattenObservation", "OccupancyGrid",
                             "GrayscaleObservation", "TimeToCollision", "LidarObservation",
                             "AttributesObservation", "ExitObservation", "MultiAgentObservation",
                             "TupleObservation")
HIGHWAY_ACTION_TYPES = ("DiscreteMetaAction", "ContinuousAction", "DiscreteAction", "MultiAgentAction",
                        "TupleAction")
#: the ones that are ours, with the options of theirs that mean the same (and the value of ours).
_OBSERVATION_OPTIONS = {"Kinematics": {"vehicles_count": "observation.vehicles_count"}}
_ACTION_OPTIONS = {"DiscreteMetaAction": ("discrete", {"target_speeds": "action.target_speeds"})}
_ACTION_HINT = ("It is [steer, pedal] (steer × action.steer_scale [rad], pedal +1 full traction, −1 full "
                "braking), not highway-env's [acceleration, steering]")
_OBSERVATION_HINT = ("the observation is fixed (help(overtake_env.envs.OvertakeEnv)): relative kinematics "
                     "of the K = observation.vehicles_count nearest vehicles within "
                     "observation.longitudinal_range, scaled and clipped to [-1, 1], plus lane features")

_noticed: set[str] = set()


def _notice(key: str, text: str) -> None:
    """One :class:`HighwayEnvKeyWarning` per highway-env key and process, pointing at the user's code."""
    if key in _noticed:
        return
    _noticed.add(key)
    warnings.warn(f"overtake_env: highway-env key `{key}` {text}", HighwayEnvKeyWarning,
                  stacklevel=_caller_level())


def _caller_level() -> int:
    """``stacklevel`` of the first frame outside overtake_env and gymnasium (the user's call)."""
    files = [getattr(m, "__file__", None) for m in (sys.modules["overtake_env"], sys.modules.get("gymnasium"))
             if m is not None]
    internal = tuple(str(Path(f).resolve().parent) for f in files if f)
    level = 2
    frame: FrameType | None = sys._getframe(2)  # 1: _notice, 2: its caller
    while frame is not None and str(Path(frame.f_code.co_filename).resolve()).startswith(internal):
        frame = frame.f_back
        level += 1
    return level


def _refuse(key: str, value: Any, source: str, target: str | None, why: str,
            expected: str | None = None) -> ConfigError:
    head = f"highway-env key `{key}`: " + (f"did you mean `{target}`? " if target else "no equivalent: ")
    if expected is None:
        expected = f"`{target}` in its own convention" if target else "a key of this env: docs/config_keys.md"
    return ConfigError(head + why, source=source, key=key, value=value, expected=expected)


def highway_key_hint(key: str) -> str | None:
    """Where a highway-env key's meaning lives here (for the error of a missing config key); None when
    ``key`` is not one of highway-env's."""
    if key in MAPPED:
        return f"highway-env's `{key}` is `{MAPPED[key][0]}` here"
    if key in ACCEPTED:
        return f"highway-env's `{key}`: {ACCEPTED[key][1]}"
    if key in REFUSED:
        target, why = REFUSED[key]
        return f"highway-env's `{key}`: " + (f"the nearest is `{target}`: {why}" if target else why)
    return None


def _typed_section(section: str, value: Mapping[str, Any], source: str) -> dict[str, Any]:
    """``observation`` / ``action`` given with highway-env's ``type``, as our dotted overrides."""
    kind = value.get("type")
    out: dict[str, Any] = {}
    if section == "observation":
        if kind not in _OBSERVATION_OPTIONS:
            raise _refuse("observation.type", kind, source, None,
                          f"only highway-env's 'Kinematics' is ours; {_OBSERVATION_HINT}")
        options = _OBSERVATION_OPTIONS[kind]
        _notice("observation.type", f"= {kind!r} ignored: the observation is kinematic (its options are "
                                    "ours)")
    else:
        if kind not in _ACTION_OPTIONS:
            if kind == "ContinuousAction":
                raise _refuse("action.type", kind, source, "action.type: continuous", _ACTION_HINT,
                              expected="'continuous', 'lateral', 'discrete' or 'manoeuvre'")
            raise _refuse("action.type", kind, source, None, "of highway-env's action types only "
                          "'DiscreteMetaAction' is ours (action.type 'discrete')")
        ours, options = _ACTION_OPTIONS[kind]
        out["action.type"] = ours
        _notice("action.type", f"= {kind!r} read as action.type = {ours!r} (0 LANE_LEFT, 1 IDLE, "
                               "2 LANE_RIGHT, 3 FASTER, 4 SLOWER, as highway-env's)")
    for key, item in value.items():
        if key == "type":
            continue
        if key in options:
            out[options[key]] = item
        elif section == "action" and key in ("longitudinal", "lateral") and item is True:
            continue  # both kinds of meta-actions, as ours
        else:
            raise _refuse(f"{section}.{key}", item, source, None,
                          _OBSERVATION_HINT if section == "observation"
                          else "the meta-actions take only target_speeds [m/s]")
    return out


def _highway_typed(key: str, value: Any) -> bool:
    """``observation`` / ``action`` (nested or dotted) written with a highway-env ``type``."""
    if key in ("observation", "action") and isinstance(value, Mapping) and "type" in value:
        value = value["type"]
        key += ".type"
    return ((key == "observation.type" and value in HIGHWAY_OBSERVATION_TYPES)
            or (key == "action.type" and value in HIGHWAY_ACTION_TYPES))


def from_highway_env(overrides: Mapping[str, Any], source: str = "config") -> dict[str, Any]:
    """``overrides`` with highway-env's keys read as ours (see the module docstring); every other key
    unchanged and in order, a mapped one as the dotted key of ours at its place.

    :param source: named in errors (``config``, ``options['config']``, ...).
    :raises ConfigError: a refused key or value, naming it and our nearest key.
    """
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        if key in MAPPED:
            target, what = MAPPED[key]
            _notice(key, f"= {value!r} read as `{target}` ({what}); write `{target}` to silence this")
            out[target] = value
        elif key in ACCEPTED:
            expected, why = ACCEPTED[key]
            if value != expected or type(value) is not type(expected):
                raise _refuse(key, value, source, None, why, expected=f"{expected!r}, or no `{key}`")
            _notice(key, f"= {value!r} ignored: {why}")
        elif key in REFUSED:
            raise _refuse(key, value, source, *REFUSED[key])
        elif _highway_typed(key, value):
            section, _, _ = key.partition(".")
            out.update(_typed_section(section, value if isinstance(value, Mapping) else {"type": value},
                                      source))
        else:
            out[key] = value
    return out
