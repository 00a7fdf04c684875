"""Cost of the ego vehicle models per simulated second, single car and batched.

    python benchmarks/vehicle.py [--quick] [--out benchmarks/results/vehicle.json]

For every registered model (DSTP, and the full model when it is installed): one car stepped at 100 Hz
from Python, the way an environment steps it (real-time factor = simulated s / wall s), and batches
of 1, 64 and 1024 cars stepped by one call per control step (car-seconds per wall second). For the
DSTP the same equations written as numpy over a leading axis are measured beside the compiled
kernel, in the same run, to show which way pays for one car and for thousands. Last, the RK4
integration error on a double lane change against the step size, which is how the step was chosen.
Figures are medians of repeated runs; this machine is shared, so compare ratios within one run.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import itertools

from common import RESULTS, median_time, table, write_json

from overtake_env.vehicle import MODELS, get_model, load_vehicle, simulate
from overtake_env.vehicle.params import GRAVITY, VehicleParams

DT = 0.01  # control interval: 100 Hz


def numpy_dstp_step(x: np.ndarray, cmd: np.ndarray, q: VehicleParams, dt: float) -> None:
    """Reference: the DSTP equations of ``dstp.py`` as numpy over a leading axis (RK4), for timing."""
    m, Jz, a, b = q.mass, q.yaw_inertia, q.cg_to_front, q.cg_to_rear
    L, hg, lam = a + b, q.cg_height, q.road_friction
    target = np.clip(cmd[:, 0], -q.max_steer, q.max_steer)
    rate = np.clip((target - x[:, 6]) / dt, -q.max_steer_rate, q.max_steer_rate)
    pedal = np.clip(cmd[:, 1], -1.0, 1.0)

    def rhs(s: np.ndarray) -> np.ndarray:
        V = np.maximum(s[:, 3], 0.0)
        v, r, delta, psi = s[:, 4], s[:, 5], s[:, 6], s[:, 2]
        F_aero = 0.5 * q.air_density * q.drag_area * V * V
        F_roll = m * GRAVITY * (q.rolling_f0 + q.rolling_f2 * V * V)
        omega = q.gear_ratio * V / q.wheel_radius
        cut = np.clip((q.motor_max_speed - omega) / (0.05 * q.motor_max_speed), 0, 1)
        T = np.maximum(pedal, 0) * np.minimum(
            q.motor_max_torque, q.motor_max_power / np.maximum(omega, q.motor_base_speed)) * cut
        F_drive = np.minimum(q.driveline_efficiency * q.gear_ratio * T / q.wheel_radius,
                             lam * q.dstp_mu_front * m * GRAVITY * b / (L + lam * q.dstp_mu_front * hg))
        F_brake = np.maximum(-pedal, 0) * q.brake_max_torque / q.wheel_radius
        a_x = (F_drive - (F_brake + F_roll) * np.tanh(V / q.standstill_speed) - F_aero) / m
        dF = F_aero * q.aero_centre_height / L
        F_zf = np.maximum(m * (GRAVITY * b - a_x * hg) / L - dF, 0)
        F_zr = np.maximum(m * (GRAVITY * a + a_x * hg) / L + dF, 0)
        Vs = np.maximum(V, 0.01)
        beta = np.arctan(v / Vs)
        out = np.empty_like(s)
        for col, alpha, Fz, mu, B in ((0, beta + a * r / Vs - delta, F_zf, q.dstp_mu_front, q.dstp_p3_front),
                                      (1, beta - b * r / Vs, F_zr, q.dstp_mu_rear, q.dstp_p3_rear)):
            z = B * alpha
            out[:, col] = -lam * mu * Fz * np.sin(q.dstp_p2 * np.arctan(z - q.dstp_p4 * (z - np.arctan(z))))
        F_yf, F_yr = out[:, 0].copy(), out[:, 1].copy()
        xb = np.minimum(V / q.low_speed_blend, 1.0)
        w = xb * xb * (3 - 2 * xb)
        cd, td = np.cos(delta), np.tan(delta)
        dcurv = (a_x * td + V * rate / (cd * cd)) / L
        out[:, 0] = V * np.cos(psi) - v * np.sin(psi)
        out[:, 1] = V * np.sin(psi) + v * np.cos(psi)
        out[:, 2] = r
        out[:, 3] = a_x
        out[:, 4] = w * ((F_yf * cd + F_yr) / m - r * V) + (1 - w) * (b * dcurv + (V * b * td / L - v) / 0.1)
        out[:, 5] = w * (a * F_yf * cd - b * F_yr) / Jz + (1 - w) * (dcurv + (V * td / L - r) / 0.1)
        out[:, 6] = rate
        return out

    k1 = rhs(x)
    k2 = rhs(x + 0.5 * dt * k1)
    k3 = rhs(x + 0.5 * dt * k2)
    k4 = rhs(x + dt * k3)
    x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x[:, 3] = np.maximum(x[:, 3], 0)


def time_stepping(step, n_cars: int, sim_seconds: float, repeats: int) -> float:
    """Wall seconds per simulated second for ``n_cars`` stepped together at 100 Hz."""
    n_steps = round(sim_seconds / DT)
    rng = np.random.default_rng(0)
    cmd = np.column_stack([rng.uniform(-0.05, 0.05, n_cars), rng.uniform(-0.2, 0.6, n_cars)])

    def run() -> None:
        x = step.initial(n_cars)
        for _ in range(n_steps):
            step(x, cmd)

    return median_time(run, repeats=repeats) / sim_seconds


class CompiledStep:
    def __init__(self, name: str, params: VehicleParams, threaded: bool = False) -> None:
        self.model = get_model(name)
        self.threaded = threaded
        self.params = params
        self.p = params.to_array()
        self.deriv: np.ndarray | None = None
        self.nsub = self.model.substeps(DT)

    def initial(self, n: int) -> np.ndarray:
        self.deriv = np.empty((n, self.model.n_states))
        return self.model.initial_state(self.params, np.full(n, 25.0), np.zeros(n))

    def __call__(self, x: np.ndarray, cmd: np.ndarray) -> None:
        fn = self.model.parallel_step_fn if self.threaded else self.model.step_fn
        fn(x, cmd, self.p, DT, self.nsub, self.deriv)


class NumpyStep:
    def __init__(self, params: VehicleParams) -> None:
        self.params = params

    def initial(self, n: int) -> np.ndarray:
        x = np.zeros((n, 7))
        x[:, 3] = 25.0
        return x

    def __call__(self, x: np.ndarray, cmd: np.ndarray) -> None:
        numpy_dstp_step(x, cmd, self.params, DT)


def dlc_controls(t: float) -> tuple[float, float]:
    if 1.0 <= t < 3.0:
        return 0.03 * math.sin(math.pi * (t - 1.0)), 0.1
    if 4.0 <= t < 6.0:
        return -0.03 * math.sin(math.pi * (t - 4.0)), 0.1
    return 0.0, 0.1


def convergence(model: str, params: VehicleParams, steps: list[float]) -> list[dict[str, float]]:
    """Max position error on a 10 s double lane change at 22 m/s vs a reference with h / 16."""
    control_dt = 0.02
    ref = simulate(model, params, dlc_controls, dt=control_dt, initial_speed=22.0, duration=10.0,
                   substeps=max(1, round(control_dt / (min(steps) / 16))))
    rows = []
    for h in steps:
        nsub = max(1, round(control_dt / h))
        tr = simulate(model, params, dlc_controls, dt=control_dt, initial_speed=22.0, duration=10.0,
                      substeps=nsub)
        err = float(np.max(np.hypot(tr.x - ref.x, tr.y - ref.y)))
        rows.append({"model": model, "step_ms": 1000 * control_dt / nsub, "max_position_error_m": err})
    for prev, row in itertools.pairwise(rows):
        if row["max_position_error_m"] > 0 and prev["max_position_error_m"] > 0:
            row["observed_order"] = math.log2(prev["max_position_error_m"] / row["max_position_error_m"])
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repeats and shorter runs (smoke test)")
    parser.add_argument("--vehicle", default="compact_ev", help="vehicle config name or path")
    parser.add_argument("--out", default=str(RESULTS / "vehicle.json"), help="JSON output path")
    args = parser.parse_args()

    params = load_vehicle(args.vehicle)
    with contextlib.suppress(ValueError):
        get_model("full")  # registers the full model when it is installed
    repeats = 3 if args.quick else 7
    sim_s = {1: 2.0 if args.quick else 10.0, 64: 1.0 if args.quick else 2.0, 1024: 0.2 if args.quick else 0.5}
    candidates: list[tuple[str, object]] = [(name, CompiledStep(name, params)) for name in MODELS]
    candidates += [(f"{name} (numba threads)", CompiledStep(name, params, threaded=True))
                   for name, m in MODELS.items() if m.parallel_step_fn is not None]
    candidates.append(("dstp (numpy reference)", NumpyStep(params)))

    rows = []
    for label, step in candidates:
        for n in (1, 64, 1024):
            wall_per_sim = time_stepping(step, n, sim_s[n], repeats)
            rows.append({
                "model": label,
                "cars": n,
                "us_per_car_step": 1e6 * wall_per_sim / n * DT,
                "real_time_factor": 1.0 / wall_per_sim,
                "car_seconds_per_wall_second": n / wall_per_sim,
            })
            print(f"  {label:24s} N={n:5d}: {n / wall_per_sim:12,.0f} car-s/s", flush=True)

    base = {(r["model"], r["cars"]): r for r in rows}
    for r in rows:
        ref = base.get(("dstp (numpy reference)", r["cars"]))
        if ref is not None and r["model"].startswith("dstp"):
            r["speedup_vs_numpy"] = r["car_seconds_per_wall_second"] / ref["car_seconds_per_wall_second"]

    print("\nCost per simulated second at 100 Hz (medians):\n")
    print(table(rows, ["model", "cars", "us_per_car_step", "real_time_factor", "car_seconds_per_wall_second",
                       "speedup_vs_numpy"]))

    conv = convergence("dstp", params, [0.02, 0.01, 0.005, 0.0025])
    if "full" in MODELS:
        conv += convergence("full", params, [0.002, 0.001, 0.0005])
    print("\nRK4 integration error, 10 s double lane change at 22 m/s (reference: step / 16):\n")
    print(table(conv, ["model", "step_ms", "max_position_error_m", "observed_order"]))

    targets = {
        "dstp_single_real_time_factor": next(r["real_time_factor"] for r in rows
                                             if r["model"] == "dstp" and r["cars"] == 1),
        "dstp_1024_car_seconds_per_s": next(r["car_seconds_per_wall_second"] for r in rows
                                            if r["model"] == "dstp" and r["cars"] == 1024),
        "dstp_threads_1024_car_seconds_per_s": next(r["car_seconds_per_wall_second"] for r in rows
                                                    if r["model"] == "dstp (numba threads)"
                                                    and r["cars"] == 1024),
    }
    print(f"\nTargets: DSTP one car {targets['dstp_single_real_time_factor']:,.0f}x real time "
          f"(target 2000x); 1024 cars {targets['dstp_1024_car_seconds_per_s']:,.0f} car-s/s one thread, "
          f"{targets['dstp_threads_1024_car_seconds_per_s']:,.0f} with numba threads (target 20 000)")
    path = write_json(args.out, {"dt": DT, "stepping": rows, "convergence": conv, "targets": targets})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
