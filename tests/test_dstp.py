"""DSTP against closed-form vehicle dynamics (vehicle-models.md section 5), robustness, integration."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from overtake_env.vehicle import load_vehicle, simulate
from overtake_env.vehicle.dstp import S, dstp_derivatives
from overtake_env.vehicle.params import GRAVITY

PARAMS = load_vehicle("compact_ev")


def resistance(params, V: float) -> float:
    """F_aero + F_roll at speed V [N]."""
    return 0.5 * params.air_density * params.drag_area * V**2 + params.mass * GRAVITY * (
        params.rolling_f0 + params.rolling_f2 * V**2)


def reference_steady_pedal(params, V: float) -> float:
    """Pedal whose traction force cancels the resistance at V (the DSTP's V̇ is then exactly 0)."""
    omega = params.gear_ratio * V / params.wheel_radius
    torque = min(params.motor_max_torque, params.motor_max_power / max(omega, params.motor_base_speed))
    return resistance(params, V) / (params.driveline_efficiency * params.gear_ratio * torque
                                    / params.wheel_radius)


def linear_coefficients(params, V: float):
    """C_f, C_r [N/rad] at the axle loads of steady running at V (aero load transfer included), K."""
    m, a, b, L = params.mass, params.cg_to_front, params.cg_to_rear, params.wheelbase
    dF = 0.5 * params.air_density * params.drag_area * V**2 * params.aero_centre_height / L
    Fzf, Fzr = m * GRAVITY * b / L - dF, m * GRAVITY * a / L + dF
    lam = params.road_friction
    Cf = lam * params.dstp_mu_front * Fzf * params.dstp_p2 * params.dstp_p3_front
    Cr = lam * params.dstp_mu_rear * Fzr * params.dstp_p2 * params.dstp_p3_rear
    K = m * (b * Cr - a * Cf) / (L**2 * Cf * Cr)
    return Cf, Cr, K


@pytest.mark.parametrize("V", [10.0, 20.0, 30.0])
def test_steady_state_yaw_gain(V):
    _Cf, _Cr, K = linear_coefficients(PARAMS, V)
    L = PARAMS.wheelbase
    gain = V / (L * (1 + K * V**2))  # r / δ
    delta = 0.5 / (V * gain)  # a_y = V r = 0.5 m/s²: linear range
    pedal = reference_steady_pedal(PARAMS, V)
    traj = simulate("dstp", PARAMS, np.tile([delta, pedal], (1200, 1)), dt=0.01, initial_speed=V)
    assert traj.vx[-1] == pytest.approx(V, rel=1e-9)
    assert abs(traj.lateral_accel[-1]) < 1.0
    assert traj.yaw_rate[-1] / traj.steer[-1] == pytest.approx(gain, rel=0.005)
    assert K > 0  # the default car understeers


@pytest.mark.parametrize("V", [10.0, 20.0, 30.0])
def test_yaw_natural_frequency_and_damping_from_step_response(V):
    """Identify the lateral dynamics [v̇, ṙ] = A [v, r] + c from the simulated step response.

    The measured signals are lateral velocity and yaw rate (as a GPS/IMU test would log them),
    differentiated by central differences; least squares gives A, whose characteristic polynomial
    s² − tr(A) s + det(A) yields ω_n² = det A and 2 ζ ω_n = −tr A. (Fitting the yaw rate alone is
    ill-conditioned at 10 m/s: the near-critically damped response with its zero looks first-order.)
    """
    params = PARAMS.replace(max_steer_rate=1000.0)  # a true step (reached within one 2 ms step)
    Cf, Cr, K = linear_coefficients(params, V)
    m, Jz, a, b, L = params.mass, params.yaw_inertia, params.cg_to_front, params.cg_to_rear, params.wheelbase
    wn2 = Cf * Cr * L**2 * (1 + K * V**2) / (m * Jz * V**2)
    two_zeta_wn = (Cf + Cr) / (m * V) + (a**2 * Cf + b**2 * Cr) / (Jz * V)
    wn, zeta = np.sqrt(wn2), two_zeta_wn / (2 * np.sqrt(wn2))

    dt = 0.002
    n = int(2.0 / dt)
    delta = 0.3 / (V**2 / (L * (1 + K * V**2)))  # a_y,ss = 0.3 m/s²
    controls = np.tile([delta, reference_steady_pedal(params, V)], (n, 1))
    traj = simulate("dstp", params, controls, dt=dt, initial_speed=V)
    window = slice(2, int(1.0 / dt))  # after the step, while the transient is alive
    states = np.column_stack([traj.vy, traj.yaw_rate])
    rates = (states[2:] - states[:-2]) / (2 * dt)
    X = np.column_stack([states[1:-1], np.ones(n - 1)])[window]
    coef, *_ = np.linalg.lstsq(X, rates[window], rcond=None)
    A = coef[:2].T
    wn_fit = np.sqrt(np.linalg.det(A))
    zeta_fit = -np.trace(A) / (2 * wn_fit)
    assert wn_fit == pytest.approx(wn, rel=0.03)
    assert zeta_fit == pytest.approx(zeta, rel=0.03)
    # The response is really a step response with the expected steady state.
    assert traj.yaw_rate[-1] == pytest.approx(delta * V / (L * (1 + K * V**2)), rel=0.005)


def test_top_speed_matches_power_balance():
    # η P_max = (F_aero + F_roll) V, solved by bisection.
    lo, hi = 1.0, 150.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if PARAMS.driveline_efficiency * PARAMS.motor_max_power > resistance(PARAMS, mid) * mid:
            lo = mid
        else:
            hi = mid
    traj = simulate("dstp", PARAMS, lambda t: (0.0, 1.0), dt=0.05, initial_speed=50.0, duration=200.0)
    assert traj.speed[-1] == pytest.approx(lo, rel=0.01)
    assert abs(traj.longitudinal_accel[-1]) < 0.01


@pytest.mark.parametrize("V", [5.0, 15.0, 30.0, 45.0])
def test_coast_down_deceleration(V):
    traj = simulate("dstp", PARAMS, np.zeros((100, 2)), dt=0.01, initial_speed=V)
    assert traj.longitudinal_accel[0] == pytest.approx(-resistance(PARAMS, V) / PARAMS.mass, rel=1e-9)
    # Over one second the speed lost equals the integral of the same deceleration.
    dv = traj.speed[0] - traj.speed[-1]
    mean_decel = np.mean([resistance(PARAMS, v) for v in traj.speed]) / PARAMS.mass
    assert dv == pytest.approx(mean_decel * 1.0, rel=2e-3)


STEERS = [-2.0, -0.5, -0.1, 0.0, 0.1, 0.5, 2.0]  # beyond ±δ_max too
PEDALS = [-5.0, -1.0, -0.2, 0.0, 0.3, 1.0, 5.0]  # out-of-range pedals are clipped


@pytest.mark.parametrize("V0", [0.0, 0.05, 3.0])
def test_standstill_and_start_stay_finite(V0):
    combos = list(itertools.product(STEERS, PEDALS))
    controls = np.array([[s, p] for s, p in combos])
    traj = simulate("dstp", PARAMS, np.tile(controls, (500, 1, 1)), dt=0.01,
                    initial_speed=np.full(len(combos), V0))
    for name in traj:
        assert np.all(np.isfinite(traj[name])), name
    assert np.all(np.abs(traj.steer) <= PARAMS.max_steer + 1e-12)
    assert np.all(traj.vx >= 0.0)
    for j, (_, pedal) in enumerate(combos):
        if V0 == 0.0 and pedal <= 0.0:
            # A car at rest without traction stays exactly where it is, whatever the steering.
            assert traj.x[-1, j] == 0.0 and traj.y[-1, j] == 0.0 and traj.speed[-1, j] == 0.0
        if pedal < 0.0:
            assert traj.speed[-1, j] < 1e-2  # braked to rest
        if pedal > 0.0:
            assert traj.speed[-1, j] > V0  # drives off


def test_braking_stops_and_does_not_reverse():
    traj = simulate("dstp", PARAMS, np.tile([0.0, -1.0], (600, 1)), dt=0.01, initial_speed=30.0)
    stop = np.argmax(traj.speed < 1e-3)
    assert stop > 0 and np.all(traj.vx >= 0)
    assert np.all(np.diff(traj.x) >= 0)
    # Braking is limited by grip: deceleration at most λ μ g.
    assert traj.longitudinal_accel.min() > -PARAMS.road_friction * max(
        PARAMS.dstp_mu_front, PARAMS.dstp_mu_rear) * GRAVITY - 1.0


def test_spin_out_stays_finite():
    ice = PARAMS.replace(road_friction=0.1)
    traj = simulate("dstp", ice, lambda t: (0.5 * np.sign(np.sin(2 * t)), 1.0), dt=0.01,
                    initial_speed=40.0, duration=20.0)
    for name in traj:
        assert np.all(np.isfinite(traj[name])), name
    assert np.max(np.abs(traj.sideslip)) > 0.3  # it really does slide


def double_lane_change(t: float) -> tuple[float, float]:
    """Open-loop steering of a double lane change at 22 m/s (peak a_y ≈ 4 m/s²)."""
    if 1.0 <= t < 5.0:
        return 0.03 * np.sin(np.pi * (t - 1.0) / 2.0), 0.1
    if 6.0 <= t < 8.0:
        return -0.03 * np.sin(np.pi * (t - 6.0) / 2.0), 0.1
    return 0.0, 0.1


def test_halving_dt_changes_double_lane_change_by_less_than_1cm():
    coarse = simulate("dstp", PARAMS, double_lane_change, dt=0.01, initial_speed=22.0, duration=10.0)
    fine = simulate("dstp", PARAMS, double_lane_change, dt=0.005, initial_speed=22.0, duration=10.0)
    assert np.max(np.abs(coarse.lateral_accel)) > 2.0  # a real manoeuvre
    dx = np.abs(coarse.x - fine.x[::2])
    dy = np.abs(coarse.y - fine.y[::2])
    assert np.max(np.hypot(dx, dy)) < 0.01
    # Same controls, integration step halved: the integrator alone converges far tighter.
    sub = simulate("dstp", PARAMS, double_lane_change, dt=0.01, initial_speed=22.0, duration=10.0,
                   substeps=2)
    assert np.max(np.hypot(coarse.x - sub.x, coarse.y - sub.y)) < 1e-4


def test_same_inputs_same_trajectory_bit_for_bit_and_batch_equals_single():
    controls = np.stack([np.tile([0.02, 0.3], (300, 1)), np.tile([-0.05, -0.4], (300, 1))], axis=1)
    batch = simulate("dstp", PARAMS, controls, initial_speed=np.array([20.0, 15.0]))
    again = simulate("dstp", PARAMS, controls, initial_speed=np.array([20.0, 15.0]))
    for j, v0 in enumerate((20.0, 15.0)):
        single = simulate("dstp", PARAMS, controls[:, j], initial_speed=v0)
        for name in single:
            if name != "t":
                np.testing.assert_array_equal(single[name], batch[name][:, j])
    for name in batch:
        np.testing.assert_array_equal(batch[name], again[name])


def test_sign_conventions_left_turn():
    traj = simulate("dstp", PARAMS, np.tile([0.03, reference_steady_pedal(PARAMS, 20.0)], (500, 1)),
                    initial_speed=20.0)
    assert traj.yaw_rate[-1] > 0 and traj.lateral_accel[-1] > 0 and traj.y[-1] > 0


def test_low_speed_blend_is_kinematic_bicycle():
    """At 1 m/s and below the car follows the kinematic bicycle: β = atan(b tan δ / L)."""
    delta = 0.3
    traj = simulate("dstp", PARAMS, np.tile([delta, 0.0], (200, 1)), dt=0.01, initial_speed=0.5)
    L, b = PARAMS.wheelbase, PARAMS.cg_to_rear
    tail = slice(-50, None)
    np.testing.assert_allclose(traj.sideslip[tail], np.arctan(b * np.tan(delta) / L), rtol=0.05)
    np.testing.assert_allclose(traj.yaw_rate[tail], traj.vx[tail] * np.tan(delta) / L, rtol=0.05)


def test_derivative_function_is_batched_and_pure():
    x = np.zeros((3, 7))
    x[:, S.VX] = [0.0, 10.0, 30.0]
    u = np.array([[0.1, 0.5], [0.0, -1.0], [-0.2, 1.0]])
    d1 = dstp_derivatives(x, u, PARAMS.to_array())
    d2 = dstp_derivatives(x.copy(), u.copy(), PARAMS.to_array())
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(d1[1], dstp_derivatives(x[1:2], u[1:2], PARAMS.to_array())[0])
    assert d1[0, S.X] == 0.0 and d1[0, S.STEER] == 0.1


def test_bad_simulate_inputs():
    with pytest.raises(ValueError, match="finite"):
        simulate("dstp", PARAMS, np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        simulate("dstp", PARAMS, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="not known"):
        simulate("bicycle", PARAMS, np.zeros((10, 2)))
    with pytest.raises(ValueError, match="duration"):
        simulate("dstp", PARAMS, lambda t: (0, 0))
    with pytest.raises(ValueError, match="initial_speed"):
        simulate("dstp", PARAMS, np.zeros((10, 2)), initial_speed=-3.0)


def test_threaded_kernel_gives_the_serial_results_bit_for_bit():
    from overtake_env.vehicle.dstp import dstp_step, dstp_step_parallel

    rng = np.random.default_rng(4)
    n = 300
    x1 = np.zeros((n, 7))
    x1[:, S.VX] = rng.uniform(0, 40, n)
    x2 = x1.copy()
    d1, d2 = np.empty_like(x1), np.empty_like(x1)
    p = PARAMS.to_array()
    for _ in range(50):
        cmd = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-1, 1, n)])
        dstp_step(x1, cmd, p, 0.01, 1, d1)
        dstp_step_parallel(x2, cmd, p, 0.01, 1, d2)
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_array_equal(d1, d2)
