"""Glue between the environment and the top-down renderer (:mod:`overtake_env.render`).

Imported only when an environment renders, so ``import overtake_env`` never loads pygame.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from overtake_env.envs.core import OvertakeSim
from overtake_env.render import Renderer, RoadGeometry, Scene, View
from overtake_env.traffic import TRUCK, Road

SAMPLE_SPACING = 2.0  # [m] between polyline points of the drawn road
EXTENSION = 300.0  # [m] drawn before s = 0 and after the end of the configured segments


def road_geometry(road: Road) -> RoadGeometry:
    """Polylines of the paved edges and lane markings of ``road`` in global coordinates."""
    s = np.arange(-EXTENSION, road.length + EXTENSION, SAMPLE_SPACING)

    def line(d: float) -> np.ndarray:
        X, Y, _ = road.to_global(s, np.full_like(s, d))
        return np.column_stack([X, Y])

    w = road.lane_width
    n = road.n_lanes
    edge = 0.5 * n * w
    lines: list[tuple[np.ndarray, str]] = [(line(-edge), "edge"), (line(edge), "edge")]
    for k in range(1, n):
        d = (k - 0.5 * n) * w
        # Solid between the two directions of a highway-style divided road, dashed between lanes.
        separates_directions = k == road.lanes_forward and road.lanes_forward > 1
        lines.append((line(d), "solid" if separates_directions else "dashed"))
    return RoadGeometry(left_edge=line(road.half_width), right_edge=line(-road.half_width),
                        lines=tuple(lines), shoulder_left=line(edge), shoulder_right=line(-edge),
                        lane_bounds=tuple(float(k - 0.5 * n) * w for k in range(n + 1)))


def scene(sim: OvertakeSim, rewards: Mapping[str, float], e: int = 0) -> Scene:
    """The current frame of environment ``e`` of ``sim``, with the reward terms of its last step."""
    sig = {k: v[e:e + 1] for k, v in sim.signals().items()}
    params = sim.params
    ego = np.array([sig["x"][0], sig["y"][0], sig["yaw"][0], params.length, params.width])
    tr = sim.traffic
    assert tr is not None, "reset() first"
    active = tr.active[e]
    X, Y, theta = sim.road.to_global(tr.s[e], tr.d[e])
    yaw = theta + tr.heading[e]
    vehicles = np.column_stack([X, Y, yaw, tr.length[e], tr.width[e]])[active]
    hit = int(sim.collided_with[e])
    collided = int(np.cumsum(active)[hit] - 1) if hit >= 0 and active[hit] else -1
    info = sim.info(e)
    # Renderer conventions: "speed", "steer" and "pedal" keys get bars (steer in [-1, 1] of δ_max);
    # keys starting with "r_" go to the reward panel.
    hud: dict[str, Any] = {
        "speed km/h": round(3.6 * info["speed"], 1),
        "steer": round(float(sig["steer"][0]) / params.max_steer, 3),
        "pedal": round(info["pedal"], 2),
        "t s": round(info["time"], 1),
        "lane": info["lane"],
        "overtakes": info["overtakes"],
    }
    for name, value in rewards.items():
        hud[f"r_{name}"] = round(value, 3)
    return Scene(ego=ego, vehicles=vehicles, oncoming=(tr.direction[e] < 0)[active],
                 is_truck=(tr.vehicle_class[e] == TRUCK)[active], hud=hud,
                 ego_steer=float(sig["steer"][0]), collided_with=collided,
                 ego_sd=np.array([sim.frenet_s[e], sim.frenet_d[e]]),
                 vehicles_sd=np.column_stack([tr.s[e], tr.d[e]])[active])


def render_frame(sim: OvertakeSim, rewards: Mapping[str, float], renderer: Renderer | None,
                 mode: str = "rgb_array", fps: int = 10, e: int = 0,
                 view: View | None = None) -> tuple[np.ndarray, Renderer]:
    """Draw environment ``e`` of ``sim``; creates the renderer (``mode``, ``fps``, ``view``) on first
    use. Returns (frame (H, W, 3) uint8, renderer)."""
    if renderer is None:
        renderer = Renderer(road_geometry(sim.road), mode=mode, render_fps=fps,
                            **asdict(view if view is not None else View()))
    return renderer.render(scene(sim, rewards, e)), renderer


def render_frames(sim: OvertakeSim, terms: np.ndarray, renderers: dict[int, Renderer], envs: Any,
                  fps: int, view: View | None = None) -> tuple[np.ndarray, ...]:
    """Frames of the environments ``envs`` of ``sim`` with the reward terms ``terms`` (E, 11) of their
    last step; ``renderers`` (env -> Renderer) is filled on first use and reused."""
    from overtake_env.envs.reward import REWARD_TERMS

    frames = []
    for e in envs:
        rewards = dict(zip(REWARD_TERMS, terms[e].tolist(), strict=True))
        frame, renderers[e] = render_frame(sim, rewards, renderers.get(e), fps=fps, e=e, view=view)
        frames.append(frame)
    return tuple(frames)
