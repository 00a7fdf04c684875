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
 12–15   F_x,w        N        lagged longitudinal tyre force (wheel frame), FL..RR
 16–19   F_y,w        N        lagged lateral tyre force (wheel frame), FL..RR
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
  R_e ω / V_x,w − 1 (braking); the guard makes σ = 0 at standstill and σ → +1 for a wheel spinning
  on a car that stands still. R_e = R_0 − F_z / k_z (kept ≥ R_0 / 2).
* Pure-slip forces F_x0(σ, F_z), F_y0(α, F_z): Pacejka '89 of :mod:`overtake_env.vehicle.tyres`
  (2.3). Combined slip (2.4), rule: when (F_x0/D_x)² + (F_y0/D_y)² > 1 both are scaled by the same
  factor onto the ellipse (direction kept); a wheel without grip (D = 0) gets exactly 0.
* Relaxation (2.5): Ḟ_x,w = (F_x,Pac − F_x,w) V_cr,w / L_rel,L, Ḟ_y,w = (F_y,Pac − F_y,w) V_cr,w / L_rel,T,
  V_cr,w = max(sqrt(u_w² + v_w²), |R_e ω|, ``relaxation_min_speed``). The tread speed |R_e ω| is
  an addition to the doc (equal to the wheel-centre speed for a rolling wheel, so it changes only
  spinning wheels): the relaxation length is a distance travelled by the tread through the contact
  patch, and without it a wheel launched at full pedal from standstill spins up for
  L_rel,L / V_min = 0.2 s before its force builds, runs past the slip peak and keeps spinning
  (0–100 km/h 10 % slower than with it, σ = 1 at launch). With different relaxation lengths the
  lagged pair may leave the ellipse (e.g. a jump from pure cornering to pure braking: F_x follows
  2.5 times faster than F_y decays), and it also may when F_z falls faster than the force relaxes.
  The force **transmitted** to the wheel and the body is therefore the lagged pair projected onto the
  ellipse of the current load (the same rule as above): it never exceeds the ellipse and a lifted
  wheel transmits nothing at once, while the lag state keeps its memory.
* Vertical loads (2.6): F_z,w = F_z,st + ΔF_z,acc + ΔF_z,aero + ΔF_z,lat, clamped at 0. The seed
  takes a_x from the previous step to break an algebraic loop; here the loop does not arise: the
  lagged forces are states, so a_x = (Σ F_x,b − F_aero) / m and the axle lateral forces of ΔF_z,lat
  (body-frame F_y,b of the lagged forces, at the roll centres) are functions of the current state.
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

Integrator (chosen by measurement). The stiffest modes are the wheel-spin / longitudinal-force
pairs: I_w ω̇ = −R_e F_x with the force lag gives s² + (V / L_rel,L) s + C_σ R_e² / (I_w L_rel,L) = 0,
ω_n ≈ 235 rad/s at any speed (slip stiffness C_σ ≈ 1.15e5 N per unit slip), up to ≈ 740 rad/s at
standstill where the slip guard V_g raises the slip gain; the relaxation lags alone have
1/τ = V / L_rel ≤ 300 1/s. Measured (scratch study, this shared 2-core machine) against a reference
with h = 0.1 ms, maximum error over (1) an 80 km/h sine lane change (δ̂ = 0.03 rad, 3 s),
(2) a full stop from 100 km/h on λ_μ = 0.3 with locked wheels and standstill after it, (3) a launch
from standstill with full pedal and full steer; cost of one car stepped at 100 Hz:

=======  ========================  ===========  ============  ===========  ==================
 h [ms]   scheme                    (1) |ΔY| m   (2) |Δu| m/s  (3) |ΔX| m   cost [ms per sim s]
=======  ========================  ===========  ============  ===========  ==================
 0.5      RK4                       3e-12        1e-06         —            4.3
 1.0      RK4                       3e-11        2e-05         —            2.2
 2.0      RK4                       2e-10        2e-04         3e-03        1.3 – 1.5
 2.5      RK4                       1e-09        1e-03         4e-03        1.0
 5.0      RK4                       5e-08        5e-03         1e-02        0.55
 2.0      linearly implicit Euler   1e-02        3e-02         —            1.2
 5.0      linearly implicit Euler   3e-02        5e-02         —            0.45
=======  ========================  ===========  ============  ===========  ==================

("—": not run). The linearly implicit (Rosenbrock–Euler) scheme treats each wheel's (ω, F_x) pair
with a 2×2 implicit solve and F_y with its exact decay, the body explicitly; it is first order, so
at equal cost it is 10⁷ times less accurate than RK4 on the lane change: the stiff modes (λ h ≤ 1.5
at h = 2 ms, inside RK4's stability region of 2.8 on the imaginary axis) are not stiff enough to
pay for implicitness. The errors at standstill (2, 3) are first order whatever the scheme: the slip
guard and the brake stick condition are not smooth. Chosen: **RK4, h = 2 ms** (5 substeps per
10 ms control interval), about 700 times faster than real time for one car; 5 ms still runs but
is 25 times less accurate when braking.

Known limitation of the force-lag relaxation at standstill: when a car with locked wheels stops, the
lagged braking force decays over L_rel,L / V_min = 0.2 s instead of vanishing, so the car rocks back
by ≈ 7 cm (peak −0.47 m/s on λ_μ = 1) and settles within ≈ 2 s; a larger ``relaxation_min_speed``
shortens this.
"""

from __future__ import annotations

import enum
import math

import numpy as np
from numba import njit

from overtake_env.vehicle.base import VehicleModel, body_signals
from overtake_env.vehicle.params import GRAVITY, P, VehicleParams
from overtake_env.vehicle.powertrain import brake_torque_total, motor_torque, steer_rate
from overtake_env.vehicle.tyres import pacejka89_lateral, pacejka89_longitudinal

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
    """Index of each full-model state (wheel blocks start at OMEGA_FL, FX_FL, FY_FL)."""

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
    FX_FL = 12
    FX_FR = 13
    FX_RL = 14
    FX_RR = 15
    FY_FL = 16
    FY_FR = 17
    FY_RL = 18
    FY_RR = 19
    STEER = 20


N_STATES = 21
# Plain ints for the kernels (offsets of the per-wheel blocks).
_OMEGA = 8
_FX = 12
_FY = 16

# Rows of the per-wheel scratch array filled by _tyres (shape (N_WQ, 4)).
WQ_FZ = 0  # F_z,w [N]
WQ_RE = 1  # R_e [m]
WQ_SIGMA = 2  # σ [-]
WQ_ALPHA = 3  # α_w [rad]
WQ_FX = 4  # transmitted F_x,w [N] (lagged, projected on the ellipse)
WQ_FY = 5  # transmitted F_y,w [N]
WQ_FX_PAC = 6  # F_x,Pac [N], combined-slip target of the lag
WQ_FY_PAC = 7  # F_y,Pac [N]
WQ_DX = 8  # D_x, ellipse semi-axis [N]
WQ_DY = 9  # D_y [N]
WQ_VCR = 10  # relaxation speed max(V_cr,w, |R_e ω|, V_min) [m/s]
N_WQ = 11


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
def _tyres(x, p, wq):
    """Loads, slips and tyre forces of the four wheels of state ``x`` into ``wq`` (N_WQ, 4).

    :return: F_aero = ½ ρ C_x A_f u |u| [N].
    """
    m = p[P.MASS]
    a = p[P.CG_TO_FRONT]
    b = p[P.CG_TO_REAR]
    L = a + b
    hg = p[P.CG_HEIGHT]
    Tf = p[P.TRACK_FRONT]
    Tr = p[P.TRACK_REAR]
    R0 = p[P.WHEEL_RADIUS]
    kz = p[P.TYRE_RADIAL_STIFFNESS]
    lam = p[P.ROAD_FRICTION]
    Vg = p[P.SLIP_GUARD_SPEED]
    Vmin = p[P.RELAXATION_MIN_SPEED]
    coef_a = p[P.PACEJKA_A:P.PACEJKA_A + 14]
    coef_b = p[P.PACEJKA_B:P.PACEJKA_B + 11]

    u = x[3]
    v = x[4]
    r = x[5]
    phi = x[6]
    phid = x[7]
    delta = x[20]
    cos_d = math.cos(delta)
    sin_d = math.sin(delta)
    F_aero = 0.5 * p[P.AIR_DENSITY] * p[P.DRAG_AREA] * u * abs(u)

    # Load transfer from the lagged forces (states): a_x and the axle lateral forces (body frame).
    sum_fxb = 0.0
    fyb_front = 0.0
    fyb_rear = 0.0
    for w in range(4):
        Fx = x[_FX + w]
        Fy = x[_FY + w]
        if w < 2:
            sum_fxb += Fx * cos_d - Fy * sin_d
            fyb_front += Fx * sin_d + Fy * cos_d
        else:
            sum_fxb += Fx
            fyb_rear += Fy
    a_x = (sum_fxb - F_aero) / m
    Fz_st_f = m * GRAVITY * b / (2.0 * L)
    Fz_st_r = m * GRAVITY * a / (2.0 * L)
    d_acc = m * a_x * hg / (2.0 * L)
    d_aero = F_aero * p[P.AERO_CENTRE_HEIGHT] / (2.0 * L)
    d_lat_f = (p[P.ROLL_STIFFNESS_FRONT] * phi + p[P.ROLL_DAMPING_FRONT] * phid
               + fyb_front * p[P.ROLL_CENTRE_FRONT]) / Tf
    d_lat_r = (p[P.ROLL_STIFFNESS_REAR] * phi + p[P.ROLL_DAMPING_REAR] * phid
               + fyb_rear * p[P.ROLL_CENTRE_REAR]) / Tr
    wq[WQ_FZ, 0] = max(Fz_st_f - d_acc - d_aero - d_lat_f, 0.0)
    wq[WQ_FZ, 1] = max(Fz_st_f - d_acc - d_aero + d_lat_f, 0.0)
    wq[WQ_FZ, 2] = max(Fz_st_r + d_acc + d_aero - d_lat_r, 0.0)
    wq[WQ_FZ, 3] = max(Fz_st_r + d_acc + d_aero + d_lat_r, 0.0)

    for w in range(4):
        Fz = wq[WQ_FZ, w]
        Re = max(R0 - Fz / kz, 0.5 * R0)
        if w < 2:
            xw = a
            yw = 0.5 * Tf if w == 0 else -0.5 * Tf
            cw = cos_d
            sw = sin_d
        else:
            xw = -b
            yw = 0.5 * Tr if w == 2 else -0.5 * Tr
            cw = 1.0
            sw = 0.0
        uw = u - r * yw
        vw = v + r * xw
        Vx = uw * cw + vw * sw  # wheel-centre velocity along the wheel plane
        Vy = -uw * sw + vw * cw  # and across it
        alpha = math.atan(Vy / max(abs(Vx), Vg))  # = β_w − δ_w for V_x,w > V_g
        Rw = Re * x[_OMEGA + w]
        den = max(abs(Rw), abs(Vx), Vg)
        sigma = min(max((Rw - Vx) / den, -1.0), 1.0)
        Fx0, Dx = pacejka89_longitudinal(sigma, Fz, coef_b, lam)
        Fy0, Dy = pacejka89_lateral(alpha, Fz, coef_a, lam)
        s_pac = _ellipse_scale(Fx0, Fy0, Dx, Dy)
        Fx_lag = x[_FX + w]
        Fy_lag = x[_FY + w]
        s_lag = _ellipse_scale(Fx_lag, Fy_lag, Dx, Dy)
        wq[WQ_RE, w] = Re
        wq[WQ_SIGMA, w] = sigma
        wq[WQ_ALPHA, w] = alpha
        wq[WQ_FX, w] = s_lag * Fx_lag
        wq[WQ_FY, w] = s_lag * Fy_lag
        wq[WQ_FX_PAC, w] = s_pac * Fx0
        wq[WQ_FY_PAC, w] = s_pac * Fy0
        wq[WQ_DX, w] = Dx
        wq[WQ_DY, w] = Dy
        # Relaxation speed: the wheel-centre speed V_cr,w, or the tread speed |R_e ω| of a spinning
        # wheel if larger (see the module docstring), clamped below by V_min.
        wq[WQ_VCR, w] = max(math.sqrt(uw * uw + vw * vw), abs(Rw), Vmin)
    return F_aero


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

    # Powertrain and brakes (section 3).
    omega_em = ig * 0.5 * (x[_OMEGA] + x[_OMEGA + 1])
    C_m = 0.5 * p[P.DRIVELINE_EFFICIENCY] * ig * motor_torque(pedal, omega_em, p)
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
        Vcr = wq[WQ_VCR, w]
        dx[_FX + w] = (wq[WQ_FX_PAC, w] - x[_FX + w]) * Vcr / p[P.RELAXATION_LONG]
        dx[_FY + w] = (wq[WQ_FY_PAC, w] - x[_FY + w]) * Vcr / p[P.RELAXATION_LAT]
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
        ``WQ_FY_PAC`` (combined-slip Pacejka targets N), ``WQ_DX``/``WQ_DY`` (ellipse semi-axes N),
        ``WQ_VCR`` (clamped V_cr,w m/s).
    """
    out = np.empty((states.shape[0], N_WQ, 4))
    for i in range(states.shape[0]):
        _tyres(states[i], p, out[i])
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
    """Straight running at ``speed`` [m/s]: wheel spin and longitudinal forces at their quasi-steady
    values (coasting, pedal 0), lateral forces, roll and steering zero."""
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
                sum_fx += x[_FX + w]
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
                x[_FX + w] = pacejka89_longitudinal(sigma, Fz, coef_b, lam)[0]


def full_initial_state(params: VehicleParams, speed: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 21) states of straight running at ``speed`` [m/s] with heading ``yaw`` [rad].

    Quasi-steady coasting: every wheel spins at the slip that makes its lagged force balance its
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
