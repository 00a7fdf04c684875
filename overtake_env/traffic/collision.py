"""Collisions between oriented rectangles by the separating-axis theorem, compiled.

Rectangles live in the Frenet plane (s, d) with their heading relative to the road; on a curve of
radius R this is exact to O(length / R). Two rectangles overlap unless one of the four axes (two
edge normals each) separates their projections: |Δ·a| > r_1(a) + r_2(a) with
r(a) = L/2 |cos(ψ − α)| + W/2 |sin(ψ − α)|.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from overtake_env.arrays import broadcast_call
from overtake_env.traffic.columns import TB, TF, TI
from overtake_env.traffic.geometry import _wrap, traffic_heading_scalar

if TYPE_CHECKING:
    from overtake_env.traffic.simulation import EgoState, TrafficState

__all__ = ["COLLISION_KINDS", "HEAD_ON", "NO_COLLISION", "REAR_END", "SIDE", "ego_collision", "ego_hit",
           "rectangles_overlap", "traffic_collisions"]

NO_COLLISION = 0
REAR_END = 1
HEAD_ON = 2
SIDE = 3
#: names of the collision kinds, by code
COLLISION_KINDS = ("none", "rear-end", "head-on", "side")


@njit(cache=True, inline='always')
def overlap_scalar(s1, d1, psi1, L1, W1, s2, d2, psi2, L2, W2):
    """Separating-axis test of two oriented rectangles in the (s, d) plane (touching: separate):
    centres (s, d) [m], headings ψ relative to the road [rad], lengths L and widths W [m]."""
    ds = s2 - s1
    dd = d2 - d1
    for k in range(4):
        if k == 0:
            alpha = psi1
        elif k == 1:
            alpha = psi1 + 0.5 * math.pi
        elif k == 2:
            alpha = psi2
        else:
            alpha = psi2 + 0.5 * math.pi
        ca, sa = math.cos(alpha), math.sin(alpha)
        dist = abs(ds * ca + dd * sa)
        r1 = 0.5 * L1 * abs(math.cos(psi1 - alpha)) + 0.5 * W1 * abs(math.sin(psi1 - alpha))
        r2 = 0.5 * L2 * abs(math.cos(psi2 - alpha)) + 0.5 * W2 * abs(math.sin(psi2 - alpha))
        if dist >= r1 + r2:
            return False
    return True


@njit(cache=True)
def _overlap_loop(s1, d1, psi1, L1, W1, s2, d2, psi2, L2, W2, out):
    for i in range(out.size):
        out[i] = overlap_scalar(s1[i], d1[i], psi1[i], L1[i], W1[i], s2[i], d2[i], psi2[i], L2[i], W2[i])


def rectangles_overlap(s1: Any, d1: Any, psi1: Any, L1: Any, W1: Any, s2: Any, d2: Any, psi2: Any,
                       L2: Any, W2: Any) -> Any:
    """:func:`overlap_scalar` over arrays broadcast together: True where they overlap."""
    return broadcast_call(_overlap_loop, np.bool_, s1, d1, psi1, L1, W1, s2, d2, psi2, L2, W2)


@njit(cache=True, inline='always')
def ego_hit(e, s_e, d_e, psi_e, L_e, W_e, tf, ti, tb):
    """The traffic vehicle the ego's rectangle (centre (s_e, d_e) [m], heading ψ_e [rad], L_e × W_e
    [m]) overlaps in environment e of the traffic tables, and the kind of collision: (index, kind),
    (−1, ``NO_COLLISION``) for none.

    If several vehicles overlap, the one nearest to the ego's centre. Kind: ``HEAD_ON`` if it drives
    the other way (|ψ_e − ψ_j| > π / 2), else ``REAR_END`` when the longitudinal penetration is the
    smaller one (front / back contact), else ``SIDE``.
    """
    tr_s, tr_d, tr_speed, tr_len, tr_wid = tf[TF.S], tf[TF.D], tf[TF.SPEED], tf[TF.LENGTH], tf[TF.WIDTH]
    tr_ddot, tr_dir, tr_active = tf[TF.D_DOT], ti[TI.DIRECTION], tb[TB.ACTIVE]
    hit = -1
    hit_dist = np.inf
    reach_e = 0.5 * (L_e + W_e) + 1.0
    for j in range(tr_s.shape[1]):
        if not tr_active[e, j]:
            continue
        # Farther apart than the half-diagonals plus 1 m: the rectangles are at least 0.7 m apart
        # along one of the four test axes, so the overlap test would say False (skipping it changes nothing).
        reach = reach_e + 0.5 * (tr_len[e, j] + tr_wid[e, j])
        if abs(tr_s[e, j] - s_e) > reach or abs(tr_d[e, j] - d_e) > reach:
            continue
        psi_j = traffic_heading_scalar(tr_ddot[e, j], tr_dir[e, j], tr_speed[e, j])
        if overlap_scalar(s_e, d_e, psi_e, L_e, W_e, tr_s[e, j], tr_d[e, j], psi_j, tr_len[e, j],
                          tr_wid[e, j]):
            dist = math.hypot(tr_s[e, j] - s_e, tr_d[e, j] - d_e)
            if dist < hit_dist:
                hit_dist = dist
                hit = j
    if hit < 0:
        return -1, NO_COLLISION
    psi_j = traffic_heading_scalar(tr_ddot[e, hit], tr_dir[e, hit], tr_speed[e, hit])
    rel = _wrap(psi_e - psi_j)
    pen_long = 0.5 * (L_e + tr_len[e, hit]) - abs(tr_s[e, hit] - s_e)
    pen_lat = 0.5 * (W_e + tr_wid[e, hit]) - abs(tr_d[e, hit] - d_e)
    if abs(rel) > 0.5 * math.pi:
        return hit, HEAD_ON
    if pen_long < pen_lat:
        return hit, REAR_END
    return hit, SIDE


@njit(cache=True)
def _ego_collision_kernel(eg, tf, ti, tb, hit, kind):
    for e in range(eg.shape[1]):
        hit[e], kind[e] = ego_hit(e, eg[0, e], eg[1, e], eg[3, e], eg[4, e], eg[5, e], tf, ti, tb)


def ego_collision(state: TrafficState, ego: EgoState) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ego_hit` for every environment, the ego's heading being ``ego.heading``.

    :param state: traffic, (E, N).
    :param ego: the ego, (E,).
    :return: ``hit_index`` (E,) int, −1 for no collision; ``kind`` (E,) int (``COLLISION_KINDS``).
    """
    hit = np.full(state.n_envs, -1, dtype=np.int64)
    kind = np.zeros(state.n_envs, dtype=np.int64)
    _ego_collision_kernel(ego.t, state.f, state.i, state.b, hit, kind)
    return hit, kind


def traffic_collisions(state: TrafficState, lane_changes_only: bool = True) -> np.ndarray:
    """Pairs of traffic vehicles that overlap, (E, N, N) bool (symmetric, False on the diagonal).

    Traffic keeps its lanes and IDM keeps gaps, so only pairs with a vehicle in a lane change need
    a check (``lane_changes_only``); pass False to test all pairs (O(N²): diagnostics and tests).
    """
    s, d, psi = state.s, state.d, state.heading
    L, W = state.length, state.width
    both = state.active[:, :, None] & state.active[:, None, :]
    if lane_changes_only:
        lc = state.changing_lane
        both &= lc[:, :, None] | lc[:, None, :]
    hit = rectangles_overlap(s[:, :, None], d[:, :, None], psi[:, :, None], L[:, :, None],
                             W[:, :, None], s[:, None, :], d[:, None, :], psi[:, None, :],
                             L[:, None, :], W[:, None, :]) & both
    n = state.n_vehicles
    hit[:, np.arange(n), np.arange(n)] = False
    return hit
