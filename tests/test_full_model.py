"""Tests of the full 10-DOF model against the DSTP and for robustness (issue 3, point 5)."""

from __future__ import annotations

import numpy as np
import pytest

from overtake_env.vehicle import full as fm
from overtake_env.vehicle import get_model, load_vehicle, simulate
from overtake_env.vehicle.driver import Path, simulate_closed_loop
from overtake_env.vehicle.powertrain import steady_pedal

KMH = 1 / 3.6


@pytest.fixture(scope="module")
def params():
    return load_vehicle("compact_ev")


def _constant(steer: float, pedal: float, seconds: float, dt: float = 0.01) -> np.ndarray:
    n = round(seconds / dt)
    return np.column_stack([np.full(n, steer), np.full(n, pedal)])


def _finite(traj) -> bool:
    return all(np.all(np.isfinite(traj[k])) for k in traj)


def test_registered_signals_and_shapes(params):
    model = get_model("full")
    assert model.name == "full" and model.n_states == fm.N_STATES
    traj = simulate("full", params, _constant(0.01, 0.1, 1.0), initial_speed=20.0)
    for key in ("x", "y", "yaw", "vx", "vy", "speed", "yaw_rate", "sideslip", "lateral_accel",
                "longitudinal_accel", "steer", "roll"):
        assert traj[key].shape == (101,)
    for key in ("wheel_speed", "slip_ratio", "slip_angle", "Fx", "Fy", "Fz"):
        assert traj[key].shape == (101, 4)
    batch = simulate("full", params, _constant(0.01, 0.1, 0.5), initial_speed=np.array([10., 20.]))
    assert batch["Fz"].shape == (51, 2, 4)


def test_initial_state_is_coasting_equilibrium(params):
    """Started at 25 m/s with pedal 0 the car just coasts: no start transient in the wheels."""
    traj = simulate("full", params, _constant(0.0, 0.0, 1.0), initial_speed=25.0)
    a_x = traj.longitudinal_accel
    assert np.all(a_x < 0) and np.ptp(a_x[:50]) < 0.01  # smooth deceleration
    assert np.max(np.abs(traj.Fx[:50] - traj.Fx[0])) < 5.0  # N: lagged forces at steady values
    np.testing.assert_allclose(traj.wheel_speed[0, 0] * (0.31 - traj.Fz[0, 0] / 250000.0), 25.0,
                               rtol=1e-3)
    assert np.all(traj.y == 0) and np.all(traj.roll == 0)
    dstp = simulate("dstp", params, _constant(0.0, 0.0, 1.0), initial_speed=25.0)
    # Same coast-down within the rotating inertia of the wheels (4 I_w / R_e² ≈ 3 % of m).
    np.testing.assert_allclose(a_x[0], dstp.longitudinal_accel[0], rtol=0.05)


def test_linear_range_steady_yaw_rate_agrees_with_dstp(params):
    """a_y ≤ 2 m/s² at 80 km/h: steady yaw rates within 5 %."""
    speed = 80 * KMH
    u = _constant(0.012, min(float(steady_pedal(params, speed)), 1.0), 6.0)
    rates = {}
    for model in ("dstp", "full"):
        traj = simulate(model, params, u, initial_speed=speed)
        assert 1.0 < np.mean(traj.lateral_accel[-100:]) <= 2.0
        rates[model] = np.mean(traj.yaw_rate[-100:])
    assert abs(rates["full"] / rates["dstp"] - 1) < 0.05


def _top_speed(model: str, params, v0: float) -> tuple[float, float]:
    traj = simulate(model, params, _constant(0.0, 1.0, 60.0), initial_speed=v0)
    return float(traj.speed[-1]), float(np.mean(traj.longitudinal_accel[-100:]))


def test_top_speeds_within_one_percent(params):
    """Start both at the DSTP's power-balance top speed, full pedal for 60 s (≈ 3.5 time constants)."""
    lo, hi = 10.0, 100.0
    for _ in range(60):  # η P_max = (F_aero + F_roll) V
        v = 0.5 * (lo + hi)
        resist = (0.5 * params.air_density * params.drag_area * v * v
                  + params.mass * 9.81 * (params.rolling_f0 + params.rolling_f2 * v * v))
        lo, hi = (v, hi) if params.driveline_efficiency * params.motor_max_power > resist * v else (lo, v)
    v_top = 0.5 * (lo + hi)
    v_dstp, a_dstp = _top_speed("dstp", params, v_top)
    v_full, a_full = _top_speed("full", params, v_top)
    assert abs(a_dstp) < 0.01 and abs(a_full) < 0.02
    assert abs(v_full / v_dstp - 1) < 0.01


def test_zero_to_hundred_agrees_with_dstp(params):
    """Straight line 0–100 km/h. At pedal 0.6 (no wheel spin) within 3 %; at full pedal within 8 %:
    there the full model spins its front wheels at launch (the torque step outruns the force lag
    and the slip passes the Pacejka peak), which the DSTP, traction capped at the grip, cannot."""
    for pedal, tol in ((0.6, 0.03), (1.0, 0.08)):
        times = {}
        for model in ("dstp", "full"):
            traj = simulate(model, params, _constant(0.0, pedal, 20.0), initial_speed=0.0)
            times[model] = traj.t[np.argmax(traj.speed >= 100 * KMH)]
            assert times[model] > 0
        assert abs(times["full"] / times["dstp"] - 1) < tol, (pedal, times)


def test_full_braking_low_friction_locks_wheels_and_stops(params):
    vp = params.replace(road_friction=0.3)
    traj = simulate("full", vp, _constant(0.0, -1.0, 16.0), initial_speed=100 * KMH)
    assert _finite(traj)
    moving = traj.speed > 2.0
    assert moving[:300].all()
    np.testing.assert_allclose(traj.slip_ratio[100:300], -1.0, atol=1e-6)  # locked, no ABS
    np.testing.assert_allclose(traj.wheel_speed[100:300], 0.0, atol=1e-6)
    assert traj.speed[-1] < 0.05 and np.all(np.abs(traj.wheel_speed[-1]) < 1e-6)
    assert np.all(traj.wheel_speed >= -1e-9)  # the brake never reverses a wheel
    assert np.abs(traj.vx[-100:]).max() < 0.01  # at rest (after the rock-back of the force lag)


def _ellipse(Fx, Fy, Dx, Dy):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((Dx > 0) & (Dy > 0), (Fx / Dx) ** 2 + (Fy / Dy) ** 2,
                        np.where((Fx == 0) & (Fy == 0), 0.0, np.inf))


def test_friction_ellipse_never_exceeded(params):
    """Brake hard in a turn, then release: the transmitted forces (the lagged pair projected onto the
    current ellipse) and the Pacejka targets stay inside it; the lag state itself may leave it
    (different relaxation lengths, falling loads), which is why the projection exists."""
    n = 600
    u = np.zeros((n, 2))
    u[:, 0] = 0.08
    u[150:400, 1] = -0.8
    u[400:, 1] = 1.0
    for mu in (1.0, 0.3):
        traj = simulate("full", params.replace(road_friction=mu), u, initial_speed=25.0)
        assert _finite(traj)
        assert np.max(_ellipse(traj.Fx, traj.Fy, traj.Dx, traj.Dy)) <= 1 + 1e-9
        assert np.max(_ellipse(traj.Fx_pacejka, traj.Fy_pacejka, traj.Dx, traj.Dy)) <= 1 + 1e-9
        assert np.max(_ellipse(traj.Fx, traj.Fy, traj.Dx, traj.Dy)) > 0.9  # the test does reach it


def test_lifted_wheel_carries_no_force(params):
    soft = params.replace(cg_height=1.2, roll_stiffness_front=8000.0, roll_stiffness_rear=6000.0)
    n = 500
    u = np.column_stack([np.where(np.arange(n) > 50, 0.12, 0.0), np.full(n, 0.3)])
    traj = simulate("full", soft, u, initial_speed=25.0)
    assert _finite(traj)
    lifted = traj.Fz == 0.0
    assert lifted.any(), "the set-up should lift a wheel"
    assert np.all(traj.Fx[lifted] == 0.0) and np.all(traj.Fy[lifted] == 0.0)
    assert np.all(traj.Fz >= 0.0)


@pytest.mark.parametrize("steer", [-0.5, 0.0, 0.5])
@pytest.mark.parametrize("pedal", [-1.0, 0.0, 1.0])
def test_standstill_any_controls_finite(params, steer, pedal):
    traj = simulate("full", params, _constant(steer, pedal, 4.0), initial_speed=0.0)
    assert _finite(traj)
    assert np.abs(traj.speed).max() < 60.0
    if pedal <= 0:  # no drive: the car stays where it is
        assert np.abs(traj.speed).max() < 1e-9 and np.abs(traj.x).max() < 1e-9
    else:
        assert traj.speed[-1] > 5.0


def test_spin_out_finite(params):
    """Full steer and hard braking at 126 km/h: the rear wheels lock, the car spins and stops."""
    n = 800
    u = np.column_stack([np.where(np.arange(n) > 50, 0.4, 0.0), np.full(n, -0.5)])
    traj = simulate("full", params, u, initial_speed=35.0)
    assert _finite(traj)
    assert np.abs(traj.sideslip).max() > 1.0  # it did spin
    assert traj.speed[-1] < 0.1


def test_step_size_convergence(params):
    """Halving the substep (2 ms → 1 ms) changes the trajectory by < 1e-6 m on a lane change and
    < 2 cm at standstill-stop (first order there: slip guard, brake stick condition)."""
    t = (np.arange(600) + 1) * 0.01
    u = np.column_stack([np.where((t > 1) & (t < 4), 0.03 * np.sin(2 * np.pi * (t - 1) / 3), 0.0),
                         np.full(600, 0.1)])
    a = simulate("full", params, u, initial_speed=80 * KMH, substeps=5)
    b = simulate("full", params, u, initial_speed=80 * KMH, substeps=10)
    assert np.abs(a.y).max() > 3.0
    assert np.max(np.hypot(a.x - b.x, a.y - b.y)) < 1e-6
    assert np.max(np.abs(a.yaw_rate - b.yaw_rate)) < 1e-6
    u = _constant(0.0, -1.0, 6.0)
    a = simulate("full", params, u, initial_speed=60 * KMH, substeps=5)
    b = simulate("full", params, u, initial_speed=60 * KMH, substeps=10)
    assert np.max(np.abs(a.x - b.x)) < 0.02 and np.max(np.abs(a.vx - b.vx)) < 0.05


def test_derivatives_match_step(params):
    p = params.to_array()
    x = fm.full_initial_state(params, np.array([20.0, 0.0]), np.zeros(2))
    d = fm.full_derivatives(x, np.array([[0.1, 0.5], [0.0, -1.0]]), p)
    assert d.shape == x.shape and np.all(np.isfinite(d))
    assert d[0, fm.S.STEER] == 0.1 and d[0, fm.S.X] == pytest.approx(20.0)
    assert np.all(d[1] == 0.0)  # braked car at rest


def test_closed_loop_driver_follows_a_lane_change_on_both_models(params):
    x = np.arange(0.0, 300.0, 0.5)
    y = 3.5 * 0.5 * (1 - np.cos(np.pi * np.clip((x - 50) / 75, 0, 1)))
    path = Path.from_lateral(x, y)
    for model in ("dstp", "full"):
        traj = simulate_closed_loop(model, params, path, 25.0, duration=9.0)
        assert abs(traj.y[-1] - 3.5) < 0.1
        assert np.abs(traj.path_error).max() < 0.4
        assert abs(traj.speed[-1] - 25.0) < 0.2
