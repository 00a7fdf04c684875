"""Column names of the traffic and ego state tables (:mod:`overtake_env.tables`).

Kept apart from :mod:`overtake_env.traffic.simulation` so that the compiled kernels, which that
module imports, can name the columns too.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["EG", "TB", "TF", "TI"]


class TF(IntEnum):
    """Float columns of the traffic table :attr:`TrafficState.f` (units in :class:`TrafficState`)."""

    S = 0
    D = 1
    SPEED = 2
    LANE_CHANGE_TIME = 3
    LANE_CHANGE_FROM = 4
    D_DOT = 5
    COOLDOWN = 6
    LENGTH = 7
    WIDTH = 8
    DESIRED_SPEED = 9
    DELTA = 10
    TIME_HEADWAY = 11
    ACCELERATION = 12


class TI(IntEnum):
    """Integer columns of the traffic table :attr:`TrafficState.i`."""

    DIRECTION = 0
    LANE = 1
    TARGET_LANE = 2
    VEHICLE_CLASS = 3
    SPAWN_END = 4


class TB(IntEnum):
    """Boolean columns of the traffic table :attr:`TrafficState.b`."""

    ACTIVE = 0


class EG(IntEnum):
    """Columns of the ego table :attr:`EgoState.t`."""

    S = 0
    D = 1
    SPEED = 2
    HEADING = 3
    LENGTH = 4
    WIDTH = 5
