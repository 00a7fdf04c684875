"""Full vehicle model, 10 DOF of which 8 move (vehicle-models.md section 2, powertrain section 3).

State vector (one row per vehicle, index :class:`S`):

=======  ===========  =======  ==========================================================
 i       symbol       unit     meaning
=======  ===========  =======  ==========================================================
 0       X            m        CG position, global frame
 1       Y            m        CG position, global frame
 2       ψ            rad      yaw angle, counter-clockwise
 3       u            m/s      longitudinal velocity of the CG, vehicle frame
 4       v            m/s      lateral velocity of the CG, vehicle frame (y left)
 5       r            rad/s    yaw rate ψ̇
 6       φ            rad      roll angle about +x (positive lowers the right side)
 7       φ̇            rad/s    roll rate
 8–11    ω_w          rad/s    wheel spin, order FL, FR, RL, RR
 12–15   κ'_w         –        transient longitudinal slip (tread deflection / L_rel,L), FL..RR
 16–19   tan α'_w     –        transient slip angle (lateral deflection / L_rel,T), FL..RR
 20      δ            rad      road-wheel steering angle of the front wheels (actuator state)
=======  ===========  =======  ==========================================================

Inputs of the derivative: the actuator rate δ̇ [rad/s] and ``pedal`` ∈ [-1, 1], as for the DSTP.

Equations, per wheel w at (x_w, y_w) = FL (a, T_f/2), FR (a, −T_f/2), RL (−b, T_r/2), RR (−b, −T_r/2):

* Kinematics (2.1, with the typo of seed Eq. 2.29 fixed): u_w = u − r y_w, v_w = v + r x_w;
  in the wheel frame V_x,w = u_w cos δ_w + v_w sin δ_w, V_y,w = −u_w sin δ_w + v_w cos δ_w, and
  α_w = atan(V_y,w / max(|V_x,w|, V_g)), which equals β_w − δ_w = atan(v_w / u_w) − δ_w whenever
  V_x,w > V_g (``slip_guard_speed``) and goes to 0 at standstill instead of to −δ_w.
* Slip (2.2): σ = (R_e ω − V_x,w) / max(|R_e ω|, |V_x,w|, V_g), clipped to [−1, 1]: for
  R_e ω ≥ V_x,w > 0 this is 1 − V_x,w / (R_e ω) (traction), for R_e ω < V_x,w it is
  R_e ω / V_x,w − 1 (braking). σ and α_w are the *kinematic* slips, reported as signals; the forces
  are those of the transient slips below. R_e = R_0 − F_z / k_z (kept ≥ R_0 / 2).
* Transient slip (replaces the force lag of 2.5; Pacejka, *Tyre and Vehicle Dynamics*, 3rd ed.,
  7.2, the contact-point model): each wheel carries a longitudinal and a lateral tread deflection,
  kept as the dimensionless κ' = u / L_rel,L and tan α' = v / L_rel,T, driven by the slip velocities
  s_x = R_e ω − V_x,w and V_y,w:

      L_eff κ̇' = s_x − V_ref κ',       V_ref = max(|V_x,w|, |R_e ω|, |s_x|)
      L_rel,T (tan α')˙ = V_y,w − max(|V_x,w|, |V_y,w|) tan α'

  At speed and for a rolling wheel the steady state is κ' = σ, tan α' = tan α_w and the dynamics are
  the force lag of 2.5 with V_cr = V_x,w (the linear model is the same equation). At standstill they
  differ where 2.5 is wrong: there is no leak (V_ref → 0), so a deflected tread is a spring held by
  static friction, and a wheel that starts to turn deflects its tread (its force grows with the
  distance turned) instead of being at σ = 1 whatever it turns. V_ref includes |R_e ω| and |s_x| so
  that a spinning or locked wheel tends to σ ∈ [−1, 1] (the states stay in [−1, 1]).
  L_eff = max(L_rel,L g, V_ref τ_min), g = (∂F_x0/∂κ')/C_κ ∈ [0.05, 1]: the relaxation length falls
  with the local slope of the characteristic (Pacejka 7.2, the carcass stiffness C_κ / L_rel,L
  stays), so past the peak, where the deflection is saturated and the tread slides, the slip memory
  follows the slip within millimetres of travel; τ_min = 5 ms keeps it non-stiff for RK4 at speed.
* Low-speed damping (Pacejka 8.7, MF-Tyre's k_Vlow): below V_low (``tyre_damping_speed``, 2 m/s) the
  tread springs get viscous damping on the slip velocities, F_x += c_x s_x, F_y −= c_y V_y,w, with
  c_x = 2 ζ_0 sqrt(C_κ I_w / L_rel,L) / R_e (ζ_0 of critical for the wheel-spin mode, which the
  leak no longer damps at standstill) and c_y = 2 ζ_0 sqrt(C_α m_w / L_rel,T) (m_w the wheel's static
  share of the mass), faded by ½ (1 + cos(π V / V_low)); ζ_0 = ``tyre_damping_ratio`` (0.7).
* Pure-slip forces F_x0(κ', F_z), F_y0(α', F_z): Pacejka '89 of :mod:`overtake_env.vehicle.tyres`
  (2.3), damped as above. Combined slip (2.4), rule: when (F_x0/D_x)² + (F_y0/D_y)² > 1 both are
  scaled by the same factor onto the ellipse (direction kept); a wheel without grip (D = 0) gets
  exactly 0. This is the force transmitted to the wheel and the body.
* Vertical loads (2.6): F_z,w = F_z,st + ΔF_z,acc + ΔF_z,aero + ΔF_z,lat, clamped at 0. The loads
  depend on the forces (a_x = (Σ F_x,b − F_aero) / m, the axle lateral forces at the roll centres)
  and the forces on the loads: :data:`LOAD_PASSES` = 3 evaluations settle the loop (pass 1 without
  the force-dependent transfer). Against 5 passes: stopping distance from 100 km/h on λ_μ = 1
  −0.05 % (2 passes: +0.5 %), lateral path of a 0.08 rad sine steer at 25 m/s 3 mm (2 passes:
  4 cm). Cost: the inner passes compute the forces only; one car, 100 Hz control, RK4 at 2 ms,
  alternating with the force-lag model of before (revision 100fc5f) on this shared machine:
  11–14 ms against 4.2–4.7 ms of kernel time per simulated second (2.6–3.0×).
* Roll (2.7): (J_x + m h_φ²) φ̈ = m a_y h_φ cos φ + m g h_φ sin φ − (K_f + K_r) φ − (C_f + C_r) φ̇,
  h_φ = h_g − (b h_rc,f + a h_rc,r) / L, a_y = Σ F_y,b / m (transmitted forces).
* Body (2.8): m (u̇ − r v) = Σ F_x,b − F_aero, m (v̇ + r u) = Σ F_y,b,
  J_z ṙ = Σ (x_w F_y,b − y_w F_x,b), F_aero = ½ ρ C_x A_f u |u|.
* Wheels (2.9): I_w ω̇ = C_m − C_b − C_rr − F_x R_e with
  C_rr = F_z R_e (f0 + f2 (R_e ω)²) tanh(R_e ω / V_s) (smoothed sign, V_s = ``standstill_speed``)
  and the brake torque C_b opposing ω. The brake is a Coulomb friction torque: its sign jumps at
  ω = 0, which a smooth sign would turn into a very stiff term and a hard one into chatter. It is
  treated as a stick condition over the integration step h: the brake delivers the torque that
  would bring ω to 0 within h, limited to ±C_b, i.e. C_b,eff = clip(T_o + I_w ω / h, −C_b, C_b) with
  T_o the other torques. Far from 0 this is ±C_b; once the wheel is held, ω̇ = −ω / h, so a
  braked wheel locks at ω = 0 without reversing (RK4 amplification 0.375 per step, no sign change).
* Powertrain (3): front-wheel drive, open differential, ω_em = i_g (ω_FL + ω_FR) / 2,
  C_m = ½ η i_g T_em(pedal, ω_em) on each front wheel; brakes split by ``brake_balance_front``.

Integrator (chosen by measurement). The stiffest modes are the wheel-spin / tread pairs: I_w ω̇ =
−R_e F_x with the transient slip gives s² + (V / L_rel,L) s + C_κ R_e² / (I_w L_rel,L) = 0, ω_n ≈
235 rad/s at any speed (C_κ ≈ 1.15e5 N per unit slip; the slope-dependent L_eff leaves the product
C_κ,local / L_eff unchanged), damped at standstill by the low-speed damping (c_x R_e² / I_w ≈ 450 1/s);
the transient slips alone have 1/τ = V_ref / L_eff ≤ 1 / τ_min = 200 1/s. Measured against a
reference with h = 0.1 ms, maximum error over (1) an 80 km/h sine lane change (δ̂ = 0.03 rad, 3 s),
(2) a full stop from 100 km/h on λ_μ = 0.3 with locked wheels and standstill after it, (3) a launch
from standstill with full pedal and 0.5 rad of steer (transient-slip tyre, 2026-12-17; the force-lag
model of before in brackets):

=======  ==============  ===============  ===============
 h [ms]   (1) |ΔY| m      (2) |Δu| m/s     (3) |ΔX| m
=======  ==============  ===============  ===============
 0.5      9e-14 (3e-12)   2e-04 (1e-06)    1e-07
 1.0      1e-12 (3e-11)   4e-04 (2e-05)    2e-06
 2.0      2e-11 (2e-10)   4e-03 (2e-04)    4e-06 (3e-03)
 2.5      5e-11 (1e-09)   1e-02 (1e-03)    7e-06 (4e-03)
 5.0      9e-10 (5e-08)   6e-02 (5e-03)    8e-05 (1e-02)
=======  ==============  ===============  ===============

A linearly implicit (Rosenbrock–Euler) scheme was measured on the force-lag model: first order, 10⁷
times less accurate than RK4 at equal cost on the lane change; the stiff modes (λ h ≤ 1 at h = 2 ms,
inside RK4's stability region of 2.8) are not stiff enough to pay for implicitness. The errors when
braking to a stop (2) are first order whatever the scheme: the locking wheels' switch to the sliding
branch and the brake stick condition are not smooth. Chosen: **RK4, h = 2 ms** (5 substeps per 10 ms
control interval); 5 ms still runs but is 15 times less accurate when braking.

Low speed (measured, ``tests/test_full_low_speed.py``; compact_ev): braked from 10 m/s to a stop with
the brake held, the car springs back by the carcass deflection it stopped with (≈ 1.4 cm, peak
−0.36 m/s for ≈ 0.1 s) and then stands, wheels locked; with the force lag of 2.5 it rolled back
9.4 cm at up to 0.47 m/s. A full-pedal launch keeps the front slip ratio at 0.04 at 0.5 s (force lag:
0.87, above 0.2 for 2.1 s); 0–100 km/h 7.47 s against the DSTP's 7.25 s (force lag 7.79 s), the
remaining 3 % being the wheels' rotational inertia (4 I_w / R_0² = 42 kg of 1 500 kg).
"""

from __future__ import annotations

import enum
import math

import numpy as np
from numba import njit

from overtake_env.vehicle.base import VehicleModel, body_signals
from overtake_env.vehicle.params import GRAVITY, P, VehicleParams
from overtake_env.vehicle.powertrain import brake_torque_total, motor_torque, steer_rate
from overtake_env.vehicle.tyres import (
    pacejka89_lateral,
    pacejka89_longitudinal,
    pacejka89_longitudinal_slope,
)

__all__ = [
    "MAX_STEP",
    "N_STATES",
    "WHEELS",
    "S",
    "full_derivatives",
    "full_initial_state",
    "full_signals",
    "full_step",
    "wheel_quantities",
]

#: Integration substep of the full model [s] (see the module docstring for the measurement).
MAX_STEP = 0.002
#: Wheel order of every per-wheel array.
WHEELS = ("FL", "FR", "RL", "RR")


class S(enum.IntEnum):
    """Index of each full-model state (wheel blocks start at OMEGA_FL, KAPPA_FL, ALPHA_FL)."""

    X = 0
    Y = 1
    YAW = 2
    VX = 3
    VY = 4
    YAW_RATE = 5
    ROLL = 6
    ROLL_RATE = 7
    OMEGA_FL = 8
    OMEGA_FR = 9
    OMEGA_RL = 10
    OMEGA_RR = 11
    KAPPA_FL = 12
    KAPPA_FR = 13
    KAPPA_RL = 14
    KAPPA_RR = 15
    ALPHA_FL = 16
    ALPHA_FR = 17
    ALPHA_RL = 18
    ALPHA_RR = 19
    STEER = 20


N_STATES = 21
# Plain ints for the kernels (offsets of the per-wheel blocks).
_OMEGA = 8
_KAPPA = 12
_ALPHA = 16
#: Evaluations of the tyre forces per derivative: the vertical loads depend on the forces (load
#: transfer), the forces on the loads; pass 1 takes the loads without the force-dependent transfer,
#: pass 2 the loads of pass 1's forces (measured in the module docstring).
LOAD_PASSES = 3

# Rows of the per-wheel scratch array filled by _tyres (shape (N_WQ, 4)).
WQ_FZ = 0  # F_z,w [N]
WQ_RE = 1  # R_e [m]
WQ_SIGMA = 2  # σ [-]
WQ_ALPHA = 3  # α_w [rad]
WQ_FX = 4  # transmitted F_x,w [N] (of the transient slips, damped, on the ellipse)
WQ_FY = 5  # transmitted F_y,w [N]
WQ_FX_PAC = 6  # F_x,Pac [N]: steady-state combined-slip force at the kinematic slips σ, α (signals)
WQ_FY_PAC = 7  # F_y,Pac [N]
WQ_DX = 8  # D_x, ellipse semi-axis [N]
WQ_DY = 9  # D_y [N]
WQ_SX = 10  # longitudinal slip velocity s_x = R_e ω − V_x,w [m/s]
WQ_VY = 11  # lateral slip velocity V_y,w [m/s]
WQ_VREF = 12  # V_ref,x = max(|V_x,w|, |R_e ω|, |s_x|) [m/s]
WQ_VREFY = 13  # V_ref,y = max(|V_x,w|, |V_y,w|) [m/s]
WQ_LEFF = 14  # effective longitudinal relaxation length L_rel,L g(κ') [m]
WQ_SLOPE = 15  # g = (∂F_x0/∂κ') / C_κ at κ', the normalised local slip stiffness (< 0 past the peak)
N_WQ = 16

#: Floor of g(κ') = (∂F_x/∂κ') / C_κ in the effective relaxation length (past the peak the slope is
#: negative: the deflection is saturated and the slip memory follows the slip quickly).
RELAXATION_SLOPE_MIN = 0.05
#: Shortest longitudinal relaxation time L_eff / V_ref [s]: keeps the transient slip non-stiff for the
#: RK4 step (V_ref h / L_eff ≤ 0.4 at h = 2 ms).
RELAXATION_TIME_MIN = 0.005


@njit(cache=True)
def _ellipse_scale(Fx, Fy, Dx, Dy):
    """Factor onto the friction ellipse (F_x/D_x)² + (F_y/D_y)² ≤ 1; 0 for a wheel without grip."""
    if Dx <= 0.0 or Dy <= 0.0:
        return 0.0
    ex = Fx / Dx
    ey = Fy / Dy
    n2 = ex * ex + ey * ey
    if n2 > 1.0:
        return 1.0 / math.sqrt(n2)
    return 1.0


@njit(cache=True)
def _loads(x, p, F_aero, sum_fxb, fyb_front, fyb_rear, wq):
    """Vertical loads F_z,w (2.6) into ``wq[WQ_FZ]``, from the roll state, the drag ``F_aero`` [N] and the
    body-frame tyre forces: their sum along x (``sum_fxb``, through a_x) and the axle lateral forces
    (``fyb_front``, ``fyb_rear``, at the roll centres) [N]."""
    m = p[P.MASS]
    a = p[P.CG_TO_FRONT]
    b = p[P.CG_TO_REAR]
    L = a + b
    hg = p[P.CG_HEIGHT]
    phi = x[6]
    phid = x[7]
    a_x = (sum_fxb - F_aero) / m
    Fz_st_f = m * GRAVITY * b / (2.0 * L)
    Fz_st_r = m * GRAVITY * a / (2.0 * L)
    d_acc = m * a_x * hg / (2.0 * L)
    d_aero = F_aero * p[P.AERO_CENTRE_HEIGHT] / (2.0 * L)
    d_lat_f = (p[P.ROLL_STIFFNESS_FRONT] * phi + p[P.ROLL_DAMPING_FRONT] * phid
               + fyb_front * p[P.ROLL_CENTRE_FRONT]) / p[P.TRACK_FRONT]
    d_lat_r = (p[P.ROLL_STIFFNESS_REAR] * phi + p[P.ROLL_DAMPING_REAR] * phid
               + fyb_rear * p[P.ROLL_CENTRE_REAR]) / p[P.TRACK_REAR]
    wq[WQ_FZ, 0] = max(Fz_st_f - d_acc - d_aero - d_lat_f, 0.0)
    wq[WQ_FZ, 1] = max(Fz_st_f - d_acc - d_aero + d_lat_f, 0.0)
    wq[WQ_FZ, 2] = max(Fz_st_r + d_acc + d_aero - d_lat_r, 0.0)
    wq[WQ_FZ, 3] = max(Fz_st_r + d_acc + d_aero + d_lat_r, 0.0)


@njit(cache=True)
def _wheel_forces(x, p, wq, final, steady):
    """Slips and transmitted forces of the four wheels at the loads in ``wq[WQ_FZ]`` (rows of ``wq``).

    :param final: the last pass of the load loop: also fill the slips, slip velocities, relaxation
        lengths and slopes the derivative reads (the inner passes need the forces only).
    :param steady: also fill ``WQ_FX_PAC``/``WQ_FY_PAC`` with the steady-state forces at the kinematic
        slips (for the signals; the derivative does not need them).
    :return: ``(Σ F_x,b, F_y,b front axle, F_y,b rear axle)`` [N], body frame.
    """
    m = p[P.MASS]
    a = p[P.CG_TO_FRONT]
    b = p[P.CG_TO_REAR]
    L = a + b
    R0 = p[P.WHEEL_RADIUS]
    kz = p[P.TYRE_RADIAL_STIFFNESS]
    lam = p[P.ROAD_FRICTION]
    Vg = p[P.SLIP_GUARD_SPEED]
    Iw = p[P.WHEEL_INERTIA]
    zeta = p[P.TYRE_DAMPING_RATIO]
    V_low = p[P.TYRE_DAMPING_SPEED]
    LL = p[P.RELAXATION_LONG]
    LT = p[P.RELAXATION_LAT]
    coef_a = p[P.PACEJKA_A:P.PACEJKA_A + 14]
    coef_b = p[P.PACEJKA_B:P.PACEJKA_B + 11]
    u = x[3]
    v = x[4]
    r = x[5]
    delta = x[20]
    cos_d = math.cos(delta)
    sin_d = math.sin(delta)
    sum_fxb = 0.0
    fyb_front = 0.0
    fyb_rear = 0.0
    for w in range(4):
        Fz = wq[WQ_FZ, w]
        Re = max(R0 - Fz / kz, 0.5 * R0)
        if w < 2:
            xw = a
            yw = 0.5 * p[P.TRACK_FRONT] if w == 0 else -0.5 * p[P.TRACK_FRONT]
            cw = cos_d
            sw = sin_d
            m_w = 0.5 * m * b / L  # static share of the body mass [kg]
        else:
            xw = -b
            yw = 0.5 * p[P.TRACK_REAR] if w == 2 else -0.5 * p[P.TRACK_REAR]
            cw = 1.0
            sw = 0.0
            m_w = 0.5 * m * a / L
        uw = u - r * yw
        vw = v + r * xw
        Vx = uw * cw + vw * sw  # wheel-centre velocity along the wheel plane
        Vy = -uw * sw + vw * cw  # and across it
        Rw = Re * x[_OMEGA + w]
        sx = Rw - Vx
        # Transient slips (states, within [-1, 1]; clipped against round-off of the integrator).
        kappa = min(max(x[_KAPPA + w], -1.0), 1.0)
        tan_a = min(max(x[_ALPHA + w], -1.0), 1.0)
        Fx0, Dx = pacejka89_longitudinal(kappa, Fz, coef_b, lam)
        Fy0, Dy = pacejka89_lateral(math.atan(tan_a), Fz, coef_a, lam)
        # Low-speed damping of the tread (Pacejka, Tyre and Vehicle Dynamics, 8.7): viscous forces on
        # the slip velocities, ζ_0 of critical for the wheel-spin mode (longitudinal) and for the wheel's
        # share of the body on its lateral tread spring, faded out by ½ (1 + cos(π V / V_low)).
        Vw = math.sqrt(uw * uw + vw * vw)
        if zeta > 0.0 and Vw < V_low and Fz > 0.0:
            fade = 0.5 * (1.0 + math.cos(math.pi * Vw / V_low))
            fz = Fz * 1e-3
            C_k = 100.0 * (coef_b[3] * fz * fz + coef_b[4] * fz) * math.exp(-coef_b[5] * fz)  # [N]
            C_a = coef_a[3] * math.sin(2.0 * math.atan(fz / coef_a[4])) * (180.0 / math.pi)  # [N/rad]
            Fx0 += fade * 2.0 * zeta * math.sqrt(max(C_k, 0.0) * Iw / LL) / Re * sx
            Fy0 -= fade * 2.0 * zeta * math.sqrt(max(C_a, 0.0) * m_w / LT) * Vy
        sc = _ellipse_scale(Fx0, Fy0, Dx, Dy)
        Fx = sc * Fx0
        Fy = sc * Fy0
        wq[WQ_RE, w] = Re
        wq[WQ_FX, w] = Fx
        wq[WQ_FY, w] = Fy
        if w < 2:
            sum_fxb += Fx * cos_d - Fy * sin_d
            fyb_front += Fx * sin_d + Fy * cos_d
        else:
            sum_fxb += Fx
            fyb_rear += Fy
        if not final:  # an inner pass of the load loop needs the forces only
            continue
        wq[WQ_SIGMA, w] = min(max(sx / max(abs(Rw), abs(Vx), Vg), -1.0), 1.0)
        wq[WQ_ALPHA, w] = math.atan(Vy / max(abs(Vx), Vg))  # = β_w − δ_w for V_x,w > V_g
        wq[WQ_DX, w] = Dx
        wq[WQ_DY, w] = Dy
        wq[WQ_SX, w] = sx
        wq[WQ_VY, w] = Vy
        wq[WQ_VREF, w] = max(abs(Vx), abs(Rw), abs(sx))
        wq[WQ_VREFY, w] = max(abs(Vx), abs(Vy))
        # Relaxation length proportional to the local slope of the characteristic (Pacejka, 7.2: the
        # carcass stiffness C_κ / L_rel,L stays, the slip stiffness falls towards the peak).
        slope, C_k0 = pacejka89_longitudinal_slope(kappa, Fz, coef_b, lam)
        g = slope / C_k0 if C_k0 > 0.0 else 1.0
        wq[WQ_SLOPE, w] = g
        wq[WQ_LEFF, w] = max(LL * min(max(g, RELAXATION_SLOPE_MIN), 1.0),
                             wq[WQ_VREF, w] * RELAXATION_TIME_MIN)
        if steady:
            Fxs, _ = pacejka89_longitudinal(wq[WQ_SIGMA, w], Fz, coef_b, lam)
            Fys, _ = pacejka89_lateral(wq[WQ_ALPHA, w], Fz, coef_a, lam)
            ss = _ellipse_scale(Fxs, Fys, Dx, Dy)
            wq[WQ_FX_PAC, w] = ss * Fxs
            wq[WQ_FY_PAC, w] = ss * Fys
    return sum_fxb, fyb_front, fyb_rear


@njit(cache=True)
def _tyres(x, p, wq, steady=False):
    """Loads, slips and tyre forces of the four wheels of state ``x`` into ``wq`` (N_WQ, 4).

    The loads and the forces depend on each other (load transfer); :data:`LOAD_PASSES` evaluations
    of the forces settle the loop (pass 1 at the loads without the force-dependent transfer).

    :return: F_aero = ½ ρ C_x A_f u |u| [N].
    """
    u = x[3]
    F_aero = 0.5 * p[P.AIR_DENSITY] * p[P.DRAG_AREA] * u * abs(u)
    sum_fxb = 0.0
    fyb_front = 0.0
    fyb_rear = 0.0
    for k in range(LOAD_PASSES):
        _loads(x, p, F_aero, sum_fxb, fyb_front, fyb_rear, wq)
        last = k == LOAD_PASSES - 1
        sum_fxb, fyb_front, fyb_rear = _wheel_forces(x, p, wq, last, steady and last)
    return F_aero


@njit(cache=True, inline='always')
def slip_control_factor(g, g_on):
    """Torque factor of the idealised slip controls (traction control, ABS) from the tyre's normalised
    local slip stiffness g = (∂F_x0/∂κ') / C_κ at its transient slip: 1 while g ≥ g* (``g_on``), falling
    linearly to 0 at the force peak (g = 0). The wheel is held just below its peak whatever the load
    and the road; a static limiter, without the pressure cycles of a real ABS."""
    return min(max(g / g_on, 0.0), 1.0)


@njit(cache=True)
def _rhs(x, rate, pedal, p, h, dx, wq):
    """State derivative of one vehicle into ``dx``.

    :param h: integration step [s], used by the stick condition of the brakes.
    :param wq: (N_WQ, 4) scratch for the per-wheel quantities.
    :return: lateral acceleration a_y = v̇ + r u [m/s²].
    """
    m = p[P.MASS]
    a = p[P.CG_TO_FRONT]
    b = p[P.CG_TO_REAR]
    L = a + b
    Tf = p[P.TRACK_FRONT]
    Tr = p[P.TRACK_REAR]
    Iw = p[P.WHEEL_INERTIA]
    ig = p[P.GEAR_RATIO]
    u = x[3]
    v = x[4]
    r = x[5]
    phi = x[6]
    phid = x[7]
    delta = x[20]
    F_aero = _tyres(x, p, wq)
    cos_d = math.cos(delta)
    sin_d = math.sin(delta)

    # Powertrain and brakes (section 3), with the optional slip controls.
    omega_em = ig * 0.5 * (x[_OMEGA] + x[_OMEGA + 1])
    C_m = 0.5 * p[P.DRIVELINE_EFFICIENCY] * ig * motor_torque(pedal, omega_em, p)
    if p[P.TRACTION_CONTROL] > 0.0 and C_m > 0.0:  # the driven (front) wheel nearer its peak
        g_tc = 1.0
        for w in range(2):
            if x[_KAPPA + w] > 0.0:
                g_tc = min(g_tc, wq[WQ_SLOPE, w])
        C_m *= slip_control_factor(g_tc, p[P.SLIP_CONTROL_SLOPE])
    C_b_total = brake_torque_total(pedal, p)
    bal = p[P.BRAKE_BALANCE_FRONT]
    f0 = p[P.ROLLING_F0]
    f2 = p[P.ROLLING_F2]
    Vs = p[P.STANDSTILL_SPEED]

    sum_fxb = 0.0
    sum_fyb = 0.0
    Mz = 0.0
    for w in range(4):
        Fz = wq[WQ_FZ, w]
        Re = wq[WQ_RE, w]
        Fx = wq[WQ_FX, w]
        Fy = wq[WQ_FY, w]
        # Transient slip (Pacejka, 7.2): L_rel κ̇' = s_x − V_ref κ', the tread deflection u = L_rel κ'.
        dx[_KAPPA + w] = (wq[WQ_SX, w] - wq[WQ_VREF, w] * x[_KAPPA + w]) / wq[WQ_LEFF, w]
        dx[_ALPHA + w] = (wq[WQ_VY, w] - wq[WQ_VREFY, w] * x[_ALPHA + w]) / p[P.RELAXATION_LAT]
        if w < 2:
            xw = a
            yw = 0.5 * Tf if w == 0 else -0.5 * Tf
            fxb = Fx * cos_d - Fy * sin_d
            fyb = Fx * sin_d + Fy * cos_d
            drive = C_m
            C_b = 0.5 * bal * C_b_total
        else:
            xw = -b
            yw = 0.5 * Tr if w == 2 else -0.5 * Tr
            fxb = Fx
            fyb = Fy
            drive = 0.0
            C_b = 0.5 * (1.0 - bal) * C_b_total
        sum_fxb += fxb
        sum_fyb += fyb
        Mz += xw * fyb - yw * fxb
        # Wheel spin (2.9): rolling resistance with a smoothed sign, brake as a stick condition.
        omega = x[_OMEGA + w]
        Rw = Re * omega
        C_rr = Fz * Re * (f0 + f2 * Rw * Rw) * math.tanh(Rw / Vs)
        T_o = drive - C_rr - Fx * Re
        if p[P.ABS] > 0.0 and C_b > 0.0 and x[_KAPPA + w] * u < 0.0:  # braking slip of a moving car
            C_b *= slip_control_factor(wq[WQ_SLOPE, w], p[P.SLIP_CONTROL_SLOPE])
        C_b_eff = 0.0
        if C_b > 0.0:
            C_b_eff = min(max(T_o + Iw * omega / h, -C_b), C_b)
        dx[_OMEGA + w] = (T_o - C_b_eff) / Iw

    # Body (2.8) and roll (2.7).
    a_y = sum_fyb / m
    hphi = p[P.CG_HEIGHT] - (b * p[P.ROLL_CENTRE_FRONT] + a * p[P.ROLL_CENTRE_REAR]) / L
    K = p[P.ROLL_STIFFNESS_FRONT] + p[P.ROLL_STIFFNESS_REAR]
    C = p[P.ROLL_DAMPING_FRONT] + p[P.ROLL_DAMPING_REAR]
    phidd = (m * a_y * hphi * math.cos(phi) + m * GRAVITY * hphi * math.sin(phi) - K * phi
             - C * phid) / (p[P.ROLL_INERTIA] + m * hphi * hphi)
    psi = x[2]
    s, c = math.sin(psi), math.cos(psi)
    dx[0] = u * c - v * s
    dx[1] = u * s + v * c
    dx[2] = r
    dx[3] = (sum_fxb - F_aero) / m + r * v
    dx[4] = a_y - r * u
    dx[5] = Mz / p[P.YAW_INERTIA]
    dx[6] = phid
    dx[7] = phidd
    dx[20] = rate
    return a_y


@njit(cache=True)
def full_derivatives(states, inputs, p, h=MAX_STEP):
    """Batched state derivative ẋ = f(x, u, p).

    :param states: (N, 21) full-model states (see :class:`S`).
    :param inputs: (N, 2) of ``[δ̇ rad/s, pedal]``.
    :param p: parameter vector of :meth:`VehicleParams.to_array`.
    :param h: integration step [s] that the brake stick condition assumes.
    :return: (N, 21) derivatives.
    """
    out = np.empty_like(states)
    wq = np.empty((N_WQ, 4))
    for i in range(states.shape[0]):
        _rhs(states[i], inputs[i, 0], min(max(inputs[i, 1], -1.0), 1.0), p, h, out[i], wq)
    return out


@njit(cache=True)
def full_step(states, commands, p, dt, substeps, deriv):
    """Advance every vehicle by one control interval ``dt`` in place (classic RK4).

    As :func:`~overtake_env.vehicle.dstp.dstp_step`: the steering command becomes an actuator rate
    once per interval and the pedal is clipped to [-1, 1]; both are held over the ``substeps`` RK4
    steps of size h = ``dt / substeps`` (the model's default h is :data:`MAX_STEP`).

    :param states: (N, 21) states, modified in place.
    :param commands: (N, 2) of ``[steer_cmd rad, pedal]``.
    :param p: parameter vector.
    :param dt: control interval [s].
    :param substeps: RK4 steps per interval (≥ 1).
    :param deriv: (N, 21) output: the derivative at the start of the interval with the applied inputs.
    """
    h = dt / substeps
    k1 = np.empty(N_STATES)
    k2 = np.empty(N_STATES)
    k3 = np.empty(N_STATES)
    k4 = np.empty(N_STATES)
    tmp = np.empty(N_STATES)
    wq = np.empty((N_WQ, 4))
    for i in range(states.shape[0]):
        x = states[i]
        rate = steer_rate(x[20], commands[i, 0], dt, p)
        pedal = min(max(commands[i, 1], -1.0), 1.0)
        for sub in range(substeps):
            _rhs(x, rate, pedal, p, h, k1, wq)
            if sub == 0:
                deriv[i, :] = k1
            for j in range(N_STATES):
                tmp[j] = x[j] + 0.5 * h * k1[j]
            _rhs(tmp, rate, pedal, p, h, k2, wq)
            for j in range(N_STATES):
                tmp[j] = x[j] + 0.5 * h * k2[j]
            _rhs(tmp, rate, pedal, p, h, k3, wq)
            for j in range(N_STATES):
                tmp[j] = x[j] + h * k3[j]
            _rhs(tmp, rate, pedal, p, h, k4, wq)
            for j in range(N_STATES):
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@njit(cache=True)
def wheel_quantities(states, p):
    """Per-wheel loads, slips and forces of a batch of states (recomputed, they are not states).

    :param states: (M, 21) states.
    :param p: parameter vector.
    :return: (M, N_WQ, 4): rows ``WQ_FZ`` (F_z,w N), ``WQ_RE`` (R_e m), ``WQ_SIGMA`` (σ),
        ``WQ_ALPHA`` (α_w rad), ``WQ_FX``/``WQ_FY`` (transmitted F_x,w, F_y,w N), ``WQ_FX_PAC``/
        ``WQ_FY_PAC`` (steady-state combined-slip forces at σ, α_w, N), ``WQ_DX``/``WQ_DY`` (ellipse
        semi-axes N), ``WQ_SX``/``WQ_VY`` (slip velocities m/s), ``WQ_VREF``/``WQ_VREFY`` (m/s).
    """
    out = np.empty((states.shape[0], N_WQ, 4))
    for i in range(states.shape[0]):
        _tyres(states[i], p, out[i], True)
    return out


@njit(cache=True)
def _slip_for_force(target, Fz, coef_b, lam):
    """σ with F_x0(σ, F_z) = ``target`` near σ = 0 (Newton on the rising branch)."""
    sigma = 0.0
    for _ in range(40):
        f, _D0 = pacejka89_longitudinal(sigma, Fz, coef_b, lam)
        f2, _D = pacejka89_longitudinal(sigma + 1e-7, Fz, coef_b, lam)
        slope = (f2 - f) / 1e-7
        if slope <= 0.0:
            break
        step = (f - target) / slope
        sigma = min(max(sigma - step, -0.5), 0.5)
        if abs(step) < 1e-13:
            break
    return sigma


@njit(cache=True)
def _initial_states(speed, yaw, p, out):
    """Straight running at ``speed`` [m/s]: wheel spin and transient slips at their quasi-steady
    values (coasting, pedal 0), lateral slips, roll and steering zero."""
    m = p[P.MASS]
    R0 = p[P.WHEEL_RADIUS]
    Iw = p[P.WHEEL_INERTIA]
    coef_b = p[P.PACEJKA_B:P.PACEJKA_B + 11]
    lam = p[P.ROAD_FRICTION]
    wq = np.empty((N_WQ, 4))
    for i in range(out.shape[0]):
        x = out[i]
        x[:] = 0.0
        V = speed[i]
        x[2] = yaw[i]
        x[3] = V
        for w in range(4):
            x[_OMEGA + w] = V / R0
        if V <= 0.0:
            continue
        for _ in range(8):  # fixed point: F_x → a_x → F_z, R_e → F_x
            F_aero = _tyres(x, p, wq)
            sum_fx = 0.0
            for w in range(4):
                sum_fx += wq[WQ_FX, w]
            a_x = (sum_fx - F_aero) / m
            for w in range(4):
                Fz = wq[WQ_FZ, w]
                Re = wq[WQ_RE, w]
                Rw = V
                C_rr = Fz * Re * (p[P.ROLLING_F0] + p[P.ROLLING_F2] * Rw * Rw) * math.tanh(
                    Rw / p[P.STANDSTILL_SPEED])
                # I_w ω̇ = −C_rr − F_x R_e with ω̇ = a_x / R_e (the wheel decelerates with the car).
                target = -(C_rr + Iw * a_x / Re) / Re
                sigma = _slip_for_force(target, Fz, coef_b, lam)
                if sigma < 0.0:
                    x[_OMEGA + w] = V * (1.0 + sigma) / Re
                else:
                    x[_OMEGA + w] = V / ((1.0 - sigma) * Re)
                x[_KAPPA + w] = sigma  # the transient slip at its steady value


def full_initial_state(params: VehicleParams, speed: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 21) states of straight running at ``speed`` [m/s] with heading ``yaw`` [rad].

    Quasi-steady coasting: every wheel spins at the slip that makes its transient-slip force balance its
    rolling resistance and its share of the deceleration, the loads include that deceleration and
    the aerodynamic drag, so a car started with pedal 0 just coasts (no start transient).
    """
    speed = np.ascontiguousarray(speed, dtype=np.float64)
    yaw = np.ascontiguousarray(yaw, dtype=np.float64)
    out = np.empty((len(speed), N_STATES))
    _initial_states(speed, yaw, params.to_array(), out)
    return out


def full_signals(states: np.ndarray, deriv: np.ndarray, params: VehicleParams
                 ) -> dict[str, np.ndarray]:
    """Signals of a batch of full-model states (leading dims preserved, per-wheel axis last).

    Adds to the common signals ``roll`` [rad], ``roll_rate`` [rad/s] and, with a trailing axis of 4
    (FL, FR, RL, RR), ``wheel_speed`` ω_w [rad/s], ``slip_ratio`` σ, ``slip_angle`` α_w [rad],
    ``Fx``, ``Fy`` (transmitted wheel-frame forces, N), ``Fz`` [N], ``Fx_pacejka``, ``Fy_pacejka``
    (combined-slip targets, N), ``Dx``, ``Dy`` (ellipse semi-axes, N).
    """
    lead = states.shape[:-1]
    flat = np.ascontiguousarray(states.reshape(-1, N_STATES))
    wq = wheel_quantities(flat, params.to_array()).reshape(*lead, N_WQ, 4)
    return {
        **body_signals(states, deriv, S.STEER, coupled=True),
        "roll": states[..., S.ROLL],
        "roll_rate": states[..., S.ROLL_RATE],
        "wheel_speed": states[..., _OMEGA:_OMEGA + 4],
        "slip_ratio": wq[..., WQ_SIGMA, :],
        "slip_angle": wq[..., WQ_ALPHA, :],
        "Fx": wq[..., WQ_FX, :],
        "Fy": wq[..., WQ_FY, :],
        "Fz": wq[..., WQ_FZ, :],
        "Fx_pacejka": wq[..., WQ_FX_PAC, :],
        "Fy_pacejka": wq[..., WQ_FY_PAC, :],
        "Dx": wq[..., WQ_DX, :],
        "Dy": wq[..., WQ_DY, :],
    }


@njit(cache=True)
def full_repeat(states, commands, p, dt, substeps, deriv, n):
    """``n`` consecutive :func:`full_step` intervals in one call (identical results)."""
    for _ in range(n):
        full_step(states, commands, p, dt, substeps, deriv)


#: the full model, for the registry (:func:`overtake_env.vehicle.get_model`)
MODEL = VehicleModel(
    name="full",
    state_names=tuple(m.name.lower() for m in S),
    max_step=MAX_STEP,
    initial_state=full_initial_state,
    step_fn=full_step,
    signals_fn=full_signals,
    repeat_fn=full_repeat,
)
