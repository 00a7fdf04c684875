"""The full model at standstill and at launch (issue 16): physical limits in centimetres and slip ratios.

Before the transient-slip tyre (force lag of vehicle-models.md 2.5 with V_cr ≥ 1 m/s) the car rolled
back 9.4 cm at up to 0.47 m/s after a stop with the brake held, and the front wheels of a full-pedal
launch stayed at σ ≈ 0.87 after 0.5 s although the drive force was below grip.
"""

from __future__ import annotations

import numpy as np
import pytest

from overtake_env.vehicle import load_vehicle, simulate
from overtake_env.vehicle.full import S, full_initial_state

VEHICLES = ("compact_ev", "commonroad_ford_escort")
DT = 0.01


def _run(params, v0: float, pedal: float, duration: float):
    """Straight running from ``v0`` [m/s] (negative: rolling backwards) with a constant pedal."""
    x0 = full_initial_state(params, np.array([abs(v0)]), np.zeros(1))[0]
    if v0 < 0:
        x0[S.VX] = v0
        x0[S.OMEGA_FL:S.OMEGA_RR + 1] *= -1.0
        x0[S.KAPPA_FL:S.KAPPA_RR + 1] *= -1.0
    n = round(duration / DT)
    u = np.column_stack([np.zeros(n), np.full(n, pedal)])
    tr = simulate("full", params, u, dt=DT, initial_state=x0)
    for name in ("x", "vx", "wheel_speed", "slip_ratio", "Fx", "Fy"):
        assert np.all(np.isfinite(tr[name])), name
    return tr


def _assert_stops_and_holds(tr, back_cm: float, offset_cm: float) -> None:
    k = int(np.flatnonzero(tr.vx <= 0.0)[0])  # first sample at or past the stop
    x_stop = tr.x[k]
    assert 100 * (x_stop - tr.x[k:].min()) <= back_cm, "rolled back behind the stop point"
    assert abs(100 * (tr.x[-1] - x_stop)) <= offset_cm, "did not stay at the stop point"
    last = slice(-round(1.0 / DT), None)
    assert np.abs(tr.vx[last]).max() < 1e-3, "still moving in the last second with the brake held"
    assert np.abs(tr.wheel_speed[last]).max() < 1e-3, "wheels not held by the brake"


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize(("v0", "pedal"), [(10.0, -1.0), (5.0, -0.3)])
def test_stop_and_hold(vehicle: str, v0: float, pedal: float) -> None:
    """Braked to a stop, brake held: the car springs back by the carcass deflection it stopped with
    (measured 0.9-2.0 cm) and stands; it does not roll back (the old force lag: 9.4 cm)."""
    tr = _run(load_vehicle(vehicle), v0, pedal, 6.0)
    _assert_stops_and_holds(tr, back_cm=3.0, offset_cm=2.0)


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("pedal", [0.2, 0.5, 1.0])
def test_launch_without_wheelspin_below_grip(vehicle: str, pedal: float) -> None:
    """From standstill on a dry road (the drive force is below the front axle's grip at every pedal):
    the front slip ratio stays below 0.1 after the first 0.1 s (the old model: 0.87 at 0.5 s)."""
    tr = _run(load_vehicle(vehicle), 0.0, pedal, 3.0)
    front = tr.slip_ratio[:, :2]
    assert np.abs(front[round(0.1 / DT):]).max() < 0.1
    assert tr.vx[-1] > 2.0 * pedal  # it drives off


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_launch_spins_above_grip(vehicle: str) -> None:
    """The same launch at λ_μ = 0.3, where full drive force exceeds grip: the wheels do spin (σ > 0.5
    at 0.5 s), so the test above can tell spin from grip."""
    tr = _run(load_vehicle(vehicle).replace(road_friction=0.3), 0.0, 1.0, 1.0)
    assert tr.slip_ratio[round(0.5 / DT), :2].mean() > 0.5


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_zero_to_hundred_matches_dstp_but_for_wheel_inertia(vehicle: str) -> None:
    """Full-pedal 0-100 km/h: the full model is slower than the DSTP only by the wheels' rotational
    inertia, t_full / t_dstp ≈ 1 + 4 I_w / (R_0² m) (compact_ev 7.47 s vs 7.25 s; before, 7.79 s)."""
    p = load_vehicle(vehicle)
    n = round(20.0 / DT)
    u = np.column_stack([np.zeros(n), np.ones(n)])
    t100 = {}
    for model in ("dstp", "full"):
        tr = simulate(model, p, u, dt=DT, initial_speed=0.0)
        t100[model] = float(tr.t[np.flatnonzero(tr.speed >= 100 / 3.6)[0]])
    expected = 1.0 + 4.0 * p.wheel_inertia / (p.wheel_radius ** 2 * p.mass)
    assert t100["full"] / t100["dstp"] == pytest.approx(expected, abs=0.015)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_creep(vehicle: str) -> None:
    """Creeping at 0.5 m/s with a light pedal: the speed rises smoothly, the treads roll (slip velocity
    under 5 cm/s, kinematic slip under 1 %)."""
    p = load_vehicle(vehicle)
    tr = _run(p, 0.5, 0.03, 5.0)
    after = slice(round(0.2 / DT), None)
    assert np.all(np.diff(tr.vx[after]) >= -1e-6), "speed oscillates"
    slip_velocity = tr.wheel_speed * p.wheel_radius - tr.vx[:, None]
    assert np.abs(slip_velocity[after]).max() < 0.05
    assert np.abs(tr.slip_ratio[after]).max() < 0.01


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("v0", [0.1, -0.1])
def test_brake_through_zero(vehicle: str, v0: float) -> None:
    """Full braking from ±0.1 m/s: the car stops within a centimetre and stands, either direction."""
    tr = _run(load_vehicle(vehicle), v0, -1.0, 3.0)
    assert abs(100 * tr.x[-1]) < 1.0
    assert np.abs(tr.vx[-round(1.0 / DT):]).max() < 1e-3


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_reversal_under_drive(vehicle: str) -> None:
    """Rolling backwards at 0.1 m/s, full pedal forwards: the car reverses through zero once, without
    wheelspin (kinematic slip under 0.1 after 0.2 s), and is under way at 0.5 s."""
    tr = _run(load_vehicle(vehicle), -0.1, 1.0, 1.0)
    crossings = np.flatnonzero(np.diff(np.sign(tr.vx)) != 0)
    assert len(crossings) == 1
    assert np.abs(tr.slip_ratio[round(0.2 / DT):, :2]).max() < 0.1
    assert tr.vx[round(0.5 / DT)] > 1.0


# ------------------------------------------------------------------ traction control and ABS
def test_slip_controls_off_by_default() -> None:
    for vehicle in VEHICLES:
        p = load_vehicle(vehicle)
        assert p.traction_control is False and p.abs is False


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_abs_keeps_wheels_rolling(vehicle: str) -> None:
    """Full braking from 100 km/h on λ_μ = 0.3: without ABS every wheel locks (σ = −1); with it no wheel
    passes σ = −0.2 while the car is above 5 m/s, and it stops shorter (measured 166 → 97 m, compact_ev)."""
    from overtake_env.vehicle.maneuvers import run_braking

    p = load_vehicle(vehicle)
    off = run_braking(p, 0.3, models=("full",), anti_lock=False)
    on = run_braking(p, 0.3, models=("full",), anti_lock=True)
    moving = on.trajectories["full"].speed > 5.0
    assert on.trajectories["full"].slip_ratio[moving].min() > -0.2
    assert off.trajectories["full"].slip_ratio[off.trajectories["full"].speed > 5.0].min() == -1.0
    d_on = on.figures["full"]["stopping_distance_m"]
    d_off = off.figures["full"]["stopping_distance_m"]
    assert d_on < 0.7 * d_off


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_abs_still_holds_a_stopped_car(vehicle: str) -> None:
    """ABS acts only on a moving car: braked to a stop with ABS on, the car stands as without it."""
    tr = _run(load_vehicle(vehicle).replace(abs=True), 10.0, -1.0, 6.0)
    _assert_stops_and_holds(tr, back_cm=3.0, offset_cm=2.0)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_traction_control_on_low_friction(vehicle: str) -> None:
    """Full pedal on λ_μ = 0.3: without traction control the front wheels spin (σ > 0.5 after 1 s);
    with it they stay below σ = 0.1 after the first 0.3 s and the car is faster at 5 s."""
    p = load_vehicle(vehicle).replace(road_friction=0.3)
    off = _run(p, 0.0, 1.0, 5.0)
    on = _run(p.replace(traction_control=True), 0.0, 1.0, 5.0)
    assert off.slip_ratio[round(1.0 / DT), :2].min() > 0.5
    assert on.slip_ratio[round(0.3 / DT):, :2].max() < 0.1
    assert on.vx[-1] > off.vx[-1]


@pytest.mark.parametrize("speed", [0.5, 2.0])
@pytest.mark.parametrize("steer", [0.1, 0.3])
def test_handover_to_kinematic_rolling(speed: float, steer: float) -> None:
    """At walking pace the treads roll without slip: the full model's path curvature r / V and sideslip
    are those of the kinematic bicycle, κ = cos β tan δ / L and β = atan(b tan δ / L), within 3 %
    (measured ≤ 2.2 % and ≤ 0.9 %)."""
    from overtake_env.vehicle.powertrain import steady_pedal

    p = load_vehicle("compact_ev").replace(max_steer_rate=1000.0)
    n = round(max(20.0, 40.0 / speed) / DT)
    pedal = float(steady_pedal(p, speed))
    tr = simulate("full", p, np.column_stack([np.full(n, steer), np.full(n, pedal)]), dt=DT,
                  initial_speed=speed)
    beta = np.arctan(p.cg_to_rear * np.tan(steer) / p.wheelbase)
    curvature = np.cos(beta) * np.tan(steer) / p.wheelbase
    assert tr.yaw_rate[-1] / tr.speed[-1] == pytest.approx(curvature, rel=0.03)
    assert tr.sideslip[-1] == pytest.approx(beta, rel=0.03)
