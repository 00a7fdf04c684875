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

import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from overtake_env.arrays import all_finite
from overtake_env.envs import kernels as kern
from overtake_env.envs.config import EnvConfig
from overtake_env.envs.controllers import (
    MANOEUVRES,
    controller_constants,
    controller_kernel,
    lateral_kernel,
    lateral_span,
    manoeuvre_constants,
    manoeuvre_kernel,
)
from overtake_env.envs.observation import (
    EGO_FEATURES,
    LANE_FEATURES,
    VEHICLE_FEATURES,
    observation_dim,
    observation_vector,
    observe_kernel,
)
from overtake_env.envs.reward import (
    REWARD_TERMS,
    TTC_CAP,
    Term,
    progress_potential_kernel,
    reward_vector,
)
from overtake_env.envs.state import (
    EB,
    EF,
    EI,
    VB,
    VF,
    VI,
    G,
    InfoB,
    InfoF,
    InfoI,
    episode_tables,
    info_tables,
    road_vector,
    tracker_tables,
)
from overtake_env.tables import with_columns
from overtake_env.traffic import COLLISION_KINDS, EgoState, Road, TrafficState, init_traffic
from overtake_env.traffic import kernels as traffic_kernels
from overtake_env.traffic.geometry import to_global_point
from overtake_env.traffic.simulation import _cfg_array, _init_rows, _lane_counts
from overtake_env.vehicle import get_model, load_vehicle
from overtake_env.vehicle.dstp import dstp_repeat

__all__ = ["EGO_FEATURES", "LANE_FEATURES", "REWARD_TERMS", "TTC_CAP", "VEHICLE_FEATURES",
           "NonFiniteStepError", "OvertakeSim", "StepResult", "observation_dim"]

# Discrete meta-actions (highway-env's order).
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)
META_ACTIONS = ("LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER")


#: The keys of an env's ``info`` (besides ``rewards``), in order.
#: ``action.type: lateral``: |a₀| above it starts a change to the next lane left (a₀ > 0) or right.
LATERAL_THRESHOLD = 0.5

INFO_KEYS = ("time", "overtakes", "returns_home", "manoeuvres", "success", "collision", "collision_kind",
             "offroad", "lost_control", "time_in_oncoming", "time_out_of_home", "distance", "min_ttc",
             "speed", "lane", "s", "d", "lateral_accel", "peak_lateral_accel", "peak_jerk", "pass_durations",
             "steer", "pedal", "episode_rewards")
#: Where each info entry comes from: the info tables' columns (``InfoF``, ``InfoI``, ``InfoB``, in
#: that order), then the entries that are not numbers.
_INFO_SOURCES = (*(c.name.lower() for c in (*InfoF, *InfoI, *InfoB)), "collision_kind", "pass_durations",
                 "episode_rewards")
#: picks the info entries, in INFO_KEYS order, out of one list in _INFO_SOURCES order
_INFO_PICK = operator.itemgetter(*(_INFO_SOURCES.index(key) for key in INFO_KEYS))
_KIND_NAMES = np.array(COLLISION_KINDS, dtype=object)
#: (E,) object array of lists -> (E,) object array of copies of them
_copy_lists = np.frompyfunc(list, 1, 1)


@dataclass
class StepResult:
    """Outcome of one policy step of E environments (all arrays have a leading axis E)."""

    observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    #: (E, 11) reward terms of the step, columns in the order of ``REWARD_TERMS`` (a view: copy to keep)
    terms: np.ndarray


class NonFiniteStepError(FloatingPointError):
    """A step produced a NaN or inf (vehicle state, observation or reward): the message names the
    environment, the time and the vehicle parameter set. Never returned as a reward."""


@with_columns(ef=EF, ei=EI, eb=EB, vf=VF, vi=VI, vb=VB)
class OvertakeSim:
    """E overtaking environments stepped together as arrays.

    The state beyond the vehicle model's ``x`` (E, n_states) and the traffic is in the tables of
    :mod:`overtake_env.envs.state`: ``ef``, ``ei``, ``eb`` (episode) and ``vf``, ``vi``, ``vb``
    (the overtake tracker, per traffic vehicle); every column is also an attribute
    (``sim.frenet_s`` is the (E,) view ``sim.ef[EF.FRENET_S]``).

    :param config: the validated environment configuration.
    :param n_envs: E.
    """

    # The columns that @with_columns makes attributes (Column descriptors), declared for type checkers:
    # annotations only, they add no class attribute (tests/test_typing.py checks that they name the
    # columns of the tables exactly). (E,) views of ef, ei, eb:
    frenet_s: np.ndarray
    frenet_d: np.ndarray
    heading_error: np.ndarray
    start_s: np.ndarray
    prev_ay: np.ndarray
    t: np.ndarray
    potential: np.ndarray
    excursion_start: np.ndarray
    time_oncoming: np.ndarray
    time_out_of_home: np.ndarray
    min_ttc: np.ndarray
    peak_ay: np.ndarray
    peak_jerk: np.ndarray
    pass_time: np.ndarray
    lateral_target: np.ndarray
    lane: np.ndarray
    prev_lane: np.ndarray
    target_lane: np.ndarray
    target_speed: np.ndarray
    modes: np.ndarray
    overtakes: np.ndarray
    returns_home: np.ndarray
    manoeuvres: np.ndarray
    return_lane: np.ndarray
    passes_excursion: np.ndarray
    collision_kind: np.ndarray
    collided_with: np.ndarray
    done: np.ndarray
    offroad: np.ndarray
    lost_control: np.ndarray
    returned_now: np.ndarray
    # (E, N) views of vf, vi, vb:
    old_s: np.ndarray
    pass_lane: np.ndarray
    passing: np.ndarray
    follow: np.ndarray
    old_active: np.ndarray

    def __init__(self, config: EnvConfig, n_envs: int = 1) -> None:
        self.cfg = config
        self.E = E = int(n_envs)
        self.params = load_vehicle(config.vehicle, config.vehicle_overrides or None)
        self.p = self.params.to_array()
        self.model = get_model(config.vehicle_model)
        if self.model.state_names[:6] != ("x", "y", "yaw", "vx", "vy", "yaw_rate"):
            raise ValueError(f"vehicle model {self.model.name!r}: the first six states must be "
                             "x, y, yaw, vx, vy, yaw_rate")
        self.steer_index = self.model.state_names.index("steer")
        self.road = Road(config.road)
        self.seg = np.ascontiguousarray(self.road.segment_table)
        self.dt = config.physics_dt
        self.dt_traffic = 1.0 / config.simulation.traffic_frequency
        self.nsub = self.model.substeps(self.dt)
        self.obs_dim = observation_dim(config)
        #: integer actions: the 5 meta-actions (``discrete``) or the manoeuvre decisions (``manoeuvre``)
        self.discrete = config.action.type in ("discrete", "manoeuvre")
        self.manoeuvre = config.action.type == "manoeuvre"
        #: ``lateral``: [lane command, pedal], the lane controller steers
        self.lateral = config.action.type == "lateral"
        #: the controllers turn targets into commands every traffic interval
        self.controlled = self.discrete or self.lateral
        self.n_actions = len(MANOEUVRES) if self.manoeuvre else len(META_ACTIONS)
        self.traffic_cfg = _cfg_array(config.traffic)
        self.controller_c = controller_constants(config.action, self.params)
        self.manoeuvre_c = manoeuvre_constants(config.action, config.road.speed_limit)
        self.target_speeds = np.asarray(config.action.target_speeds, dtype=np.float64)
        self.lane_centers = np.ascontiguousarray(self.road.lane_centers, dtype=np.float64)
        self.lane_dirs = np.ascontiguousarray(self.road.lane_directions)
        self.lateral_d = lateral_span(self.road)  # the span of d* [m] (lateral)
        self.reward_params = reward_vector(config)
        self.geo = road_vector(self.road, self.params.length, self.params.width, self.dt_traffic)
        self.obs_c = observation_vector(config, self.params.max_steer)
        self.progress_weight = float(config.reward.K_progress)
        self._traffic_counts = _lane_counts(self.road, config.traffic, config.traffic_vehicles)  # per lane
        self.x = np.zeros((E, self.model.n_states))
        self.deriv = np.zeros_like(self.x)
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(E)]
        self.traffic: TrafficState | None = None
        self.commands = np.zeros((E, 2))
        self.ego = EgoState.make(0.0, 0.0, 0.0, 0.0, self.params.length, self.params.width, n_envs=E)
        self.terms = np.zeros((E, len(REWARD_TERMS)))
        self._obs = np.zeros((E, self.obs_dim))
        self.nf, self.ni, self.nb = info_tables(E)  # the numbers of the info, filled when it is read
        self._poses: dict[tuple[float, float], tuple[float, float, float]] = {}  # see _start_pose
        self._all_rows = np.arange(E)
        self._no_skip = np.zeros(E, dtype=np.bool_)
        # Config-derived numbers a step reads (read once: a config property costs µs per step).
        self._per_traffic = config.physics_per_traffic
        #: the single env on the DSTP without controllers: a policy step's intervals run in one compiled
        #: call. It saves the calls' fixed cost (whole env steps 1.38x as fast on one env) but its code
        #: runs batches slower (0.89x on 16 and 64 envs; same process, alternating, 2026-12-17)
        self._fused_dstp = self.model.repeat_fn is dstp_repeat and not self.controlled and E == 1
        self._n_traffic = config.physics_per_policy // self._per_traffic
        self._uniform_shape = (self._n_traffic, config.traffic.max_spawns_per_step,
                               traffic_kernels.N_SPAWN_UNIFORMS)
        self._steer_scale = float(config.action.steer_scale)
        self._t_end = config.episode.duration - 1e-9
        self._home_d = float(self.lane_centers[int(self.geo[G.HOME_LANE])])  # the home lane's centre [m]
        self._alloc_episode_arrays()

    # ------------------------------------------------------------------ state
    def _alloc_episode_arrays(self) -> None:
        E = self.E
        self.ef, self.ei, self.eb = episode_tables(E)
        self._alloc_tracker(0)
        self.episode_terms = np.zeros((E, len(REWARD_TERMS)))  # reward terms summed over the episode
        self.pass_durations: list[list[float]] = [[] for _ in range(E)]

    def _alloc_tracker(self, n_vehicles: int) -> None:
        self.vf, self.vi, self.vb = tracker_tables(self.E, n_vehicles)

    def reset(self, mask: np.ndarray | None = None, seeds: Sequence[int | None] | None = None) -> np.ndarray:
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
        N = int(self._traffic_counts.sum())  # vehicles per environment
        speeds = np.empty(len(idx))
        uniforms = np.empty((len(idx), N, 5))
        s0 = cfg.traffic.range_behind + 50.0
        home_d = float(self.road.lane_center(self.road.home_lane))
        d0 = np.full(len(idx), home_d)
        p_pass = cfg.episode.start_in_passing_lane
        passing_lane = min(self.road.home_lane + 1, self.road.n_lanes - 1)
        lo, hi = cfg.episode.initial_speed
        prog_lo, prog_hi = cfg.episode.start_pass_progress
        lat_lo, lat_hi = cfg.episode.start_lateral
        partway = (lat_lo, lat_hi) != (1.0, 1.0)  # starts part-way through the pull-out are drawn
        passing_d = float(self.road.lane_center(passing_lane))
        progress = np.zeros(len(idx))
        for k, (e, seed) in enumerate(zip(idx, seeds, strict=True)):
            if seed is not None:
                self.rngs[e] = np.random.default_rng(seed)
            rng = self.rngs[e]
            if getattr(self, "_upos", None) is not None:
                self._upos[e] = self.UNIFORM_BLOCK  # numbers of the old episode are not used
            # Each environment draws from its own generator, in this order: start speed, (start lane,)
            # traffic.
            speeds[k] = rng.uniform(lo, hi)
            if p_pass > 0.0 and rng.random() < p_pass:
                d0[k] = passing_d
                if prog_hi > 0.0:
                    progress[k] = rng.uniform(prog_lo, prog_hi)
                if partway:
                    d0[k] = home_d + rng.uniform(lat_lo, lat_hi) * (passing_d - home_d)
            rng.random(out=uniforms[k])
        if len(idx):
            # Traffic is placed around an ego part-way across as around one in the home lane: its leader
            # keeps the usual start gap, and no home-lane vehicle is placed beside it.
            placed_d = np.where(d0 == passing_d, d0, home_d) if partway else d0
            # (n, 3): X, Y, θ; a start part-way across is not cached (its d is drawn)
            pose = np.array([self._start_pose(s0, d) if d in (home_d, passing_d)
                             else to_global_point(s0, d, self.seg) for d in d0.tolist()])
            rows = self.model.initial_state(self.params, speeds, np.ascontiguousarray(pose[:, 2]))
            rows[:, 0] = pose[:, 0]
            rows[:, 1] = pose[:, 1]
            self.x[idx] = rows
            self.deriv[idx] = 0.0
            self.t[idx] = 0.0
            self.start_s[idx] = s0
            if self.traffic is None or len(idx) == E:
                new = init_traffic(self.road, cfg.traffic, None, ego_s=s0, ego_speed=speeds, n_envs=len(idx),
                                   ego_d=placed_d, ego_length=self.params.length,
                                   n_vehicles=cfg.traffic_vehicles, uniforms=uniforms)
                self._merge_traffic(idx, new)
            else:  # what init_traffic + _merge_traffic do, straight into the rows
                n = len(idx)
                _init_rows(self.traffic, idx, uniforms, self._traffic_counts, self.lane_centers,
                           self.lane_dirs, float(self.road.lane_width), np.full(n, s0), placed_d,
                           speeds, float(self.params.length), self.traffic_cfg)
                self.passing[idx] = False
                self.pass_lane[idx] = 0
                self.follow[idx] = False
            if prog_hi > 0.0:
                self._advance_starts(idx, progress, d0, speeds, home_d)
        self._reset_episode_rows(idx)
        self._project()
        self.prev_lane[idx] = self.lane[idx]
        if p_pass > 0.0:  # passes under way for a start in the passing lane (or across the lane line)
            self._start_passes(idx[self.lane[idx] != self.road.home_lane])
        self.modes[idx] = 0
        if self.discrete:
            self.target_lane[idx] = self.lane[idx]
            speed = self.x[idx, 3]
            self.target_speed[idx] = np.argmin(np.abs(self.target_speeds[None, :] - speed[:, None]), axis=1)
        if self.lateral:
            self.lateral_target[idx] = self.frenet_d[idx]
        self.commands[idx] = 0.0
        self.terms[idx] = 0.0
        self.episode_terms[idx] = 0.0
        if self.progress_weight:
            self.potential[idx] = self.progress_weight * self._potential(idx)[idx]
        obs = self.observe(idx)
        if not all_finite(self.potential, obs, self.x):  # a start state the model cannot integrate
            raise NonFiniteStepError(self._non_finite_message(obs, np.zeros(E)))
        return obs

    def _start_pose(self, s: float, d: float) -> tuple[float, float, float]:
        """(X, Y, θ) of the road point (s, d) where episodes start, computed once per point (every
        reset starts at the same s, in the home or the passing lane)."""
        key = (s, d)
        if key not in self._poses:
            self._poses[key] = to_global_point(s, d, self.seg)
        return self._poses[key]

    #: Free bumper-to-bumper distance [m] in its lane that a start moved by start_pass_progress needs.
    START_CLEARANCE = 10.0

    def _advance_starts(self, idx: np.ndarray, progress: np.ndarray, d0: np.ndarray, speeds: np.ndarray,
                        home_d: float) -> None:
        """Move the ego of each environment ``idx[k]`` with ``progress[k]`` = p > 0 forward along its
        lane so that the pass of the nearest same-direction vehicle j ahead in the home lane is the
        fraction p under way: with Δs₀ = s_j − s the centre distance at the usual start and
        Δs₁ = −(L_j + L)/2 − margin that of a completed pass, the ego starts at Δs = (1 − p) Δs₀ + p Δs₁
        (``episode.start_pass_progress``). Without such a vehicle within ``overtake_start_distance``, or
        with a vehicle of the ego's own lane within ``START_CLEARANCE`` [m] (bumper to bumper) of
        where it would start, the start is kept."""
        tr = self.traffic
        assert tr is not None, "reset() first"
        L, margin = float(self.params.length), float(self.cfg.reward.overtake_margin)
        half_lane = 0.5 * float(self.road.lane_width)
        for k in np.flatnonzero(progress > 0.0):
            e = idx[k]
            s = float(self.start_s[e])
            ds = tr.s[e] - s
            ahead = (tr.active[e] & (tr.direction[e] > 0) & (np.abs(tr.d[e] - home_d) < half_lane)
                     & (ds > 0.0) & (ds < self.cfg.reward.overtake_start_distance))
            if not ahead.any():
                continue
            j = int(np.flatnonzero(ahead)[np.argmin(ds[ahead])])
            done_ds = -0.5 * (float(tr.length[e, j]) + L) - margin
            s_new = s + progress[k] * (float(ds[j]) - done_ds)
            # no vehicle of the ego's own lane (highway traffic, an oncoming car) where it would land
            in_lane = tr.active[e] & (np.abs(tr.d[e] - d0[k]) < half_lane)
            clear = 0.5 * (tr.length[e] + L) + self.START_CLEARANCE
            if np.any(in_lane & (np.abs(tr.s[e] - s_new) < clear)):
                continue
            X, Y, theta = to_global_point(s_new, float(d0[k]), self.seg)
            row = self.model.initial_state(self.params, speeds[k:k + 1], np.array([theta]))[0]
            row[0], row[1] = X, Y
            self.x[e] = row
            self.start_s[e] = s_new

    def _start_passes(self, rows: np.ndarray) -> None:
        """Episodes that start in the passing lane (``episode.start_in_passing_lane``) start as if the
        ego had just pulled out there from behind the same-direction vehicles ahead of its rear within
        ``overtake_start_distance``: their passes are under way (a curriculum's start state)."""
        tr = self.traffic
        assert tr is not None, "reset() first"
        for e in rows:
            ds = tr.s[e] - self.frenet_s[e]
            front_ahead_of_rear = ds + 0.5 * tr.length[e] > -0.5 * self.params.length
            ahead = (tr.active[e] & (tr.direction[e] > 0) & front_ahead_of_rear
                     & (ds < self.cfg.reward.overtake_start_distance))
            self.passing[e] = ahead
            self.pass_lane[e] = np.where(ahead, self.lane[e], 0)

    def _merge_traffic(self, idx: np.ndarray, new: TrafficState) -> None:
        if len(idx) == self.E:
            self.traffic = new
        elif self.traffic is None:
            raise RuntimeError("the first reset must reset every environment")
        else:
            self.traffic.set_rows(idx, new)
        N = self.traffic.n_vehicles
        if self.passing.shape != (self.E, N):
            self._alloc_tracker(N)
        self.passing[idx] = False
        self.pass_lane[idx] = 0
        self.follow[idx] = False

    def _reset_episode_rows(self, idx: np.ndarray) -> None:
        for name in ("overtakes", "returns_home", "manoeuvres", "return_lane", "passes_excursion",
                     "time_oncoming",
                     "time_out_of_home", "peak_ay", "peak_jerk", "prev_ay", "collision_kind", "pass_time"):
            getattr(self, name)[idx] = 0
        self.done[idx] = False
        self.offroad[idx] = False
        self.lost_control[idx] = False
        self.returned_now[idx] = False
        self.collided_with[idx] = -1
        self.excursion_start[idx] = -1.0
        self.min_ttc[idx] = TTC_CAP
        for e in idx:
            self.pass_durations[e] = []
        self._obs[idx] = 0.0

    # ------------------------------------------------------------------ helpers
    def signals(self) -> dict[str, np.ndarray]:
        """The vehicle model's signals of every ego (``x``, ``y``, ``yaw``, ``speed``, ``steer``, …),
        (E,) arrays (see :class:`~overtake_env.vehicle.VehicleModel`)."""
        return self.model.signals_fn(self.x, self.deriv, self.params)

    def _project(self) -> None:
        eg = self.ego
        kern.project_kernel(self.x, self.seg, self.geo, self.ef, self.ei, eg.t, self._no_skip)

    def set_commands(self, e: int, steer: float, pedal: float) -> None:
        """Continuous action of environment ``e`` (already finite): clipped, scaled commands."""
        self.commands[e] = (min(max(steer, -1.0), 1.0) * self._steer_scale, min(max(pedal, -1.0), 1.0))

    def action_commands(self, actions: np.ndarray) -> None:
        """Turn the agents' actions (E, 2) floats or (E,) ints into commands / controller targets."""
        cfg = self.cfg.action
        if self.manoeuvre:
            self.modes[:] = np.asarray(actions).reshape(self.E)
        elif self.discrete:
            a: np.ndarray = np.asarray(actions).reshape(self.E)
            n_lanes = self.road.n_lanes
            self.target_lane = np.where(a == LANE_LEFT, np.minimum(self.target_lane + 1, n_lanes - 1),
                                        self.target_lane)
            self.target_lane = np.where(a == LANE_RIGHT, np.maximum(self.target_lane - 1, 0),
                                        self.target_lane)
            n_speeds = len(cfg.target_speeds)
            self.target_speed = np.where(a == FASTER, np.minimum(self.target_speed + 1, n_speeds - 1),
                                         self.target_speed)
            self.target_speed = np.where(a == SLOWER, np.maximum(self.target_speed - 1, 0),
                                         self.target_speed)
        elif self.lateral:  # a0 > 1/2 (< -1/2): d* = the centre of the next lane left (right); else kept
            a = np.asarray(actions, dtype=np.float64).reshape(self.E, 2)
            d0, d1 = self.lateral_d
            step = np.where(a[:, 0] > LATERAL_THRESHOLD, 1.0,
                            np.where(a[:, 0] < -LATERAL_THRESHOLD, -1.0, 0.0))
            d = self.lane_centers[self.lane] + step * self.road.lane_width
            self.lateral_target[:] = np.where(step != 0.0, np.clip(d, min(d0, d1), max(d0, d1)),
                                              self.lateral_target)
            self.commands[:, 1] = np.clip(a[:, 1], -1.0, 1.0)
        else:  # clipped to [-1, 1] (np.clip's result, without its Python wrapper)
            a = np.minimum(np.maximum(np.asarray(actions, dtype=np.float64).reshape(self.E, 2), -1.0), 1.0)
            self.commands[:, 0] = a[:, 0] * self._steer_scale
            self.commands[:, 1] = a[:, 1]

    def _controller_commands(self) -> None:
        if self.lateral:
            lateral_kernel(self.x, self.ef, self.seg, self.controller_c, self.commands)
            return
        if self.manoeuvre:
            tr = self.traffic
            assert tr is not None, "reset() first"
            manoeuvre_kernel(self.x, self.ef, self.ei, self.ego.t, tr.f, tr.i, tr.b, self.lane_centers,
                             self.geo, self.seg, self.p, self.controller_c, self.manoeuvre_c, self.commands)
            return
        controller_kernel(self.x, self.ef, self.lane_centers[self.target_lane],
                          self.target_speeds[self.target_speed], self.seg, self.p, self.controller_c,
                          self.commands)

    # ------------------------------------------------------------------ step
    # Per-environment state: every array with a leading axis E, and every column of the tables
    # (for snapshot / restore).
    _ROW_ARRAYS = ("x", "deriv", "commands", "terms", "_obs", "episode_terms")

    def _rows(self) -> list[np.ndarray]:
        rows = [getattr(self, name) for name in self._ROW_ARRAYS]
        for table in (self.ef, self.ei, self.eb, self.vf, self.vi, self.vb):
            rows += list(table)
        assert self.traffic is not None, "reset() first"
        rows += self.ego.columns() + self.traffic.columns()
        return rows

    def snapshot(self, idx: np.ndarray) -> list[np.ndarray]:
        """Copies of the rows ``idx`` of every per-environment array (the whole state of those
        environments; the tests check with it that :meth:`step` leaves skipped rows alone)."""
        return [a[idx].copy() for a in self._rows()]

    def restore(self, idx: np.ndarray, snap: list[np.ndarray]) -> None:
        """Put back rows taken by :meth:`snapshot`."""
        for a, saved in zip(self._rows(), snap, strict=True):
            a[idx] = saved

    #: The per-environment arrays a step changes in the environments it skips (the kernels after
    #: the vehicle model leave those alone): put back afterwards.
    _SKIP_RESTORE = ("x", "deriv", "commands", "target_lane", "target_speed", "modes", "lateral_target",
                     "_obs")

    def step(self, actions: np.ndarray | None, skip: np.ndarray | None = None) -> StepResult:
        """One policy step of every environment.

        :param actions: (E, 2) continuous actions, (E,) meta-actions, or None when the commands were
            set with :meth:`set_commands`.
        :param skip: (E,) bool: environments left exactly as they are (no random draw, no change),
            e.g. those a vector env has just reset; their rows of the result are not meaningful.
        """
        skipped = None if skip is None or not np.any(skip) else np.flatnonzero(skip)
        if skipped is None:
            return self._step(actions, None, self._no_skip)
        snap = [getattr(self, name)[skipped] for name in self._SKIP_RESTORE]
        res = self._step(actions, skip, np.ascontiguousarray(skip, dtype=np.bool_))
        for name, saved in zip(self._SKIP_RESTORE, snap, strict=True):
            getattr(self, name)[skipped] = saved
        return res

    #: Policy steps of traffic random numbers drawn at once per environment of a batch.
    UNIFORM_BLOCK = 64

    def _batched_uniforms(self, shape: tuple[int, ...], skip_mask: np.ndarray) -> np.ndarray:
        """(n_traffic, E, spawns, 7) uniforms for one policy step, each environment from its own
        generator (none drawn for the environments ``skip_mask`` (E,) skips). Drawn in blocks of
        ``UNIFORM_BLOCK`` steps: a generator fills an array in order, so a block holds exactly the
        numbers that step-by-step draws would give. Gathered by
        :func:`~overtake_env.envs.kernels.uniforms_kernel` into an array reused every step."""
        buf = self._uniform_buffer(shape)
        out, refill = self._ustep, self._urefill
        n = kern.uniforms_kernel(buf, self._upos, skip_mask, out, refill)
        if n:
            for e in refill[:n].tolist():
                self.rngs[e].random(out=buf[e])
                self._upos[e] = 0
            kern.uniforms_kernel(buf, self._upos, skip_mask, out, refill)
        return out

    def _uniform_buffer(self, shape: tuple[int, ...]) -> np.ndarray:
        """The (E, UNIFORM_BLOCK, *shape) block of drawn uniforms, (re)made empty (every position
        ``_upos`` at the end of its block: refilled at the next draw) when the shape changes."""
        buf = getattr(self, "_ubuf", None)
        if buf is None or buf.shape[2:] != shape:
            self._ubuf = buf = np.empty((self.E, self.UNIFORM_BLOCK, *shape))
            self._upos = np.full(self.E, self.UNIFORM_BLOCK, dtype=np.int64)
            self._ustep = np.empty((shape[0], self.E, *shape[1:]))  # a step's, (n_traffic, E, ...)
            self._urefill = np.empty(self.E, dtype=np.int64)  # the environments whose block is used up
        return buf

    def _single_uniforms(self, shape: tuple[int, ...]) -> np.ndarray:
        """(n_traffic, 1, spawns, 7): :meth:`_batched_uniforms` of a single environment, without the
        batch's index arithmetic (the same block, the same numbers)."""
        B = self.UNIFORM_BLOCK
        buf = self._uniform_buffer(shape)
        pos = int(self._upos[0])
        if pos >= B:
            self.rngs[0].random(out=buf[0])
            pos = 0
        self._upos[0] = pos + 1
        return buf[0, pos][:, None]

    def _step(self, actions: np.ndarray | None, skip: np.ndarray | None, skip_mask: np.ndarray) -> StepResult:
        tr = self.traffic
        assert tr is not None, "reset() first"
        eg = self.ego
        done = self.done
        alive = ~done
        self.terms[:] = 0.0
        if actions is not None:
            self.action_commands(actions)
        per_traffic = self._per_traffic
        # One generator per environment: a batch draws exactly what each environment alone would.
        if self.E == 1 and skip is None:
            uniforms = self._single_uniforms(self._uniform_shape)
        else:
            uniforms = self._batched_uniforms(self._uniform_shape, skip_mask)
        fused = self._fused_dstp and not self.model._threaded(self.x)
        k = 0
        while k < self._n_traffic:
            if fused:  # the same intervals in one compiled call
                k, n_returned = kern.dstp_intervals_kernel(
                    self.x, self.commands, self.p, self.dt, self.nsub, per_traffic, self.deriv, self.seg,
                    self.geo, self.ef, self.ei, self.eb, eg.t, tr.f, tr.i, tr.b, self.vf, self.vi, self.vb,
                    self.lane_centers, self.lane_dirs, self.traffic_cfg, uniforms, self.terms,
                    self.reward_params, skip_mask, k)
            else:
                if self.controlled:
                    self._controller_commands()
                self.model.step_many(self.x, self.commands, self.p, self.dt, per_traffic, self.deriv,
                                     self.nsub)
                n_returned = kern.interval_kernel(
                    self.x, self.deriv, self.seg, self.geo, self.ef, self.ei, self.eb, eg.t, tr.f, tr.i, tr.b,
                    self.vf, self.vi, self.vb, self.lane_centers, self.lane_dirs, self.traffic_cfg,
                    uniforms[k], self.terms, self.reward_params, skip_mask)
                k += 1
            if n_returned:
                for e in np.flatnonzero(self.returned_now):
                    if skip is None or not skip[e]:
                        self.pass_durations[e].append(float(self.pass_time[e]))
                    self.returned_now[e] = False
        if self.progress_weight:
            self._progress_term(alive, done & alive, skip)
        reward = np.empty(self.E)
        terminated = np.empty(self.E, dtype=bool)
        truncated = np.empty(self.E, dtype=bool)
        kern.step_end_kernel(done, alive, self.t, self._t_end, self.terms, self.episode_terms, reward,
                             terminated, truncated)
        obs = self.observe()
        if not all_finite(reward, obs, self.x):
            raise NonFiniteStepError(self._non_finite_message(obs, reward))
        return StepResult(obs, reward, terminated, truncated, self.terms)

    def _non_finite_message(self, obs: np.ndarray, reward: np.ndarray) -> str:
        """Which environment went non-finite where, and with which vehicle parameters."""
        bad_x = cast(np.ndarray, ~np.isfinite(self.x).all(axis=1))  # numpy: bool | array
        bad = bad_x | ~np.isfinite(obs).all(axis=1) | ~np.isfinite(reward)
        e = int(np.flatnonzero(bad)[0])
        names = np.asarray(self.model.state_names)[~np.isfinite(self.x[e])]
        where = (f"the vehicle state ({', '.join(names)})" if bad_x[e]
                 else "the reward" if not np.isfinite(reward[e]) else "the observation")
        cfg = self.cfg
        return (f"non-finite {where} in environment {e} at t = {self.t[e]:.2f} s: vehicle {cfg.vehicle!r} "
                f"with vehicle_overrides {dict(cfg.vehicle_overrides or {})} on the {cfg.vehicle_model} "
                "model (a parameter set outside what the model integrates; see VehicleParams' ranges)")

    # ------------------------------------------------------------------ progress shaping
    def _potential(self, rows: np.ndarray | None = None) -> np.ndarray:
        """Φ (E,) of :func:`~overtake_env.envs.reward.progress_potential_kernel` (rows outside
        ``rows`` are not meaningful)."""
        sel = self._all_rows if rows is None else np.asarray(rows, dtype=np.int64)
        tr = self.traffic
        assert tr is not None, "reset() first"
        out = np.zeros(self.E)
        rw = self.cfg.reward
        progress_potential_kernel(self.frenet_s, self.frenet_d, self.ego.length, tr.s, tr.length,
                                  tr.direction, tr.active, self.overtakes, self.passes_excursion,
                                  self._home_d, self.road.lane_width, rw.overtake_margin,
                                  rw.progress_distance, rw.progress_pull_out, rw.progress_go_back, out, sel)
        return out

    def _progress_term(self, alive: np.ndarray, terminated: np.ndarray, skip: np.ndarray | None) -> None:
        """F = γ K Φ(s') − K Φ(s) for the environments alive at the start of the step, with
        Φ(s') = 0 where the step terminated (Ng et al. 1999: an absorbing state has no potential)."""
        live = alive if skip is None else alive & ~np.asarray(skip, dtype=bool)
        rows = np.flatnonzero(live)
        if not len(rows):
            return
        phi = self.progress_weight * self._potential(rows)[rows]
        nxt = np.where(terminated[rows], 0.0, phi)
        self.terms[rows, Term.PROGRESS] = self.cfg.reward.progress_gamma * nxt - self.potential[rows]
        self.potential[rows] = phi

    # ------------------------------------------------------------------ observation
    def observe(self, rows: np.ndarray | None = None) -> np.ndarray:
        """(E, obs_dim) float32 in [-1, 1]; features documented in :class:`OvertakeEnv`.

        :param rows: environments whose state changed since the last call (all by default); the
            other rows are those of the last call.
        """
        tr = self.traffic
        assert tr is not None, "reset() first"
        sel = self._all_rows if rows is None else np.asarray(rows, dtype=np.int64)
        observe_kernel(self.x, self.steer_index, self.ef, self.ei, self.ego.t, tr.f, tr.i, tr.b, self.obs_c,
                       self.geo, self.lane_centers, self._obs, sel)
        return self._obs.astype(np.float32)

    # ------------------------------------------------------------------ info
    def info_arrays(self) -> dict[str, Any]:
        """What evaluation needs about every environment (cumulative over the episode), the entries
        of :meth:`info` as (E,) arrays (copies), ``pass_durations`` an object array of lists and
        ``episode_rewards`` a dict of (E,) arrays, one per reward term."""
        kern.info_kernel(0, self.E, self.x, self.deriv, self.commands, self.ef, self.ei, self.eb, self.nf,
                         self.ni, self.nb)
        values = [*self.nf.copy(), *self.ni.copy(), *self.nb.copy(), _KIND_NAMES[self.ei[EI.COLLISION_KIND]],
                  _copy_lists(np.fromiter(self.pass_durations, dtype=object, count=self.E)),
                  dict(zip(REWARD_TERMS, self.episode_terms.T.copy(), strict=True))]
        return dict(zip(INFO_KEYS, _INFO_PICK(values), strict=True))

    def infos(self) -> list[dict[str, Any]]:
        """:meth:`info` of every environment, built from :meth:`info_arrays` in one pass (what a
        vector env of single-env dicts, e.g. SB3's, returns every step)."""
        arrays = self.info_arrays()
        episode = {name: v.tolist() for name, v in arrays.pop("episode_rewards").items()}
        columns = {key: v.tolist() for key, v in arrays.items()}
        out = []
        for e in range(self.E):
            info = {key: columns[key][e] for key in columns}
            info["episode_rewards"] = {name: v[e] for name, v in episode.items()}
            out.append(info)
        return out

    def info(self, e: int) -> dict[str, Any]:
        """What evaluation needs about environment ``e`` (cumulative over the episode), as Python
        numbers, strings and lists (the single env's ``info``): the entries of :meth:`info_arrays`,
        by the same kernel on environment ``e`` alone (a step of the single env reads this)."""
        kern.info_kernel(e, e + 1, self.x, self.deriv, self.commands, self.ef, self.ei, self.eb, self.nf,
                         self.ni, self.nb)
        values = self.nf[:, e].tolist() + self.ni[:, e].tolist() + self.nb[:, e].tolist()
        values += (COLLISION_KINDS[self.ei.item(EI.COLLISION_KIND, e)], list(self.pass_durations[e]),
                   dict(zip(REWARD_TERMS, self.episode_terms[e].tolist(), strict=True)))
        return dict(zip(INFO_KEYS, _INFO_PICK(values), strict=True))
