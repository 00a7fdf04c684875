"""Column names of the task's state tables (:mod:`overtake_env.tables`) and of the road vector.

:class:`~overtake_env.envs.core.OvertakeSim` keeps the state of E environments, beyond the vehicle
model's state ``x`` and the traffic (:class:`~overtake_env.traffic.TrafficState`), in six tables:

- the episode tables ``ef`` (len(EF), E) float64, ``ei`` (len(EI), E) int64, ``eb`` (len(EB), E)
  bool: the ego's Frenet pose and lane, the action targets, the overtake events and the metrics;
- the overtake tracker ``vf``, ``vi``, ``vb`` (len(V*), E, N), one column per traffic vehicle: is the
  ego following it, passing it, from which lane, and where it was one traffic interval ago.

Each column is also an attribute of the simulation (``sim.frenet_s`` is ``sim.ef[EF.FRENET_S]``).
The compiled kernels take the tables whole and read the columns by these names.
"""

from __future__ import annotations

from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np

from overtake_env.envs.reward import TTC_CAP
from overtake_env.tables import new_table, pack

if TYPE_CHECKING:
    from overtake_env.traffic import Road

__all__ = ["EB", "EF", "EI", "VB", "VF", "VI", "G", "InfoB", "InfoF", "InfoI", "episode_tables",
           "info_tables", "road_vector", "tracker_tables"]


class EF(IntEnum):
    """Float episode columns, each (E,)."""

    FRENET_S = 0  #: s of the ego's centre [m]
    FRENET_D = 1  #: d of the ego's centre, left positive [m]
    HEADING_ERROR = 2  #: ψ − θ(s), body heading relative to the road [rad]
    START_S = 3  #: s at the reset [m]
    PREV_AY = 4  #: lateral acceleration a_y one traffic interval ago [m/s²]
    T = 5  #: time since the reset [s]
    POTENTIAL = 6  #: K_progress · Φ of the progress shaping at the last policy step
    EXCURSION_START = 7  #: time the ego left the home lane [s] (−1: not yet)
    TIME_ONCOMING = 8  #: time in an oncoming lane [s]
    TIME_OUT_OF_HOME = 9  #: time out of the home lane [s]
    MIN_TTC = 10  #: smallest time-to-collision [s] (capped)
    PEAK_AY = 11  #: largest |a_y| [m/s²]
    PEAK_JERK = 12  #: largest |ȧ_y| [m/s³]
    PASS_TIME = 13  #: duration of the manoeuvre that just went back [s]
    LATERAL_TARGET = 14  #: lateral offset d* the lane controller steers to (``action.type: lateral``) [m]


class EI(IntEnum):
    """Integer episode columns, each (E,)."""

    LANE = 0  #: the ego's lane
    PREV_LANE = 1  #: its lane one traffic interval ago
    TARGET_LANE = 2  #: lane target of the meta-actions
    TARGET_SPEED = 3  #: index into ``action.target_speeds`` of the meta-actions
    MODES = 4  #: manoeuvre decision of the last step
    OVERTAKES = 5  #: completed passes
    RETURNS_HOME = 6  #: completed go-backs
    MANOEUVRES = 7  #: manoeuvres with at least one completed pass
    RETURN_LANE = 8  #: going back: a lane right of this one (or home)
    PASSES_EXCURSION = 9  #: passes completed since the ego left the home lane
    COLLISION_KIND = 10  #: ``COLLISION_KINDS`` index of the collision
    COLLIDED_WITH = 11  #: traffic vehicle hit (−1: none)


class EB(IntEnum):
    """Boolean episode columns, each (E,)."""

    DONE = 0  #: terminated (latched)
    OFFROAD = 1
    LOST_CONTROL = 2
    RETURNED_NOW = 3  #: went back in this traffic interval


class VF(IntEnum):
    """Float tracker columns, each (E, N)."""

    OLD_S = 0  #: the vehicle's s one traffic interval ago [m] (a jump: it was recycled)


class VI(IntEnum):
    """Integer tracker columns, each (E, N)."""

    PASS_LANE = 0  #: leftmost lane the ego passed it from


class VB(IntEnum):
    """Boolean tracker columns, each (E, N)."""

    PASSING = 0  #: a pass of this vehicle is under way
    FOLLOW = 1  #: the ego is behind it in its lane, within ``overtake_start_distance``
    OLD_ACTIVE = 2  #: it was active one traffic interval ago


class InfoF(IntEnum):
    """Float entries of an env's ``info``, each (E,): the key is the lower-case name. Filled by
    :func:`~overtake_env.envs.kernels.info_kernel` (the info tables ``nf``, ``ni``, ``nb``)."""

    TIME = 0  #: time since the reset [s]
    TIME_IN_ONCOMING = 1  #: time in an oncoming lane [s]
    TIME_OUT_OF_HOME = 2  #: time out of the home lane [s]
    DISTANCE = 3  #: s travelled since the reset [m]
    MIN_TTC = 4  #: smallest time-to-collision [s] (capped)
    SPEED = 5  #: V = √(u² + v²) [m/s]
    S = 6  #: Frenet s of the ego's centre [m]
    D = 7  #: Frenet d, left positive [m]
    LATERAL_ACCEL = 8  #: a_y = v̇ + r u [m/s²]
    PEAK_LATERAL_ACCEL = 9  #: largest |a_y| [m/s²]
    PEAK_JERK = 10  #: largest |ȧ_y| [m/s³]
    STEER = 11  #: road-wheel steering command δ [rad]
    PEDAL = 12  #: pedal command in [−1, 1]


class InfoI(IntEnum):
    """Integer entries of an env's ``info``, each (E,)."""

    OVERTAKES = 0  #: completed passes
    RETURNS_HOME = 1  #: completed go-backs
    MANOEUVRES = 2  #: manoeuvres with at least one completed pass
    LANE = 3  #: the ego's lane


class InfoB(IntEnum):
    """Boolean entries of an env's ``info``, each (E,)."""

    SUCCESS = 0  #: a whole, clean manoeuvre so far (:func:`~overtake_env.envs.reward.is_success`)
    COLLISION = 1
    OFFROAD = 2
    LOST_CONTROL = 3


class G(IntEnum):
    """The road and ego constants the kernels read, one float vector (:func:`road_vector`)."""

    N_LANES = 0
    LANE_WIDTH = 1  #: [m]
    HALF_WIDTH = 2  #: half the paved width [m]
    LANES_FORWARD = 3  #: lanes in the ego's direction (the others are oncoming)
    HOME_LANE = 4
    EGO_LENGTH = 5  #: [m]
    EGO_WIDTH = 6  #: [m]
    DT_TRAFFIC = 7  #: traffic interval [s]


def road_vector(road: Road, ego_length: float, ego_width: float, dt_traffic: float) -> np.ndarray:
    """The :class:`G` vector of a :class:`~overtake_env.traffic.Road` and the ego's size."""
    return pack(G, {G.N_LANES: "n_lanes", G.LANE_WIDTH: "lane_width", G.HALF_WIDTH: "half_width",
                    G.LANES_FORWARD: "lanes_forward", G.HOME_LANE: "home_lane", G.EGO_LENGTH: ego_length,
                    G.EGO_WIDTH: ego_width, G.DT_TRAFFIC: dt_traffic}, road)


def episode_tables(n_envs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ef, ei, eb) of E fresh episodes: zeros, but EXCURSION_START −1, MIN_TTC ``TTC_CAP`` and
    COLLIDED_WITH −1."""
    shape = (int(n_envs),)
    return (new_table(EF, shape, fill={EF.EXCURSION_START: -1.0, EF.MIN_TTC: TTC_CAP}),
            new_table(EI, shape, np.int64, fill={EI.COLLIDED_WITH: -1}),
            new_table(EB, shape, np.bool_))


def tracker_tables(n_envs: int, n_vehicles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vf, vi, vb) of the overtake tracker for E environments of N vehicles, all zero."""
    shape = (int(n_envs), int(n_vehicles))
    return new_table(VF, shape), new_table(VI, shape, np.int64), new_table(VB, shape, np.bool_)


def info_tables(n_envs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nf, ni, nb): the info tables of E environments (:class:`InfoF`, :class:`InfoI`,
    :class:`InfoB`), zeros until :func:`~overtake_env.envs.kernels.info_kernel` fills them."""
    shape = (int(n_envs),)
    return new_table(InfoF, shape), new_table(InfoI, shape, np.int64), new_table(InfoB, shape, np.bool_)
