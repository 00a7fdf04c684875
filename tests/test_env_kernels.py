"""The compiled environment kernels agree with the reference numpy implementations."""

from __future__ import annotations

import numpy as np
import pytest

from overtake_env.config import config_to_dict
from overtake_env.envs import kernels
from overtake_env.envs.observation import OB, lane_features_kernel
from overtake_env.envs.reward import REWARD_TERMS, RW, Term
from overtake_env.envs.state import EB, EF, EI, VB, VF, G, episode_tables, tracker_tables
from overtake_env.traffic import (
    EgoState,
    Road,
    TrafficState,
    ego_collision,
    init_traffic,
    load_road_config,
    load_scenario,
)
from overtake_env.traffic.collision import HEAD_ON, NO_COLLISION, REAR_END, SIDE
from overtake_env.traffic.geometry import frenet_point, to_global_point


@pytest.fixture(scope="module")
def curved_road() -> Road:
    base = config_to_dict(load_scenario("rural")[0])
    return Road(load_road_config({**base, "segment_lengths": [300.0, 400.0, 300.0, 500.0],
                                  "segment_curvatures": [0.0, 1 / 250.0, 0.0, -1 / 180.0]}))


def _reference_to_global(road: Road, s: float, d: float) -> tuple[float, float]:
    """(X, Y) of the Frenet point (s, d), walking the configured segments one by one (straight
    before s = 0 and after the end): independent of the segment table the kernels read."""
    x, y, th = (float(v) for v in road.config.origin)
    lengths, kappas = road.config.segment_lengths, road.config.segment_curvatures
    if s < 0.0:
        u = s
    else:
        u = s
        for L, k in zip(lengths, kappas, strict=True):
            step = min(u, L)
            if k == 0.0:
                x, y = x + step * np.cos(th), y + step * np.sin(th)
            else:  # an arc of radius 1/k about the centre on the left (k > 0) of the heading
                cx, cy = x - np.sin(th) / k, y + np.cos(th) / k
                th += k * step
                x, y = cx + np.sin(th) / k, cy - np.cos(th) / k
            u -= step
            if u <= 0.0:
                break
    x, y = x + u * np.cos(th), y + u * np.sin(th)  # the rest: straight (u < 0 before the start)
    return x - d * np.sin(th), y + d * np.cos(th)


def test_frenet_kernels_against_the_segment_walk(curved_road):
    """to_global_point agrees with an independent walk along the segments, and frenet_point inverts
    it (the road's nearest point), on a road of straights and left and right arcs."""
    rng = np.random.default_rng(0)
    seg = curved_road.segment_table
    s = rng.uniform(-100.0, curved_road.length + 100.0, 2000)
    d = rng.uniform(-4.0, 4.0, 2000)
    for i in range(len(s)):
        X, Y, th = to_global_point(s[i], d[i], seg)
        X_ref, Y_ref = _reference_to_global(curved_road, s[i], d[i])
        assert pytest.approx(X_ref, abs=1e-7) == X and pytest.approx(Y_ref, abs=1e-7) == Y
        yaw = th + rng.uniform(-0.5, 0.5)
        sk, dk, hk = frenet_point(X, Y, yaw, seg)
        assert sk == pytest.approx(s[i], abs=1e-6) and dk == pytest.approx(d[i], abs=1e-6)
        assert hk == pytest.approx(yaw - th, abs=1e-9)
    # the Road's array methods are these kernels over arrays
    X, Y, th = curved_road.to_global(s, d)
    s_back, d_back, _ = curved_road.to_frenet(X, Y, th)
    np.testing.assert_allclose(s_back, s, atol=1e-6)
    np.testing.assert_allclose(d_back, d, atol=1e-6)


def _corners(s: float, d: float, psi: float, L: float, W: float) -> np.ndarray:
    c, sn = np.cos(psi), np.sin(psi)
    local = np.array([[L, W], [-L, W], [-L, -W], [L, -W]]) * 0.5  # counter-clockwise
    return np.column_stack([s + local[:, 0] * c - local[:, 1] * sn, d + local[:, 0] * sn + local[:, 1] * c])


def _intersection_area(p: np.ndarray, q: np.ndarray) -> float:
    """Area of the intersection of two convex counter-clockwise polygons (Sutherland-Hodgman)."""
    out = list(p)
    for i in range(len(q)):
        a, b = q[i], q[(i + 1) % len(q)]
        inside = [(b[0] - a[0]) * (v[1] - a[1]) - (b[1] - a[1]) * (v[0] - a[0]) >= 0 for v in out]
        clipped = []
        for k in range(len(out)):
            v, w = out[k], out[(k + 1) % len(out)]
            if inside[k]:
                clipped.append(v)
            if inside[k] != inside[(k + 1) % len(out)]:
                e = w - v
                t = ((b[0] - a[0]) * (a[1] - v[1]) - (b[1] - a[1]) * (a[0] - v[0])) / (
                    (b[0] - a[0]) * e[1] - (b[1] - a[1]) * e[0])
                clipped.append(v + t * e)
        out = clipped
        if not out:
            return 0.0
    x, y = np.array(out).T
    return 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))


def test_collision_against_polygon_clipping_and_in_the_env_kernel():
    """ego_collision (the compiled ego_hit) finds the nearest vehicle whose rectangle intersects the
    ego's with positive area (polygon clipping, independent of the separating-axis test), with the
    documented kind; the evaluation kernel reports the same vehicle and kind."""
    road_cfg, traffic_cfg = load_scenario("rural")
    road = Road(road_cfg)
    rng = np.random.default_rng(1)
    hits = 0
    for trial in range(300):
        tr = init_traffic(road, traffic_cfg, np.random.default_rng(trial), ego_s=300.0, ego_speed=20.0)
        N = tr.n_vehicles
        # Scatter the vehicles close to the ego so that many overlap.
        tr.s[0] = 300.0 + rng.uniform(-15, 15, N)
        tr.d[0] = rng.uniform(-3, 3, N)
        tr.d_dot[0] = rng.uniform(-1, 1, N)
        ego = EgoState.make(300.0, rng.uniform(-2, 2), 20.0, rng.uniform(-0.4, 0.4), 4.3, 1.8)
        j_ref, kind_ref = ego_collision(tr, ego)
        # the reference: polygon clipping of every active vehicle, the nearest with area > 1e-9 m²
        ego_poly = _corners(300.0, ego.d[0], ego.heading[0], 4.3, 1.8)
        psi = np.arctan2(tr.d_dot[0], tr.direction[0] * np.maximum(tr.speed[0], 0.1))
        best, best_dist = -1, np.inf
        for j in range(N):
            poly = _corners(tr.s[0, j], tr.d[0, j], psi[j], tr.length[0, j], tr.width[0, j])
            if tr.active[0, j] and _intersection_area(ego_poly, poly) > 1e-9:
                dist = np.hypot(tr.s[0, j] - 300.0, tr.d[0, j] - ego.d[0])
                if dist < best_dist:
                    best, best_dist = j, dist
        assert j_ref[0] == best, trial
        if best >= 0:
            rel = (ego.heading[0] - psi[best] + np.pi) % (2 * np.pi) - np.pi
            pen_long = 0.5 * (4.3 + tr.length[0, best]) - abs(tr.s[0, best] - 300.0)
            pen_lat = 0.5 * (1.8 + tr.width[0, best]) - abs(tr.d[0, best] - ego.d[0])
            kind = HEAD_ON if abs(rel) > 0.5 * np.pi else (REAR_END if pen_long < pen_lat else SIDE)
            assert kind_ref[0] == kind, trial
        else:
            assert kind_ref[0] == NO_COLLISION
        # One evaluation step of the kernel on the same scene: the ego at rest in its tables, its
        # Frenet pose that of `ego`, the tracker saying every vehicle was where it is now.
        ef, ei, eb = episode_tables(1)
        ef[EF.FRENET_S], ef[EF.FRENET_D], ef[EF.HEADING_ERROR] = ego.s, ego.d, ego.heading
        vf, vi, vb = tracker_tables(1, N)
        vf[VF.OLD_S] = tr.s
        vb[VB.OLD_ACTIVE] = tr.active
        x = np.zeros((1, 7))
        x[0, 3] = 20.0  # u [m/s]
        rp = np.ones(len(RW))
        rp[RW.MAX_SIDESLIP] = rp[RW.MAX_HEADING_ERROR] = 10.0
        rp[RW.SPEED_LIMIT] = 25.0
        rp[RW.TTC_CAP] = 100.0
        rp[RW.RECYCLE_JUMP] = 30.0
        geo = _geo(dt=0.05, half_width=4.0, lanes_forward=1, home_lane=0)
        kernels.evaluate_kernel(x, np.zeros((1, 7)), ef, ei, eb, ego.t, tr.f, tr.i, tr.b, vf, vi, vb,
                                np.zeros((1, len(REWARD_TERMS))), rp, geo, np.zeros(1, dtype=np.bool_))
        assert ei[EI.COLLIDED_WITH, 0] == j_ref[0], trial
        assert ei[EI.COLLISION_KIND, 0] == kind_ref[0], trial
        assert eb[EB.DONE, 0] == (j_ref[0] >= 0)
        hits += j_ref[0] >= 0
    assert 50 < hits < 290  # both outcomes well represented


def _headway_term(vehicles: list[dict], K: float = 2.0, threshold: float = 1.0, ego_v: float = 20.0,
                  term: Term = Term.HEADWAY) -> float:
    """The headway term (or, with ``term=Term.TTC``, the ttc term) of one evaluation interval (dt 0.1 s)
    of an ego at s = 100 m, d = −1.75 m (4.5 m × 1.8 m, heading along the road at ``ego_v``) among
    ``vehicles`` (keys s, d, direction, optional speed [m/s], default 20; 4 m × 1.8 m cars); the other
    term's weight is 0."""
    tr = TrafficState.empty(1, len(vehicles))
    for j, veh in enumerate(vehicles):
        tr.s[0, j], tr.d[0, j], tr.direction[0, j] = veh["s"], veh["d"], veh["direction"]
        tr.speed[0, j] = veh.get("speed", 20.0)
        tr.length[0, j], tr.width[0, j], tr.active[0, j] = 4.0, 1.8, True
        tr.lane[0, j] = tr.target_lane[0, j] = 0 if veh["direction"] > 0 else 1
    ego = EgoState.make(100.0, -1.75, ego_v, 0.0, 4.5, 1.8)
    ef, ei, eb = episode_tables(1)
    ef[EF.FRENET_S], ef[EF.FRENET_D] = 100.0, -1.75
    vf, vi, vb = tracker_tables(1, len(vehicles))
    vf[VF.OLD_S] = tr.s
    vb[VB.OLD_ACTIVE] = tr.active
    x = np.zeros((1, 7))
    x[0, 3] = ego_v
    rp = np.zeros(len(RW))
    rp[RW.ACCEL_THRESHOLD], rp[RW.JERK_THRESHOLD] = 3.0, 5.0
    rp[RW.MAX_SIDESLIP] = rp[RW.MAX_HEADING_ERROR] = 10.0
    rp[RW.SPEED_LIMIT], rp[RW.TTC_CAP], rp[RW.RECYCLE_JUMP] = 25.0, 100.0, 30.0
    rp[RW.START_DISTANCE], rp[RW.OVERTAKE_MARGIN] = 120.0, 5.0
    if term == Term.HEADWAY:
        rp[RW.K_HEADWAY], rp[RW.HEADWAY_THRESHOLD], rp[RW.TTC_THRESHOLD] = K, threshold, 3.0
    else:
        rp[RW.K_TTC], rp[RW.TTC_THRESHOLD], rp[RW.HEADWAY_THRESHOLD] = K, threshold, 1.0
    terms = np.zeros((1, len(REWARD_TERMS)))
    kernels.evaluate_kernel(x, np.zeros((1, 7)), ef, ei, eb, ego.t, tr.f, tr.i, tr.b, vf, vi, vb, terms, rp,
                            _geo(dt=0.1), np.zeros(1, dtype=np.bool_))
    assert not eb[EB.DONE, 0]  # no collision in these scenes
    assert np.count_nonzero(terms[0, [t for t in Term if t != term]]) == 0
    return float(terms[0, term])


def test_headway_term_costs_following_closer_than_the_threshold():
    """−K_headway · clip(1 − h / h_min, 0, 1) · dt, h = bumper gap / speed to the nearest same-direction
    vehicle ahead in the ego's path: a car 10 m ahead (bumper to bumper) at 20 m/s is h = 0.5 s, half
    the 1 s threshold: −2 · 0.5 · 0.1. Not behind the ego, not oncoming, not in the next lane, not at
    h ≥ h_min, not at standstill, and exactly 0 with K_headway = 0."""
    ahead = {"s": 100.0 + 10.0 + 0.5 * (4.5 + 4.0), "d": -1.75, "direction": 1}
    assert _headway_term([ahead]) == pytest.approx(-2.0 * 0.5 * 0.1, rel=1e-12)
    far = {**ahead, "s": 100.0 + 30.0 + 4.25}  # h = 1.5 s
    assert _headway_term([far]) == 0.0
    assert _headway_term([far, ahead]) == pytest.approx(-0.1, rel=1e-12)  # the nearest one counts
    assert _headway_term([{**ahead, "s": 100.0 - 14.25}]) == 0.0  # behind the ego
    assert _headway_term([{**ahead, "direction": -1}]) == 0.0  # oncoming: TTC's business, not headway's
    assert _headway_term([{**ahead, "d": 1.75}]) == 0.0  # in the next lane, no lateral overlap
    assert _headway_term([{**ahead, "d": -1.75 + 1.7}]) < 0.0  # half in the lane: still in the path
    assert _headway_term([ahead], threshold=0.25) == 0.0  # h = 0.5 s above a 0.25 s threshold
    assert _headway_term([ahead], ego_v=0.0) == 0.0  # standstill: no headway
    assert _headway_term([ahead], K=0.0) == 0.0


def test_ttc_term_costs_a_time_to_collision_below_the_threshold():
    """−K_ttc · clip(1 − TTC / TTC_min, 0, 1) · dt, TTC = bumper gap / closing speed to the nearest
    oncoming vehicle in the ego's path: an oncoming car 40 m ahead in the ego's lane, both at 20 m/s,
    is TTC = 1 s, a third of the 3 s threshold: −2 · (2/3) · 0.1. Not a same-direction vehicle (the
    headway term's), not an oncoming one in the next lane, not at TTC ≥ TTC_min, and exactly 0 with
    K_ttc = 0."""
    def ttc(vehicles: list[dict], **kw: float) -> float:
        return _headway_term(vehicles, **{"K": 2.0, "threshold": 3.0, **kw}, term=Term.TTC)

    oncoming = {"s": 100.0 + 40.0 + 0.5 * (4.5 + 4.0), "d": -1.75, "direction": -1}
    assert ttc([oncoming]) == pytest.approx(-2.0 * (2.0 / 3.0) * 0.1, rel=1e-12)
    slower = {"s": 100.0 + 10.0 + 4.25, "d": -1.75, "direction": 1, "speed": 10.0}  # TTC 1 s, same way
    assert ttc([slower]) == 0.0
    faster_behind = {"s": 100.0 - 10.0 - 4.25, "d": -1.75, "direction": 1, "speed": 30.0}  # TTC 1 s
    assert ttc([faster_behind]) == 0.0
    assert ttc([slower, oncoming]) == pytest.approx(-2.0 * (2.0 / 3.0) * 0.1, rel=1e-12)
    assert ttc([{**oncoming, "speed": 0.0}]) == pytest.approx(-2.0 * (1.0 - 2.0 / 3.0) * 0.1, rel=1e-12)
    far = {**oncoming, "s": 100.0 + 200.0 + 4.25}  # TTC 5 s
    assert ttc([far]) == 0.0
    assert ttc([far, oncoming]) == pytest.approx(-2.0 * (2.0 / 3.0) * 0.1, rel=1e-12)  # the nearest
    assert ttc([{**oncoming, "d": 1.75}]) == 0.0  # in the oncoming lane, the ego in its own: no overlap
    assert ttc([{**oncoming, "s": 100.0 - 40.0 - 4.25}]) == 0.0  # met and behind: moving away
    assert ttc([oncoming], threshold=0.5) == 0.0  # TTC 1 s above a 0.5 s threshold
    assert ttc([oncoming], K=0.0) == 0.0
    assert _headway_term([oncoming]) == 0.0  # and the headway term does not see an oncoming car


def _geo(dt: float = 0.1, half_width: float = 4.0, lanes_forward: int = 1, home_lane: int = 0,
         n_lanes: int = 2, lane_width: float = 3.5) -> np.ndarray:
    geo = np.zeros(len(G))
    geo[G.N_LANES], geo[G.LANE_WIDTH], geo[G.HALF_WIDTH] = n_lanes, lane_width, half_width
    geo[G.LANES_FORWARD], geo[G.HOME_LANE], geo[G.DT_TRAFFIC] = lanes_forward, home_lane, dt
    return geo


def _lane_features(ego_s: float, ego_lane: int, ego_v: float, vehicles: list[dict], n_lanes: int = 2,
                   obs_range: float = 400.0, gap_scale: float = 30.0, ttc_scale: float = 2.0) -> np.ndarray:
    """The 15 lane features of one ego (heading along the road, 4.5 m long) among ``vehicles``
    (keys s, speed, direction, lane, length, active)."""
    ef, ei, _ = episode_tables(1)
    ef[EF.FRENET_S] = ego_s
    ei[EI.LANE] = ego_lane
    ego = EgoState.make(ego_s, 0.0, ego_v, 0.0, 4.5, 1.8)
    tr = TrafficState.empty(1, len(vehicles))
    for j, veh in enumerate(vehicles):
        tr.s[0, j], tr.speed[0, j], tr.length[0, j] = veh["s"], veh["speed"], veh["length"]
        tr.direction[0, j], tr.lane[0, j] = veh["direction"], veh["lane"]
        tr.target_lane[0, j] = veh["lane"]
        tr.active[0, j] = veh.get("active", True)
    oc = np.zeros(len(OB))
    oc[OB.LONGITUDINAL_RANGE], oc[OB.GAP_SCALE], oc[OB.TTC_SCALE] = obs_range, gap_scale, ttc_scale
    out = np.full((1, 15), np.nan)
    lane_features_kernel(ef, ei, ego.t, tr.f, tr.i, tr.b, oc, _geo(n_lanes=n_lanes), out, 0, np.array([0]))
    return out[0]


def test_lane_features_kernel_gaps_and_closing_rates():
    """Hand-computed features: a truck ahead in the ego's lane, an oncoming car in the left lane."""
    out = _lane_features(100.0, 0, 20.0, [
        dict(s=130.0, speed=15.0, direction=1, lane=0, length=12.0),                # truck ahead
        dict(s=200.0, speed=20.0, direction=-1, lane=1, length=4.5),                # oncoming car
        dict(s=100.0 - 450.0, speed=25.0, direction=1, lane=0, length=4.5),         # behind, too far
        dict(s=105.0, speed=10.0, direction=1, lane=0, length=4.5, active=False)])  # inactive
    g_truck = 30.0 - 6.0 - 2.25  # bumper gap [m]: Δs − L_truck / 2 − L_ego / 2
    g_car = 100.0 - 2.25 - 2.25
    expected = [1.0, g_truck / (g_truck + 30.0), 5.0 * 2.0 / g_truck, 1.0, 0.0,  # own lane (behind: too far)
                1.0, g_car / (g_car + 30.0), 40.0 * 2.0 / g_car, 1.0, 0.0,    # left: the oncoming lane
                0.0, 0.0, 0.0, 0.0, 0.0]                                     # right: no lane
    np.testing.assert_allclose(out, expected, rtol=1e-12)


def test_lane_features_alongside_is_negative_and_clipped():
    """A vehicle overlapping the ego has a negative gap; a closing rate above ttc_scale / 1 s is clipped."""
    out = _lane_features(0.0, 1, 30.0, [dict(s=3.0, speed=10.0, direction=1, lane=0, length=12.0)])
    right = out[10:15]  # the ego is in lane 1: lane 0 is on its right
    assert right[0] == 1.0
    assert -1.0 < right[1] < 0.0
    assert right[2] == 1.0  # (30 - 10) * 2 / max(g, 1) clipped
    assert np.all(out[5:10] == 0.0)  # no lane 2


def test_row_sum_adds_in_numpys_order_bit_for_bit():
    """The step's reward is row_sum of its terms inside a kernel: the same number as terms.sum(axis=1)."""
    from numba import njit

    from overtake_env.arrays import row_sum

    @njit
    def sums(a):
        out = np.empty(a.shape[0])
        for e in range(a.shape[0]):
            out[e] = row_sum(a[e])
        return out

    rng = np.random.default_rng(0)
    for n in (1, 5, 8, 9, 16, 23, 40, 127):
        a = rng.standard_normal((2000, n)) * 10.0 ** rng.integers(-8, 4, (2000, n))
        np.testing.assert_array_equal(sums(a), a.sum(axis=1))
    naive = a[:, 0].copy()  # a left-to-right sum differs: the test can tell the orders apart
    for j in range(1, a.shape[1]):
        naive += a[:, j]
    assert np.any(naive != a.sum(axis=1))


def test_speed_scalar_is_numpys_hypot():
    import math

    from overtake_env.vehicle.base import speed_scalar

    rng = np.random.default_rng(1)
    u, v = rng.standard_normal((2, 20000)) * [[30.0], [3.0]]
    ours = np.array([speed_scalar(a, b) for a, b in zip(u.tolist(), v.tolist(), strict=True)])
    np.testing.assert_array_equal(ours, np.hypot(u, v))
    python = np.array([math.hypot(a, b) for a, b in zip(u.tolist(), v.tolist(), strict=True)])
    assert np.any(python != np.hypot(u, v))  # why math.hypot is not used


def test_uniforms_kernel_gathers_each_environments_next_draws_and_asks_for_refills():
    B, shape = 4, (2, 3, 7)  # block of 4 steps; (n_traffic, spawns, 7) per step
    rng = np.random.default_rng(2)
    block = rng.random((4, B, *shape))
    pos = np.array([0, 2, B, B], dtype=np.int64)
    out = np.empty((shape[0], 4, *shape[1:]))
    refill = np.full(4, -1, dtype=np.int64)
    skip = np.array([False, False, True, True])
    # environments 2 and 3 have used up their blocks, but they are skipped: no refill, their pos stays
    assert kernels.uniforms_kernel(block, pos, skip, out, refill) == 0
    for e, p in enumerate([0, 2, B - 1, B - 1]):
        np.testing.assert_array_equal(out[:, e], block[e, p])
    np.testing.assert_array_equal(pos, [1, 3, B, B])
    # not skipped, both are handed back for a refill before anything is gathered or advanced
    out[:] = -1.0
    assert kernels.uniforms_kernel(block, pos, np.zeros(4, dtype=bool), out, refill) == 2
    np.testing.assert_array_equal(refill[:2], [2, 3])
    assert np.all(out == -1.0)
    np.testing.assert_array_equal(pos, [1, 3, B, B])


def test_info_kernel_fills_the_info_tables_from_the_state():
    from overtake_env.envs.state import InfoB, InfoF, InfoI, info_tables

    E = 6
    rng = np.random.default_rng(3)
    ef, ei, eb = episode_tables(E)
    ef[:] = rng.standard_normal(ef.shape) * 50.0
    ei[EI.OVERTAKES] = [0, 1, 2, 1, 1, 3]
    ei[EI.RETURNS_HOME] = [0, 1, 1, 0, 1, 1]
    ei[EI.MANOEUVRES] = [0, 1, 1, 1, 1, 2]
    ei[EI.LANE] = [0, 1, 0, 1, 0, 0]
    ei[EI.COLLIDED_WITH] = [-1, -1, -1, -1, 4, -1]
    eb[EB.OFFROAD] = [False, False, True, False, False, False]
    eb[EB.LOST_CONTROL] = [False] * 5 + [True]
    x = rng.standard_normal((E, 8)) * 10.0
    deriv = rng.standard_normal((E, 8))
    commands = rng.standard_normal((E, 2))
    nf, ni, nb = info_tables(E)
    kernels.info_kernel(0, E, x, deriv, commands, ef, ei, eb, nf, ni, nb)
    u, v, r = x[:, 3], x[:, 4], x[:, 5]
    np.testing.assert_array_equal(nf[InfoF.SPEED], np.hypot(u, v))
    np.testing.assert_array_equal(nf[InfoF.LATERAL_ACCEL], deriv[:, 4] + r * u)  # a_y = v̇ + r u
    np.testing.assert_array_equal(nf[InfoF.DISTANCE], ef[EF.FRENET_S] - ef[EF.START_S])
    np.testing.assert_array_equal(nf[InfoF.TIME], ef[EF.T])
    np.testing.assert_array_equal(nf[InfoF.STEER], commands[:, 0])
    np.testing.assert_array_equal(ni[InfoI.OVERTAKES], ei[EI.OVERTAKES])
    # success: a pass and a return, and no collision, off-road or loss of control
    np.testing.assert_array_equal(nb[InfoB.SUCCESS], [False, True, False, False, False, False])
    np.testing.assert_array_equal(nb[InfoB.COLLISION], ei[EI.COLLIDED_WITH] >= 0)
    # a range fills only its environments
    nf2, ni2, nb2 = info_tables(E)
    kernels.info_kernel(2, 3, x, deriv, commands, ef, ei, eb, nf2, ni2, nb2)
    assert np.all(nf2[:, [0, 1, 3, 4, 5]] == 0.0) and nf2[InfoF.SPEED, 2] == nf[InfoF.SPEED, 2]
