"""The observation: its layout, its scales, the kernel that fills it and :func:`decode`.

One observation row (float32, every entry in [−1, 1], never NaN) is, in order:

- 8 ego features (:data:`EGO_FEATURES`): speed u / ``speed_scale``; yaw rate r / 0.5 rad/s; sideslip
  β / ``max_sideslip``; offset from the lane centre / half a lane width; heading error / (π/4);
  steering angle / δ_max; lane / (lanes − 1); d / half the road width;
- K = ``vehicles_count`` rows of 6 (:data:`VEHICLE_FEATURES`), the K nearest active vehicles within
  ``longitudinal_range``, nearest first (zeros where fewer; with ``oncoming_behind`` false, the
  oncoming vehicles that have passed the ego are not among them): present 1; Δs / ``longitudinal_range``;
  Δd / ``lateral_scale``; Δv along the road / ``relative_speed_scale``; length / 15 m; oncoming 1/0;
- with ``lane_features``, 3 lanes × 5 (:data:`LANE_FEATURES`): the ego's lane, the one to its left
  and the one to its right (see :func:`lane_features_kernel`).

:func:`observation_vector` packs the scales into the :class:`OB` vector the kernel reads;
:func:`decode` turns a row back into SI units (what a rule-based agent reads).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any

import numpy as np
from numba import njit

from overtake_env.envs.state import EF, EI, G
from overtake_env.tables import pack
from overtake_env.traffic.columns import EG, TB, TF, TI
from overtake_env.traffic.kernels import insertion_sort
from overtake_env.vehicle.base import sideslip_scalar

__all__ = ["EGO_FEATURES", "HEADING_SCALE", "LANE_FEATURES", "LANE_SLOTS", "LENGTH_SCALE", "OB",
           "VEHICLE_FEATURES", "YAW_RATE_SCALE", "decode", "hidden", "lane_features_kernel",
           "observation_dim", "observation_vector", "observe_kernel"]

#: Names of the ego features of the observation, in order.
EGO_FEATURES = ("speed", "yaw_rate", "sideslip", "lane_offset", "heading_error", "steer", "lane",
                "road_position")
#: Names of the features of each observed vehicle, in order.
VEHICLE_FEATURES = ("presence", "ds", "dd", "dv", "length", "oncoming")
#: Names of the features of each lane described by ``observation.lane_features`` (the ego's lane,
#: the one to its left, the one to its right, in that order).
LANE_FEATURES = ("exists", "front_gap", "front_closing", "rear_gap", "rear_closing")
#: Lanes described by the lane features: the ego's, the one to its left, the one to its right.
LANE_SLOTS = 3
YAW_RATE_SCALE = 0.5  #: [rad/s]
HEADING_SCALE = 0.25 * math.pi  #: [rad]
LENGTH_SCALE = 15.0  #: [m]

_N_EGO = len(EGO_FEATURES)
_N_VEH = len(VEHICLE_FEATURES)
_N_LANE = len(LANE_FEATURES)


class OB(IntEnum):
    """The observation constants the kernel reads (:func:`observation_vector`)."""

    VEHICLES_COUNT = 0  #: K
    LONGITUDINAL_RANGE = 1  #: [m]
    LATERAL_SCALE = 2  #: [m]
    SPEED_SCALE = 3  #: [m/s]
    RELATIVE_SPEED_SCALE = 4  #: [m/s]
    MAX_SIDESLIP = 5  #: β scale [rad] (``episode.max_sideslip``)
    MAX_STEER = 6  #: δ_max [rad]
    LANE_FEATURES = 7  #: 1: append the lane features
    GAP_SCALE = 8  #: g₀ [m]
    TTC_SCALE = 9  #: [s]
    ONCOMING_BEHIND = 10  #: 1: oncoming vehicles that have passed the ego are seen; 0: not


def observation_dim(cfg: Any) -> int:
    """Length of the observation row of an :class:`~overtake_env.envs.EnvConfig`."""
    obs = cfg.observation
    return _N_EGO + _N_VEH * obs.vehicles_count + (LANE_SLOTS * _N_LANE if obs.lane_features else 0)


def observation_vector(cfg: Any, max_steer: float) -> np.ndarray:
    """The :class:`OB` vector of an env config and the ego's steering limit δ_max [rad]."""
    return pack(OB, {OB.VEHICLES_COUNT: "observation.vehicles_count",
                     OB.LONGITUDINAL_RANGE: "observation.longitudinal_range",
                     OB.LATERAL_SCALE: "observation.lateral_scale", OB.SPEED_SCALE: "observation.speed_scale",
                     OB.RELATIVE_SPEED_SCALE: "observation.relative_speed_scale",
                     OB.MAX_SIDESLIP: "episode.max_sideslip", OB.MAX_STEER: max_steer,
                     OB.LANE_FEATURES: "observation.lane_features", OB.GAP_SCALE: "observation.gap_scale",
                     OB.TTC_SCALE: "observation.ttc_scale",
                     OB.ONCOMING_BEHIND: "observation.oncoming_behind"}, cfg)


@njit(cache=True, inline="always")
def hidden(oc, direction, ds, length, ego_length):
    """Whether a vehicle at Δs [m] (its centre from the ego's) of ``length`` [m] is left out of the
    observation: with ``observation.oncoming_behind`` false, an oncoming vehicle (``direction`` < 0)
    whose front bumper is behind the ego's rear bumper (it has met the ego and moves away)."""
    return oc[OB.ONCOMING_BEHIND] == 0.0 and direction < 0 and ds + 0.5 * length < -0.5 * ego_length


def decode(obs: np.ndarray, cfg: Any) -> tuple[dict[str, float], np.ndarray]:
    """An observation row back in SI units.

    :param obs: one row (obs_dim,).
    :param cfg: the env config it was made with.
    :return: the ego (``V`` speed [m/s], ``heading_error`` [rad], ``lane``, ``d`` [m]) and an (n, 6)
        array of the vehicles present, columns ds [m], dd [m], dv [m/s], length [m], oncoming (1/0),
        dv_clipped (1 where |Δv| reached ``relative_speed_scale``: the true Δv may be larger).
    """
    oc = cfg.observation
    road = cfg.road
    n_lanes = road.n_lanes
    half_width = road.half_width
    obs = np.asarray(obs, dtype=np.float64).reshape(-1)
    ego = {"V": obs[0] * oc.speed_scale, "heading_error": obs[4] * HEADING_SCALE,
           "lane": round(obs[6] * max(n_lanes - 1, 1)), "d": obs[7] * half_width}
    rows = obs[_N_EGO:_N_EGO + _N_VEH * oc.vehicles_count].reshape(-1, _N_VEH)
    rows = rows[rows[:, 0] >= 0.5]
    return ego, np.column_stack([rows[:, 1] * oc.longitudinal_range, rows[:, 2] * oc.lateral_scale,
                                 rows[:, 3] * oc.relative_speed_scale, rows[:, 4] * LENGTH_SCALE,
                                 rows[:, 5], np.abs(rows[:, 3]) > 0.999])


@njit(cache=True)
def observe_kernel(x, steer_index, ef, ei, eg, tf, ti, tb, oc, geo, lane_centers, out, rows):
    """Fill the ``rows`` of ``out`` (E, obs_dim) with the observation of the module docstring, from
    the vehicle state ``x`` (its column ``steer_index`` is δ), the episode tables ``ef``, ``ei``,
    the ego table ``eg``, the traffic tables, the :class:`OB` vector ``oc`` and the road vector
    ``geo`` (:class:`~overtake_env.envs.state.G`); the other rows are left as they are."""
    fs, fd, fhe, lane = ef[EF.FRENET_S], ef[EF.FRENET_D], ef[EF.HEADING_ERROR], ei[EI.LANE]
    ego_v, ego_psi, ego_L = eg[EG.SPEED], eg[EG.HEADING], eg[EG.LENGTH]
    tr_s, tr_d, tr_speed, tr_len = tf[TF.S], tf[TF.D], tf[TF.SPEED], tf[TF.LENGTH]
    tr_dir, tr_active = ti[TI.DIRECTION], tb[TB.ACTIVE]
    K = int(oc[OB.VEHICLES_COUNT])
    obs_range = oc[OB.LONGITUDINAL_RANGE]
    lat_scale = oc[OB.LATERAL_SCALE]
    speed_scale = oc[OB.SPEED_SCALE]
    rel_speed_scale = oc[OB.RELATIVE_SPEED_SCALE]
    max_beta = oc[OB.MAX_SIDESLIP]
    max_steer = oc[OB.MAX_STEER]
    lane_width = geo[G.LANE_WIDTH]
    n_lanes = int(geo[G.N_LANES])
    half_width = geo[G.HALF_WIDTH]
    N = tr_s.shape[1]
    W = out.shape[1]
    n_obs = min(_N_EGO + _N_VEH * K, W)
    cand_d = np.empty(N)
    cand_j = np.empty(N, dtype=np.int64)
    for e in rows:
        u = x[e, 3]
        v = x[e, 4]
        for i in range(W):
            out[e, i] = 0.0
        out[e, 0] = u / speed_scale
        out[e, 1] = x[e, 5] / YAW_RATE_SCALE
        out[e, 2] = sideslip_scalar(u, v) / max_beta
        out[e, 3] = (fd[e] - lane_centers[lane[e]]) / (0.5 * lane_width)
        out[e, 4] = fhe[e] / HEADING_SCALE
        out[e, 5] = x[e, steer_index] / max_steer
        out[e, 6] = lane[e] / max(n_lanes - 1, 1)
        out[e, 7] = fd[e] / half_width
        v_along = ego_v[e] * math.cos(ego_psi[e])
        # The K nearest active vehicles within obs_range, nearest first, ties in index order: a
        # stable sort of the candidates by distance (what K passes of "the nearest one not yet
        # chosen" pick).
        s_e = fs[e]
        n = 0
        for j in range(N):
            if not tr_active[e, j] or hidden(oc, tr_dir[e, j], tr_s[e, j] - s_e, tr_len[e, j], ego_L[e]):
                continue
            dist = abs(tr_s[e, j] - s_e)
            if dist <= obs_range:
                cand_d[n] = dist
                cand_j[n] = j
                n += 1
        insertion_sort(cand_d, cand_j, n)
        for k in range(min(K, n)):
            best = cand_j[k]
            base = _N_EGO + _N_VEH * k
            out[e, base] = 1.0
            out[e, base + 1] = (tr_s[e, best] - s_e) / obs_range
            out[e, base + 2] = (tr_d[e, best] - fd[e]) / lat_scale
            out[e, base + 3] = (tr_dir[e, best] * tr_speed[e, best] - v_along) / rel_speed_scale
            out[e, base + 4] = tr_len[e, best] / LENGTH_SCALE
            out[e, base + 5] = 1.0 if tr_dir[e, best] < 0 else 0.0
        for i in range(n_obs):  # the other columns are 0
            value = out[e, i]
            if not math.isfinite(value):
                value = 0.0
            out[e, i] = min(max(value, -1.0), 1.0)
    if oc[OB.LANE_FEATURES] > 0.0:
        lane_features_kernel(ef, ei, eg, tf, ti, tb, oc, geo, out, _N_EGO + _N_VEH * K, rows)


@njit(cache=True)
def lane_features_kernel(ef, ei, eg, tf, ti, tb, oc, geo, out, offset, rows):
    """Fill columns ``offset`` … ``offset`` + 14 of the ``rows`` of ``out`` with the gap and
    closing-rate features of the ego's lane and its neighbours (tables as in :func:`observe_kernel`).

    For the ego's lane ℓ, ℓ + 1 (left) and ℓ − 1 (right), five features each: the lane exists (1 / 0);
    the bumper gap g to the nearest vehicle ahead as g / (|g| + g₀) (1: nothing within
    ``obs_range``; < 0: overlapping, i.e. alongside); its closing rate as ``ttc_scale`` / TTC
    = (V_ego − V_j) · ttc_scale / max(g, 1 m), where V are velocities along the road (oncoming vehicles
    close at V_ego + V_j); the same two for the nearest vehicle behind (closing = V_j − V_ego). A
    vehicle changing lanes counts in both lanes. Everything is clipped to [−1, 1].

    g₀ is ``oc[OB.GAP_SCALE]`` [m], ``ttc_scale`` ``oc[OB.TTC_SCALE]`` [s].
    """
    fs, lane = ef[EF.FRENET_S], ei[EI.LANE]
    ego_v, ego_psi, ego_L = eg[EG.SPEED], eg[EG.HEADING], eg[EG.LENGTH]
    tr_s, tr_speed, tr_len = tf[TF.S], tf[TF.SPEED], tf[TF.LENGTH]
    tr_dir, tr_lane, tr_target, tr_active = ti[TI.DIRECTION], ti[TI.LANE], ti[TI.TARGET_LANE], tb[TB.ACTIVE]
    n_lanes = int(geo[G.N_LANES])
    obs_range = oc[OB.LONGITUDINAL_RANGE]
    gap_scale = oc[OB.GAP_SCALE]
    ttc_scale = oc[OB.TTC_SCALE]
    N = tr_s.shape[1]
    for e in rows:
        v_ego = ego_v[e] * math.cos(ego_psi[e])
        half_ego = 0.5 * ego_L[e]
        for slot in range(LANE_SLOTS):
            lane_k = lane[e] + (0, 1, -1)[slot]
            base = offset + _N_LANE * slot
            if lane_k < 0 or lane_k >= n_lanes:
                for i in range(_N_LANE):
                    out[e, base + i] = 0.0
                continue
            front_gap = np.inf
            front_v = 0.0
            rear_gap = np.inf
            rear_v = 0.0
            for j in range(N):
                if not tr_active[e, j] or (tr_lane[e, j] != lane_k and tr_target[e, j] != lane_k):
                    continue
                ds = tr_s[e, j] - fs[e]
                if abs(ds) > obs_range or hidden(oc, tr_dir[e, j], ds, tr_len[e, j], ego_L[e]):
                    continue
                if ds >= 0.0:
                    gap = ds - 0.5 * tr_len[e, j] - half_ego
                    if gap < front_gap:
                        front_gap = gap
                        front_v = tr_dir[e, j] * tr_speed[e, j]
                else:
                    gap = -ds - 0.5 * tr_len[e, j] - half_ego
                    if gap < rear_gap:
                        rear_gap = gap
                        rear_v = tr_dir[e, j] * tr_speed[e, j]
            out[e, base] = 1.0
            if math.isfinite(front_gap):
                out[e, base + 1] = front_gap / (abs(front_gap) + gap_scale)
                out[e, base + 2] = (v_ego - front_v) * ttc_scale / max(front_gap, 1.0)
            else:
                out[e, base + 1] = 1.0
                out[e, base + 2] = 0.0
            if math.isfinite(rear_gap):
                out[e, base + 3] = rear_gap / (abs(rear_gap) + gap_scale)
                out[e, base + 4] = (rear_v - v_ego) * ttc_scale / max(rear_gap, 1.0)
            else:
                out[e, base + 3] = 1.0
                out[e, base + 4] = 0.0
            for i in range(_N_LANE):
                value = out[e, base + i]
                if not math.isfinite(value):
                    value = 0.0
                out[e, base + i] = min(max(value, -1.0), 1.0)
