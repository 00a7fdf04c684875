"""DSTP demonstration: an ISO 7401-style step steer and an overtaking lane change, printed and plotted.

    python -m overtake_env.demo [--vehicle compact_ev] [--model dstp] [--out runs/demo]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from overtake_env.vehicle import Trajectory, load_vehicle, simulate
from overtake_env.vehicle.params import VehicleParams
from overtake_env.vehicle.powertrain import steady_pedal


def step_steer(model: str, params: VehicleParams, speed: float = 80 / 3.6) -> Trajectory:
    """Steer step at t = 1 s to the angle that gives a_y ≈ 4 m/s² in steady state (ISO 7401)."""
    L = params.wheelbase
    delta = 4.0 * L * (1 + params.understeer_gradient * speed**2) / speed**2
    pedal = float(steady_pedal(params, speed))
    return simulate(model, params, lambda t: (delta if t >= 1.0 else 0.0, pedal), dt=0.01,
                    initial_speed=speed, duration=5.0)


def lane_change(model: str, params: VehicleParams, speed: float = 25.0) -> Trajectory:
    """A 3.5 m lane change in about 3 s and back (sinusoidal steering, open loop)."""
    L = params.wheelbase
    # A one-period sine of steering of duration T moves the car sideways by
    # ≈ V² δ0 T² / (2 π L (1 + K V²)) (steady-state lateral gain, understeer included).
    T = 3.0
    delta0 = 3.5 * 2 * math.pi * L * (1 + params.understeer_gradient * speed**2) / (speed**2 * T**2)
    pedal = float(steady_pedal(params, speed))

    def controls(t: float) -> tuple[float, float]:
        if 1.0 <= t < 1.0 + T:
            return delta0 * math.sin(2 * math.pi * (t - 1.0) / T), pedal
        if 6.0 <= t < 6.0 + T:
            return -delta0 * math.sin(2 * math.pi * (t - 6.0) / T), pedal
        return 0.0, pedal

    return simulate(model, params, controls, dt=0.01, initial_speed=speed, duration=11.0)


def summarise(name: str, traj: Trajectory) -> dict[str, str | float]:
    return {
        "manoeuvre": name,
        "peak lateral accel [m/s²]": float(np.max(np.abs(traj.lateral_accel))),
        "peak yaw rate [deg/s]": float(np.degrees(np.max(np.abs(traj.yaw_rate)))),
        "peak sideslip [deg]": float(np.degrees(np.max(np.abs(traj.sideslip)))),
        "final lateral position [m]": float(traj.y[-1]),
        "final speed [km/h]": float(traj.speed[-1] * 3.6),
    }


def plot(results: dict[str, Trajectory], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), dpi=90)
    for name, tr in results.items():
        axes[0, 0].plot(tr.x, tr.y, label=name)
        axes[0, 1].plot(tr.t, np.degrees(tr.yaw_rate), label=name)
        axes[1, 0].plot(tr.t, tr.lateral_accel, label=name)
        axes[1, 1].plot(tr.t, np.degrees(tr.steer), label=name)
    for ax, (xl, yl) in zip(axes.flat, [("X [m]", "Y [m]"), ("t [s]", "yaw rate [deg/s]"),
                                         ("t [s]", "lateral accel. [m/s²]"),
                                         ("t [s]", "road-wheel steer [deg]")], strict=True):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    fig.suptitle("DSTP: step steer at 80 km/h and a 3.5 m lane change at 90 km/h")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vehicle", default="compact_ev", help="vehicle config name or YAML path")
    parser.add_argument("--model", default="dstp", choices=["dstp", "full"], help="vehicle model")
    parser.add_argument("--out", default="runs/demo", help="output folder")
    args = parser.parse_args(argv)
    params = load_vehicle(args.vehicle)
    results = {"step steer 80 km/h": step_steer(args.model, params),
               "lane change 90 km/h": lane_change(args.model, params)}
    rows = [summarise(k, v) for k, v in results.items()]
    keys = list(rows[0])
    print(f"{args.model.upper()} on {params.name}:")
    print("  " + " | ".join(keys))
    for r in rows:
        print("  " + " | ".join(f"{r[k]:.2f}" if isinstance(r[k], float) else str(r[k]) for k in keys))
    out = Path(args.out)
    png = plot(results, out / "dstp_demo.png")
    (out / "dstp_demo.json").write_text(json.dumps(rows, indent=2))
    print(f"wrote {png} and {out / 'dstp_demo.json'}")


if __name__ == "__main__":
    main()
