"""The overtaking task as a batched simulation of E environments: :class:`OvertakeSim`.

Both the single :class:`~overtake_env.envs.OvertakeEnv` (E = 1) and the batched vector env step
this class, so they share one code path and, environment by environment, one random stream: each
environment owns a ``numpy.random.Generator`` seeded at its reset, and everything random about it
(start speed, traffic) is drawn from that generator alone.

One policy step is ``physics_per_policy`` vehicle-model steps. Every ``physics_per_traffic`` of
them the ego is projected onto the road (Frenet s, d, heading error), the traffic takes one IDM /
MOBIL step with the ego as a participant, and collisions, road departure, loss of control, the
overtake events and the per-second reward terms are evaluated. Termination latches: an
environment that terminated keeps integrating to the end of the policy step (it is reset before
its next step) but collects no further reward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from overtake_env.envs.config import EnvConfig
from overtake_env.envs.controllers import lane_steering, speed_pedal
from overtake_env.traffic import (
    COLLISION_KINDS,
    EgoState,
    Road,
    TrafficState,
    ego_collision,
    init_traffic,
    relative_to_ego,
    step_traffic,
)
from overtake_env.vehicle import get_model, load_vehicle

__all__ = ["EGO_FEATURES", "REWARD_TERMS", "TTC_CAP", "VEHICLE_FEATURES", "OvertakeSim", "StepResult"]

#: Names of the ego features of the observation, in order.
EGO_FEATURES = ("speed", "yaw_rate", "sideslip", "lane_offset", "heading_error", "steer", "lane",
                "road_position")
#: Names of the features of each observed vehicle, in order.
VEHICLE_FEATURES = ("presence", "ds", "dd", "dv", "length", "oncoming")
#: Names of the reward terms reported in ``info["rewards"]``.
REWARD_TERMS = ("overtake", "goback", "collision", "offroad", "lost_control", "speed", "oncoming",
                "comfort")
#: Time-to-collision reported when nothing is closing in [s].
TTC_CAP = 100.0
YAW_RATE_SCALE = 0.5  # [rad/s] observation scale
HEADING_SCALE = math.pi / 4  # [rad]
LENGTH_SCALE = 15.0  # [m]
RECYCLE_JUMP = 30.0  # [m] a vehicle whose s jumps by more than this in one traffic step was recycled

# Discrete meta-actions (highway-env's order).
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)
META_ACTIONS = ("LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER")


@dataclass
class StepResult:
    """Outcome of one policy step of E environments (all arrays have a leading axis E)."""

    observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    terms: dict[str, np.ndarray] = field(default_factory=dict)


class OvertakeSim:
    """E overtaking environments stepped together as arrays.

    :param config: the validated environment configuration.
    :param n_envs: E.
    """

    def __init__(self, config: EnvConfig, n_envs: int = 1) -> None:
        self.cfg = config
        self.E = int(n_envs)
        self.params = load_vehicle(config.vehicle, config.vehicle_overrides or None)
        self.p = self.params.to_array()
        self.model = get_model(config.vehicle_model)
        self.road = Road(config.road)
        self.dt = config.physics_dt
        self.dt_traffic = 1.0 / config.simulation.traffic_frequency
        self.nsub = self.model.substeps(self.dt)
        self.K_understeer = self.params.understeer_gradient
        self.obs_dim = len(EGO_FEATURES) + len(VEHICLE_FEATURES) * config.observation.vehicles_count
        self.discrete = config.action.type == "discrete"
        E = self.E
        self.x = np.zeros((E, self.model.n_states))
        self.deriv = np.zeros_like(self.x)
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(E)]
        self.traffic: TrafficState | None = None
        self.commands = np.zeros((E, 2))
        self.t = np.zeros(E)
        self._alloc_episode_arrays()

    # ------------------------------------------------------------------ state
    def _alloc_episode_arrays(self) -> None:
        E = self.E
        z = np.zeros
        self.done = z(E, dtype=bool)
        self.frenet_s = z(E)
        self.frenet_d = z(E)
        self.heading_error = z(E)
        self.lane = z(E, dtype=np.int64)
        self.prev_lane = z(E, dtype=np.int64)
        self.start_s = z(E)
        self.prev_ay = z(E)
        self.target_lane = z(E, dtype=np.int64)
        self.target_speed = z(E, dtype=np.int64)
        # Episode metrics.
        self.overtakes = z(E, dtype=np.int64)
        self.returns_home = z(E, dtype=np.int64)
        self.passes_this_excursion = z(E, dtype=np.int64)
        self.excursion_start = np.full(E, -1.0)
        self.time_oncoming = z(E)
        self.time_out_of_home = z(E)
        self.min_ttc = np.full(E, TTC_CAP)
        self.peak_ay = z(E)
        self.peak_jerk = z(E)
        self.collision_kind = z(E, dtype=np.int64)
        self.collided_with = np.full(E, -1, dtype=np.int64)
        self.offroad = z(E, dtype=bool)
        self.lost_control = z(E, dtype=bool)
        self.pass_durations: list[list[float]] = [[] for _ in range(E)]
        self.passing = None  # (E, N) bool, set at reset
        self.pass_lane = None

    def reset(self, mask: np.ndarray | None = None, seeds: list[int | None] | None = None) -> np.ndarray:
        """Start new episodes in the environments where ``mask`` is True (all by default).

        :param mask: (E,) bool.
        :param seeds: one seed (or None) per environment in the mask, in order; a seed re-creates that
            environment's generator, None keeps drawing from the current one.
        :return: (E, obs_dim) observations (rows outside the mask are those of the current state).
        """
        E, cfg = self.E, self.cfg
        mask = np.ones(E, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        idx = np.flatnonzero(mask)
        seeds = [None] * len(idx) if seeds is None else list(seeds)
        n_vehicles = cfg.traffic_vehicles
        new_rows: list[TrafficState] = []
        for e, seed in zip(idx, seeds, strict=True):
            if seed is not None:
                self.rngs[e] = np.random.default_rng(seed)
            rng = self.rngs[e]
            lo, hi = cfg.episode.initial_speed
            v0 = float(rng.uniform(lo, hi))
            s0 = cfg.traffic.range_behind + 50.0
            d0 = float(self.road.lane_center(self.road.home_lane))
            X, Y, th = self.road.to_global(np.array([s0]), np.array([d0]))
            row = self.model.initial_state(self.params, np.array([v0]), th)
            names = self.model.state_names
            row[0, names.index("x")] = X[0]
            row[0, names.index("y")] = Y[0]
            self.x[e] = row[0]
            tr = init_traffic(self.road, cfg.traffic, rng, ego_s=s0, ego_speed=v0, n_envs=1,
                              ego_d=d0, ego_length=self.params.length, n_vehicles=n_vehicles)
            new_rows.append(tr)
            self.t[e] = 0.0
            self.start_s[e] = s0
        if new_rows:
            self._merge_traffic(idx, new_rows)
        self._reset_episode_rows(idx)
        self._project()
        self.prev_lane[idx] = self.lane[idx]
        speed = self._signals()["vx"]
        if self.discrete:
            ts = np.asarray(cfg.action.target_speeds)
            self.target_lane[idx] = self.lane[idx]
            self.target_speed[idx] = np.argmin(np.abs(ts[None, :] - speed[idx, None]), axis=1)
        self.commands[idx] = 0.0
        return self.observe()

    def _merge_traffic(self, idx: np.ndarray, rows: list[TrafficState]) -> None:
        fields = TrafficState.__dataclass_fields__
        sizes = {r.n_vehicles for r in rows}
        if self.traffic is not None and len(idx) < self.E:
            sizes.add(self.traffic.n_vehicles)
        if len(sizes) > 1:
            raise ValueError("every environment of a batch needs the same number of vehicles: "
                             "set traffic_vehicles in the config")
        if len(idx) == self.E:
            self.traffic = TrafficState(**{f: np.concatenate([getattr(r, f) for r in rows], axis=0)
                                           for f in fields})
        elif self.traffic is None:
            raise RuntimeError("the first reset must reset every environment")
        else:
            for e, r in zip(idx, rows, strict=True):
                for f in fields:
                    getattr(self.traffic, f)[e] = getattr(r, f)[0]
        N = self.traffic.n_vehicles
        if self.passing is None or self.passing.shape != (self.E, N):
            self.passing = np.zeros((self.E, N), dtype=bool)
            self.pass_lane = np.zeros((self.E, N), dtype=np.int64)
            self.follow = np.zeros((self.E, N), dtype=bool)
        self.passing[idx] = False
        self.pass_lane[idx] = 0
        self.follow[idx] = False

    def _reset_episode_rows(self, idx: np.ndarray) -> None:
        for name in ("overtakes", "returns_home", "passes_this_excursion", "time_oncoming",
                     "time_out_of_home", "peak_ay", "peak_jerk", "prev_ay", "collision_kind"):
            getattr(self, name)[idx] = 0
        self.done[idx] = False
        self.offroad[idx] = False
        self.lost_control[idx] = False
        self.collided_with[idx] = -1
        self.excursion_start[idx] = -1.0
        self.min_ttc[idx] = TTC_CAP
        for e in idx:
            self.pass_durations[e] = []

    # ------------------------------------------------------------------ helpers
    def _signals(self) -> dict[str, np.ndarray]:
        return self.model.signals_fn(self.x, self.deriv, self.params)

    def _project(self) -> None:
        sig = self._signals()
        s, d, he = self.road.to_frenet(sig["x"], sig["y"], sig["yaw"])
        self.frenet_s[:] = s
        self.frenet_d[:] = d
        self.heading_error[:] = he
        self.lane[:] = self.road.lane_index(d)

    def _ego(self, sig: dict[str, np.ndarray]) -> EgoState:
        return EgoState.make(self.frenet_s, self.frenet_d, sig["speed"],
                             self.heading_error + sig["sideslip"], self.params.length,
                             self.params.width, n_envs=self.E)

    def action_commands(self, actions: np.ndarray) -> None:
        """Turn the agents' actions (E, 2) floats or (E,) ints into commands / controller targets."""
        cfg = self.cfg.action
        if self.discrete:
            a = np.asarray(actions).reshape(self.E)
            n_lanes = self.road.lanes_forward + self.road.lanes_oncoming
            self.target_lane = np.where(a == LANE_LEFT, np.minimum(self.target_lane + 1, n_lanes - 1),
                                        self.target_lane)
            self.target_lane = np.where(a == LANE_RIGHT, np.maximum(self.target_lane - 1, 0),
                                        self.target_lane)
            n_speeds = len(cfg.target_speeds)
            self.target_speed = np.where(a == FASTER, np.minimum(self.target_speed + 1, n_speeds - 1),
                                         self.target_speed)
            self.target_speed = np.where(a == SLOWER, np.maximum(self.target_speed - 1, 0),
                                         self.target_speed)
        else:
            a = np.asarray(actions, dtype=np.float64).reshape(self.E, 2)
            self.commands[:, 0] = np.clip(a[:, 0], -1.0, 1.0) * cfg.steer_scale
            self.commands[:, 1] = np.clip(a[:, 1], -1.0, 1.0)

    def _controller_commands(self, sig: dict[str, np.ndarray]) -> None:
        cfg = self.cfg.action
        d_target = self.road.lane_center(self.target_lane)
        kappa = self.road.curvature(self.frenet_s)
        self.commands[:, 0] = lane_steering(self.frenet_d, d_target, self.heading_error, sig["vx"], kappa,
                                            self.params, cfg, self.K_understeer)
        target = np.asarray(cfg.target_speeds)[self.target_speed]
        self.commands[:, 1] = speed_pedal(sig["vx"], target, self.params, cfg)

    # ------------------------------------------------------------------ step
    def step(self, actions: np.ndarray) -> StepResult:
        """One policy step of every environment."""
        cfg = self.cfg
        rw = cfg.reward
        E = self.E
        terms = {name: np.zeros(E) for name in REWARD_TERMS}
        alive = ~self.done
        self.action_commands(actions)
        per_traffic = cfg.physics_per_traffic
        v_lim = self.road.speed_limit
        oncoming_lanes = np.asarray(self.road.oncoming_lanes, dtype=np.int64)
        sig = self._signals()
        for k in range(cfg.physics_per_policy):
            if self.discrete and k % per_traffic == 0:
                self._controller_commands(sig)
            self.model.step(self.x, self.commands, self.p, self.dt, self.nsub, self.deriv)
            if (k + 1) % per_traffic:
                continue
            # ---- traffic-rate evaluation
            sig = self._signals()
            self._project()
            ego = self._ego(sig)
            old_s = self.traffic.s.copy()
            old_active = self.traffic.active.copy()
            for e in range(E):
                # One generator per environment: batched and single runs draw the same numbers.
                row = TrafficState(**{f: getattr(self.traffic, f)[e:e + 1]
                                      for f in TrafficState.__dataclass_fields__})
                ego_e = EgoState(*(getattr(ego, f)[e:e + 1] for f in EgoState.__dataclass_fields__))
                step_traffic(row, self.road, cfg.traffic, ego_e, self.dt_traffic, self.rngs[e], inplace=True)
            recycled = (np.abs(self.traffic.s - old_s) > RECYCLE_JUMP) | (self.traffic.active != old_active)
            ego = self._ego(sig)
            live = alive & ~self.done
            dt = self.dt_traffic
            self.t += dt
            # Collisions, road departure, loss of control.
            hit, kind = ego_collision(self.traffic, ego)
            collided = live & (hit >= 0)
            offroad = live & ~self.road.on_paved_road(self.frenet_d, 0.0)
            lost = live & ((np.abs(sig["sideslip"]) > cfg.episode.max_sideslip)
                           | (np.abs(self.heading_error) > cfg.episode.max_heading_error))
            self.collided_with = np.where(collided, hit, self.collided_with)
            self.collision_kind = np.where(collided, kind, self.collision_kind)
            self.offroad |= offroad & ~collided
            self.lost_control |= lost & ~collided & ~offroad
            terms["collision"] -= rw.K_collision * collided
            terms["offroad"] -= rw.K_offroad * (offroad & ~collided)
            terms["lost_control"] -= rw.K_lost_control * (lost & ~collided & ~offroad)
            # Per-second terms.
            in_oncoming = np.isin(self.lane, oncoming_lanes)
            speed_track = np.clip(1.0 - np.abs(sig["vx"] - v_lim) / v_lim, 0.0, 1.0)
            ay = sig["lateral_accel"]
            jerk = (ay - self.prev_ay) / dt
            self.prev_ay = ay.copy()
            comfort = (np.maximum(np.abs(ay) - rw.comfort_accel_threshold, 0) / rw.comfort_accel_threshold
                       + np.maximum(np.abs(jerk) - rw.comfort_jerk_threshold, 0) / rw.comfort_jerk_threshold)
            terms["speed"] += live * rw.K_speed * speed_track * dt
            terms["oncoming"] -= live * rw.K_oncoming * in_oncoming * dt
            terms["comfort"] -= live * rw.K_comfort * comfort * dt
            self.time_oncoming += live * in_oncoming * dt
            self.time_out_of_home += live * (self.lane != self.road.home_lane) * dt
            self.peak_ay = np.where(live, np.maximum(self.peak_ay, np.abs(ay)), self.peak_ay)
            self.peak_jerk = np.where(live, np.maximum(self.peak_jerk, np.abs(jerk)), self.peak_jerk)
            self._update_ttc(ego, live)
            passed, returned = self._update_overtakes(ego, recycled, live)
            terms["overtake"] += rw.K_overtake * passed
            terms["goback"] += rw.K_goback * returned
            self.done |= collided | offroad | lost
        reward = np.zeros(E)
        for v in terms.values():
            reward += v
        terminated = self.done & alive
        truncated = ~self.done & (self.t >= cfg.episode.duration - 1e-9)
        return StepResult(self.observe(), reward, terminated, truncated & alive, terms)

    def _update_ttc(self, ego: EgoState, live: np.ndarray) -> None:
        rel = relative_to_ego(self.traffic, ego)
        overlap = rel.active & (np.abs(rel.dd) < 0.5 * (ego.width[:, None] + rel.width))
        gap = np.abs(rel.ds) - 0.5 * (ego.length[:, None] + rel.length)
        closing = np.where(rel.ds > 0, -rel.dv, rel.dv)
        ok = overlap & (closing > 0.1) & (gap > 0)
        ttc = np.where(ok, gap / np.where(ok, closing, 1.0), TTC_CAP)
        nearest = ttc.min(axis=1, initial=TTC_CAP)
        self.min_ttc = np.where(live, np.minimum(self.min_ttc, nearest), self.min_ttc)

    def _update_overtakes(self, ego: EgoState, recycled: np.ndarray, live: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        """Overtake events (``overtaking-task.md``): returns (vehicles passed (E,), returned home (E,))."""
        rw = self.cfg.reward
        tr = self.traffic
        ego_lane = self.lane[:, None]
        same_dir = (tr.direction > 0) & tr.active & ~recycled
        ds = tr.s - ego.s[:, None]  # > 0: vehicle ahead
        in_its_lane = ego_lane == tr.lane
        behind = (ds > 0) & (ds < rw.overtake_start_distance)
        # Start: the ego was following j in j's lane and has left it, j still ahead.
        start = self.follow & ~in_its_lane & (ds > 0) & same_dir & ~self.passing
        self.passing = (self.passing | start) & same_dir
        self.pass_lane = np.where(start, ego_lane, np.where(self.passing,
                                                            np.maximum(self.pass_lane, ego_lane), 0))
        # Abort: back in j's lane while still behind it.
        self.passing &= ~(in_its_lane & (ds > 0))
        # Complete: rear bumper ahead of j's front bumper by the margin, in a lane right of the pass lane.
        ahead = (-ds - 0.5 * (ego.length[:, None] + tr.length)) > rw.overtake_margin
        done = self.passing & ahead & (ego_lane < self.pass_lane) & live[:, None]
        self.passing &= ~done
        self.follow = behind & in_its_lane & same_dir
        n_passed = done.sum(axis=1)
        self.overtakes += n_passed
        self.passes_this_excursion += n_passed
        # Going back: returning to the home lane after at least one pass in this excursion.
        home = self.road.home_lane
        left_home = (self.prev_lane == home) & (self.lane != home)
        self.excursion_start = np.where(left_home, self.t, self.excursion_start)
        back = live & (self.prev_lane != home) & (self.lane == home)
        returned = back & (self.passes_this_excursion > 0)
        for e in np.flatnonzero(returned):
            self.pass_durations[e].append(float(self.t[e] - max(self.excursion_start[e], 0.0)))
        self.returns_home += returned
        self.passes_this_excursion = np.where(back, 0, self.passes_this_excursion)
        self.prev_lane = self.lane.copy()
        return n_passed.astype(np.float64), returned

    # ------------------------------------------------------------------ observation
    def observe(self) -> np.ndarray:
        """(E, obs_dim) float32 in [-1, 1]; features documented in :class:`OvertakeEnv`."""
        cfg = self.cfg.observation
        sig = self._signals()
        road = self.road
        E, K = self.E, cfg.vehicles_count
        obs = np.zeros((E, self.obs_dim))
        lane_c = road.lane_center(self.lane)
        obs[:, 0] = sig["vx"] / cfg.speed_scale
        obs[:, 1] = sig["yaw_rate"] / YAW_RATE_SCALE
        obs[:, 2] = sig["sideslip"] / self.cfg.episode.max_sideslip
        obs[:, 3] = (self.frenet_d - lane_c) / (0.5 * road.lane_width)
        obs[:, 4] = self.heading_error / HEADING_SCALE
        obs[:, 5] = sig["steer"] / self.params.max_steer
        obs[:, 6] = self.lane / max(road.n_lanes - 1, 1)
        obs[:, 7] = self.frenet_d / road.half_width
        if self.traffic is not None and self.traffic.n_vehicles:
            rel = relative_to_ego(self.traffic, self._ego(sig))
            dist = np.where(rel.active & (np.abs(rel.ds) <= cfg.longitudinal_range), np.abs(rel.ds), np.inf)
            order = np.argsort(dist, axis=1, kind="stable")[:, :K]
            rows = np.arange(E)[:, None]
            present = np.isfinite(dist[rows, order])
            feats = np.stack([
                present.astype(np.float64),
                rel.ds[rows, order] / cfg.longitudinal_range,
                rel.dd[rows, order] / cfg.lateral_scale,
                rel.dv[rows, order] / cfg.speed_scale,
                rel.length[rows, order] / LENGTH_SCALE,
                rel.oncoming[rows, order].astype(np.float64),
            ], axis=-1) * present[..., None]
            k = feats.shape[1]
            obs[:, len(EGO_FEATURES):len(EGO_FEATURES) + k * len(VEHICLE_FEATURES)] = feats.reshape(E, -1)
        np.clip(obs, -1.0, 1.0, out=obs)
        return np.nan_to_num(obs, nan=0.0, posinf=1.0, neginf=-1.0).astype(np.float32)

    # ------------------------------------------------------------------ info
    def info(self, e: int) -> dict[str, Any]:
        """What evaluation needs about environment ``e`` (cumulative over the episode)."""
        sig = self._signals()
        kind = int(self.collision_kind[e])
        return {
            "time": float(self.t[e]),
            "overtakes": int(self.overtakes[e]),
            "returns_home": int(self.returns_home[e]),
            "collision": bool(self.collided_with[e] >= 0),
            "collision_kind": COLLISION_KINDS[kind] if 0 <= kind < len(COLLISION_KINDS) else str(kind),
            "offroad": bool(self.offroad[e]),
            "lost_control": bool(self.lost_control[e]),
            "time_in_oncoming": float(self.time_oncoming[e]),
            "time_out_of_home": float(self.time_out_of_home[e]),
            "distance": float(self.frenet_s[e] - self.start_s[e]),
            "min_ttc": float(self.min_ttc[e]),
            "speed": float(sig["speed"][e]),
            "lane": int(self.lane[e]),
            "s": float(self.frenet_s[e]),
            "d": float(self.frenet_d[e]),
            "lateral_accel": float(sig["lateral_accel"][e]),
            "peak_lateral_accel": float(self.peak_ay[e]),
            "peak_jerk": float(self.peak_jerk[e]),
            "pass_durations": list(self.pass_durations[e]),
            "steer": float(self.commands[e, 0]),
            "pedal": float(self.commands[e, 1]),
        }
