"""Traffic behaviour: every constant of IDM, MOBIL, the vehicle classes, density and spawning.

The ``traffic:`` section of ``configs/env/<scenario>.yaml`` is read into :class:`TrafficConfig`. The
defaults are highway-env's (``overtaking-task.md``, Traffic) with the gap s measured bumper to bumper.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np

from overtake_env.config import ConfigError, ConfigMapping, build, find_config, load_yaml, spec
from overtake_env.tables import pack
from overtake_env.traffic.road import RoadConfig, load_road_config

__all__ = ["CAR", "TRUCK", "TrafficConfig", "load_scenario", "load_traffic_config"]

CAR = 0  #: vehicle class index of a car
TRUCK = 1  #: vehicle class index of a truck


class TK(IntEnum):
    """Entries of the traffic config vector the compiled kernels read (:meth:`TrafficConfig.to_array`)."""

    MAX_ACCELERATION = 0
    COMFORTABLE_DECELERATION = 1
    MIN_GAP = 2
    ACCELERATION_LIMIT = 3
    POLITENESS = 4
    LANE_CHANGE_THRESHOLD = 5
    MAX_IMPOSED_BRAKING = 6
    KEEP_RIGHT_BIAS = 7
    LANE_CHANGE_DURATION = 8
    LANE_CHANGE_COOLDOWN = 9
    LANE_CHANGE_MIN_GAP = 10
    OVERTAKING_IN_ONCOMING_LANE = 11
    OVERTAKE_SIGHT_DISTANCE = 12
    RANGE_BEHIND = 13
    RANGE_AHEAD = 14
    SPAWN_MARGIN = 15
    SPAWN_JITTER = 16
    SPAWN_MAX_BRAKING = 17
    EGO_LANE_OVERLAP = 18
    CAR_LENGTH = 19
    CAR_WIDTH = 20
    TRUCK_LENGTH = 21
    TRUCK_WIDTH = 22
    CAR_V0_LO = 23
    CAR_V0_HI = 24
    TRUCK_V0_LO = 25
    TRUCK_V0_HI = 26
    ONCOMING_CAR_V0_LO = 27
    ONCOMING_CAR_V0_HI = 28
    TRUCK_FRACTION = 29
    ONCOMING_TRUCK_FRACTION = 30
    DELTA_LO = 31
    DELTA_HI = 32
    T_LO = 33
    T_HI = 34
    ONCOMING_RESPAWN_DELAY = 35


#: Where each :class:`TK` entry comes from in a :class:`TrafficConfig`.
_TK_SOURCE: dict[TK, str] = {
    TK.MAX_ACCELERATION: "max_acceleration",
    TK.COMFORTABLE_DECELERATION: "comfortable_deceleration",
    TK.MIN_GAP: "min_gap",
    TK.ACCELERATION_LIMIT: "acceleration_limit",
    TK.POLITENESS: "politeness",
    TK.LANE_CHANGE_THRESHOLD: "lane_change_threshold",
    TK.MAX_IMPOSED_BRAKING: "max_imposed_braking",
    TK.KEEP_RIGHT_BIAS: "keep_right_bias",
    TK.LANE_CHANGE_DURATION: "lane_change_duration",
    TK.LANE_CHANGE_COOLDOWN: "lane_change_cooldown",
    TK.LANE_CHANGE_MIN_GAP: "lane_change_min_gap",
    TK.OVERTAKING_IN_ONCOMING_LANE: "overtaking_in_oncoming_lane",
    TK.OVERTAKE_SIGHT_DISTANCE: "overtake_sight_distance",
    TK.RANGE_BEHIND: "range_behind",
    TK.RANGE_AHEAD: "range_ahead",
    TK.SPAWN_MARGIN: "spawn_margin",
    TK.SPAWN_JITTER: "spawn_jitter",
    TK.SPAWN_MAX_BRAKING: "spawn_max_braking",
    TK.EGO_LANE_OVERLAP: "ego_lane_overlap",
    TK.CAR_LENGTH: "car_size.0",
    TK.CAR_WIDTH: "car_size.1",
    TK.TRUCK_LENGTH: "truck_size.0",
    TK.TRUCK_WIDTH: "truck_size.1",
    TK.CAR_V0_LO: "car_desired_speed.0",
    TK.CAR_V0_HI: "car_desired_speed.1",
    TK.TRUCK_V0_LO: "truck_desired_speed.0",
    TK.TRUCK_V0_HI: "truck_desired_speed.1",
    TK.ONCOMING_CAR_V0_LO: "oncoming_car_desired_speed.0",
    TK.ONCOMING_CAR_V0_HI: "oncoming_car_desired_speed.1",
    TK.TRUCK_FRACTION: "truck_fraction",
    TK.ONCOMING_TRUCK_FRACTION: "oncoming_truck_fraction",
    TK.DELTA_LO: "delta.0",
    TK.DELTA_HI: "delta.1",
    TK.T_LO: "time_headway.0",
    TK.T_HI: "time_headway.1",
    TK.ONCOMING_RESPAWN_DELAY: "oncoming_respawn_delay",
}


@dataclass(frozen=True, kw_only=True)
class TrafficConfig(ConfigMapping):
    """Traffic of one scenario (SI units); IDM and MOBIL symbols of ``overtaking-task.md``."""

    # --- IDM, a = a_max [1 − (v / v0)^δ − (s* / s)²], s* = s0 + max(0, v T + v Δv / (2 sqrt(a_max b)))
    max_acceleration: float = spec(lo=0.0, lo_open=True, hi=10.0, unit="m/s²", doc="a_max")
    comfortable_deceleration: float = spec(lo=0.0, lo_open=True, hi=10.0, unit="m/s²", doc="b")
    time_headway: tuple[float, ...] = spec(length=2, lo=0.1, hi=5.0, unit="s",
                                           doc="T, drawn uniformly in [lo, hi] per vehicle")
    min_gap: float = spec(lo=0.0, hi=50.0, unit="m", doc="s0, bumper-to-bumper jam gap")
    delta: tuple[float, ...] = spec(length=2, lo=1.0, hi=10.0,
                                    doc="δ, acceleration exponent drawn uniformly in [lo, hi]")
    acceleration_limit: float = spec(lo=0.0, lo_open=True, hi=20.0, unit="m/s²",
                                     doc="|a| clip of the IDM output")
    # --- MOBIL, (ã_c − a_c) + p [(ã_n − a_n) + (ã_o − a_o)] > Δa_th (± Δa_bias to the right / left)
    politeness: float = spec(lo=0.0, hi=2.0, doc="p")
    lane_change_threshold: float = spec(lo=0.0, hi=5.0, unit="m/s²", doc="Δa_th")
    max_imposed_braking: float = spec(lo=0.0, lo_open=True, hi=10.0, unit="m/s²",
                                      doc="b_safe, braking MOBIL may impose on the new follower")
    keep_right_bias: float = spec(lo=0.0, hi=5.0, unit="m/s²",
                                  doc="Δa_bias of the European (keep-right) MOBIL variant")
    lane_change_duration: float = spec(lo=0.5, hi=10.0, unit="s",
                                       doc="T_lc of the quintic (minimum-jerk) lateral profile")
    lane_change_cooldown: float = spec(lo=0.0, hi=60.0, unit="s",
                                       doc="minimum time from the end of a lane change to the next")
    lane_change_min_gap: float = spec(lo=0.0, hi=50.0, unit="m",
                                      doc="bumper gap to the new leader and follower required")
    overtaking_in_oncoming_lane: bool = spec(doc="may traffic overtake through an "
                                                        "oncoming lane (rural road)")
    overtake_sight_distance: float = spec(lo=0.0, hi=2000.0, unit="m",
                                          doc="free oncoming lane needed ahead to start such a pass")
    # --- vehicle classes
    car_size: tuple[float, ...] = spec(length=2, lo=0.5, hi=30.0, unit="m",
                                       doc="length, width of a car")
    truck_size: tuple[float, ...] = spec(length=2, lo=0.5, hi=30.0, unit="m",
                                         doc="length, width of a truck")
    car_desired_speed: tuple[float, ...] = spec(length=2, lo=0.5, hi=70.0,
                                                unit="m/s", doc="v0 range of cars, same direction")
    truck_desired_speed: tuple[float, ...] = spec(length=2, lo=0.5, hi=70.0,
                                                  unit="m/s", doc="v0 range of trucks")
    oncoming_car_desired_speed: tuple[float, ...] = spec(length=2, lo=0.5, hi=70.0,
                                                         unit="m/s", doc="v0 range of oncoming cars")
    truck_fraction: float = spec(lo=0.0, hi=1.0, doc="share of trucks, same direction")
    oncoming_truck_fraction: float = spec(lo=0.0, hi=1.0, doc="share of trucks, oncoming")
    # --- density and recycling around the ego
    density: float = spec(lo=0.0, hi=150.0, unit="veh/km/lane",
                          doc="vehicles per km in each lane of the ego's direction; each lane holds "
                              "round(density × (range_behind + range_ahead) / 1000) vehicles")
    oncoming_density: float = spec(lo=0.0, hi=150.0, unit="veh/km/lane",
                                   doc="vehicles per km in each oncoming lane, rounded to a count the "
                                       "same way (on the rural road's 650 m: 0 below 0.77, 1 up to 2.3, "
                                       "2 at the default 3)")
    range_behind: float = spec(lo=20.0, hi=5000.0, unit="m",
                               doc="a vehicle more than this behind the ego is recycled ahead")
    range_ahead: float = spec(lo=20.0, hi=5000.0, unit="m",
                              doc="a vehicle more than this ahead of the ego is recycled behind")
    spawn_margin: float = spec(lo=0.0, unit="m",
                               doc="recycled vehicles appear this far inside the range end")
    spawn_jitter: float = spec(lo=0.0, unit="m",
                               doc="plus a uniform random extra distance toward the ego")
    spawn_max_braking: float = spec(lo=0.0, lo_open=True, hi=10.0, unit="m/s²",
                                    doc="a spawn may make no one (itself included) brake harder")
    max_spawns_per_step: int = spec(lo=1, hi=16, doc="recycling attempts per env per step")
    oncoming_respawn_delay: float = spec(
        lo=0.0, hi=600.0, unit="s",
        doc="mean τ of an exponential wait before a recycled oncoming vehicle may reappear ahead (each "
            "traffic step it may with probability 1 − exp(−dt/τ)); thins the oncoming flow below what a "
            "count of vehicles gives (one vehicle on the rural road passes the ego every ~13 s, plus τ). "
            "0: it reappears at the first admissible attempt. A waiting vehicle takes one of the step's "
            "max_spawns_per_step attempts")
    ego_lane_overlap: float = spec(lo=0.0, hi=2.0, unit="m",
                                   doc="the ego counts in a lane it enters by more than this")

    # ------------------------------------------------------------------ derived
    @property
    def range_length(self) -> float:
        """Length of the window kept populated around the ego [m]."""
        return self.range_behind + self.range_ahead

    def vehicles_per_lane(self, oncoming: bool) -> int:
        """Number of vehicles in one lane: density × range length."""
        rho = self.oncoming_density if oncoming else self.density
        return round(rho * self.range_length / 1000.0)

    def to_array(self) -> np.ndarray:
        """Flat float64 vector read by the compiled kernels, indexed by :class:`TK`."""
        return pack(TK, _TK_SOURCE, self)

    def _check(self) -> None:
        for key in ("time_headway", "delta", "car_desired_speed", "truck_desired_speed",
                    "oncoming_car_desired_speed"):
            lo, hi = getattr(self, key)
            if lo > hi:
                raise ConfigError("the range is reversed", key=key, value=[lo, hi],
                                  expected="[lo, hi] with lo <= hi")
        for key in ("range_behind", "range_ahead"):
            if self.spawn_margin + self.spawn_jitter >= getattr(self, key):
                raise ConfigError("spawn_margin + spawn_jitter must lie inside the range",
                                  key=key, value=getattr(self, key),
                                  expected=f"> {self.spawn_margin + self.spawn_jitter} m")
        for key in ("density", "oncoming_density"):
            rho = getattr(self, key)
            if rho <= 0.0:
                continue
            spacing = 1000.0 / rho
            jam = max(self.car_size[0], self.truck_size[0]) * max(self.truck_fraction, 0.0)
            jam += self.car_size[0] * (1.0 - self.truck_fraction) + self.min_gap
            if spacing < jam:
                raise ConfigError("denser than a standing queue", key=key, value=rho,
                                  expected=f"<= {1000.0 / jam:.1f} veh/km/lane")


def load_traffic_config(data: Mapping[str, Any] | None, source: str = "<dict>") -> TrafficConfig:
    """Build and validate the ``traffic:`` section of a scenario file.

    :param data: the mapping under ``traffic:`` (every key is required: the values live in the
        scenario files).
    :param source: the file it came from, named in errors.
    :raises ConfigError: naming the key, on unknown keys, wrong types, values out of range.
    """
    return build(TrafficConfig, data, source=source, prefix="traffic")


def load_scenario(name: str | Path = "rural") -> tuple[RoadConfig, TrafficConfig]:
    """Read the ``road:`` and ``traffic:`` sections of ``configs/env/<name>.yaml``.

    Other top-level sections (``reward:``, ``episode:``, ...) are left to their own loaders.

    :param name: ``"rural"``, ``"highway"`` or a path to a YAML file.
    """
    path = find_config("env", name)
    data = load_yaml(path)
    return (load_road_config(data.get("road"), source=str(path)),
            load_traffic_config(data.get("traffic"), source=str(path)))
