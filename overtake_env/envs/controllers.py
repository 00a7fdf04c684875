"""Lane and speed controllers of the discrete meta-actions (and of the rule-based baseline).

They act through the same vehicle model as any agent: they only produce ``[steer_cmd, pedal]``,
which then goes through the steering actuator and the powertrain. Scalar numba kernels, used by the
environment's compiled step, with numpy wrappers for agents.

Lateral (cascaded, after highway-env's controller, with the physics of a real car):

    v_lat = clip((d_target − d) / τ_lat, ±v_lat,max)          lateral speed wanted [m/s]
    ψ_ref = asin(v_lat / V)                                    heading wanted relative to the road
    r_ref = V κ_road + (ψ_ref − ψ_err) / τ_ψ                   yaw rate wanted [rad/s]
    δ     = atan(L r_ref / V) (1 + K V²)                       kinematic + understeer compensation
    |δ|  ≤ a_y,max L (1 + K V²) / V²                           lateral acceleration cap

Longitudinal: ``pedal = steady_pedal(V_target) + k_v (V_target − V)``, clipped to
[−``max_brake_pedal``, 1]: braking harder while changing lanes unloads the rear axle and spins the car.
"""

from __future__ import annotations

import enum
import math
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from overtake_env.envs.config import ActionConfig
from overtake_env.envs.state import EF, EI, G
from overtake_env.tables import pack
from overtake_env.traffic.columns import EG, TB, TF, TI
from overtake_env.traffic.geometry import curvature_at
from overtake_env.traffic.kernels import insertion_sort
from overtake_env.vehicle.params import VehicleParams
from overtake_env.vehicle.powertrain import steady_pedal_p

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from overtake_env.traffic import Road

__all__ = [
    "FOLLOW",
    "LC",
    "MANOEUVRES",
    "PASS",
    "M",
    "controller_kernel",
    "idm_target_speed",
    "lane_steering",
    "lane_steering_scalar",
    "lateral_kernel",
    "lateral_span",
    "manoeuvre_constants",
    "manoeuvre_kernel",
    "speed_pedal",
    "speed_pedal_scalar",
]


@njit(cache=True, inline='always')
def lane_steering_scalar(d, d_target, heading_error, speed, curvature, L, K, max_steer, tau_lat,
                         v_lat_max, tau_psi, ay_max):
    """Road-wheel steering command δ [rad] toward the lateral offset ``d_target`` [m].

    :param d: lateral offset of the ego [m], left positive; ``heading_error`` ψ − ψ_road [rad];
        ``speed`` V [m/s]; ``curvature`` κ of the road [1/m]; ``L`` wheelbase [m]; ``K`` understeer
        gradient [s²/m²]; ``max_steer`` δ_max [rad]; the constants of :class:`ActionConfig`.
    """
    V = max(speed, 1.0)
    v_lat = min(max((d_target - d) / tau_lat, -v_lat_max), v_lat_max)
    psi_ref = math.asin(min(max(v_lat / V, -0.5), 0.5))
    r_ref = V * curvature + (psi_ref - heading_error) / tau_psi
    gain = 1.0 + K * V * V
    delta = math.atan(L * r_ref / V) * gain
    cap = min(ay_max * L * gain / (V * V), max_steer)
    return min(max(delta, -cap), cap)


@njit(cache=True, inline='always')
def speed_pedal_scalar(speed, target, p, gain, max_brake):
    """Pedal ∈ [−max_brake, 1] tracking ``target`` [m/s]: feed-forward plus ``gain`` × speed error."""
    return min(max(steady_pedal_p(target, p) + gain * (target - speed), -max_brake), 1.0)


class LC(enum.IntEnum):
    """Entries of the lane and speed controllers' constant vector (:func:`controller_constants`)."""

    TAU_LAT = 0            # τ_lat [s]
    MAX_LATERAL_SPEED = 1  # v_lat,max [m/s]
    TAU_PSI = 2            # τ_ψ [s]
    MAX_LATERAL_ACCEL = 3  # a_y,max [m/s²]
    SPEED_GAIN = 4         # k_v [1/(m/s)]
    MAX_BRAKE_PEDAL = 5
    WHEELBASE = 6          # L [m] (the ego's)
    UNDERSTEER = 7         # K [s²/m²] (the ego's understeer gradient)
    MAX_STEER = 8          # δ_max [rad]


#: Where each :class:`LC` entry comes from: the ``action`` block, or the ego's parameters.
_LC_SOURCE = {LC.TAU_LAT: "action.lateral_time_constant", LC.MAX_LATERAL_SPEED: "action.max_lateral_speed",
              LC.TAU_PSI: "action.heading_time_constant", LC.MAX_LATERAL_ACCEL: "action.max_lateral_accel",
              LC.SPEED_GAIN: "action.speed_gain", LC.MAX_BRAKE_PEDAL: "action.max_brake_pedal",
              LC.WHEELBASE: "params.wheelbase", LC.UNDERSTEER: "params.understeer_gradient",
              LC.MAX_STEER: "params.max_steer"}


@njit(cache=True, inline='always')
def _lane_steer(e, x, fs, fd, fhe, d_target, seg, c):
    """δ command [rad] of environment e toward ``d_target`` [m] (the :class:`LC` vector ``c``)."""
    return lane_steering_scalar(fd[e], d_target, fhe[e], x[e, 3], curvature_at(fs[e], seg),
                                c[LC.WHEELBASE], c[LC.UNDERSTEER], c[LC.MAX_STEER], c[LC.TAU_LAT],
                                c[LC.MAX_LATERAL_SPEED], c[LC.TAU_PSI], c[LC.MAX_LATERAL_ACCEL])


@njit(cache=True, inline='always')
def _lane_command(e, x, fs, fd, fhe, d_target, v_target, seg, p, c, commands):
    """[δ command, pedal] of environment e toward ``d_target`` [m] at ``v_target`` [m/s]."""
    commands[e, 0] = _lane_steer(e, x, fs, fd, fhe, d_target, seg, c)
    commands[e, 1] = speed_pedal_scalar(x[e, 3], v_target, p, c[LC.SPEED_GAIN], c[LC.MAX_BRAKE_PEDAL])


@njit(cache=True)
def controller_kernel(x, ef, d_target, v_target, seg, p, c, commands):
    """Commands (E, 2) of the lane and speed controllers for every environment: toward the lateral
    offsets ``d_target`` (E,) [m] at the speeds ``v_target`` (E,) [m/s]; ``ef`` the episode table
    (Frenet pose), ``p`` the vehicle vector, ``c`` the :class:`LC` vector."""
    fs, fd, fhe = ef[EF.FRENET_S], ef[EF.FRENET_D], ef[EF.HEADING_ERROR]
    for e in range(x.shape[0]):
        _lane_command(e, x, fs, fd, fhe, d_target[e], v_target[e], seg, p, c, commands)


def lateral_span(road: Road) -> tuple[float, float]:
    """(d_home, d_pass) [m]: the span of the lateral target of ``action.type: lateral``, from the centre
    of the home lane to that of the passing lane furthest left (rural road: the oncoming lane; highway:
    the leftmost lane). ``road`` is a :class:`~overtake_env.traffic.Road`."""
    far = road.lanes_forward - 1 if road.lanes_forward > 1 else min(road.home_lane + 1, road.n_lanes - 1)
    return float(road.lane_center(road.home_lane)), float(road.lane_center(far))


@njit(cache=True)
def lateral_kernel(x, ef, seg, c, commands):
    """Steering commands (E,) of ``action.type: lateral`` into ``commands[:, 0]``: the lane controller
    toward the lateral offset ``ef[EF.LATERAL_TARGET]`` [m]; the pedal (``commands[:, 1]``) is the
    agent's own."""
    fs, fd, fhe, target = ef[EF.FRENET_S], ef[EF.FRENET_D], ef[EF.HEADING_ERROR], ef[EF.LATERAL_TARGET]
    for e in range(x.shape[0]):
        commands[e, 0] = _lane_steer(e, x, fs, fd, fhe, target[e], seg, c)


class M(enum.IntEnum):
    """Entries of the manoeuvre controller's constant vector (:func:`manoeuvre_constants`)."""

    PASS_OVERSPEED = 0     # v_pass = v_lim + this [m/s]
    TIME_HEADWAY = 1       # T [s] of the IDM while following
    MIN_GAP = 2            # s0 [m]
    MAX_ACCEL = 3          # a_max [m/s²]
    COMFORT_DECEL = 4      # b [m/s²]
    SPEED_HORIZON = 5      # [s] target speed = V + a_IDM · horizon
    MERGE_GAP_FRONT = 6    # [m] bumper gap ahead in the home lane needed to merge back
    MERGE_GAP_REAR = 7     # [m] bumper gap behind, plus MERGE_TIME_REAR s of closing speed
    MERGE_TIME_REAR = 8    # [s]
    ABORT_SPEED_DROP = 9   # [m/s] fall back to this far below the vehicle beside when aborting
    SPEED_LIMIT = 10       # v_lim [m/s] (the road's)
    PULL_OUT_TIME = 11     # [s] PASS pulls out once the gap < Δv · this + PULL_OUT_GAP (a flying start)
    PULL_OUT_GAP = 12      # [m]


#: Manoeuvre actions (``action.type: manoeuvre``).
FOLLOW, PASS = range(2)
MANOEUVRES = ("FOLLOW", "PASS")


#: Where each :class:`M` entry comes from in the ``action`` block (and the road's v_lim).
_M_SOURCE = {M.PASS_OVERSPEED: "action.pass_overspeed", M.TIME_HEADWAY: "action.follow_time_headway",
             M.MIN_GAP: "action.follow_min_gap", M.MAX_ACCEL: "action.follow_max_accel",
             M.COMFORT_DECEL: "action.follow_comfortable_decel", M.SPEED_HORIZON: "action.speed_horizon",
             M.MERGE_GAP_FRONT: "action.merge_gap_front", M.MERGE_GAP_REAR: "action.merge_gap_rear",
             M.MERGE_TIME_REAR: "action.merge_time_rear", M.ABORT_SPEED_DROP: "action.abort_speed_drop",
             M.SPEED_LIMIT: "speed_limit", M.PULL_OUT_TIME: "action.pull_out_time",
             M.PULL_OUT_GAP: "action.pull_out_gap"}


def manoeuvre_constants(cfg: ActionConfig, speed_limit: float) -> np.ndarray:
    """The vector of :class:`M` entries from an :class:`ActionConfig` and the road's v_lim [m/s]."""
    return pack(M, _M_SOURCE, SimpleNamespace(action=cfg, speed_limit=speed_limit))


@njit(cache=True, inline='always')
def idm_target_speed(V, v_des, gap, v_leader, mc):
    """Target speed [m/s] of IDM car-following: V + a · horizon, a = a_max [1 − (V / v_des)^4 − (s* / g)²],
    s* = s0 + max(0, V T + V (V − v_l) / (2 sqrt(a_max b))); ``gap`` g = inf for a free road."""
    a_max = mc[M.MAX_ACCEL]
    acc = a_max * (1.0 - (V / max(v_des, 1.0)) ** 4)
    if math.isfinite(gap):
        s_star = mc[M.MIN_GAP] + max(0.0, V * mc[M.TIME_HEADWAY] + V * (V - v_leader)
                                     / (2.0 * math.sqrt(a_max * mc[M.COMFORT_DECEL])))
        acc -= a_max * (s_star / max(gap, 0.1)) ** 2
    return min(max(V + acc * mc[M.SPEED_HORIZON], 0.0), v_des)


@njit(cache=True, inline='always')
def _nearest_slot(e, s_e, half, V, tr_s, tr_speed, tr_dir, tr_lane, tr_target, tr_len, tr_active, home_lane,
                  mc, slot_s, slot_j):
    """The free slot of the home lane nearest to the ego (a gap between two same-direction vehicles
    long enough for the ego plus ``merge_gap_rear`` (+ ``merge_time_rear`` · closing speed) behind and
    ``merge_gap_front`` ahead) on the ego's side of the nearest home-lane vehicle: ahead of it when the
    ego's centre is ahead of its centre, else behind. Returns (Δ, g, v): how far the ego must move along
    the road to fit
    it (0: it fits now, > 0 forward, < 0 back) [m], and the bumper gap to and speed of the slot's
    leader (inf, 0 for none)."""
    N = tr_s.shape[1]
    n = 0
    for j in range(N):
        in_home = tr_lane[e, j] == home_lane or tr_target[e, j] == home_lane
        if tr_active[e, j] and tr_dir[e, j] > 0 and in_home and abs(tr_s[e, j] - s_e) < 300.0:
            slot_s[n] = tr_s[e, j]
            slot_j[n] = j
            n += 1
    insertion_sort(slot_s, slot_j, n)
    rear, front = s_e - half, s_e + half
    # the direction is the side of the nearest vehicle the ego is on (ahead of its centre: forward), so
    # that falling back or pulling ahead, once begun, is kept until the ego is back
    forward = True
    nearest = np.inf
    for k in range(n):
        if abs(slot_s[k] - s_e) < nearest:
            nearest = abs(slot_s[k] - s_e)
            forward = s_e >= slot_s[k]
    best_cost, best_delta, best_k = np.inf, 0.0, -1
    for k in range(n + 1):  # between vehicle k - 1 (behind) and k (ahead)
        lo = -np.inf
        if k > 0:
            jb = slot_j[k - 1]
            lo = tr_s[e, jb] + 0.5 * tr_len[e, jb] + mc[M.MERGE_GAP_REAR]
            if forward:  # returning ahead of it: also room for its closing speed
                lo += mc[M.MERGE_TIME_REAR] * max(tr_speed[e, jb] - V, 0.0)
        hi = np.inf
        if k < n:
            ja = slot_j[k]
            hi = tr_s[e, ja] - 0.5 * tr_len[e, ja] - mc[M.MERGE_GAP_FRONT]
        if hi - lo < 2.0 * half:
            continue
        if rear < lo:
            delta = lo - rear
        elif front > hi:
            delta = hi - front
        else:
            delta = 0.0
        if delta != 0.0 and (delta > 0.0) != forward:
            continue
        if abs(delta) < best_cost:
            best_cost, best_delta, best_k = abs(delta), delta, k
    if best_k < 0 or best_k >= n:
        return best_delta, np.inf, 0.0
    ja = slot_j[best_k]
    return best_delta, tr_s[e, ja] - 0.5 * tr_len[e, ja] - front, tr_speed[e, ja]


@njit(cache=True)
def manoeuvre_kernel(x, ef, ei, eg, tf, ti, tb, lane_centers, geo, seg, p, c, mc, commands):
    """Commands (E, 2) of the manoeuvre actions: the ``ei`` column MODES (E,), FOLLOW or PASS.

    PASS: to the passing lane (one left of the home lane) at v_pass = v_lim + ``pass_overspeed``,
    IDM-following any same-direction vehicle ahead in it and, while the ego still overlaps the home
    lane, the one ahead there (it pulls out without running into the vehicle it passes). Oncoming
    vehicles are not avoided: choosing when to pass is the agent's decision.
    FOLLOW in the home lane: IDM car-following at v_lim. FOLLOW from the passing lane: back into the
    home lane once its slot is free (bumper gap ahead ≥ ``merge_gap_front`` and behind ≥
    ``merge_gap_rear`` + ``merge_time_rear`` · closing speed); until then the ego keeps its lane and
    either completes the pass at v_pass (its centre ahead of the vehicle beside) or aborts, falling
    back to ``abort_speed_drop`` below that vehicle's speed to merge behind it.
    Steering and pedal come from :func:`lane_steering_scalar` and :func:`speed_pedal_scalar`.
    The state comes from the episode, ego and traffic tables, the constants from the :class:`LC`
    vector ``c``, the :class:`M` vector ``mc`` and the road vector ``geo``.
    """
    fs, fd, fhe = ef[EF.FRENET_S], ef[EF.FRENET_D], ef[EF.HEADING_ERROR]
    modes, lane = ei[EI.MODES], ei[EI.LANE]
    ego_L = eg[EG.LENGTH]
    tr_s, tr_speed, tr_len = tf[TF.S], tf[TF.SPEED], tf[TF.LENGTH]
    tr_dir, tr_lane, tr_target, tr_active = ti[TI.DIRECTION], ti[TI.LANE], ti[TI.TARGET_LANE], tb[TB.ACTIVE]
    lane_width = geo[G.LANE_WIDTH]
    home_lane = int(geo[G.HOME_LANE])
    N = tr_s.shape[1]
    n_lanes = lane_centers.shape[0]
    pass_lane = min(home_lane + 1, n_lanes - 1)
    v_lim = mc[M.SPEED_LIMIT]
    v_pass = v_lim + mc[M.PASS_OVERSPEED]
    slot_s = np.empty(N)
    slot_j = np.empty(N, dtype=np.int64)
    for e in range(x.shape[0]):
        V = x[e, 3]
        s_e = fs[e]
        d_e = fd[e]
        half = 0.5 * ego_L[e]
        overlaps_home = abs(d_e - lane_centers[home_lane]) < 0.5 * lane_width + 0.9
        # nearest same-direction vehicles ahead in the home lane and in the passing lane (bumper gaps)
        g_home, v_home = np.inf, 0.0
        g_pass, v_pass_lead = np.inf, 0.0
        for j in range(N):
            if not tr_active[e, j] or tr_dir[e, j] < 0:
                continue
            ds = tr_s[e, j] - s_e
            g = abs(ds) - 0.5 * tr_len[e, j] - half
            in_home = tr_lane[e, j] == home_lane or tr_target[e, j] == home_lane
            in_pass = tr_lane[e, j] == pass_lane or tr_target[e, j] == pass_lane
            if ds > 0.0:
                if in_home and g < g_home and ds > 0.5 * tr_len[e, j]:
                    g_home, v_home = g, tr_speed[e, j]
                if in_pass and g < g_pass:
                    g_pass, v_pass_lead = g, tr_speed[e, j]
        ego_home = lane[e] == home_lane and abs(d_e - lane_centers[home_lane]) < 0.5
        if (modes[e] == PASS and pass_lane != home_lane and ego_home and math.isfinite(g_home)
                and g_home > max(V - v_home, 0.0) * mc[M.PULL_OUT_TIME] + mc[M.PULL_OUT_GAP]):
            # a flying start: close up on the slower leader in the home lane at full acceleration
            d_target = lane_centers[home_lane]
            v_target = v_pass
        elif modes[e] == PASS and pass_lane != home_lane:
            d_target = lane_centers[pass_lane]  # full acceleration to v_pass unless someone is ahead
            v_target = v_pass if not math.isfinite(g_pass) else idm_target_speed(V, v_pass, g_pass,
                                                                                 v_pass_lead, mc)
            if overlaps_home and math.isfinite(g_home):
                # pulling out behind the vehicle ahead: do not close on it faster than the ego clears its
                # lane (the body clears it past the lane line + half a car width, at v_lat,max)
                t_clear = ((0.5 * lane_width + 0.9 - abs(d_e - lane_centers[home_lane]))
                           / c[LC.MAX_LATERAL_SPEED])
                if g_home - max(V - v_home, 0.0) * t_clear < mc[M.MIN_GAP] * 0.5:
                    v_target = min(v_target, v_home)
        elif lane[e] == home_lane or pass_lane == home_lane:
            d_target = lane_centers[home_lane]
            v_target = idm_target_speed(V, v_lim, g_home, v_home, mc)
        else:  # FOLLOW from the passing lane: back into the nearest free slot of the home lane
            delta, g_lead, v_lead = _nearest_slot(e, s_e, half, V, tr_s, tr_speed, tr_dir, tr_lane, tr_target,
                                                  tr_len, tr_active, home_lane, mc, slot_s, slot_j)
            if delta == 0.0:  # it fits: return (or abort) into it, following its leader; no slowing
                d_target = lane_centers[home_lane]  # down to v_lim before the ego is back in its lane
                v_des = min(max(V, v_lim), v_pass)
                v_target = min(idm_target_speed(V, v_des, g_lead, v_lead, mc),
                               idm_target_speed(V, v_des, g_pass, v_pass_lead, mc))
            elif delta > 0.0:  # the slot is ahead: complete the pass, then return
                d_target = lane_centers[lane[e]]
                v_target = v_pass if not math.isfinite(g_pass) else idm_target_speed(V, v_pass, g_pass,
                                                                                     v_pass_lead, mc)
            else:  # the slot is behind: abort, falling back below its leader's speed
                v_target = min(max(v_lead - mc[M.ABORT_SPEED_DROP], 0.0),
                               idm_target_speed(V, v_pass, g_pass, v_pass_lead, mc))
                # steer home already if the slot will be reached before the ego's body enters the home
                # lane (~MERGE_TIME_REAR s, braking at b); until then keep the lane
                t_m = mc[M.MERGE_TIME_REAR]
                reach = (v_lead - V) * t_m + 0.5 * mc[M.COMFORT_DECEL] * t_m * t_m  # fallen back by then
                d_target = lane_centers[home_lane] if reach >= -delta else lane_centers[lane[e]]
        _lane_command(e, x, fs, fd, fhe, d_target, v_target, seg, p, c, commands)


def controller_constants(action: ActionConfig, params: VehicleParams) -> np.ndarray:
    """The :class:`LC` vector of the ``action`` block and the ego's parameters."""
    return pack(LC, _LC_SOURCE, SimpleNamespace(action=action, params=params))


_lane_vec = np.vectorize(lane_steering_scalar, otypes=[np.float64])


def lane_steering(d: ArrayLike, d_target: ArrayLike, heading_error: ArrayLike, speed: ArrayLike,
                  curvature: ArrayLike, params: VehicleParams, cfg: ActionConfig, K: float | None = None
                  ) -> np.ndarray:
    """:func:`lane_steering_scalar` over arrays (broadcast), for agents; δ [rad]."""
    K = params.understeer_gradient if K is None else K
    return _lane_vec(d, d_target, heading_error, speed, curvature, params.wheelbase, K, params.max_steer,
                     cfg.lateral_time_constant, cfg.max_lateral_speed, cfg.heading_time_constant,
                     cfg.max_lateral_accel)


def speed_pedal(speed: ArrayLike, target: ArrayLike, params: VehicleParams, cfg: ActionConfig) -> np.ndarray:
    """:func:`speed_pedal_scalar` over arrays (broadcast), for agents; pedal ∈ [−max_brake_pedal, 1]."""
    p = params.to_array()
    speed, target = np.broadcast_arrays(np.asarray(speed, dtype=np.float64),
                                        np.asarray(target, dtype=np.float64))
    out = np.empty(speed.shape)
    for i in np.ndindex(speed.shape):
        out[i] = speed_pedal_scalar(float(speed[i]), float(target[i]), p, cfg.speed_gain, cfg.max_brake_pedal)
    return out
