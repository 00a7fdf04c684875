"""Configuration of the overtaking environment: ``configs/env/<scenario>.yaml``.

A scenario file is merged over a base file, ``configs/env/base.yaml`` unless it names another with
``extends: NAME``: the base is read first and the scenario deep-merged over it, so the values
shared by every scenario (reward weights, episode, actions, observation) live once. Overrides
from ``gymnasium.make(id, config={...})``, ``reset(options={"config": {...}})`` or
``--set key.sub=value`` are merged last, and the result is validated as a whole by :func:`load_env_config`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from overtake_env.config import (
    ConfigError,
    ConfigMapping,
    apply_overrides,
    build,
    parse_overrides,
    read_layered,
    spec,
)
from overtake_env.envs.highway_compat import from_highway_env, highway_key_hint
from overtake_env.traffic import RoadConfig, TrafficConfig

__all__ = ["ActionConfig", "EnvConfig", "EpisodeConfig", "ObservationConfig", "RewardConfig",
           "SimulationConfig", "load_env_config", "read_scenario"]


@dataclass(frozen=True, kw_only=True)
class SimulationConfig(ConfigMapping):
    """Step frequencies; each must divide the physics frequency."""

    physics_frequency: int = spec(lo=10, hi=2000, unit="Hz", doc="vehicle-model control rate")
    traffic_frequency: int = spec(lo=1, hi=1000, unit="Hz", doc="traffic (IDM/MOBIL) step rate")
    policy_frequency: int = spec(lo=1, hi=100, unit="Hz", doc="agent decision rate")

    def _check(self) -> None:
        for key in ("traffic_frequency", "policy_frequency"):
            f = getattr(self, key)
            if f > self.physics_frequency or self.physics_frequency % f:
                raise ConfigError("must divide the physics frequency", key=key, value=f,
                                  expected=f"a divisor of physics_frequency = {self.physics_frequency}")


@dataclass(frozen=True, kw_only=True)
class EpisodeConfig(ConfigMapping):
    """Start and end of an episode."""

    duration: float = spec(lo=1.0, hi=3600.0, unit="s", doc="truncation time")
    initial_speed: tuple[float, ...] = spec(length=2, lo=0.0, hi=60.0, unit="m/s",
                                            doc="ego start speed, uniform in [lo, hi]")
    max_sideslip: float = spec(lo=0.05, hi=1.5, unit="rad", doc="|β| above it: lost control")
    max_heading_error: float = spec(lo=0.2, hi=3.2, unit="rad",
                                    doc="|ψ − ψ_road| above it: spun (lost control)")
    start_in_passing_lane: float = spec(lo=0.0, hi=1.0,
                                        doc="probability that an episode starts in the passing lane, the "
                                            "passes of the vehicles ahead under way (a curriculum's start "
                                            "state; 0: always the home lane)")
    start_pass_progress: tuple[float, ...] = spec(
        length=2, lo=0.0, hi=0.95,
        doc="in an episode that starts in the passing lane, how far the pass of the nearest vehicle ahead "
            "in the home lane is under way, uniform in [lo, hi]: 0 the ego at its usual start behind it, 1 "
            "its rear bumper the overtake margin ahead of that vehicle's front (a reverse curriculum's start "
            "state; [0, 0] draws nothing; meant for levels without oncoming traffic)")
    start_lateral: tuple[float, ...] = spec(
        length=2, lo=0.0, hi=1.0,
        doc="in an episode that starts in the passing lane, how far across the ego starts, uniform in "
            "[lo, hi]: 0 the home lane's centre, 1 the passing lane's (a reverse curriculum's start part-way "
            "through the pull-out, heading along the road; [1, 1] draws nothing; meant for levels without "
            "oncoming traffic)")

    def _check(self) -> None:
        for key in ("initial_speed", "start_pass_progress", "start_lateral"):
            lo, hi = getattr(self, key)
            if lo > hi:
                raise ConfigError("lower bound above upper bound", key=key,
                                  value=list(getattr(self, key)), expected="[lo, hi] with lo <= hi")
        if tuple(self.start_lateral) != (1.0, 1.0) and self.start_pass_progress[1] > 0.0:
            # a start moved along the pass checks for room in one lane; part-way across it straddles two
            raise ConfigError("cannot be combined with episode.start_pass_progress", key="start_lateral",
                              value=list(self.start_lateral),
                              expected="[1, 1] while start_pass_progress is not [0, 0]")


@dataclass(frozen=True, kw_only=True)
class ActionConfig(ConfigMapping):
    """How actions map to the vehicle controls (see :class:`~overtake_env.envs.OvertakeEnv`)."""

    type: Literal["continuous", "lateral", "discrete", "manoeuvre"] = spec(
        doc="Box [steer, pedal], Box [lane command, pedal], 5 meta-actions, or 2 manoeuvre-level "
            "decisions (FOLLOW, PASS)")
    steer_scale: float = spec(lo=0.001, hi=1.2, unit="rad",
                              doc="road-wheel steering command at action[0] = ±1 (continuous)")
    target_speeds: tuple[float, ...] = spec(lo=0.0, hi=60.0, unit="m/s",
                                            doc="speeds FASTER/SLOWER step through (discrete)")
    lateral_time_constant: float = spec(lo=0.1, hi=10.0, unit="s",
                                        doc="τ_lat of the lane controller: v_lat = Δd / τ_lat")
    max_lateral_speed: float = spec(lo=0.1, hi=5.0, unit="m/s", doc="cap of v_lat")
    heading_time_constant: float = spec(lo=0.05, hi=5.0, unit="s", doc="τ_ψ of the lane controller")
    max_lateral_accel: float = spec(lo=0.5, hi=10.0, unit="m/s²",
                                    doc="steering of the lane controller is capped to this a_y")
    speed_gain: float = spec(lo=0.0, lo_open=True, hi=10.0, unit="1/(m/s)",
                             doc="pedal per m/s of speed error (speed controller)")
    max_brake_pedal: float = spec(lo=0.0, lo_open=True, hi=1.0,
                                  doc="the speed controller brakes at most this pedal (hard braking "
                                      "while changing lanes unloads the rear axle and spins the car)")
    pass_overspeed: float = spec(lo=0.0, hi=30.0, unit="m/s",
                                 doc="manoeuvre PASS drives at v_lim + this (manoeuvre)")
    follow_time_headway: float = spec(lo=0.1, hi=5.0, unit="s", doc="T of the IDM car-following (manoeuvre)")
    follow_min_gap: float = spec(lo=0.5, hi=30.0, unit="m", doc="s0 of the IDM car-following (manoeuvre)")
    follow_max_accel: float = spec(lo=0.1, hi=10.0, unit="m/s²", doc="a_max of the IDM (manoeuvre)")
    follow_comfortable_decel: float = spec(lo=0.1, hi=10.0, unit="m/s²", doc="b of the IDM (manoeuvre)")
    speed_horizon: float = spec(lo=0.05, hi=10.0, unit="s",
                                doc="target speed = V + a_IDM · horizon (manoeuvre)")
    pull_out_time: float = spec(lo=0.0, hi=10.0, unit="s",
                                doc="PASS pulls out once the bumper gap to a slower leader < Δv · this + "
                                    "pull_out_gap, accelerating in the home lane until then (manoeuvre)")
    pull_out_gap: float = spec(lo=0.0, hi=100.0, unit="m", doc="see pull_out_time (manoeuvre)")
    merge_gap_front: float = spec(lo=0.0, hi=100.0, unit="m",
                                  doc="bumper gap ahead in the home lane to merge back (manoeuvre)")
    merge_gap_rear: float = spec(lo=0.0, hi=100.0, unit="m",
                                 doc="bumper gap behind in the home lane to merge back (manoeuvre)")
    merge_time_rear: float = spec(lo=0.0, hi=10.0, unit="s",
                                  doc="plus this times the closing speed of the vehicle behind (manoeuvre)")
    abort_speed_drop: float = spec(lo=0.0, hi=30.0, unit="m/s",
                                   doc="an abort falls back to this below the vehicle beside (manoeuvre)")

    def _check(self) -> None:
        if len(self.target_speeds) < 2 or list(self.target_speeds) != sorted(self.target_speeds):
            raise ConfigError("need at least two speeds in increasing order", key="target_speeds",
                              value=list(self.target_speeds), expected="e.g. [15, 20, 25, 30]")


@dataclass(frozen=True, kw_only=True)
class ObservationConfig(ConfigMapping):
    """Kinematic observation of the ego and its K nearest vehicles."""

    vehicles_count: int = spec(lo=1, hi=32, doc="K, vehicles observed (nearest first)")
    longitudinal_range: float = spec(lo=10.0, hi=1000.0, unit="m", doc="|Δs| beyond it: not seen")
    lateral_scale: float = spec(lo=1.0, hi=50.0, unit="m", doc="Δd is divided by it")
    speed_scale: float = spec(lo=1.0, hi=100.0, unit="m/s", doc="the ego's speed is divided by it")
    relative_speed_scale: float = spec(lo=1.0, hi=200.0, unit="m/s",
                                       doc="Δv is divided by it (oncoming traffic closes at ~50 m/s)")
    lane_features: bool = spec(doc="append gaps and closing rates in the ego's lane and its neighbours")
    gap_scale: float = spec(lo=1.0, hi=500.0, unit="m", doc="g₀ of the lane features' gaps, g / (|g| + g₀)")
    ttc_scale: float = spec(lo=0.1, hi=60.0, unit="s", doc="the lane features' closing rates are this / TTC")
    oncoming_behind: bool = spec(doc="see the oncoming vehicles that have passed the ego (front bumper "
                                     "behind its rear); false: they are left out of the vehicle rows and the "
                                     "lane features (they move away and cannot meet it)")


@dataclass(frozen=True, kw_only=True)
class RewardConfig(ConfigMapping):
    """Weights of the reward terms (``overtaking-task.md``, Reward) and their thresholds."""

    K_overtake: float = spec(lo=-1e6, hi=1e6, doc="+ per vehicle passed")
    K_goback: float = spec(lo=-1e6, hi=1e6, doc="+ on returning to the home lane after a pass")
    K_collision: float = spec(lo=0.0, hi=1e6, doc="− on a collision (terminates)")
    K_offroad: float = spec(lo=0.0, hi=1e6, doc="− on leaving the paved road (terminates)")
    K_lost_control: float = spec(lo=0.0, hi=1e6, doc="− on a spin or excessive sideslip (terminates)")
    K_speed: float = spec(lo=0.0, hi=1e6, doc="× speed tracking in [0, 1], per second")
    K_oncoming: float = spec(lo=0.0, hi=1e6, doc="− per second in the oncoming lane")
    K_comfort: float = spec(lo=0.0, hi=1e6, doc="− per second × (excess a_y + excess jerk), normalised")
    comfort_accel_threshold: float = spec(lo=0.0, lo_open=True, hi=20.0, unit="m/s²",
                                          doc="|a_y| above it is penalised")
    comfort_jerk_threshold: float = spec(lo=0.0, lo_open=True, hi=100.0, unit="m/s³",
                                         doc="|da_y/dt| above it is penalised")
    overtake_margin: float = spec(lo=0.0, hi=50.0, unit="m",
                                  doc="ego rear bumper this far ahead of the front bumper: passed")
    overtake_start_distance: float = spec(lo=5.0, hi=500.0, unit="m",
                                          doc="a vehicle further ahead than this is not being passed")
    K_progress: float = spec(lo=0.0, hi=1e6,
                             doc="weight of the potential-based progress shaping (0: off); "
                                 "F = γ K Φ(s') − K Φ(s), Φ in passes (envs/reward.py)")
    progress_distance: float = spec(lo=1.0, hi=1000.0, unit="m",
                                    doc="D of the progress potential: Φ rises over the last D metres "
                                        "of each pass")
    progress_pull_out: float = spec(lo=0.0, hi=10.0, unit="passes",
                                    doc="weight of Φ's pulling-out term: the way into the next lane left, "
                                        "times how close the nearest vehicle still to pass is (0: off)")
    progress_go_back: float = spec(lo=0.0, hi=10.0, unit="passes",
                                   doc="weight of Φ's going-back term: the way back to the home lane while "
                                       "a completed pass has not gone back (0: off)")
    progress_gamma: float = spec(lo=0.0, hi=1.0,
                                 doc="γ of the shaping, per policy step: the agent's discount, so that "
                                     "the optimal policy is unchanged")
    K_headway: float = spec(lo=0.0, hi=1e6,
                            doc="− per second × clip(1 − h / headway_threshold, 0, 1), h the time headway "
                                "to the vehicle ahead in the ego's path (0: off)")
    headway_threshold: float = spec(lo=0.0, lo_open=True, hi=10.0, unit="s",
                                    doc="h_min of the headway term: following closer than this costs")
    K_ttc: float = spec(lo=0.0, hi=1e6,
                        doc="− per second × clip(1 − TTC / ttc_threshold, 0, 1), TTC the time to collision "
                            "with the nearest oncoming vehicle in the ego's path (0: off)")
    ttc_threshold: float = spec(lo=0.0, lo_open=True, hi=20.0, unit="s",
                                doc="TTC_min of the ttc term: a time to collision below this costs")


@dataclass(frozen=True, kw_only=True)
class EnvConfig(ConfigMapping):
    """Everything the environment reads. Sections: ``simulation``, ``episode``, ``action``,
    ``observation``, ``reward``, ``road``, ``traffic``.

    Read as attributes (``cfg.episode.duration``) or as a nested mapping (``cfg["episode"]["duration"]``,
    :class:`~overtake_env.config.ConfigMapping`); ``cfg.to_dict()`` is a plain nested dict."""

    scenario: str = spec(doc="scenario name (informative)")
    vehicle: str = spec(doc="ego vehicle: a name under configs/vehicles/ or a YAML path")
    vehicle_overrides: dict = spec({}, doc="vehicle keys to change, e.g. {road_friction: 0.5}")
    vehicle_model: Literal["dstp", "full"] = spec(doc="ego dynamics: DSTP (fast) or the 10-DOF model")
    traffic_vehicles: int | None = spec(None, lo=0, hi=200,
                                        doc="N vehicles per episode (default: from the densities)")
    simulation: SimulationConfig = spec()
    episode: EpisodeConfig = spec()
    action: ActionConfig = spec()
    observation: ObservationConfig = spec()
    reward: RewardConfig = spec()
    road: RoadConfig = spec()
    traffic: TrafficConfig = spec()

    @property
    def physics_dt(self) -> float:
        """Δt of the vehicle model [s]."""
        return 1.0 / self.simulation.physics_frequency

    @property
    def policy_dt(self) -> float:
        """Δt between two agent decisions [s]."""
        return 1.0 / self.simulation.policy_frequency

    @property
    def physics_per_policy(self) -> int:
        return self.simulation.physics_frequency // self.simulation.policy_frequency

    @property
    def physics_per_traffic(self) -> int:
        return self.simulation.physics_frequency // self.simulation.traffic_frequency

    def _missing_key(self, key: Any, names: tuple[str, ...]) -> str:
        hint = highway_key_hint(str(key))
        return super()._missing_key(key, names) if hint is None else f"{key!r}: {hint}"


def read_scenario(name: str | os.PathLike[str]) -> tuple[dict[str, Any], str]:
    """The raw mapping of a scenario file with its ``extends:`` chain merged; returns (data, source)."""
    return read_layered("env", name)


def as_overrides(config: Any, source: str = "config") -> dict[str, Any]:
    """The ``config=`` argument of an env as a nested dict of overrides (None: none), highway-env's
    keys read as ours (:func:`~overtake_env.envs.highway_compat.from_highway_env`).

    :param source: what the mapping is called in errors (``config``, ``options['config']``, ...).
    :raises ConfigError: when it is not a mapping (a string, a number, a list of pairs, ...), or holds a
        highway-env key without an equivalent."""
    if config is None:
        return {}
    if not isinstance(config, Mapping):
        raise ConfigError("wrong type", source=source, key=source, value=config,
                          expected='a mapping of overrides, e.g. {"reward.K_overtake": 2.0}, or None')
    return apply_overrides({}, from_highway_env(config, source))


def load_env_config(scenario: str | os.PathLike[str] = "rural",
                    overrides: Mapping[str, Any] | Sequence[str] | None = None) -> EnvConfig:
    """Load, merge and validate a scenario.

    :param scenario: ``"rural"``, ``"highway"`` or a path to a YAML file.
    :param overrides: nested or dotted mapping, or ``["reward.K_overtake=2"]`` strings; highway-env's
        top-level keys are read as ours (:mod:`overtake_env.envs.highway_compat`).
    :raises ConfigError: naming the file (``+ overrides`` when they were given), the key, the value.
    """
    if not isinstance(overrides, (Mapping, list, tuple, type(None))):
        raise ConfigError("wrong type", source="config", key="config", value=overrides,
                          expected='a mapping of overrides, e.g. {"reward.K_overtake": 2.0}, or None')
    data, source = read_scenario(scenario)
    if data.get("scenario") == "base" and Path(source).stem != "base":
        data["scenario"] = Path(source).stem
    if overrides:
        if not isinstance(overrides, Mapping):
            overrides = parse_overrides(list(overrides))
        data = apply_overrides(data, from_highway_env(overrides, f"{source} + overrides"))
        source = f"{source} + overrides"
    return build(EnvConfig, data, source=source)
