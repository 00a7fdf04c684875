"""DSTP against the full 10-DOF model on the validation manoeuvres of vehicle-models.md section 5.

Usage::

    python -m overtake_env.validate [--vehicle compact_ev] [--out runs/validation]

Runs every manoeuvre of :mod:`overtake_env.vehicle.maneuvers` on both models (progress bar on
stderr) and writes into ``--out``:

* ``report.md`` — set-up, per manoeuvre the RMS and peak differences (full − DSTP, same time base)
  of yaw rate, lateral acceleration, lateral position and speed, the key figures of each model, and
  the plots;
* one PNG per manoeuvre (trajectory or speed, yaw rate, lateral acceleration, sideslip, roll, wheel
  slip) and ``understeer.png`` (ISO 4138 δ vs a_y);
* ``summary.json`` — the same numbers, machine-readable.

The report ends with a section against an outside reference, CommonRoad's single-track model
(``commonroad-vehicle-models``, the ``dev`` extra), on CommonRoad's vehicle 1
(``commonroad_ford_escort``, whatever ``--vehicle`` is): steady yaw gain, yaw-rate response time and
sine-steer differences at 10, 20, 30 m/s (:mod:`overtake_env.vehicle.commonroad`), with
``commonroad_st.png``. Without the package the section says that it was skipped and why.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from overtake_env.cli import count
from overtake_env.config import ConfigError
from overtake_env.paths import check_writable_dir

if TYPE_CHECKING:  # for annotations only: the functions import the vehicle package when they run
    from overtake_env.vehicle.commonroad import CommonRoadComparison
    from overtake_env.vehicle.maneuvers import ManeuverResult
    from overtake_env.vehicle.params import VehicleParams
    from overtake_env.vehicle.simulate import Trajectory

__all__ = ["compare", "main", "run_validation"]

#: Signals compared between the models: (key in the trajectory, label, unit).
COMPARED = (("yaw_rate", "yaw rate", "rad/s"), ("lateral_accel", "lateral accel.", "m/s²"),
            ("y", "lateral position", "m"), ("speed", "speed", "m/s"))


def compare(reference: Trajectory, other: Trajectory) -> dict[str, dict[str, float]]:
    """RMS and peak of ``other − reference`` for each signal of :data:`COMPARED`.

    :param reference: trajectory of the reference model (the DSTP).
    :param other: trajectory of the compared model, same time base.
    :return: ``{signal: {"rms": …, "peak": …}}`` in the signal's unit.
    """
    out = {}
    for key, _, _ in COMPARED:
        a = np.asarray(reference[key])
        b = np.asarray(other[key])
        n = min(len(a), len(b))
        d = b[:n] - a[:n]
        out[key] = {"rms": float(np.sqrt(np.mean(d * d))), "peak": float(np.max(np.abs(d)))}
    return out


def _maneuver_list(params: VehicleParams) -> list[tuple[str, Callable[[], ManeuverResult]]]:
    from overtake_env.vehicle import maneuvers as mv

    return [
        ("ISO 7401 step steer", lambda: mv.run_step_steer(params)),
        ("ISO 4138 circular", lambda: mv.run_circular(params)),
        ("ISO 3888-1 DLC 60", lambda: mv.run_double_lane_change(params, 60.0)),
        ("ISO 3888-1 DLC 80", lambda: mv.run_double_lane_change(params, 80.0)),
        ("overtake", lambda: mv.run_overtake(params)),
        ("acceleration", lambda: mv.run_acceleration(params, traction_control=False)),
        ("acceleration, TC", lambda: mv.run_acceleration(params, traction_control=True)),
        ("acceleration λ=0.3", lambda: mv.run_acceleration(params, road_friction=0.3,
                                                          traction_control=False)),
        ("acceleration λ=0.3, TC", lambda: mv.run_acceleration(params, road_friction=0.3,
                                                              traction_control=True)),
        ("braking λ=1", lambda: mv.run_braking(params, 1.0, anti_lock=False)),
        ("braking λ=1, ABS", lambda: mv.run_braking(params, 1.0, anti_lock=True)),
        ("braking λ=0.3", lambda: mv.run_braking(params, 0.3, anti_lock=False)),
        ("braking λ=0.3, ABS", lambda: mv.run_braking(params, 0.3, anti_lock=True)),
    ]


# ------------------------------------------------------------------ plots
_COLOURS = {"dstp": "tab:blue", "full": "tab:red", "commonroad_st": "tab:green"}


def _plot_maneuver(result: ManeuverResult, path: Path, dpi: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trajs = result.trajectories
    straight = result.key.startswith(("braking", "acceleration"))
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.4))
    ax = axes[0, 0]
    if straight:
        for m, tr in trajs.items():
            ax.plot(tr.t, tr.speed * 3.6, color=_COLOURS.get(m), label=m)
        ax.set(xlabel="t [s]", ylabel="speed [km/h]", title="speed")
    else:
        for lane in result.lanes:
            for side in (-1, 1):
                yc = lane.centre + side * 0.5 * lane.width
                ax.plot([lane.x0, lane.x1], [yc, yc], "k.-", ms=4, lw=0.8)
        for m, tr in trajs.items():
            ax.plot(tr.x, tr.y, color=_COLOURS.get(m), label=m)
        ax.set(xlabel="X [m]", ylabel="Y [m]", title="trajectory (CG)")
        if result.key == "circular":
            ax.set_aspect("equal")
    ax.legend(fontsize=8)
    panels = [(axes[0, 1], "yaw_rate", "yaw rate [rad/s]", 1.0),
              (axes[0, 2], "lateral_accel", "a_y [m/s²]", 1.0),
              (axes[1, 0], "sideslip", "sideslip β [deg]", 180 / math.pi)]
    if straight:
        panels[0] = (axes[0, 1], "longitudinal_accel", "a_x [m/s²]", 1.0)
        panels[1] = (axes[0, 2], "x", "X [m]", 1.0)
    for ax, key, label, scale in panels:
        for m, tr in trajs.items():
            ax.plot(tr.t, tr[key] * scale, color=_COLOURS.get(m), label=m)
        ax.set(xlabel="t [s]", title=label)
    full = trajs.get("full")
    ax = axes[1, 1]
    if full is not None:
        ax.plot(full.t, np.degrees(full["roll"]), color=_COLOURS["full"], label="full roll")
        ax.set(xlabel="t [s]", title="roll φ [deg] (full model)")
    ax = axes[1, 2]
    if full is not None:
        for w, name in enumerate(("FL", "FR", "RL", "RR")):
            ax.plot(full.t, full["slip_ratio"][:, w], label=f"σ {name}", lw=1)
        if not straight:
            ax2 = ax.twinx()
            for w, name in enumerate(("FL", "FR", "RL", "RR")):
                ax2.plot(full.t, np.degrees(full["slip_angle"][:, w]), ls="--", lw=0.8,
                         label=f"α {name}")
            ax2.set_ylabel("α [deg] (dashed)", fontsize=8)
        ax.set(xlabel="t [s]", title="wheel slip σ (full model)")
        ax.legend(fontsize=7, ncol=2)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.suptitle(result.title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _plot_understeer(result: ManeuverResult, path: Path, dpi: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for m, lv in result.levels.items():
        held = lv["path_error"] < 1.0
        ax.plot(lv["a_y"][held], np.degrees(lv["steer"][held]), "o-", ms=3,
                color=_COLOURS.get(m), label=m)
        if (~held).any():
            ax.plot(lv["a_y"][~held], np.degrees(lv["steer"][~held]), "x", color=_COLOURS.get(m))
    ack = next(iter(result.figures.values()))["ackermann_steer_deg"]
    ax.axhline(ack, color="k", lw=0.8, ls=":", label="Ackermann L/R")
    ax.set(xlabel="a_y [m/s²]", ylabel="road-wheel angle δ [deg]", title=result.title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _plot_commonroad(res: CommonRoadComparison, path: Path, dpi: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    speeds = list(res.traces)
    fig, axes = plt.subplots(3, len(speeds), figsize=(4 * len(speeds), 8.4), squeeze=False)
    labels = {"dstp": "DSTP", "commonroad_st": "CommonRoad ST"}
    for j, V in enumerate(speeds):
        tr = res.traces[V]
        row = res.rows[j]
        for m, sig in tr["step"].items():
            axes[0, j].plot(sig["t"], sig["yaw_rate"] / row["step_steer_rad"], color=_COLOURS[m],
                            ls="-" if m == "dstp" else "--", label=labels[m])
        axes[0, j].set(xlabel="t [s]", title=f"{V:g} m/s: step steer, r / δ [1/s]")
        for m, sig in tr["sine"].items():
            ls = "-" if m == "dstp" else "--"
            axes[1, j].plot(sig["t"], sig["yaw_rate"], color=_COLOURS[m], ls=ls, label=labels[m])
            axes[2, j].plot(sig["t"], sig["lateral_accel"], color=_COLOURS[m], ls=ls, label=labels[m])
        axes[1, j].set(xlabel="t [s]", title=f"{V:g} m/s: sine steer, yaw rate [rad/s]")
        axes[2, j].set(xlabel="t [s]", title=f"{V:g} m/s: sine steer, a_y [m/s²]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"DSTP vs CommonRoad's single-track model, vehicle `{res.setup['vehicle']}`")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _commonroad_section(out: Path, dpi: int, progress: Callable[[str], None] | None = None
                        ) -> tuple[list[str], dict]:
    """The report's section against CommonRoad's single-track model, and its summary entry."""
    from overtake_env.vehicle import commonroad as cr

    lines = ["## DSTP vs CommonRoad's single-track model (outside reference)", ""]
    ok, why = cr.available()
    if not ok:
        lines += [f"Skipped: {why}.", ""]
        return lines, {"skipped": why}
    res = cr.run_commonroad_comparison(cr.ESCORT, progress=progress)
    _plot_commonroad(res, out / "commonroad_st.png", dpi)
    su, c = res.setup, res.commonroad
    lines += [
        f"CommonRoad's vehicle models {su['commonroad_version']} (`vehicle_dynamics_st`, parameters "
        f"`parameters_vehicle1`, the Ford Escort), integrated with classic RK4 at dt = {su['dt']:g} s, "
        f"against the DSTP on `configs/vehicles/{cr.ESCORT}.yaml` (whatever `--vehicle` is: this file "
        "is CommonRoad's vehicle 1 wherever the two share a parameter, see its header and "
        "`scripts/fit_commonroad_escort.py`). Both get the same road-wheel angle: the DSTP's actuator "
        f"(rate ≤ {su['max_steer_rate']:g} rad/s, |δ| ≤ {su['max_steer']:g} rad, CommonRoad's "
        "`steering.v_max` and `steering.max`) sets the steering rate that is CommonRoad's input; "
        "CommonRoad's acceleration input is 0 and the DSTP holds its speed with the cruise pedal. "
        f"Step steer at t = {su['t_step']:g} s to δ = {su['step_accel']:g}·L/V² (a_y ≈ "
        f"{su['step_accel']:g} m/s², the linear range), held to 6 s, steady values over the last second; "
        "response time from 50 % of the steering step to 90 % of the steady yaw rate (ISO 7401). "
        f"Sine steer: {su['sine_periods']:g} periods at {su['sine_freq']:g} Hz, amplitude "
        f"δ = {su['sine_accel']:g}·L/V² (a_y peak ≈ {su['sine_accel']:g} m/s²); differences DSTP − "
        "CommonRoad on the same time base, in brackets as a share of CommonRoad's RMS.",
        "",
        f"Linear tyres: CommonRoad's ST has μ = p_dy1 = {c['mu']:.4f} and C_Sf = C_Sr = −p_ky1/p_dy1 = "
        f"{c['C_Sf']:.3f} /rad, i.e. axle cornering stiffnesses {c['axle_cornering_stiffness_front']:.0f} / "
        f"{c['axle_cornering_stiffness_rear']:.0f} N/rad and understeer gradient "
        f"{c['understeer_gradient']:.2g} s²/m² (neutral steer: yaw gain V/L); the DSTP, derived from the "
        f"fitted Pacejka set, {su['dstp_cornering_stiffness'][0]:.0f} / "
        f"{su['dstp_cornering_stiffness'][1]:.0f} N/rad, μ {su['dstp_mu'][0]:.4f} / {su['dstp_mu'][1]:.4f}, "
        f"K = {su['dstp_understeer_gradient']:.2g} s²/m².",
        "",
        "| V [m/s] | yaw gain DSTP / CommonRoad [1/s] | difference | curvature gain DSTP / "
        "CommonRoad [1/m] | response time DSTP / CommonRoad [s] | sine: yaw rate RMS / peak diff. "
        "[rad/s] | sine: a_y RMS / peak diff. [m/s²] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in res.rows:
        share_r = 100 * r["sine_yaw_rate_rms_difference"] / r["sine_yaw_rate_rms_commonroad_st"]
        share_a = 100 * r["sine_a_y_rms_difference"] / r["sine_a_y_rms_commonroad_st"]
        lines.append(
            f"| {r['speed']:g} | {r['yaw_gain_dstp']:.4f} / {r['yaw_gain_commonroad_st']:.4f} | "
            f"{r['yaw_gain_difference_%']:+.3f} % | {r['curvature_gain_dstp']:.5f} / "
            f"{r['curvature_gain_commonroad_st']:.5f} | {r['response_time_dstp']:.3f} / "
            f"{r['response_time_commonroad_st']:.3f} | {r['sine_yaw_rate_rms_difference']:.2g} "
            f"({share_r:.2f} %) / {r['sine_yaw_rate_peak_difference']:.2g} | "
            f"{r['sine_a_y_rms_difference']:.2g} ({share_a:.2f} %) / {r['sine_a_y_peak_difference']:.2g} |")
    lines += [
        "",
        "![DSTP vs CommonRoad ST](commonroad_st.png)",
        "",
        "Where the models differ by design:",
        "",
        "- Tyre saturation: CommonRoad's ST is linear in the slip angles (axle force μ C_S F_z α, no "
        "peak, α without the atan, no cos δ); the DSTP's simplified Pacejka has CommonRoad's multi-body "
        "tyre's shape (peak μ F_z, C = p_cy1, E = p_ey1), so the two agree in the linear range and "
        "part towards the limit, where the DSTP's a_y saturates near μ g and the ST's keeps growing. "
        "The small differences above (a_y ≤ 2 m/s²) are this curvature, the cos δ and the DSTP's "
        "u, v states (CommonRoad: the speed V and β).",
        "- Load transfer: CommonRoad's ST moves axle load with its acceleration input and the sprung "
        f"mass' CG height h_s = {c['h_s']:.3f} m; the DSTP with the a_x of its powertrain and the total "
        f"CG height h_g = {c['h_cg']:.3f} m, plus an aerodynamic share (zero on this file: the drag acts "
        "at the ground, CommonRoad has no aerodynamics). At constant speed neither moves any.",
        f"- Longitudinal: CommonRoad's input is the acceleration (limited to a_max = {c['a_max']:g} m/s² "
        f"and, above v_switch = {c['v_switch']:g} m/s, a_max v_switch / v, a power limit); the DSTP has "
        "a pedal, motor map, brakes capped at the grip, drag and rolling resistance, and no reverse "
        f"(CommonRoad allows v from {c['v_min']:g} to {c['v_max']:g} m/s).",
        "- Low speed: CommonRoad switches to its kinematic model below |V| = 0.1 m/s (a hard switch); "
        "the DSTP blends into the kinematic bicycle below 2 m/s.",
        "- Steering: CommonRoad's input is the steering rate, clipped at the limits; the DSTP's input "
        "is an angle command through its rate-limited actuator. Here CommonRoad is fed the DSTP's "
        "actuator rate, so the two see the same δ(t).",
        "",
    ]
    summary = {"setup": su, "commonroad": c, "rows": res.rows}
    return lines, summary


# ------------------------------------------------------------------ report
def _fmt(v: float) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return "–"
    if abs(v) >= 100:
        return f"{v:.1f}"
    if abs(v) >= 1:
        return f"{v:.3f}"
    return f"{v:.3g}"


def _write_report(results: Sequence[ManeuverResult], diffs: dict[str, dict], vehicle: str, out: Path,
                  elapsed: float, sections: Sequence[str] = ()) -> None:
    lines = [
        f"# DSTP vs full 10-DOF model: validation report (vehicle `{vehicle}`)",
        "",
        f"Generated by `python -m overtake_env.validate --vehicle {vehicle}` in {elapsed:.0f} s. "
        "Both models get the same inputs (open loop) or the same driver (closed loop: pure pursuit "
        "with 0.45 s preview + PI speed control); differences are full − DSTP on the same time "
        "base, 100 Hz. Equations: `vehicle-models.md` sections 1–3.",
        "",
        "## Differences per manoeuvre (full − DSTP)",
        "",
        "| manoeuvre | yaw rate RMS / peak [rad/s] | a_y RMS / peak [m/s²] | "
        "Y RMS / peak [m] | speed RMS / peak [m/s] |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        d = diffs[r.key]
        cells = [f"{_fmt(d[k]['rms'])} / {_fmt(d[k]['peak'])}" for k, _, _ in COMPARED]
        lines.append(f"| {r.title} | " + " | ".join(cells) + " |")
    lines += ["", "On the circle the lateral position Y compares points of the two cars at the same "
              "time, which lie at different places on the circle as soon as their speeds differ "
              "slightly: its difference measures the phase along the path, not the tracking (see "
              "the path error in the table of levels instead).", ""]
    lines += _reading(results, diffs)
    lines += ["## Manoeuvres", ""]
    for r in results:
        lines += [f"### {r.title}", "", r.description, ""]
        keys = list(next(iter(r.figures.values())).keys())
        models = list(r.figures)
        lines.append("| figure | " + " | ".join(models) + " |")
        lines.append("|---|" + "---|" * len(models))
        for k in keys:
            lines.append(f"| {k} | " + " | ".join(_fmt(r.figures[m].get(k, float('nan')))
                                                  for m in models) + " |")
        lines += ["", f"![{r.title}]({r.key}.png)", ""]
        if r.levels:
            lines += ["Understeer curve (levels averaged over their last 3 s; × = not held):", "",
                      "![understeer](understeer.png)", "",
                      "| a_y target [m/s²] | " + " | ".join(f"δ {m} [deg]" for m in r.levels)
                      + " | " + " | ".join(f"a_y {m}" for m in r.levels) + " |",
                      "|---|" + "---|" * (2 * len(r.levels))]
            first = next(iter(r.levels.values()))
            for i in range(len(first["a_y"])):
                target = 0.5 * (i + 1)
                lines.append(f"| {target:.1f} | "
                             + " | ".join(f"{math.degrees(lv['steer'][i]):.3f}"
                                          for lv in r.levels.values()) + " | "
                             + " | ".join(f"{lv['a_y'][i]:.2f}" for lv in r.levels.values()) + " |")
            lines.append("")
    lines += list(sections)
    (out / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def _reading(results: Sequence[ManeuverResult], diffs: dict[str, dict]) -> list[str]:
    """Where the DSTP stops being a good stand-in, from the numbers of this run."""
    by = {r.key: r for r in results}
    out = ["## Reading: where the DSTP stops being a good stand-in", ""]
    if "step_steer" in by:
        f = by["step_steer"].figures
        out.append("- Linear range (step steer, a_y ≈ 4 m/s²): steady yaw gain "
                   f"{f['full']['yaw_gain_1/s']:.2f} vs {f['dstp']['yaw_gain_1/s']:.2f} 1/s "
                   f"({100 * (f['full']['yaw_gain_1/s'] / f['dstp']['yaw_gain_1/s'] - 1):+.1f} %), "
                   f"yaw-rate peak response time {f['full']['yaw_rate_peak_response_time_s']:.2f} vs "
                   f"{f['dstp']['yaw_rate_peak_response_time_s']:.2f} s, overshoot "
                   f"{f['full']['yaw_rate_overshoot_%']:.1f} vs "
                   f"{f['dstp']['yaw_rate_overshoot_%']:.1f} %: the DSTP is a good stand-in; the full "
                   "model responds a little faster "
                   "(roll and the tyre lag shape the transient).")
    if "circular" in by:
        lv = by["circular"].levels
        a = lv["dstp"]["a_y"]
        d = np.degrees(lv["full"]["steer"] - lv["dstp"]["steer"])
        idx = np.flatnonzero(np.abs(d) > 0.05)
        where = f"{a[idx[0]]:.1f}" if idx.size else "–"
        f = by["circular"].figures
        out.append("- Steady state (ISO 4138): the understeer curves agree to 0.05° of road-wheel "
                   f"angle up to a_y ≈ {where} m/s²; above it the full model's lateral load transfer (roll, "
                   "four loads, degressive Pacejka in F_z) adds understeer that the axle-lumped DSTP "
                   f"does not have; largest a_y held {f['full']['max_a_y_held']:.1f} vs "
                   f"{f['dstp']['max_a_y_held']:.1f} m/s².")
    if "dlc_80" in by and "dlc_60" in by:
        out.append("- Transients (ISO 3888-1): a_y peak differences "
                   f"{diffs['dlc_60']['lateral_accel']['peak']:.2f} (60 km/h) and "
                   f"{diffs['dlc_80']['lateral_accel']['peak']:.2f} m/s² (80 km/h), lateral "
                   f"position {diffs['dlc_60']['y']['peak']:.3f} and {diffs['dlc_80']['y']['peak']:.3f} m: "
                   "the driver closes the loop, so the paths stay close, but the gap grows with the "
                   "lateral acceleration (≈ 7–8 m/s² at 80 km/h).")
    if "overtake" in by:
        out.append(f"- Overtaking lane change at 25 m/s (a_y ≈ 1.5 m/s²): differences of "
                   f"{diffs['overtake']['y']['peak'] * 100:.1f} cm and "
                   f"{diffs['overtake']['lateral_accel']['peak']:.3f} m/s² — for the manoeuvres the "
                   "environment is about, the DSTP is an excellent stand-in.")
    if "braking_mu1" in by and "braking_mu03" in by:
        f1 = by["braking_mu1"].figures
        f3 = by["braking_mu03"].figures
        line = (f"- Braking is where the models part most: the full model without ABS locks its rear "
                f"wheels (σ = −1; on λ_μ = 0.3 all four) and slides on the Pacejka '89 sliding friction "
                f"(≈ 0.6 of the peak), stopping from 100 km/h in "
                f"{f1['full']['stopping_distance_m']:.0f} m vs "
                f"{f1['dstp']['stopping_distance_m']:.0f} m on λ_μ = 1 and "
                f"{f3['full']['stopping_distance_m']:.0f} m vs {f3['dstp']['stopping_distance_m']:.0f} m "
                "on λ_μ = 0.3; the DSTP caps its brake force at the peak grip, i.e. it behaves "
                "like a car with an ideal ABS.")
        if "braking_mu1_abs" in by and "braking_mu03_abs" in by:
            a1 = by["braking_mu1_abs"].figures["full"]
            a3 = by["braking_mu03_abs"].figures["full"]
            line += (f" With the full model's ABS: {a1['stopping_distance_m']:.0f} m and "
                     f"{a3['stopping_distance_m']:.0f} m. What remains is by design: on λ_μ = 1 the full "
                     "model is limited by its brake torque and fixed front share (the front wheels do not "
                     "reach their peak under the load transfer), and the DSTP's cap uses the peak friction "
                     "of the lateral tyre curve (its μ_i), above that of the longitudinal curve.")
        out.append(line)
    if "acceleration" in by:
        f = by["acceleration"].figures
        line = (f"- Full-pedal launch: 0–100 km/h in {f['full']['t_0_100_s']:.2f} s (full) vs "
                f"{f['dstp']['t_0_100_s']:.2f} s (DSTP); the difference is the wheels' rotational inertia "
                "(the transient-slip tyre keeps the front wheels below their peak slip at launch).")
        if "acceleration_mu03" in by and "acceleration_mu03_tc" in by:
            g = by["acceleration_mu03"].figures
            h = by["acceleration_mu03_tc"].figures["full"]
            line += (f" On λ_μ = 0.3 the drive force exceeds the grip: without traction control the full "
                     f"model spins its front wheels (0–100 km/h {_fmt(g['full']['t_0_100_s'])} s, – = not "
                     f"reached), with it {_fmt(h['t_0_100_s'])} s, against the DSTP's "
                     f"{_fmt(g['dstp']['t_0_100_s'])} s.")
        out.append(line + " Top speeds agree within 1 % (test suite).")
    out.append("")
    return out


def run_validation(vehicle: str = "compact_ev", out: str | Path = "runs/validation", dpi: int = 80,
                   progress: bool = True) -> dict:
    """Run every manoeuvre on both models and write the report into ``out``.

    :param vehicle: vehicle name under ``configs/vehicles/`` or a YAML path.
    :param out: output directory (created).
    :param dpi: resolution of the PNG plots.
    :param progress: show a tqdm progress bar on stderr.
    :return: the content of ``summary.json``.
    """
    from tqdm import tqdm

    from overtake_env.vehicle import get_model, load_vehicle

    get_model("full")  # registers the full model
    params = load_vehicle(vehicle)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = []
    diffs: dict[str, dict] = {}
    summary: dict = {"vehicle": params.name, "maneuvers": {}}
    items = _maneuver_list(params)
    bar = tqdm(items, desc="validation", unit="manoeuvre", disable=not progress, file=sys.stderr)
    for label, fn in bar:
        bar.set_postfix_str(label)
        r = fn()
        results.append(r)
        diffs[r.key] = compare(r.trajectories["dstp"], r.trajectories["full"])
        _plot_maneuver(r, out / f"{r.key}.png", dpi)
        if r.levels:
            _plot_understeer(r, out / "understeer.png", dpi)
        summary["maneuvers"][r.key] = {
            "title": r.title, "description": r.description, "differences": diffs[r.key],
            "figures": r.figures,
            **({"levels": {m: {k: v.tolist() for k, v in lv.items()} for m, lv in r.levels.items()}}
               if r.levels else {}),
        }
    cr_lines, summary["commonroad"] = _commonroad_section(out, dpi)
    elapsed = time.perf_counter() - t0
    summary["elapsed_s"] = elapsed
    _write_report(results, diffs, params.name, out, elapsed, cr_lines)
    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=True) + "\n",
                                      encoding="utf-8")
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    from overtake_env.cli import startup_done

    startup_done()
    parser = argparse.ArgumentParser(
        prog="python -m overtake_env.validate",
        description=("Compare the DSTP (3 DOF) with the full 10-DOF vehicle model on ISO 7401 step "
                     "steer, ISO 4138 steady-state circular, ISO 3888-1 double lane change (60 and "
                     "80 km/h), full-pedal acceleration, full braking on λ_μ = 1 and 0.3, and an "
                     "overtaking lane change, and the DSTP on CommonRoad's vehicle 1 with CommonRoad's "
                     "single-track model (if commonroad-vehicle-models is installed); write report.md, "
                     "PNG plots and summary.json."))
    parser.add_argument("--vehicle", default="compact_ev",
                        help="vehicle name under configs/vehicles/ or a YAML path (default: %(default)s)")
    parser.add_argument("--out", default="runs/validation",
                        help="output directory (default: %(default)s)")
    parser.add_argument("--dpi", type=count(1), default=80, help="PNG resolution (default: %(default)s)")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    args = parser.parse_args(argv)
    try:
        from overtake_env.vehicle import load_vehicle

        load_vehicle(args.vehicle)  # a bad --vehicle fails here, naming the known vehicles
        check_writable_dir(args.out, flag="--out")  # before the manoeuvres run, not after
        summary = run_validation(args.vehicle, args.out, dpi=args.dpi, progress=not args.no_progress)
    except ConfigError as err:  # the message names the option or file, the value and what was expected
        print(f"{parser.prog}: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # e.g. the disk filled up while writing
        print(f"{parser.prog}: cannot write to {err.filename or args.out}: {err.strerror or err}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted; {args.out} may hold an incomplete report", file=sys.stderr)
        return 130
    print(f"wrote {Path(args.out) / 'report.md'} ({len(summary['maneuvers'])} manoeuvres, "
          f"{summary['elapsed_s']:.0f} s)")
    return 0



if __name__ == "__main__":
    raise SystemExit(main())
