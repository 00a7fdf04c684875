"""Road geometry, compiled: the one home of the Frenet frame of a :class:`~overtake_env.traffic.Road`.

The road is a segment table ``seg`` of shape (6, n): rows s0, length, κ, X0, Y0, θ0 (see
:attr:`~overtake_env.traffic.Road.segment_table`); before s = 0 and after the last segment the
reference line continues straight. The scalar kernels (:func:`to_global_point`,
:func:`frenet_point`, :func:`curvature_at`, :func:`lane_of`) are what the environment's kernels
call; the Road's numpy methods are these kernels over arrays (:func:`to_global_many`,
:func:`to_frenet_many`), so each formula is written once.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from overtake_env.arrays import broadcast_call

__all__ = ["curvature_at", "frenet_point", "lane_of", "to_frenet_many", "to_global_many", "to_global_point",
           "traffic_heading", "traffic_heading_scalar"]

TWO_PI = 2.0 * math.pi


@njit(cache=True, inline='always')
def _wrap(a):
    """Wrap to [−π, π) [rad] (the same arithmetic as the Road's)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True, inline='always')
def _segment(s, seg):
    n = seg.shape[1]
    i = 0
    for j in range(n):
        if seg[0, j] <= s:
            i = j
    return i


@njit(cache=True, inline='always')
def to_global_point(s, d, seg):
    """Global (X, Y, θ) of the Frenet point (s, d) [m, m, rad]; the Road's ``to_global`` for one point."""
    n = seg.shape[1]
    i = _segment(s, seg)
    u = s - seg[0, i]
    L = seg[1, i]
    kappa = seg[2, i]
    x0 = seg[3, i]
    y0 = seg[4, i]
    th0 = seg[5, i]
    if u < 0.0:
        u_arc = 0.0
    elif i == n - 1 and u > L:
        u_arc = L
    else:
        u_arc = u
    th = th0 + kappa * u_arc
    if kappa == 0.0:
        xa = x0 + u_arc * math.cos(th0)
        ya = y0 + u_arc * math.sin(th0)
    else:
        xa = x0 + (math.sin(th) - math.sin(th0)) / kappa
        ya = y0 - (math.cos(th) - math.cos(th0)) / kappa
    rest = u - u_arc
    c, sn = math.cos(th), math.sin(th)
    return xa + rest * c - d * sn, ya + rest * sn + d * c, _wrap(th)


@njit(cache=True, inline='always')
def frenet_point(X, Y, yaw, seg):
    """(s, d, ψ − θ_road) of one global pose; the Road's ``to_frenet`` for one point."""
    n = seg.shape[1]
    best_dist = np.inf
    best_s = 0.0
    best_d = 0.0
    for i in range(n):
        kappa = seg[2, i]
        th0 = seg[5, i]
        dx = X - seg[3, i]
        dy = Y - seg[4, i]
        if kappa == 0.0:
            u = dx * math.cos(th0) + dy * math.sin(th0)
            d = -dx * math.sin(th0) + dy * math.cos(th0)
        else:
            R = 1.0 / kappa
            rx = dx + R * math.sin(th0)
            ry = dy - R * math.cos(th0)
            sgn = 1.0 if kappa > 0 else -1.0
            th = math.atan2(sgn * rx, -sgn * ry)
            u = _wrap(th - th0) / kappa
            period = TWO_PI / abs(kappa)
            u = u + np.rint((0.5 * seg[1, i] - u) / period) * period
            d = R - sgn * math.hypot(rx, ry)
        lo = -np.inf if i == 0 else 0.0
        hi = np.inf if i == n - 1 else seg[1, i]
        u_c = min(max(u, lo), hi)
        if lo - 1e-9 <= u <= hi + 1e-9:
            dist = abs(d)
        else:
            Xc, Yc, _ = to_global_point(seg[0, i] + u_c, 0.0, seg)
            dist = math.hypot(X - Xc, Y - Yc)
        if dist < best_dist:
            best_dist = dist
            best_s = seg[0, i] + u_c
            best_d = d
    _, _, theta = to_global_point(best_s, 0.0, seg)
    return best_s, best_d, _wrap(yaw - theta)


@njit(cache=True, inline='always')
def curvature_at(s, seg):
    """κ of the reference line at s [1/m] (0 on the straight extensions)."""
    i = _segment(s, seg)
    u = s - seg[0, i]
    if u < 0.0 or u > seg[1, i]:
        return 0.0
    return seg[2, i]


@njit(cache=True, inline='always')
def lane_of(d, n_lanes, lane_width):
    """Lane index of lateral offset d [m] (lanes numbered from the right, clipped)."""
    k = math.floor(d / lane_width + 0.5 * n_lanes)
    return min(max(k, 0), n_lanes - 1)


@njit(cache=True)
def to_global_many(s, d, seg, X, Y, th):
    """:func:`to_global_point` over flat arrays: (``s``, ``d``) [m] into ``X``, ``Y`` [m], ``th`` [rad]."""
    for i in range(s.shape[0]):
        X[i], Y[i], th[i] = to_global_point(s[i], d[i], seg)


@njit(cache=True)
def to_frenet_many(X, Y, yaw, seg, s, d, he):
    """:func:`frenet_point` over flat arrays: poses (``X``, ``Y`` [m], ``yaw`` [rad]) into ``s``, ``d``
    [m] and the heading error ``he`` [rad]."""
    for i in range(X.shape[0]):
        s[i], d[i], he[i] = frenet_point(X[i], Y[i], yaw[i], seg)


@njit(cache=True)
def curvature_many(s, seg, out):
    """:func:`curvature_at` over a flat array [1/m]."""
    for i in range(s.shape[0]):
        out[i] = curvature_at(s[i], seg)


@njit(cache=True, inline='always')
def traffic_heading_scalar(d_dot, direction, speed):
    """Heading of a traffic vehicle relative to the road, ψ = atan2(ḋ, direction · max(v, 0.1 m/s))
    [rad] (≈ π when oncoming) from its lateral speed ḋ [m/s], direction (±1) and speed v [m/s]."""
    return math.atan2(d_dot, direction * max(speed, 0.1))


@njit(cache=True)
def _traffic_heading_loop(d_dot, direction, speed, out):
    for i in range(out.size):
        out[i] = traffic_heading_scalar(d_dot[i], direction[i], speed[i])


def traffic_heading(d_dot: Any, direction: Any, speed: Any) -> Any:
    """:func:`traffic_heading_scalar` over arrays broadcast together (scalars give a scalar) [rad]."""
    return broadcast_call(_traffic_heading_loop, np.float64, d_dot, direction, speed)
