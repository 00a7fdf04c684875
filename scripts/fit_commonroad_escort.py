#!/usr/bin/env python
"""Fit the Escort's Pacejka '89 sets to CommonRoad's tyre and derive its other shared parameters.

Reproduces every CommonRoad-derived value of ``configs/vehicles/commonroad_ford_escort.yaml`` from
``commonroad-vehicle-models`` 3.0.2 (``from vehiclemodels.parameters_vehicle1 import
parameters_vehicle1``, the ``dev`` extra) and prints them with the fit residuals::

    python scripts/fit_commonroad_escort.py [--alpha-max 15] [--load-range 0.5 1.5] [--a4 1000]

Tyre. CommonRoad's multi-body model uses a PAC2002-style Magic Formula
(``vehiclemodels.utils.tire_model``); its pure-slip forces at camber γ = 0 are, F_z in N,

    F_y0 = D_y sin(C_y atan(B_y α − E_y (B_y α − atan(B_y α)))),  D_y = p_dy1 F_z,  C_y = p_cy1,
           E_y = p_ey1,  B_y = p_ky1 F_z / (C_y D_y)                  (α in rad, shifts 0 at γ = 0)
    F_x0 = D_x sin(C_x atan(B_x κ − E_x (B_x κ − atan(B_x κ))) + S_vx),  κ_x = κ + p_hx1,
           D_x = p_dx1 F_z,  C_x = p_cx1,  E_x = p_ex1,  B_x = p_kx1 F_z / (C_x D_x),  S_vx = p_vx1 F_z

with κ = R ω / u − 1 (SAE slip; CommonRoad passes s = 1 − R ω / u and flips its sign). Both are
self-similar in the load (F/F_z depends on the slip alone). Our Pacejka '89 formulas
(``overtake_env.vehicle.tyres``) are fitted to them by Levenberg–Marquardt least squares on F/F_z
over a grid of slips and of the loads the Escort's wheels carry (``--load-range`` × the static front
and rear wheel loads), evaluating CommonRoad's own functions:

* lateral: α ∈ [−α_max, α_max]; free a0, a1, a2, a3, a6, a7. a4 is held at ``--a4`` [kN]: our
  BCD = a3 sin(2 atan(F_z / a4)) becomes CommonRoad's K_y = p_ky1 F_z (linear in load) only as
  a4 → ∞ (the fit runs off to infinity if a4 is free); 1000 kN leaves (F_z / a4)² < 4e-5. a5, a8, a11
  are not used by our formula (camber), and the offsets a9, a10, a12, a13 stay 0 (a car that runs
  straight; CommonRoad's lateral shifts are 0 at γ = 0 too);
* longitudinal: our slip σ is 1 − V / (R ω) in traction and R ω / V − 1 in braking, so the target at
  σ is CommonRoad's force at κ = σ / (1 − σ) (traction) or κ = σ (braking): the same wheel state.
  σ ∈ [−1, 0.98], plus a denser grid on |σ| ≤ 0.25; free b0, b1, b2, b3, b4, b6, b7, b8 (b5 is held
  at 0: with b3 it makes a degenerate pair). The offsets b9, b10 stay 0, and the target is
  CommonRoad's formula without its shifts p_hx1, p_vx1 (which give a force of about −1 % of D at
  zero slip); the residual against the shifted formula is printed too.

Other parameters (printed with their formulas): brakes (max torque m R_w a_max, front share T_sb),
steering limits, roll stiffness and damping from the suspension springs, dampers and auxiliary
(anti-roll) torsion springs in series with the tyres' vertical stiffness, the power and speed limits
of CommonRoad's acceleration constraints, and the single-track model's friction and cornering
stiffness (mu = p_dy1, C_S = −p_ky1 / p_dy1), against the DSTP's (derived from the fitted pacejka_a
at the static axle loads).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

import numpy as np

G = 9.81


def _wheel_loads(p) -> tuple[float, float]:
    L = p.a + p.b
    return p.m * G * p.b / (2 * L), p.m * G * p.a / (2 * L)


def _levenberg_marquardt(residual, theta0: np.ndarray, iters: int = 300, tol: float = 1e-14
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Minimise ‖residual(θ)‖² from θ0 (forward-difference Jacobian, Marquardt's scaling)."""
    theta = np.array(theta0, dtype=np.float64)
    r = residual(theta)
    cost = float(r @ r)
    lam = 1e-3
    for _ in range(iters):
        J = np.empty((r.size, theta.size))
        for j in range(theta.size):
            h = 1e-7 * max(abs(theta[j]), 1e-3)
            t = theta.copy()
            t[j] += h
            J[:, j] = (residual(t) - r) / h
        A = J.T @ J
        g = J.T @ r
        improved = False
        for _ in range(30):
            step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), -g)
            t = theta + step
            rt = residual(t)
            ct = float(rt @ rt)
            if np.isfinite(ct) and ct < cost:
                rel = (cost - ct) / max(cost, 1e-300)
                theta, r, cost = t, rt, ct
                lam = max(lam / 3.0, 1e-12)
                improved = True
                break
            lam *= 4.0
        if not improved or rel < tol:
            break
    return theta, r


def fit_lateral(p, loads: np.ndarray, alpha: np.ndarray, a4: float, start: list[float]
                ) -> tuple[np.ndarray, dict]:
    """Fit pacejka_a to CommonRoad's ``formula_lateral`` at γ = 0; returns (a, residual stats)."""
    from vehiclemodels.utils.tire_model import formula_lateral

    from overtake_env.vehicle.tyres import pacejka89_lateral

    A, F = np.meshgrid(alpha, loads)
    target = np.vectorize(lambda al, fz: formula_lateral(al, 0.0, fz, p.tire)[0])(A, F) / F
    free = [0, 1, 2, 3, 6, 7]
    base = np.array(start, dtype=np.float64)
    base[4] = a4
    base[[5, 8, 9, 10, 11, 12, 13]] = 0.0

    def full(theta):
        a = base.copy()
        a[free] = theta
        return a

    def residual(theta):
        return (pacejka89_lateral(A, F, full(theta), 1.0)[0] / F - target).ravel()

    r0 = residual(base[free])
    theta, r = _levenberg_marquardt(residual, base[free])
    a = full(theta)
    D = float(np.max(np.abs(target)))
    stats = {"rms_start": float(np.sqrt(np.mean(r0**2))), "rms": float(np.sqrt(np.mean(r**2))),
             "max": float(np.max(np.abs(r))), "rms_over_peak": float(np.sqrt(np.mean(r**2))) / D,
             "rms_N_at_static_front": float(np.sqrt(np.mean(r**2))) * float(loads.max() / 1.5)}
    return a, stats


def _sigma_to_kappa(sigma: np.ndarray) -> np.ndarray:
    return np.where(sigma >= 0.0, sigma / (1.0 - np.minimum(sigma, 0.999999)), sigma)


def fit_longitudinal(p, loads: np.ndarray, sigma: np.ndarray, start: list[float]
                     ) -> tuple[np.ndarray, dict]:
    """Fit pacejka_b to CommonRoad's ``formula_longitudinal`` at γ = 0 without its shifts."""
    from vehiclemodels.utils.tire_model import formula_longitudinal

    from overtake_env.vehicle.tyres import pacejka89_longitudinal

    tire0 = dataclasses.replace(p.tire, p_hx1=0.0, p_vx1=0.0)
    S, F = np.meshgrid(sigma, loads)
    K = _sigma_to_kappa(S)
    # CommonRoad's argument is s = 1 - R ω / u = -κ (it flips the sign inside).
    target = np.vectorize(lambda k, fz: formula_longitudinal(-k, 0.0, fz, tire0))(K, F) / F
    shifted = np.vectorize(lambda k, fz: formula_longitudinal(-k, 0.0, fz, p.tire))(K, F) / F
    free = [0, 1, 2, 3, 4, 6, 7, 8]
    base = np.array(start, dtype=np.float64)
    base[[5, 9, 10]] = 0.0

    def full(theta):
        b = base.copy()
        b[free] = theta
        return b

    def model(theta):
        return pacejka89_longitudinal(S, F, full(theta), 1.0)[0] / F

    def residual(theta):
        return (model(theta) - target).ravel()

    r0 = residual(base[free])
    theta, r = _levenberg_marquardt(residual, base[free])
    b = full(theta)
    D = float(np.max(np.abs(target)))
    m = model(theta)
    small = np.abs(S) <= 0.25
    locked = np.isclose(S, -1.0)
    stats = {"rms_start": float(np.sqrt(np.mean(r0**2))), "rms": float(np.sqrt(np.mean(r**2))),
             "max": float(np.max(np.abs(r))), "rms_over_peak": float(np.sqrt(np.mean(r**2))) / D,
             "rms_small_slip": float(np.sqrt(np.mean((m - target)[small] ** 2))),
             "locked_wheel": float(np.max(np.abs((m - target)[locked]))),
             "rms_vs_shifted_formula": float(np.sqrt(np.mean((m - shifted) ** 2))),
             "shifted_force_at_zero_slip": float(np.mean(shifted[np.isclose(S, 0.0)])),
             # F/F_z (fit, CommonRoad) at the locked wheel, the traction peak and the spinning wheel
             "locked": (float(np.mean(m[locked])), float(np.mean(target[locked]))),
             "peak_traction": (float(np.max(m)), float(np.max(target))),
             "peak_braking": (float(np.min(m)), float(np.min(target))),
             "spinning": (float(np.mean(m[:, -1])), float(np.mean(target[:, -1])))}
    return b, stats


def other_parameters(p) -> dict[str, tuple[float, str]]:
    """The non-tyre parameters of the Escort file computed from CommonRoad's: {key: (value, how)}."""
    half_tf2, half_tr2 = 0.5 * p.T_f**2, 0.5 * p.T_r**2
    Ks_f = half_tf2 * p.K_sf - p.K_tsf  # suspension + auxiliary torsion (negative K_ts stiffens)
    Ks_r = half_tr2 * p.K_sr - p.K_tsr
    Kt_f, Kt_r = half_tf2 * p.K_zt, half_tr2 * p.K_zt  # tyres' vertical stiffness as roll stiffness
    K_f = Ks_f * Kt_f / (Ks_f + Kt_f)
    K_r = Ks_r * Kt_r / (Ks_r + Kt_r)
    C_f = half_tf2 * p.K_sdf * (Kt_f / (Ks_f + Kt_f)) ** 2
    C_r = half_tr2 * p.K_sdr * (Kt_r / (Ks_r + Kt_r)) ** 2
    lon = p.longitudinal
    return {
        "roll_stiffness_front": (K_f, f"series(T_f²/2 K_sf − K_tsf = {Ks_f:.1f}, T_f²/2 K_zt = {Kt_f:.1f})"),
        "roll_stiffness_rear": (K_r, f"series(T_r²/2 K_sr − K_tsr = {Ks_r:.1f}, T_r²/2 K_zt = {Kt_r:.1f})"),
        "roll_damping_front": (C_f, f"T_f²/2 K_sdf = {half_tf2 * p.K_sdf:.1f} × (tyre share)²"),
        "roll_damping_rear": (C_r, f"T_r²/2 K_sdr = {half_tr2 * p.K_sdr:.1f} × (tyre share)²"),
        "roll_centre_front": (p.h_raf, "h_raf"),
        "roll_centre_rear": (p.h_rar, "h_rar"),
        "tyre_radial_stiffness": (p.K_zt, "K_zt"),
        "brake_max_torque": (p.m * p.R_w * lon.a_max, "m R_w a_max (T_B = m R_w u_2, u_2 >= -a_max)"),
        "brake_balance_front": (p.T_sb, "T_sb"),
        "max_steer": (p.steering.max, "steering.max"),
        "max_steer_rate": (p.steering.v_max, "steering.v_max"),
        "wheel_power_limit_W": (p.m * lon.a_max * lon.v_switch, "m a_max v_switch"),
        "top_speed_m_s": (lon.v_max, "longitudinal.v_max"),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python scripts/fit_commonroad_escort.py",
        description=("Fit the Pacejka '89 sets of configs/vehicles/commonroad_ford_escort.yaml to "
                     "CommonRoad's vehicle-1 tyre (commonroad-vehicle-models 3.0.2) by least squares, "
                     "print the fitted coefficients, the residuals and the other CommonRoad-derived "
                     "parameters of the file."))
    parser.add_argument("--alpha-max", type=float, default=15.0,
                        help="largest slip angle of the lateral fit [deg] (default: %(default)s)")
    parser.add_argument("--load-range", type=float, nargs=2, default=(0.5, 1.5), metavar=("LO", "HI"),
                        help="loads of the fit, as multiples of the static front and rear wheel loads "
                             "(default: 0.5 1.5)")
    parser.add_argument("--start", choices=("commonroad", "touring"), default="commonroad",
                        help="start of the fit: CommonRoad's coefficients transcribed into our form, or "
                             "the published touring sets (default: %(default)s)")
    parser.add_argument("--a4", type=float, default=1000.0,
                        help="a4 held fixed [kN] (default: %(default)s; see the docstring)")
    args = parser.parse_args(argv)
    try:
        from vehiclemodels.parameters_vehicle1 import parameters_vehicle1
    except ImportError as err:
        print(f"{parser.prog}: commonroad-vehicle-models is needed ({err}); "
              "pip install commonroad-vehicle-models==3.0.2", file=sys.stderr)
        return 2
    from overtake_env.vehicle.params import derive_dstp_tyre

    p = parameters_vehicle1()
    Fzf, Fzr = _wheel_loads(p)
    lo, hi = args.load_range
    loads = np.concatenate([np.linspace(lo, hi, 11) * Fzf, np.linspace(lo, hi, 11) * Fzr])
    alpha = np.radians(np.linspace(-args.alpha_max, args.alpha_max, 121))
    sigma = np.unique(np.concatenate([np.linspace(-1.0, 0.98, 100), np.linspace(-0.25, 0.25, 101)]))
    t = p.tire
    # Start: the transcription of CommonRoad's coefficients into our form (exact for the lateral
    # force up to the a4 term, and for the longitudinal force in braking), or the published
    # passenger-car ("touring") sets of vehicle-models.md 2.3.
    if args.start == "commonroad":
        start_a = [t.p_cy1, 0.0, 1000 * t.p_dy1, -t.p_ky1 * math.pi / 180 * 1000 * args.a4 / 2, args.a4,
                   0, 0.0, t.p_ey1, 0, 0, 0, 0, 0, 0]
        start_b = [t.p_cx1, 0.0, 1000 * t.p_dx1, 0.0, 10 * t.p_kx1, 0.0, 0.0, 0.0, t.p_ex1, 0, 0]
    else:
        start_a = [1.55, -55.0, 1750.0, 1900.0, 7.2, 0.014, -0.24, 1.0, -0.03, 0, 0, 0, 0, 0]
        start_b = [1.65, -110.0, 1800.0, 23.3, 410.0, 0.075, 0.0, 0.055, -0.024, 0, 0]
        # a3 rescaled to the fixed a4 so that the start has the touring stiffness at the front load.
        fz = Fzf / 1000
        start_a[3] *= math.sin(2 * math.atan(fz / 7.2)) / math.sin(2 * math.atan(fz / args.a4))
    a, st_a = fit_lateral(p, loads, alpha, args.a4, start_a)
    b, st_b = fit_longitudinal(p, loads, sigma, start_b)

    print(f"wheel loads: static front {Fzf:.1f} N, rear {Fzr:.1f} N; fit over {lo:g}-{hi:g} x static "
          f"({loads.min():.0f}-{loads.max():.0f} N)")
    print("\nlateral (CommonRoad formula_lateral, gamma = 0), residuals of F_y/F_z:")
    print(f"  start ({args.start}) RMS {st_a['rms_start']:.4g}; fit RMS {st_a['rms']:.3g}, max "
          f"{st_a['max']:.3g} ({100 * st_a['rms_over_peak']:.2g} % of the peak mu)")
    print("  pacejka_a: [" + ", ".join(f"{v:.8g}" for v in a) + "]")
    print(f"  closed form: a0 = p_cy1 = {t.p_cy1}, a2 = 1000 p_dy1 = {1000 * t.p_dy1:.6g}, "
          f"a3 ~ -p_ky1 (pi/180) 1000 a4 / 2 = {-t.p_ky1 * math.pi / 180 * 1000 * args.a4 / 2:.6g}, "
          f"a7 = p_ey1 = {t.p_ey1}")
    print("\nlongitudinal (CommonRoad formula_longitudinal without p_hx1, p_vx1), residuals of F_x/F_z:")
    print(f"  start ({args.start}) RMS {st_b['rms_start']:.4g}; fit RMS {st_b['rms']:.3g}, max "
          f"{st_b['max']:.3g} ({100 * st_b['rms_over_peak']:.2g} % of the peak mu); |sigma| <= 0.25: "
          f"RMS {st_b['rms_small_slip']:.3g}; locked wheel (sigma = -1): {st_b['locked_wheel']:.3g}")
    print("  F_x/F_z fit vs CommonRoad: " + ", ".join(
        f"{name} {st_b[key][0]:+.4f} vs {st_b[key][1]:+.4f}"
        for key, name in (("peak_traction", "traction peak"), ("peak_braking", "braking peak"),
                          ("locked", "locked wheel"), ("spinning", f"sigma = {sigma[-1]:g}"))))
    print(f"  against CommonRoad's formula with its shifts: RMS {st_b['rms_vs_shifted_formula']:.3g} "
          f"(its F_x/F_z at zero slip: {st_b['shifted_force_at_zero_slip']:+.4f})")
    print("  pacejka_b: [" + ", ".join(f"{v:.8g}" for v in b) + "]")
    print(f"  closed form (exact in braking): b0 = p_cx1 = {t.p_cx1}, b2 = 1000 p_dx1 = "
          f"{1000 * t.p_dx1:.6g}, b4 = 10 p_kx1 = {10 * t.p_kx1:.6g}, b8 = p_ex1 = {t.p_ex1}")

    dstp = derive_dstp_tyre(tuple(a), p.m, p.a, p.b)
    mu, C_S = t.p_dy1, -t.p_ky1 / t.p_dy1
    print("\nDSTP tyre derived from the fitted pacejka_a (static axle loads) vs CommonRoad's ST:")
    for side in ("front", "rear"):
        per_load = dstp[f"dstp_mu_{side}"] * dstp["dstp_p2"] * dstp[f"dstp_p3_{side}"]
        rel = 100 * (per_load / (mu * C_S) - 1)
        print(f"  {side}: mu {dstp[f'dstp_mu_{side}']:.6f} (ST mu {mu}), cornering stiffness per load "
              f"{per_load:.6f} 1/rad (ST mu C_S = -p_ky1 = {mu * C_S:.6f}; {rel:+.4f} %)")
    print(f"  p2 = C {dstp['dstp_p2']:.6g}, p4 = E {dstp['dstp_p4']:.6g}")

    print("\nother parameters from CommonRoad's vehicle 1:")
    for key, (value, how) in other_parameters(p).items():
        print(f"  {key}: {value:.6g}    # {how}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
