"""Roads and traffic: a reference line with lanes, IDM/MOBIL traffic as batched arrays.

Everything is a pure function over numpy arrays with a leading environment axis E (a single
environment uses E = 1); the compiled step loops over environments and vehicles inside one kernel.

- :class:`Road` (from :class:`RoadConfig`): Frenet projection ``to_frenet(X, Y, yaw) -> (s, d,
  heading_error)``, ``to_global(s, d) -> (X, Y, heading)``, lanes (0 = rightmost lane of the ego's
  direction, the home lane; oncoming lanes after the forward ones).
- :class:`TrafficConfig`: every behavioural constant (IDM, MOBIL, classes, density, spawning).
- :func:`load_scenario` reads ``road:`` and ``traffic:`` of ``configs/env/<name>.yaml``;
  :func:`load_road_config`, :func:`load_traffic_config` take one section mapping.
- :func:`init_traffic`, :func:`step_traffic` on a :class:`TrafficState` with the ego as an
  :class:`EgoState`; :func:`relative_to_ego` for observations; :func:`ego_collision` (oriented
  rectangles, separating axes) returning the vehicle hit and the kind (rear-end, head-on, side).
"""

from overtake_env.traffic.collision import (
    COLLISION_KINDS,
    HEAD_ON,
    NO_COLLISION,
    REAR_END,
    SIDE,
    ego_collision,
    rectangles_overlap,
    traffic_collisions,
)
from overtake_env.traffic.params import (
    CAR,
    TRUCK,
    TrafficConfig,
    load_scenario,
    load_traffic_config,
)
from overtake_env.traffic.road import Road, RoadConfig, load_road_config
from overtake_env.traffic.simulation import (
    EgoRelative,
    EgoState,
    TrafficState,
    equilibrium_gap,
    equilibrium_speed,
    init_traffic,
    relative_to_ego,
    step_traffic,
)

__all__ = [
    "CAR",
    "COLLISION_KINDS",
    "HEAD_ON",
    "NO_COLLISION",
    "REAR_END",
    "SIDE",
    "TRUCK",
    "EgoRelative",
    "EgoState",
    "Road",
    "RoadConfig",
    "TrafficConfig",
    "TrafficState",
    "ego_collision",
    "equilibrium_gap",
    "equilibrium_speed",
    "init_traffic",
    "load_road_config",
    "load_scenario",
    "load_traffic_config",
    "rectangles_overlap",
    "relative_to_ego",
    "step_traffic",
    "traffic_collisions",
]
