"""Roads and traffic (issue 4): IDM, MOBIL, recycling, collisions, Frenet, determinism, configs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from overtake_env.config import ConfigError, config_to_dict, load_yaml
from overtake_env.traffic import (
    HEAD_ON,
    NO_COLLISION,
    REAR_END,
    SIDE,
    EgoState,
    Road,
    TrafficState,
    ego_collision,
    equilibrium_gap,
    init_traffic,
    load_road_config,
    load_scenario,
    load_traffic_config,
    relative_to_ego,
    step_traffic,
    traffic_collisions,
)
from overtake_env.traffic.kernels import idm_acceleration

DT = 0.1  # [s]


def road_config(**changes):
    """The rural road config with some keys changed (validated like a file)."""
    return load_road_config({**config_to_dict(load_scenario("rural")[0]), **changes})


def _highway() -> tuple[Road, object]:
    road_cfg, traffic_cfg = load_scenario("highway")
    return Road(road_cfg), traffic_cfg


def _manual_state(road: Road, cfg, rng, vehicles: list[dict]) -> TrafficState:
    """A state with exactly the given vehicles (keys: s, lane, speed, desired_speed, truck)."""
    st = init_traffic(road, cfg, rng, ego_s=-1e6, ego_speed=0.0, n_vehicles=len(vehicles))
    for i, veh in enumerate(vehicles):
        lane = veh.get("lane", 0)
        truck = veh.get("truck", False)
        st.s[0, i] = veh["s"]
        st.lane[0, i] = st.target_lane[0, i] = lane
        st.d[0, i] = st.lane_change_from[0, i] = road.lane_centers[lane]
        st.direction[0, i] = road.lane_directions[lane]
        st.speed[0, i] = veh["speed"]
        st.desired_speed[0, i] = veh.get("desired_speed", 30.0)
        st.delta[0, i] = 4.0
        st.time_headway[0, i] = 1.5
        st.length[0, i] = cfg.truck_size[0] if truck else cfg.car_size[0]
        st.width[0, i] = cfg.truck_size[1] if truck else cfg.car_size[1]
        st.vehicle_class[0, i] = int(truck)
        st.lane_change_time[0, i] = -1.0
        st.cooldown[0, i] = 0.0
        st.active[0, i] = True
        st.spawn_end[0, i] = 0
    return st


def _ego_idm(st: TrafficState, ego: EgoState, road: Road, cfg, v0: float) -> np.ndarray:
    """IDM acceleration of a dummy ego following the nearest vehicle ahead in its lane [m/s²]."""
    acc = np.empty(st.n_envs)
    for e in range(st.n_envs):
        same = (st.active[e] & (np.abs(st.d[e] - ego.d[e]) < 0.5 * road.lane_width + 1.0)
                & (st.s[e] > ego.s[e]))
        if same.any():
            j = np.flatnonzero(same)[np.argmin(st.s[e][same])]
            gap = st.s[e, j] - ego.s[e] - 0.5 * (st.length[e, j] + ego.length[e])
            v_lead = st.direction[e, j] * st.speed[e, j]
            acc[e] = idm_acceleration(ego.speed[e], v0, 4.0, 1.5, gap, v_lead, True,
                                      cfg.to_array())
        else:
            acc[e] = idm_acceleration(ego.speed[e], v0, 4.0, 1.5, 1e9, 0.0, False, cfg.to_array())
    return acc


def _run_with_dummy_ego(road: Road, cfg, seed: int, seconds: float, n_envs: int = 2):
    """Simulate with an IDM-driven ego in the home lane; return (#collision steps, #lane changes,
    min acceleration, states sampled)."""
    rng = np.random.default_rng(seed)
    v0_ego = road.speed_limit
    st = init_traffic(road, cfg, rng, ego_s=0.0, ego_speed=0.8 * v0_ego, n_envs=n_envs)
    ego = EgoState.make(0.0, road.lane_centers[0], 0.8 * v0_ego, n_envs=n_envs)
    collisions = 0
    lane_changes = 0
    a_min = 0.0
    for _ in range(round(seconds / DT)):
        was_changing = st.changing_lane.copy()
        st = step_traffic(st, road, cfg, ego, DT, rng, inplace=True)
        lane_changes += int((st.changing_lane & ~was_changing).sum())
        if traffic_collisions(st, lane_changes_only=False).any():
            collisions += 1
        a_min = min(a_min, float(st.acceleration[st.active].min()))
        a_ego = _ego_idm(st, ego, road, cfg, v0_ego)
        v_new = np.maximum(ego.speed + a_ego * DT, 0.0)
        ego.s = ego.s + 0.5 * (ego.speed + v_new) * DT
        ego.speed = v_new
    return collisions, lane_changes, a_min, st


# ---------------------------------------------------------------------------------------- IDM
def test_free_road_vehicle_converges_to_desired_speed():
    road, cfg = _highway()
    rng = np.random.default_rng(0)
    st = _manual_state(road, cfg, rng, [dict(s=100.0, speed=5.0, desired_speed=30.0)])
    ego = EgoState.make(0.0, road.lane_centers[2], 0.0)
    for _ in range(900):  # 90 s
        ego.s = st.s[:, 0] - 100.0  # keep the vehicle in range, ego two lanes away
        st = step_traffic(st, road, cfg, ego, DT, rng)
    assert st.active[0, 0]
    assert abs(st.speed[0, 0] - 30.0) < 0.05


def test_follower_settles_at_equilibrium_gap():
    """For Δv = 0, IDM's equilibrium gap is s_e(v) = (s0 + v T) / sqrt(1 − (v / v0)^δ)."""
    _, cfg = _highway()
    road = Road(road_config(lanes_forward=1, lanes_oncoming=0))  # no passing
    rng = np.random.default_rng(0)
    v_lead, v0 = 20.0, 30.0
    st = _manual_state(road, cfg, rng, [dict(s=200.0, speed=v_lead, desired_speed=v_lead),
                                        dict(s=80.0, speed=v_lead, desired_speed=v0)])
    ego = EgoState.make(0.0, road.lane_centers[0], 0.0)
    for _ in range(2400):  # 240 s
        ego.s = st.s[:, 1] - 100.0  # behind the follower, in range
        st = step_traffic(st, road, cfg, ego, DT, rng)
    gap = st.s[0, 0] - st.s[0, 1] - 0.5 * (st.length[0, 0] + st.length[0, 1])
    s_e = (cfg.min_gap + v_lead * 1.5) / np.sqrt(1.0 - (v_lead / v0) ** 4.0)
    assert np.isclose(s_e, equilibrium_gap(v_lead, v0, 4.0, 1.5, cfg))
    assert abs(st.speed[0, 1] - v_lead) < 0.01
    assert abs(gap - s_e) < 0.1, (gap, s_e)


# ---------------------------------------------------------------------------------------- MOBIL
def _mobil_setup(fast_follower_gap: float | None) -> TrafficState:
    """A car stuck behind a slow truck in lane 0; lane 1 free or with a fast car behind."""
    road, cfg = _highway()
    rng = np.random.default_rng(0)
    vehicles = [dict(s=130.0, speed=15.0, desired_speed=15.0, truck=True),
                dict(s=100.0, speed=25.0, desired_speed=33.0)]
    if fast_follower_gap is not None:
        vehicles.append(dict(s=100.0 - fast_follower_gap, lane=1, speed=33.0,
                             desired_speed=33.0))
    st = _manual_state(road, cfg, rng, vehicles)
    ego = EgoState.make(-50.0, road.lane_centers[2], 20.0)
    return step_traffic(st, road, cfg, ego, DT, rng)


def test_mobil_takes_a_change_with_enough_incentive():
    st = _mobil_setup(None)
    assert st.target_lane[0, 1] == 1 and st.changing_lane[0, 1]


def test_mobil_refuses_a_change_that_makes_the_new_follower_brake_hard():
    _, cfg = _highway()
    # The would-be new follower: at 33 m/s, 15 m behind a car at 25 m/s it would brake hard.
    a_n = idm_acceleration(33.0, 33.0, 4.0, 1.5, 15.0 - cfg.car_size[0], 25.0, True, cfg.to_array())
    assert a_n < -cfg.max_imposed_braking
    st = _mobil_setup(15.0)
    assert st.target_lane[0, 1] == 0 and not st.changing_lane[0, 1]
    # Far enough behind, the same follower lets it go.
    st = _mobil_setup(150.0)
    assert st.target_lane[0, 1] == 1


def test_keep_right_bias_brings_vehicles_back_right():
    road, cfg = _highway()
    rng = np.random.default_rng(0)
    st = _manual_state(road, cfg, rng, [dict(s=100.0, lane=2, speed=30.0, desired_speed=30.0)])
    ego = EgoState.make(0.0, road.lane_centers[0], 0.0)
    for _ in range(300):
        ego.s = st.s[:, 0] - 100.0
        st = step_traffic(st, road, cfg, ego, DT, rng)
    assert st.lane[0, 0] == 0
    # The lateral profile is smooth: d stayed within the lanes, lateral speed bounded.
    assert np.isclose(st.d[0, 0], road.lane_centers[0])


# ---------------------------------------------------------------------------------------- safety
def test_no_traffic_collision_in_ten_minutes_of_dense_highway():
    road, cfg = _highway()
    cfg = dataclasses.replace(cfg, density=30.0)
    collisions, lane_changes, a_min, st = _run_with_dummy_ego(road, cfg, seed=3, seconds=600.0)
    assert collisions == 0
    assert lane_changes > 20  # the test is not vacuous: traffic did change lanes
    assert st.active.mean() > 0.4  # and the range stayed populated
    assert a_min >= -cfg.acceleration_limit


def test_no_traffic_collision_in_ten_minutes_of_rural_traffic():
    road_cfg, cfg = load_scenario("rural")
    road = Road(road_cfg)
    collisions, lane_changes, _, st = _run_with_dummy_ego(road, cfg, seed=4, seconds=600.0)
    assert collisions == 0
    assert lane_changes == 0  # rural traffic does not overtake by default
    assert st.active.mean() > 0.8


def test_oncoming_flow_keeps_moving_and_stops_for_the_ego_in_its_lane():
    road_cfg, cfg = load_scenario("rural")
    road = Road(road_cfg)
    rng = np.random.default_rng(5)
    st = init_traffic(road, cfg, rng, ego_s=0.0, ego_speed=20.0)
    ego = EgoState.make(0.0, road.lane_centers[0], 20.0)
    onc = st.direction[0] < 0
    for _ in range(1200):  # 2 min
        st = step_traffic(st, road, cfg, ego, DT, rng)
        ego.s = ego.s + 20.0 * DT
        moving = st.active[0] & onc
        assert moving.sum() >= onc.sum() - 2
        assert st.speed[0][moving].mean() > 15.0
    # A standing ego in the oncoming lane: the oncoming vehicle ahead of it stops, no collision.
    st = _manual_state(road, cfg, rng, [dict(s=300.0, lane=1, speed=25.0, desired_speed=25.0)])
    ego = EgoState.make(0.0, road.lane_centers[1], 0.0)
    for _ in range(400):
        st = step_traffic(st, road, cfg, ego, DT, rng)
        assert ego_collision(st, ego)[0][0] == -1
    assert st.speed[0, 0] < 0.1 and 0.0 < st.s[0, 0] - 0.5 * (4.5 + 4.5) < 15.0


def test_follower_brakes_for_the_ego():
    road_cfg, cfg = load_scenario("rural")
    road = Road(road_cfg)
    rng = np.random.default_rng(6)
    st = _manual_state(road, cfg, rng, [dict(s=-150.0, speed=25.0, desired_speed=25.0)])
    ego = EgoState.make(0.0, road.lane_centers[0], 0.0)
    for _ in range(400):
        st = step_traffic(st, road, cfg, ego, DT, rng)
        assert ego_collision(st, ego)[0][0] == -1
    assert st.speed[0, 0] < 0.1 and -15.0 < st.s[0, 0] + 4.5 < 0.0


def test_recycling_keeps_vehicles_in_range_without_overlap():
    road_cfg, cfg = load_scenario("rural")
    road = Road(road_cfg)
    rng = np.random.default_rng(7)
    st = init_traffic(road, cfg, rng, ego_s=0.0, ego_speed=30.0)
    ego = EgoState.make(0.0, road.lane_centers[0], 30.0)
    respawned = 0
    for _ in range(1500):
        before = st.s.copy()
        st = step_traffic(st, road, cfg, ego, DT, rng)
        rel = st.s[st.active] - ego.s[0]
        assert rel.min() >= -cfg.range_behind and rel.max() <= cfg.range_ahead
        ego.s = ego.s + 30.0 * DT
        respawned += int((np.abs(st.s - before) > 50.0).sum())
        assert not traffic_collisions(st, lane_changes_only=False).any()
    assert respawned > 10


def _oncoming_cycle(cfg, road: Road, seed: int, seconds: float = 600.0,
                    n_envs: int = 8) -> tuple[float, float]:
    """(mean time [s] between appearances of oncoming vehicles at the range end, share of the time an
    oncoming vehicle is in range) around an ego at 25 m/s in the home lane."""
    rng = np.random.default_rng(seed)
    st = init_traffic(road, cfg, rng, ego_s=0.0, ego_speed=25.0, n_envs=n_envs)
    ego = EgoState.make(0.0, road.lane_centers[0], 25.0, n_envs=n_envs)
    onc = st.direction < 0
    appearances, in_range, steps = 0, 0, round(seconds / DT)
    for _ in range(steps):
        s_before, was = st.s.copy(), st.active & onc
        st = step_traffic(st, road, cfg, ego, DT, rng, inplace=True)
        now = st.active & onc
        # a vehicle placed again: it was out, or it jumped from behind the ego to ahead within a step
        appearances += int((now & (~was | (st.s - s_before > 50.0))).sum())
        in_range += int(now.sum())
        ego.s = ego.s + 25.0 * DT
    return seconds * n_envs / max(appearances, 1), in_range / (steps * n_envs * onc[0].sum())


def test_oncoming_respawn_delay_thins_the_flow_by_its_mean_wait():
    """One oncoming vehicle (0.9 veh/km on the rural road's 650 m) passes the ego every 650 m / ~47 m/s
    ≈ 14 s; oncoming_respawn_delay τ adds an exponential wait of mean τ to each cycle."""
    road_cfg, cfg = load_scenario("rural")
    road = Road(road_cfg)
    one = dataclasses.replace(cfg, oncoming_density=0.9)
    assert one.vehicles_per_lane(oncoming=True) == 1
    cycle0, share0 = _oncoming_cycle(one, road, seed=11)
    assert 11.0 < cycle0 < 17.0 and share0 == 1.0
    for tau in (10.0, 30.0):
        cycle, share = _oncoming_cycle(dataclasses.replace(one, oncoming_respawn_delay=tau), road, seed=11)
        assert 0.75 * tau < cycle - cycle0 < 1.3 * tau, (tau, cycle, cycle0)
        assert share == pytest.approx(cycle0 / cycle, abs=0.1)
    # the vehicles of the ego's own direction are not delayed (a waiting vehicle takes one of the
    # max_spawns_per_step attempts of a step, so they may wait a step more now and then)
    out_share = []
    for tau in (0.0, 30.0):
        c = dataclasses.replace(cfg, oncoming_respawn_delay=tau)
        rng = np.random.default_rng(3)
        st = init_traffic(road, c, rng, ego_s=0.0, ego_speed=25.0, n_envs=4)
        ego = EgoState.make(0.0, road.lane_centers[0], 25.0, n_envs=4)
        fwd = st.direction > 0
        out = recycled = 0
        for _ in range(1200):
            s_before = st.s.copy()
            st = step_traffic(st, road, c, ego, DT, rng, inplace=True)
            ego.s = ego.s + 25.0 * DT
            out += int((~st.active & fwd).sum())
            recycled += int(((np.abs(st.s - s_before) > 50.0) & fwd).sum())
        assert recycled >= 20
        out_share.append(out / (1200 * fwd.sum()))
    assert out_share[1] < out_share[0] + 0.02


# ---------------------------------------------------------------------------------------- collisions
def test_ego_collision_kinds():
    road, cfg = _highway()
    rng = np.random.default_rng(0)
    st = _manual_state(road, cfg, rng, [dict(s=10.0, speed=20.0)])
    lane0 = road.lane_centers[0]
    cases = [((10.0 - 4.0, lane0, 0.0), REAR_END),
             ((10.0 + 1.0, lane0 + 1.5, 0.0), SIDE),
             ((10.0 - 30.0, lane0, 0.0), NO_COLLISION),
             ((10.0, lane0 + 2.5, 0.0), NO_COLLISION),
             ((10.0, lane0 + 2.2, -0.3), SIDE)]
    for (s, d, psi), kind in cases:
        hit, k = ego_collision(st, EgoState.make(s, d, 20.0, psi))
        assert k[0] == kind, (s, d, psi, k)
        assert hit[0] == (-1 if kind == NO_COLLISION else 0)
    st.direction[0, 0] = -1
    hit, k = ego_collision(st, EgoState.make(10.0 - 4.0, lane0, 20.0))
    assert hit[0] == 0 and k[0] == HEAD_ON
    # A rotated rectangle that an axis-aligned test would call a hit is separated.
    hit, k = ego_collision(st, EgoState.make(10.0 - 4.5, lane0 + 2.6, 20.0, 0.6))
    assert hit[0] == -1


# ---------------------------------------------------------------------------------------- road
@pytest.mark.parametrize("kappa", [1.0 / 150.0, -1.0 / 150.0])
def test_frenet_round_trip_on_a_curved_road(kappa):
    road = Road(road_config(segment_lengths=[200.0, 400.0, 300.0], segment_curvatures=[0.0, kappa, 0.0],
                            origin=[10.0, -5.0, 0.3]))
    rng = np.random.default_rng(0)
    s = rng.uniform(-50.0, 950.0, 20000)
    d = rng.uniform(-road.half_width, road.half_width, s.size)
    X, Y, theta = road.to_global(s, d)
    s2, d2, err = road.to_frenet(X, Y, theta + 0.2)
    assert np.abs(s2 - s).max() < 1e-3
    assert np.abs(d2 - d).max() < 1e-3
    assert np.abs(err - 0.2).max() < 1e-9
    # The arc really bends: the end heading is 0.3 + κ 400.
    assert np.isclose(road.heading(900.0), np.angle(np.exp(1j * (0.3 + kappa * 400.0))))


def test_lanes_of_the_two_scenarios():
    rural = Road(load_scenario("rural")[0])
    assert np.allclose(rural.lane_centers, [-1.75, 1.75])
    assert list(rural.lane_directions) == [1, -1] and rural.oncoming_lanes == (1,)
    assert list(rural.lane_index([-1.0, 1.0])) == [0, 1]
    assert rural.on_paved_road(-3.0, 0.9) and not rural.on_paved_road(-3.5, 0.9)
    highway = Road(load_scenario("highway")[0])
    assert np.allclose(highway.lane_centers, [-3.75, 0.0, 3.75])
    assert list(highway.lane_directions) == [1, 1, 1]


# ---------------------------------------------------------------------------------------- determinism
def _trajectory(seed: int) -> list[np.ndarray]:
    road, cfg = _highway()
    rng = np.random.default_rng(seed)
    st = init_traffic(road, cfg, rng, ego_s=0.0, ego_speed=33.0, n_envs=2)
    ego = EgoState.make(0.0, road.lane_centers[0], 33.0, n_envs=2)
    for _ in range(600):
        st = step_traffic(st, road, cfg, ego, DT, rng)
        ego.s = ego.s + 33.0 * DT
    return st.columns()


def test_same_seed_same_traffic_bit_for_bit():
    a, b, c = _trajectory(11), _trajectory(11), _trajectory(12)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_relative_to_ego():
    road, cfg = _highway()
    rng = np.random.default_rng(0)
    st = _manual_state(road, cfg, rng, [dict(s=50.0, lane=1, speed=20.0)])
    rel = relative_to_ego(st, EgoState.make(10.0, road.lane_centers[0], 25.0))
    assert rel.ds[0, 0] == 40.0 and rel.dd[0, 0] == 3.75 and rel.dv[0, 0] == -5.0
    assert not rel.oncoming[0, 0] and rel.active[0, 0]


# ---------------------------------------------------------------------------------------- configs
def test_scenario_files_load_and_tolerate_other_sections(tmp_path):
    for name in ("rural", "highway"):
        road_cfg, _ = load_scenario(name)
        assert road_cfg.kind == name
    data = load_yaml(load_scenario.__globals__["find_config"]("env", "rural"))
    path = tmp_path / "s.yaml"
    import yaml

    path.write_text(yaml.safe_dump({**data, "reward": {"K_overtake": 1.0}}))
    assert load_scenario(path)[1].density == data["traffic"]["density"]


@pytest.mark.parametrize(("section", "mapping", "key"), [
    ("traffic", {"densty": 10.0}, "traffic.densty"),
    ("traffic", {"density": -1.0}, "traffic.density"),
    ("traffic", {"density": 500.0}, "traffic.density"),
    ("traffic", {"delta": [4.5, 3.5]}, "delta"),
    ("road", {"lanes_forward": 7}, "road.lanes_forward"),
    ("road", {"lanes_oncoming": -1}, "road.lanes_oncoming"),
    ("road", {"segment_curvatures": [0.0, 0.1]}, "segment_curvatures"),
])
def test_config_errors_name_the_key(section, mapping, key):
    loader = load_traffic_config if section == "traffic" else load_road_config
    base = config_to_dict(load_scenario("rural")[0 if section == "road" else 1])
    with pytest.raises(ConfigError) as err:
        loader({**base, **mapping}, source="test.yaml")
    assert err.value.key is not None and err.value.key.endswith(key.split(".")[-1])
    assert key.split(".")[-1] in str(err.value) and "test.yaml" in str(err.value)


def test_equilibrium_speed_is_the_plain_bisection_bit_for_bit():
    """The bracketed solver returns exactly what 60 plain halvings of [0, v0] return."""
    from overtake_env.traffic.simulation import equilibrium_gap_scalar, equilibrium_speed_scalar

    def plain(gap, v0, delta, T, s0):
        lo, hi = 0.0, v0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if equilibrium_gap_scalar(mid, v0, delta, T, s0) <= gap:
                lo = mid
            else:
                hi = mid
        return lo

    rng = np.random.default_rng(7)
    for _ in range(3000):
        s0 = float(rng.choice([0.0, rng.uniform(0.5, 10.0)]))
        gap = float(rng.choice([s0 * (1 + 10 ** rng.uniform(-15, -2)), s0 + rng.uniform(0, 200),
                                10 ** rng.uniform(-2, 8), s0 * rng.uniform(0.5, 1.0)]))
        v0 = float(rng.choice([rng.uniform(10, 45), 10 ** rng.uniform(-3, 3)]))
        delta = float(rng.choice([float(rng.integers(1, 11)), rng.uniform(1.0, 10.0)]))
        T = float(rng.choice([0.0, rng.uniform(0.1, 5.0)]))
        want = plain(gap, v0, delta, T, s0)
        got = equilibrium_speed_scalar(gap, v0, delta, T, s0)
        assert np.float64(got).tobytes() == np.float64(want).tobytes(), (gap, v0, delta, T, s0)
