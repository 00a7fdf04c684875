"""The Escort file is CommonRoad's vehicle 1, and the DSTP on it is CommonRoad's single-track model.

Needs ``commonroad-vehicle-models`` (the ``dev`` extra); the tests that compare with it are skipped
without it, the report's fallback is tested either way. Tolerances:

* values copied from CommonRoad and rounded to >= 7 significant digits in the YAML: rel 1e-5;
* values computed from CommonRoad's (brakes, roll, power, speed), written with 5-6 digits: rel 1e-4;
* the fitted lateral tyre against CommonRoad's pure-slip formula: |ΔF_y| <= 1e-4 F_z (fit: 8e-6);
* the fitted longitudinal tyre (our slip σ is not CommonRoad's κ in traction, so it cannot match
  exactly): peaks within 0.1 %, slip stiffness within 1 %, RMS of ΔF_x/F_z <= 0.02 for |σ| <= 0.25;
* steady yaw gain of the DSTP vs CommonRoad's ST at 10/20/30 m/s: 0.1 % (observed 0.006 %, the
  curvature of the DSTP's tyre at a_y = 1 m/s²; before the file matched CommonRoad it was −2.6,
  −10.0 and −21.4 %).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from overtake_env.vehicle import commonroad as cr_mod
from overtake_env.vehicle import load_vehicle
from overtake_env.vehicle.tyres import pacejka89_lateral, pacejka89_longitudinal

G = 9.81
ROUNDED = 1e-5
COMPUTED = 1e-4


@pytest.fixture(scope="module")
def cr():
    pytest.importorskip("vehiclemodels", reason="commonroad-vehicle-models (dev extra) is not installed")
    from vehiclemodels.parameters_vehicle1 import parameters_vehicle1

    return parameters_vehicle1()


@pytest.fixture(scope="module")
def escort():
    return load_vehicle("commonroad_ford_escort")


@pytest.fixture(scope="module")
def comparison(cr):
    return cr_mod.run_commonroad_comparison(cr_mod.ESCORT)


def _wheel_loads(p):
    L = p.a + p.b
    return np.concatenate([np.linspace(0.5, 1.5, 11) * p.m * G * p.b / (2 * L),
                           np.linspace(0.5, 1.5, 11) * p.m * G * p.a / (2 * L)])


def test_geometry_masses_and_limits_are_commonroads(cr, escort):
    copied = {"mass": cr.m, "yaw_inertia": cr.I_z, "cg_to_front": cr.a, "cg_to_rear": cr.b,
              "track_front": cr.T_f, "track_rear": cr.T_r, "cg_height": cr.h_cg, "roll_inertia": cr.I_Phi_s,
              "wheel_radius": cr.R_w, "wheel_inertia": cr.I_y_w, "tyre_radial_stiffness": cr.K_zt,
              "brake_balance_front": cr.T_sb, "max_steer": cr.steering.max,
              "max_steer_rate": cr.steering.v_max, "length": cr.l, "width": cr.w}
    for key, value in copied.items():
        assert getattr(escort, key) == pytest.approx(value, rel=ROUNDED), key
    assert escort.roll_centre_front == pytest.approx(cr.h_raf, abs=1e-12)
    assert escort.roll_centre_rear == pytest.approx(cr.h_rar, abs=1e-12)
    lon = cr.longitudinal
    # CommonRoad's brake torque T_B = m R_w u_2 with u_2 >= -a_max, front share T_sb.
    assert escort.brake_max_torque == pytest.approx(cr.m * cr.R_w * lon.a_max, rel=COMPUTED)
    # Its power-like limit a <= a_max v_switch / v, at the wheels; the cut-off at v_max.
    assert escort.driveline_efficiency * escort.motor_max_power == pytest.approx(
        cr.m * lon.a_max * lon.v_switch, rel=COMPUTED)
    assert escort.motor_max_speed * escort.wheel_radius / escort.gear_ratio == pytest.approx(lon.v_max,
                                                                                            rel=COMPUTED)


def test_roll_stiffness_and_damping_from_commonroads_springs(cr, escort):
    for side, T, K_s, K_ts, K_sd in (("front", cr.T_f, cr.K_sf, cr.K_tsf, cr.K_sdf),
                                     ("rear", cr.T_r, cr.K_sr, cr.K_tsr, cr.K_sdr)):
        # Springs at ±T/2 plus the auxiliary torsion spring (CommonRoad: negative stiffens) ...
        k_susp = 0.5 * T**2 * K_s - K_ts
        # ... in series with the tyres' vertical stiffness (our tyres are rigid in roll).
        k_tyre = 0.5 * T**2 * cr.K_zt
        share = k_tyre / (k_susp + k_tyre)
        assert getattr(escort, f"roll_stiffness_{side}") == pytest.approx(k_susp * share, rel=COMPUTED)
        assert getattr(escort, f"roll_damping_{side}") == pytest.approx(0.5 * T**2 * K_sd * share**2,
                                                                       rel=COMPUTED)
    total = escort.roll_stiffness_front + escort.roll_stiffness_rear
    assert total == pytest.approx(48.6e3, rel=1e-3)  # the "about 48.6 kN m/rad"


def test_lateral_tyre_is_commonroads_pure_slip_tyre(cr, escort):
    from vehiclemodels.utils.tire_model import formula_lateral

    loads = _wheel_loads(cr)
    alpha = np.radians(np.linspace(-15.0, 15.0, 61))
    A, F = np.meshgrid(alpha, loads)
    theirs = np.vectorize(lambda al, fz: formula_lateral(al, 0.0, fz, cr.tire)[0])(A, F)
    ours = pacejka89_lateral(A, F, np.asarray(escort.pacejka_a), 1.0)[0]
    assert np.max(np.abs(ours - theirs) / F) <= 1e-4
    # Offsets that would make the car pull to one side are 0.
    assert all(escort.pacejka_a[i] == 0.0 for i in (9, 10, 12, 13))
    # The DSTP's tyre (derived at the static axle loads) is CommonRoad's ST tyre.
    mu, C_S = cr.tire.p_dy1, -cr.tire.p_ky1 / cr.tire.p_dy1
    L = cr.a + cr.b
    Cf, Cr = escort.cornering_stiffness
    assert escort.dstp_mu_front == pytest.approx(mu, rel=COMPUTED)
    assert escort.dstp_mu_rear == pytest.approx(mu, rel=COMPUTED)
    assert Cf == pytest.approx(mu * C_S * cr.m * G * cr.b / L, rel=COMPUTED)
    assert Cr == pytest.approx(mu * C_S * cr.m * G * cr.a / L, rel=COMPUTED)
    assert escort.dstp_p2 == pytest.approx(cr.tire.p_cy1, rel=COMPUTED)
    assert escort.dstp_p4 == pytest.approx(cr.tire.p_ey1, abs=1e-5)
    assert abs(escort.understeer_gradient) < 1e-6  # neutral steer, as CommonRoad's (0)


def test_longitudinal_tyre_fits_commonroads_pure_slip_tyre(cr, escort):
    from vehiclemodels.utils.tire_model import formula_longitudinal

    tire = dataclasses.replace(cr.tire, p_hx1=0.0, p_vx1=0.0)  # without its offsets, as the fit
    loads = _wheel_loads(cr)
    sigma = np.linspace(-1.0, 0.98, 199)
    S, F = np.meshgrid(sigma, loads)
    kappa = np.where(S >= 0.0, S / (1.0 - S), S)  # the same wheel state in CommonRoad's slip
    theirs = np.vectorize(lambda k, fz: formula_longitudinal(-k, 0.0, fz, tire))(kappa, F) / F
    ours = pacejka89_longitudinal(S, F, np.asarray(escort.pacejka_b), 1.0)[0] / F
    assert np.max(ours) == pytest.approx(np.max(theirs), rel=1e-3)
    assert np.min(ours) == pytest.approx(np.min(theirs), rel=1e-3)
    small = np.abs(S) <= 0.25
    assert math.sqrt(np.mean((ours - theirs)[small] ** 2)) <= 0.02
    fz = np.array([loads[5]])
    h = 1e-6
    slope = (pacejka89_longitudinal(np.array([h]), fz, np.asarray(escort.pacejka_b), 1.0)[0][0]
             - pacejka89_longitudinal(np.array([-h]), fz, np.asarray(escort.pacejka_b), 1.0)[0][0]) / (2 * h)
    assert slope / fz[0] == pytest.approx(cr.tire.p_kx1, rel=0.01)  # K_x = p_kx1 F_z per unit slip
    assert escort.pacejka_b[9] == 0.0 and escort.pacejka_b[10] == 0.0


def test_dstp_steady_yaw_gain_is_commonroad_st_s(comparison, cr):
    L = cr.a + cr.b
    assert [r["speed"] for r in comparison.rows] == [10.0, 20.0, 30.0]
    for r in comparison.rows:
        V = r["speed"]
        # The harness integrates CommonRoad's ST right: neutral steer, r/δ = V / L.
        assert r["yaw_gain_commonroad_st"] == pytest.approx(V / L, rel=1e-4)
        assert r["yaw_gain_dstp"] == pytest.approx(r["yaw_gain_commonroad_st"], rel=1e-3), r
        assert r["curvature_gain_dstp"] == pytest.approx(1.0 / L, rel=1e-3)
        assert r["response_time_dstp"] == pytest.approx(r["response_time_commonroad_st"], rel=0.05), r
        assert r["sine_yaw_rate_rms_difference"] <= 0.01 * r["sine_yaw_rate_rms_commonroad_st"], r
        assert r["sine_a_y_rms_difference"] <= 0.01 * r["sine_a_y_rms_commonroad_st"], r


def test_report_section_with_commonroad(comparison, tmp_path, monkeypatch):
    from overtake_env import validate

    monkeypatch.setattr(cr_mod, "run_commonroad_comparison", lambda *a, **k: comparison)
    lines, summary = validate._commonroad_section(tmp_path, dpi=30)
    text = "\n".join(lines)
    assert (tmp_path / "commonroad_st.png").stat().st_size > 0
    assert "![DSTP vs CommonRoad ST](commonroad_st.png)" in text
    assert sum(line.startswith(("| 10 |", "| 20 |", "| 30 |")) for line in lines) == 3
    assert "differ by design" in text and len(summary["rows"]) == 3


def test_report_section_says_why_it_was_skipped(tmp_path, monkeypatch):
    from overtake_env import validate

    monkeypatch.setattr(cr_mod, "available", lambda: (False, "commonroad-vehicle-models is not installed"))
    lines, summary = validate._commonroad_section(tmp_path, dpi=30)
    text = "\n".join(lines)
    assert "Skipped: commonroad-vehicle-models is not installed" in text
    assert summary == {"skipped": "commonroad-vehicle-models is not installed"}
    assert not (tmp_path / "commonroad_st.png").exists()
