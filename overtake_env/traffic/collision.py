"""Collisions between oriented rectangles by the separating-axis theorem, vectorised.

Rectangles live in the Frenet plane (s, d) with their heading relative to the road; on a curve of
radius R this is exact to O(length / R). Two rectangles overlap unless one of the four axes (two
edge normals each) separates their projections: |Δ·a| > r_1(a) + r_2(a) with
r(a) = L/2 |cos(ψ − α)| + W/2 |sin(ψ − α)|.
"""

from __future__ import annotations

import numpy as np

from overtake_env.traffic.simulation import EgoState, TrafficState

__all__ = ["COLLISION_KINDS", "HEAD_ON", "NO_COLLISION", "REAR_END", "SIDE", "ego_collision",
           "rectangles_overlap", "traffic_collisions"]

NO_COLLISION = 0
REAR_END = 1
HEAD_ON = 2
SIDE = 3
#: names of the collision kinds, by code
COLLISION_KINDS = ("none", "rear-end", "head-on", "side")


def rectangles_overlap(s1, d1, psi1, L1, W1, s2, d2, psi2, L2, W2) -> np.ndarray:
    """Whether oriented rectangles overlap (arrays broadcast together).

    :param s1: centre along the road [m]; ``d1`` lateral centre [m]; ``psi1`` heading [rad];
        ``L1`` length [m]; ``W1`` width [m]; likewise for the second rectangle.
    :return: bool array, True where they overlap (touching counts as separate).
    """
    ds = np.asarray(s2) - np.asarray(s1)
    dd = np.asarray(d2) - np.asarray(d1)
    overlap = np.ones(np.broadcast(ds, dd, psi1, psi2, L1, L2).shape, dtype=bool)
    for alpha in (psi1, np.asarray(psi1) + 0.5 * np.pi, psi2, np.asarray(psi2) + 0.5 * np.pi):
        ca, sa = np.cos(alpha), np.sin(alpha)
        dist = np.abs(ds * ca + dd * sa)
        r1 = 0.5 * L1 * np.abs(np.cos(psi1 - alpha)) + 0.5 * W1 * np.abs(np.sin(psi1 - alpha))
        r2 = 0.5 * L2 * np.abs(np.cos(psi2 - alpha)) + 0.5 * W2 * np.abs(np.sin(psi2 - alpha))
        overlap &= dist < r1 + r2
    return overlap


def ego_collision(state: TrafficState, ego: EgoState) -> tuple[np.ndarray, np.ndarray]:
    """Which vehicle, if any, the ego's rectangle overlaps, and the kind of collision.

    Kind: ``HEAD_ON`` if the vehicle drives the other way (|ψ_ego − ψ_j| > π / 2), else
    ``REAR_END`` when the longitudinal penetration is the smaller one (front / back contact), else
    ``SIDE``. If several vehicles overlap, the one nearest to the ego's centre is reported.

    :param state: traffic, (E, N).
    :param ego: the ego, (E,).
    :return: ``hit_index`` (E,) int, −1 for no collision; ``kind`` (E,) int (``COLLISION_KINDS``).
    """
    if state.n_vehicles == 0:
        return np.full(state.n_envs, -1), np.zeros(state.n_envs, dtype=np.int64)
    psi_j = state.heading
    hit = rectangles_overlap(ego.s[:, None], ego.d[:, None], ego.heading[:, None],
                             ego.length[:, None], ego.width[:, None],
                             state.s, state.d, psi_j, state.length, state.width) & state.active
    dist = np.where(hit, np.hypot(state.s - ego.s[:, None], state.d - ego.d[:, None]), np.inf)
    any_hit = hit.any(axis=1)
    j = np.where(any_hit, np.argmin(dist, axis=1), -1)
    rows = np.arange(state.n_envs)
    jj = np.maximum(j, 0)
    rel = np.angle(np.exp(1j * (ego.heading - psi_j[rows, jj])))
    pen_long = 0.5 * (ego.length + state.length[rows, jj]) - np.abs(state.s[rows, jj] - ego.s)
    pen_lat = 0.5 * (ego.width + state.width[rows, jj]) - np.abs(state.d[rows, jj] - ego.d)
    kind = np.where(np.abs(rel) > 0.5 * np.pi, HEAD_ON, np.where(pen_long < pen_lat, REAR_END, SIDE))
    return j, np.where(any_hit, kind, NO_COLLISION).astype(np.int64)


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
