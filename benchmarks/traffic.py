"""Cost of one traffic step: overtake_env's batched kernel against highway-env's ``Road``.

For N = 10, 20, 50, 100 vehicles on a straight 3-lane highway, both simulators are stepped in the
same run: ours (:func:`overtake_env.traffic.step_traffic`, E = 1, with and without copying the state)
and highway-env's (``Road`` on ``RoadNetwork.straight_road_network`` with ``IDMVehicle``s,
``road.act(); road.step(dt)``). Reported: the median over repeats of the mean cost per step, the
ratio, the per-environment cost when 64 environments are stepped in one call, and the exponent of a
log-log fit cost ∝ N^k of our step (N log N corresponds to k ≈ 1.2 over this range).

Usage: ``python benchmarks/traffic.py [--out benchmarks/results/traffic.json] [--repeats 7]``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

import numpy as np

from overtake_env.traffic import EgoState, Road, init_traffic, load_scenario, step_traffic

DT = 0.1  # [s]
SIZES = (10, 20, 50, 100)


def _median_step_cost(step, n_steps: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean wall time of one call of ``step`` [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n_steps):
            step()
        times.append((time.perf_counter() - t0) / n_steps)
    return float(np.median(times))


def bench_ours(n: int, repeats: int, n_envs: int = 1, inplace: bool = False) -> tuple[float, float]:
    """Cost of one :func:`step_traffic` call for E = ``n_envs`` environments of N = n [s], and the
    share of vehicles on the road (active) at the end."""
    road_cfg, cfg = load_scenario("highway")
    # The range grows with N so that all N vehicles fit at 12 veh/km/lane (none wait to spawn).
    length = max(650.0, n / (road_cfg.lanes_forward * 12.0) * 1000.0)
    cfg = dataclasses.replace(cfg, range_behind=0.4 * length, range_ahead=0.6 * length)
    road = Road(road_cfg)
    rng = np.random.default_rng(0)
    state = init_traffic(road, cfg, rng, ego_s=0.0, ego_speed=30.0, n_envs=n_envs, n_vehicles=n)
    ego = EgoState.make(0.0, road.lane_centers[0], 30.0, n_envs=n_envs)
    box = {"state": state}
    active = []

    def step() -> None:
        box["state"] = step_traffic(box["state"], road, cfg, ego, DT, rng, inplace=inplace)
        ego.s += 30.0 * DT

    for _ in range(50):  # warm-up (and numba compilation on a cold cache)
        step()
    cost = _median_step_cost(step, 400, repeats)
    active.append(box["state"].active.mean())
    return cost, float(np.mean(active))


def bench_highway_env(n: int, repeats: int) -> float:
    """Cost of ``road.act(); road.step(dt)`` with n highway-env ``IDMVehicle``s [s]."""
    from highway_env.road.road import Road as HRoad
    from highway_env.road.road import RoadNetwork
    from highway_env.vehicle.behavior import IDMVehicle

    rng = np.random.RandomState(0)
    road = HRoad(network=RoadNetwork.straight_road_network(lanes=3, length=100000.0),
                 np_random=rng, record_history=False)
    for _ in range(n):
        road.vehicles.append(IDMVehicle.create_random(road, speed=25.0, spacing=1.0))

    def step() -> None:
        road.act()
        road.step(DT)

    for _ in range(5):
        step()
    return _median_step_cost(step, 30, repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/results/traffic.json")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rows = []
    for n in SIZES:
        ours, active = bench_ours(n, args.repeats)
        ours_inplace, _ = bench_ours(n, args.repeats, inplace=True)
        batched, _ = bench_ours(n, args.repeats, n_envs=64, inplace=True)
        theirs = bench_highway_env(n, args.repeats)
        rows.append({"n_vehicles": n, "active_share": active, "ours_us": ours * 1e6,
                     "ours_inplace_us": ours_inplace * 1e6,
                     "ours_per_env_batched64_us": batched / 64 * 1e6,
                     "highway_env_us": theirs * 1e6, "ratio": theirs / ours})
    n_arr = np.array([r["n_vehicles"] for r in rows], dtype=float)
    cost = np.array([r["ours_us"] for r in rows])
    cost_inplace = np.array([r["ours_inplace_us"] for r in rows])
    cost_batched = np.array([r["ours_per_env_batched64_us"] for r in rows])
    k = float(np.polyfit(np.log(n_arr), np.log(cost), 1)[0])
    k_inplace = float(np.polyfit(np.log(n_arr), np.log(cost_inplace), 1)[0])
    k_batched = float(np.polyfit(np.log(n_arr), np.log(cost_batched), 1)[0])
    k_nlogn = float(np.polyfit(np.log(n_arr), np.log(n_arr * np.log(n_arr)), 1)[0])
    k_theirs = float(np.polyfit(np.log(n_arr), np.log([r["highway_env_us"] for r in rows]), 1)[0])
    print(f"{'N':>5} {'active':>7} {'ours [µs]':>10} {'in place':>10} {'E=64 /env':>10} "
          f"{'highway-env [µs]':>17} {'ratio':>8}")
    for r in rows:
        print(f"{r['n_vehicles']:>5} {r['active_share']:>7.0%} {r['ours_us']:>10.1f} "
              f"{r['ours_inplace_us']:>10.1f} "
              f"{r['ours_per_env_batched64_us']:>10.2f} {r['highway_env_us']:>17.1f} "
              f"{r['ratio']:>7.0f}x")
    print(f"fit cost ∝ N^k: ours k = {k:.2f} (in place {k_inplace:.2f}, batched per env "
          f"{k_batched:.2f}); N log N over this range k = {k_nlogn:.2f}; highway-env k = "
          f"{k_theirs:.2f}")
    out = {"rows": rows, "exponent_ours": k, "exponent_ours_inplace": k_inplace,
           "exponent_ours_batched": k_batched, "exponent_n_log_n": k_nlogn,
           "exponent_highway_env": k_theirs, "dt": DT, "repeats": args.repeats,
           "machine": {"python": platform.python_version(), "processor": platform.processor(),
                       "machine": platform.machine()}}
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"written {path}")


if __name__ == "__main__":
    main()
