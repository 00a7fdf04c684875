"""The compiled environment kernels agree with the reference numpy implementations."""

from __future__ import annotations

import numpy as np
import pytest

from overtake_env.config import config_to_dict
from overtake_env.envs import kernels
from overtake_env.envs.reward import REWARD_TERMS, RW
from overtake_env.traffic import EgoState, Road, ego_collision, init_traffic, load_road_config, load_scenario


@pytest.fixture(scope="module")
def curved_road() -> Road:
    base = config_to_dict(load_scenario("rural")[0])
    return Road(load_road_config({**base, "segment_lengths": [300.0, 400.0, 300.0, 500.0],
                                  "segment_curvatures": [0.0, 1 / 250.0, 0.0, -1 / 180.0]}))


def test_frenet_point_matches_road_to_frenet(curved_road):
    rng = np.random.default_rng(0)
    seg = curved_road.segment_table
    s = rng.uniform(-100.0, curved_road.length + 100.0, 2000)
    d = rng.uniform(-4.0, 4.0, 2000)
    X, Y, th = curved_road.to_global(s, d)
    yaw = th + rng.uniform(-0.5, 0.5, 2000)
    s_ref, d_ref, he_ref = curved_road.to_frenet(X, Y, yaw)
    for i in range(len(s)):
        sk, dk, hk = kernels.frenet_point(X[i], Y[i], yaw[i], seg)
        assert sk == pytest.approx(s_ref[i], abs=1e-9)
        assert dk == pytest.approx(d_ref[i], abs=1e-9)
        assert hk == pytest.approx(he_ref[i], abs=1e-9)
        assert sk == pytest.approx(s[i], abs=1e-6) and dk == pytest.approx(d[i], abs=1e-6)
        Xk, Yk, _ = kernels.to_global_point(s[i], d[i], seg)
        assert (Xk, Yk) == (pytest.approx(X[i], abs=1e-9), pytest.approx(Y[i], abs=1e-9))


def test_collision_kernel_matches_reference_ego_collision():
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
        # One evaluation step of the kernel on the same scene.
        E = 1
        z = np.zeros
        x = z((1, 7))
        x[0, 3] = 20.0
        done = z(E, dtype=np.bool_)
        collision_kind = z(E, dtype=np.int64)
        collided_with = np.full(E, -1, dtype=np.int64)
        rp = np.ones(len(RW))
        rp[RW.MAX_SIDESLIP] = rp[RW.MAX_HEADING_ERROR] = 10.0
        rp[RW.SPEED_LIMIT] = 25.0
        rp[RW.TTC_CAP] = 100.0
        rp[RW.RECYCLE_JUMP] = 30.0
        kernels.evaluate_kernel(
            x, z((1, 7)), ego.s, ego.d, ego.heading, z(E, dtype=np.int64), ego.length, ego.width,
            ego.speed, ego.heading, tr.s, tr.d, tr.speed, tr.direction, tr.lane, tr.length, tr.width,
            tr.d_dot, tr.active, tr.s.copy(), tr.active.copy(), z((1, N), dtype=np.bool_),
            z((1, N), dtype=np.bool_), z((1, N), dtype=np.int64), done, z(E, dtype=np.int64), z(E), z(E),
            z(E, dtype=np.int64), z(E, dtype=np.int64), z(E, dtype=np.int64), np.full(E, -1.0), z(E), z(E),
            np.full(E, 100.0), z(E), z(E), collision_kind, collided_with, z(E, dtype=np.bool_),
            z(E, dtype=np.bool_), z(E, dtype=np.bool_), z(E), z(E, dtype=np.int64), z(E, dtype=np.int64),
            z((1, len(REWARD_TERMS))), rp, 0.05, 4.0, 1, 0,
            z(E, dtype=np.bool_))
        assert collided_with[0] == j_ref[0], trial
        assert collision_kind[0] == kind_ref[0], trial
        assert done[0] == (j_ref[0] >= 0)
        hits += j_ref[0] >= 0
    assert 50 < hits < 290  # both outcomes well represented


def test_lane_features_kernel_gaps_and_closing_rates():
    """Hand-computed features: a truck ahead in the ego's lane, an oncoming car in the left lane."""
    fs = np.array([100.0])
    lane = np.array([0])
    ego_v, ego_psi, ego_L = np.array([20.0]), np.array([0.0]), np.array([4.5])
    #            truck ahead   oncoming car   car behind, far  inactive
    tr_s = np.array([[130.0, 200.0, 100.0 - 450.0, 105.0]])
    tr_speed = np.array([[15.0, 20.0, 25.0, 10.0]])
    tr_dir = np.array([[1.0, -1.0, 1.0, 1.0]])
    tr_lane = np.array([[0, 1, 0, 0]])
    tr_len = np.array([[12.0, 4.5, 4.5, 4.5]])
    tr_active = np.array([[True, True, True, False]])
    out = np.full((1, 15), np.nan)
    kernels.lane_features_kernel(fs, lane, ego_v, ego_psi, ego_L, tr_s, tr_speed, tr_dir, tr_lane, tr_lane,
                                 tr_len, tr_active, 2, 400.0, 30.0, 2.0, out, np.array([0]))
    g_truck = 30.0 - 6.0 - 2.25
    g_car = 100.0 - 2.25 - 2.25
    expected = [1.0, g_truck / (g_truck + 30.0), 5.0 * 2.0 / g_truck, 1.0, 0.0,  # own lane (behind: too far)
                1.0, g_car / (g_car + 30.0), 40.0 * 2.0 / g_car, 1.0, 0.0,    # left: the oncoming lane
                0.0, 0.0, 0.0, 0.0, 0.0]                                     # right: no lane
    np.testing.assert_allclose(out[0], expected, rtol=1e-12)


def test_lane_features_alongside_is_negative_and_clipped():
    """A vehicle overlapping the ego has a negative gap; a closing rate above ttc_scale / 1 s is clipped."""
    out = np.zeros((1, 15))
    kernels.lane_features_kernel(np.array([0.0]), np.array([1]), np.array([30.0]), np.array([0.0]),
                                 np.array([4.5]), np.array([[3.0]]), np.array([[10.0]]), np.array([[1.0]]),
                                 np.array([[0]]), np.array([[0]]), np.array([[12.0]]), np.array([[True]]),
                                 2, 400.0, 30.0, 2.0, out, np.array([0]))
    right = out[0, 10:15]  # the ego is in lane 1: lane 0 is on its right
    assert right[0] == 1.0
    assert -1.0 < right[1] < 0.0
    assert right[2] == 1.0  # (30 - 10) * 2 / max(g, 1) clipped
    assert np.all(out[0, 5:10] == 0.0)  # no lane 2
