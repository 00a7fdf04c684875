"""Compiled kernels of the environment step, looping over E environments and N vehicles.

Numpy over a batch of one costs about a microsecond per operation; an environment step made of
a few hundred of them would cost a millisecond. These numba kernels do the work of one traffic
interval (Frenet projection of the ego, collisions, road departure, loss of control, overtake
events, time-to-collision, reward terms) and the observation in a handful of calls, for one
environment or a thousand alike. No fastmath: the results are the same bit for bit whatever E.

Contract with the vehicle models: the first six states are X, Y, ψ, u, v, r (global position [m],
yaw [rad], longitudinal and lateral velocity [m/s], yaw rate [rad/s]); the derivative's index 4 is
v̇, so a_y = v̇ + r u (:func:`~overtake_env.vehicle.base.lateral_accel`).

The road is a segment table ``seg`` of shape (6, n) (:attr:`overtake_env.traffic.Road.segment_table`),
read by the geometry kernels of :mod:`overtake_env.traffic.geometry`.
"""

from __future__ import annotations

import math

from numba import njit

from overtake_env.arrays import row_sum
from overtake_env.envs.reward import RW, Term, success_scalar
from overtake_env.envs.state import EB, EF, EI, VB, VF, VI, G, InfoB, InfoF, InfoI
from overtake_env.traffic.collision import ego_hit
from overtake_env.traffic.columns import EG, TB, TF, TI
from overtake_env.traffic.geometry import frenet_point, lane_of
from overtake_env.traffic.kernels import step_kernel as traffic_step_kernel
from overtake_env.vehicle.base import lateral_accel_scalar, sideslip_scalar, speed_scalar
from overtake_env.vehicle.dstp import dstp_repeat

__all__ = ["dstp_intervals_kernel", "evaluate_kernel", "info_kernel", "interval_kernel", "project_kernel",
           "step_end_kernel", "uniforms_kernel"]

@njit(cache=True)
def project_kernel(x, seg, geo, ef, ei, eg, skip):
    """Project every ego onto the road and fill the ego table the traffic step reads.

    Writes the Frenet pose (``ef`` columns FRENET_S, FRENET_D, HEADING_ERROR), the lane (``ei``
    LANE), and the traffic's view of the ego (``eg``, :class:`~overtake_env.traffic.EgoState`): s,
    d, speed, the direction of its velocity relative to the road (ψ − θ + β), length, width; not in
    the environments where ``skip`` (E,) is True. ``geo`` is the :class:`G` vector.
    """
    fs, fd, fhe, lane = ef[EF.FRENET_S], ef[EF.FRENET_D], ef[EF.HEADING_ERROR], ei[EI.LANE]
    ego_s, ego_d, ego_v, ego_psi = eg[EG.S], eg[EG.D], eg[EG.SPEED], eg[EG.HEADING]
    ego_L, ego_W = eg[EG.LENGTH], eg[EG.WIDTH]
    n_lanes = int(geo[G.N_LANES])
    lane_width = geo[G.LANE_WIDTH]
    ego_length = geo[G.EGO_LENGTH]
    ego_width = geo[G.EGO_WIDTH]
    for e in range(x.shape[0]):
        if skip[e]:
            continue
        u = x[e, 3]
        v = x[e, 4]
        s, d, he = frenet_point(x[e, 0], x[e, 1], x[e, 2], seg)
        fs[e] = s
        fd[e] = d
        fhe[e] = he
        lane[e] = lane_of(d, n_lanes, lane_width)
        ego_s[e] = s
        ego_d[e] = d
        ego_v[e] = math.hypot(u, v)
        ego_psi[e] = he + math.atan2(v, max(u, 1e-9))
        ego_L[e] = ego_length
        ego_W[e] = ego_width


@njit(cache=True)
def evaluate_kernel(x, deriv, ef, ei, eb, eg, tf, ti, tb, vf, vi, vb, terms, rp, geo, skip):
    """Everything evaluated once per traffic interval dt [s] (``geo[G.DT_TRAFFIC]``), for every
    environment: the state tables of :mod:`overtake_env.envs.state` (``ef`` … ``vb``), the ego
    table ``eg`` and the traffic tables ``tf``, ``ti``, ``tb``; ``rp`` the reward vector (:class:`RW`).

    Collisions (oriented rectangles; kind rear-end, head-on or side), road departure, loss of
    control, the per-second reward terms, time-to-collision and the overtake and go-back events of
    ``overtaking-task.md``; termination latches in ``done``. ``terms`` (E, 11) accumulates the reward
    terms of the policy step; ``returned_now`` / ``pass_time`` flag a return home and its duration.
    Returns the number of environments that returned home in this interval. The environments
    where ``skip`` (E,) is True are left as they are.
    """
    fs, fd, fhe, t = ef[EF.FRENET_S], ef[EF.FRENET_D], ef[EF.HEADING_ERROR], ef[EF.T]
    prev_ay, excursion_start, pass_time = ef[EF.PREV_AY], ef[EF.EXCURSION_START], ef[EF.PASS_TIME]
    time_oncoming, time_out_of_home = ef[EF.TIME_ONCOMING], ef[EF.TIME_OUT_OF_HOME]
    min_ttc, peak_ay, peak_jerk = ef[EF.MIN_TTC], ef[EF.PEAK_AY], ef[EF.PEAK_JERK]
    lane, prev_lane, overtakes = ei[EI.LANE], ei[EI.PREV_LANE], ei[EI.OVERTAKES]
    returns_home, passes_excursion = ei[EI.RETURNS_HOME], ei[EI.PASSES_EXCURSION]
    collision_kind, collided_with = ei[EI.COLLISION_KIND], ei[EI.COLLIDED_WITH]
    manoeuvres, return_lane = ei[EI.MANOEUVRES], ei[EI.RETURN_LANE]
    done, offroad, lost_control = eb[EB.DONE], eb[EB.OFFROAD], eb[EB.LOST_CONTROL]
    returned_now = eb[EB.RETURNED_NOW]
    ego_L, ego_W, ego_v, ego_psi = eg[EG.LENGTH], eg[EG.WIDTH], eg[EG.SPEED], eg[EG.HEADING]
    tr_s, tr_d, tr_speed, tr_len = tf[TF.S], tf[TF.D], tf[TF.SPEED], tf[TF.LENGTH]
    tr_wid = tf[TF.WIDTH]
    tr_dir, tr_lane, tr_active = ti[TI.DIRECTION], ti[TI.LANE], tb[TB.ACTIVE]
    old_s, pass_lane = vf[VF.OLD_S], vi[VI.PASS_LANE]
    passing, follow, old_active = vb[VB.PASSING], vb[VB.FOLLOW], vb[VB.OLD_ACTIVE]
    dt = geo[G.DT_TRAFFIC]
    half_width = geo[G.HALF_WIDTH]
    lanes_forward = int(geo[G.LANES_FORWARD])
    home_lane = int(geo[G.HOME_LANE])
    E = x.shape[0]
    N = tr_s.shape[1]
    priced_headway = rp[RW.K_HEADWAY] > 0.0  # the headway term's per-vehicle work only when it is paid
    priced_ttc = rp[RW.K_TTC] > 0.0
    n_returned = 0
    for e in range(E):
        if skip[e]:
            continue
        live = not done[e]
        t[e] += dt
        u = x[e, 3]
        v = x[e, 4]
        r = x[e, 5]
        beta = sideslip_scalar(u, v)
        ay = lateral_accel_scalar(deriv[e, 4], r, u)
        s_e = fs[e]
        d_e = fd[e]
        psi_body = fhe[e]
        L_e = ego_L[e]
        W_e = ego_W[e]
        v_along = ego_v[e] * math.cos(ego_psi[e])
        lane_e = lane[e]
        # ---- collision: the nearest overlapping active vehicle
        hit, kind = ego_hit(e, s_e, d_e, psi_body, L_e, W_e, tf, ti, tb)
        collided = live and hit >= 0
        if collided:
            collision_kind[e] = kind
            collided_with[e] = hit
        off = live and not collided and abs(d_e) > half_width
        lost = (live and not collided and not off
                and (abs(beta) > rp[RW.MAX_SIDESLIP] or abs(fhe[e]) > rp[RW.MAX_HEADING_ERROR]))
        if off:
            offroad[e] = True
        if lost:
            lost_control[e] = True
        if collided:
            terms[e, Term.COLLISION] -= rp[RW.K_COLLISION]
        if off:
            terms[e, Term.OFFROAD] -= rp[RW.K_OFFROAD]
        if lost:
            terms[e, Term.LOST_CONTROL] -= rp[RW.K_LOST_CONTROL]
        # ---- per-second terms
        in_oncoming = lane_e >= lanes_forward
        v_lim = rp[RW.SPEED_LIMIT]
        track = min(max(1.0 - abs(u - v_lim) / v_lim, 0.0), 1.0)
        jerk = (ay - prev_ay[e]) / dt
        prev_ay[e] = ay
        a_th = rp[RW.ACCEL_THRESHOLD]
        j_th = rp[RW.JERK_THRESHOLD]
        comfort = max(abs(ay) - a_th, 0.0) / a_th + max(abs(jerk) - j_th, 0.0) / j_th
        if live:
            terms[e, Term.SPEED] += rp[RW.K_SPEED] * track * dt
            if in_oncoming:
                terms[e, Term.ONCOMING] -= rp[RW.K_ONCOMING] * dt
                time_oncoming[e] += dt
            terms[e, Term.COMFORT] -= rp[RW.K_COMFORT] * comfort * dt
            if lane_e != home_lane:
                time_out_of_home[e] += dt
            peak_ay[e] = max(peak_ay[e], abs(ay))
            peak_jerk[e] = max(peak_jerk[e], abs(jerk))
        # ---- time to collision, and overtake events, per vehicle
        ttc_min = rp[RW.TTC_CAP]
        headway_min = rp[RW.TTC_CAP]  # h [s] to the nearest same-direction vehicle ahead in the ego's path
        ttc_oncoming = rp[RW.TTC_CAP]  # TTC [s] to the nearest oncoming vehicle in the ego's path
        n_passed = 0
        for j in range(N):
            active = tr_active[e, j]
            ds = tr_s[e, j] - s_e
            if active:
                dd = tr_d[e, j] - d_e
                if abs(dd) < 0.5 * (W_e + tr_wid[e, j]):
                    gap = abs(ds) - 0.5 * (L_e + tr_len[e, j])
                    dv = tr_dir[e, j] * tr_speed[e, j] - v_along
                    closing = -dv if ds > 0 else dv
                    if closing > 0.1 and gap > 0:
                        ttc_min = min(ttc_min, gap / closing)
                        if priced_ttc and tr_dir[e, j] < 0:
                            ttc_oncoming = min(ttc_oncoming, gap / closing)
                    if priced_headway and ds > 0 and tr_dir[e, j] > 0 and gap > 0 and v_along > 0.1:
                        headway_min = min(headway_min, gap / v_along)
            recycled = abs(tr_s[e, j] - old_s[e, j]) > rp[RW.RECYCLE_JUMP] or active != old_active[e, j]
            same_dir = tr_dir[e, j] > 0 and active and not recycled
            in_its_lane = lane_e == tr_lane[e, j]
            start = follow[e, j] and not in_its_lane and ds > 0 and same_dir and not passing[e, j]
            p = (passing[e, j] or start) and same_dir
            if start:
                pass_lane[e, j] = lane_e
            elif p:
                pass_lane[e, j] = max(pass_lane[e, j], lane_e)
            else:
                pass_lane[e, j] = 0
            if in_its_lane and ds > 0:
                p = False  # back behind it in its lane: aborted
            # the pass completes with the ego's rear bumper `margin` ahead of j's front, in any lane
            ahead = (-ds - 0.5 * (L_e + tr_len[e, j])) > rp[RW.OVERTAKE_MARGIN]
            if p and ahead and live:
                p = False
                n_passed += 1
                return_lane[e] = max(return_lane[e], pass_lane[e, j])
            passing[e, j] = p
            follow[e, j] = 0 < ds < rp[RW.START_DISTANCE] and in_its_lane and same_dir
        if live:
            min_ttc[e] = min(min_ttc[e], ttc_min)
            if priced_headway:
                closeness = max(1.0 - headway_min / rp[RW.HEADWAY_THRESHOLD], 0.0)
                terms[e, Term.HEADWAY] -= rp[RW.K_HEADWAY] * closeness * dt
            if priced_ttc:
                terms[e, Term.TTC] -= rp[RW.K_TTC] * max(1.0 - ttc_oncoming / rp[RW.TTC_THRESHOLD], 0.0) * dt
        if n_passed > 0 and passes_excursion[e] == 0:
            manoeuvres[e] += 1  # the first completed pass of a manoeuvre
        overtakes[e] += n_passed
        passes_excursion[e] += n_passed
        terms[e, Term.OVERTAKE] += rp[RW.K_OVERTAKE] * n_passed
        # ---- going back: home (highway: a lane right of the one passed in) after a completed pass
        if prev_lane[e] == home_lane and lane_e != home_lane:
            excursion_start[e] = t[e]
        back = (live and passes_excursion[e] > 0
                and (lane_e == home_lane or lane_e < return_lane[e]))
        if back:
            returned_now[e] = True
            n_returned += 1
            pass_time[e] = t[e] - max(excursion_start[e], 0.0)
            returns_home[e] += 1
            terms[e, Term.GOBACK] += rp[RW.K_GOBACK]
            passes_excursion[e] = 0
            return_lane[e] = 0
        prev_lane[e] = lane_e
        if collided or off or lost:
            done[e] = True
    return n_returned


@njit(cache=True)
def interval_kernel(x, deriv, seg, geo, ef, ei, eb, eg, tf, ti, tb, vf, vi, vb, lane_centers, lane_dirs,
                    traffic_cfg, uniforms, terms, rp, skip):
    """One traffic interval after the vehicle-model steps: :func:`project_kernel`, the traffic's
    IDM/MOBIL step (:func:`overtake_env.traffic.kernels.step_kernel`) and :func:`evaluate_kernel`
    in a single compiled call, none of which touches the environments where ``skip`` (E,) is True.
    Returns the number of environments that returned home."""
    project_kernel(x, seg, geo, ef, ei, eg, skip)
    old_s, old_active, tr_s, tr_active = vf[VF.OLD_S], vb[VB.OLD_ACTIVE], tf[TF.S], tb[TB.ACTIVE]
    for e in range(x.shape[0]):  # where every vehicle was before the traffic step
        if not skip[e]:
            old_s[e] = tr_s[e]
            old_active[e] = tr_active[e]
    traffic_step_kernel(tf, ti, tb, eg, lane_centers, lane_dirs, geo[G.LANE_WIDTH], traffic_cfg, uniforms,
                        geo[G.DT_TRAFFIC], skip)
    return evaluate_kernel(x, deriv, ef, ei, eb, eg, tf, ti, tb, vf, vi, vb, terms, rp, geo, skip)


@njit(cache=True)
def dstp_intervals_kernel(x, commands, p, dt, nsub, per_traffic, deriv, seg, geo, ef, ei, eb, eg, tf, ti, tb,
                          vf, vi, vb, lane_centers, lane_dirs, traffic_cfg, uniforms, terms, rp, skip, k0):
    """The traffic intervals ``k0, k0 + 1, ...`` of a policy step with the DSTP, each its vehicle steps
    (:func:`~overtake_env.vehicle.dstp.dstp_repeat`, ``per_traffic`` intervals of ``dt`` [s] with
    ``nsub`` RK4 substeps) and then :func:`interval_kernel` on ``uniforms[k]``: the loop of
    ``OvertakeSim._step`` in one compiled call (the same operations in the same order, so the same
    numbers), for the commands held over the policy step. It stops after the first interval in which
    an environment returned home (the caller records the pass's duration) or after the last interval.
    Returns (the next interval, the number of environments that returned home)."""
    k = k0
    n_returned = 0
    while k < uniforms.shape[0] and n_returned == 0:
        dstp_repeat(x, commands, p, dt, nsub, deriv, per_traffic)
        n_returned = interval_kernel(x, deriv, seg, geo, ef, ei, eb, eg, tf, ti, tb, vf, vi, vb, lane_centers,
                                     lane_dirs, traffic_cfg, uniforms[k], terms, rp, skip)
        k += 1
    return k, n_returned


@njit(cache=True)
def step_end_kernel(done, alive, t, t_end, terms, episode_terms, reward, terminated, truncated):
    """The end of a policy step: ``terminated`` = done ∧ alive, ``truncated`` = alive ∧ ¬done ∧ t ≥ t_end
    (``alive`` (E,): not done at the start of the step; ``t`` [s], ``t_end`` [s]), ``reward`` (E,) the
    sum of the step's ``terms`` (E, n_terms) in numpy's order (:func:`~overtake_env.arrays.row_sum`),
    and ``episode_terms`` += ``terms``. The outputs are given (allocated by the caller: an array made
    here would cost more to hand back to Python than the work)."""
    for e in range(done.shape[0]):
        terminated[e] = done[e] and alive[e]
        truncated[e] = alive[e] and not done[e] and t[e] >= t_end
        reward[e] = row_sum(terms[e])
        for j in range(terms.shape[1]):
            episode_terms[e, j] += terms[e, j]


@njit(cache=True)
def uniforms_kernel(block, pos, skip, out, refill):
    """A policy step's traffic uniforms out of each environment's block of drawn ones:
    ``out[k, e] = block[e, min(pos[e], B - 1), k]`` for every environment e (``block`` (E, B, n_traffic,
    spawns, 7), ``pos`` (E,) the next unused step of each block, ``out`` (n_traffic, E, spawns, 7)), and
    ``pos[e] += 1`` where not ``skip[e]``. While an environment not skipped has used up its block
    (``pos[e] >= B``), it changes nothing: it writes those environments into ``refill`` (E,) and returns
    their number (the caller refills each block from the environment's generator, sets ``pos[e] = 0``
    and calls again); else it gathers and returns 0."""
    n_env, n_block = block.shape[0], block.shape[1]
    n_refill = 0
    for e in range(n_env):
        if pos[e] >= n_block and not skip[e]:
            refill[n_refill] = e
            n_refill += 1
    if n_refill:
        return n_refill
    for e in range(n_env):
        src = block[e, min(pos[e], n_block - 1)]
        for k in range(out.shape[0]):
            out[k, e] = src[k]
        if not skip[e]:
            pos[e] += 1
    return 0


@njit(cache=True)
def info_kernel(e0, e1, x, deriv, commands, ef, ei, eb, nf, ni, nb):
    """The numbers of the ``info`` of environments ``e0 .. e1 − 1`` into the info tables ``nf``, ``ni``,
    ``nb`` (:class:`~overtake_env.envs.state.InfoF`, ``InfoI``, ``InfoB``): the episode tables' columns
    and what follows from them and the vehicle state ``x`` (its derivative ``deriv``, the ``commands``):
    the distance s − s₀ [m], the speed V = √(u² + v²) [m/s], a_y = v̇ + r u [m/s²], whether the ego
    collided, and success."""
    for e in range(e0, e1):
        u = x[e, 3]
        collided = ei[EI.COLLIDED_WITH, e] >= 0
        offroad = eb[EB.OFFROAD, e]
        lost = eb[EB.LOST_CONTROL, e]
        nf[InfoF.TIME, e] = ef[EF.T, e]
        nf[InfoF.TIME_IN_ONCOMING, e] = ef[EF.TIME_ONCOMING, e]
        nf[InfoF.TIME_OUT_OF_HOME, e] = ef[EF.TIME_OUT_OF_HOME, e]
        nf[InfoF.DISTANCE, e] = ef[EF.FRENET_S, e] - ef[EF.START_S, e]
        nf[InfoF.MIN_TTC, e] = ef[EF.MIN_TTC, e]
        nf[InfoF.SPEED, e] = speed_scalar(u, x[e, 4])
        nf[InfoF.S, e] = ef[EF.FRENET_S, e]
        nf[InfoF.D, e] = ef[EF.FRENET_D, e]
        nf[InfoF.LATERAL_ACCEL, e] = lateral_accel_scalar(deriv[e, 4], x[e, 5], u)
        nf[InfoF.PEAK_LATERAL_ACCEL, e] = ef[EF.PEAK_AY, e]
        nf[InfoF.PEAK_JERK, e] = ef[EF.PEAK_JERK, e]
        nf[InfoF.STEER, e] = commands[e, 0]
        nf[InfoF.PEDAL, e] = commands[e, 1]
        ni[InfoI.OVERTAKES, e] = ei[EI.OVERTAKES, e]
        ni[InfoI.RETURNS_HOME, e] = ei[EI.RETURNS_HOME, e]
        ni[InfoI.MANOEUVRES, e] = ei[EI.MANOEUVRES, e]
        ni[InfoI.LANE, e] = ei[EI.LANE, e]
        nb[InfoB.SUCCESS, e] = success_scalar(ei[EI.OVERTAKES, e], ei[EI.RETURNS_HOME, e], collided, offroad,
                                              lost)
        nb[InfoB.COLLISION, e] = collided
        nb[InfoB.OFFROAD, e] = offroad
        nb[InfoB.LOST_CONTROL, e] = lost
