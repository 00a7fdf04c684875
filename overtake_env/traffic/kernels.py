"""Compiled traffic step (numba, ``cache=True``, no fastmath, no parallel: bit-reproducible).

One call steps E environments of N vehicles each; loops over environments and vehicles live inside
the kernel. Neighbours are found per lane by sorting the lane's occupants by s (a stable insertion
sort: the lists are short) and searching the sorted list: never all pairs.

The kernels read the behaviour constants from the config vector of
:meth:`overtake_env.traffic.params.TrafficConfig.to_array`, by the names of
:class:`~overtake_env.traffic.params.TK`; the state from the traffic tables (:class:`TF`, :class:`TI`,
:class:`TB`) and the ego table (:class:`EG`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from overtake_env.traffic.columns import EG, TB, TF, TI
from overtake_env.traffic.params import TK

#: uniforms drawn per recycling attempt (lane, class, v0, δ, T, position, and where to start looking)
N_SPAWN_UNIFORMS = 7
EGO_DELTA = 4.0  #: δ of the IDM stand-in used to judge how hard the ego would have to brake


@numba.njit(cache=True, inline='always')
def sample_vehicle(u_class, u_v0, u_delta, u_T, oncoming, cfg):
    """A new vehicle from four uniforms in [0, 1): truck (bool: ``u_class`` below the truck share of
    its direction), length and width [m], IDM v0 [m/s] uniform in its class's range, δ and T [s]
    uniform in theirs. The one draw of both the initial placement and the recycling."""
    truck = u_class < (cfg[TK.ONCOMING_TRUCK_FRACTION] if oncoming else cfg[TK.TRUCK_FRACTION])
    if truck:
        L = cfg[TK.TRUCK_LENGTH]
        W = cfg[TK.TRUCK_WIDTH]
        lo, hi = cfg[TK.TRUCK_V0_LO], cfg[TK.TRUCK_V0_HI]
    else:
        L = cfg[TK.CAR_LENGTH]
        W = cfg[TK.CAR_WIDTH]
        if oncoming:
            lo, hi = cfg[TK.ONCOMING_CAR_V0_LO], cfg[TK.ONCOMING_CAR_V0_HI]
        else:
            lo, hi = cfg[TK.CAR_V0_LO], cfg[TK.CAR_V0_HI]
    v0 = lo + (hi - lo) * u_v0
    dlt = cfg[TK.DELTA_LO] + (cfg[TK.DELTA_HI] - cfg[TK.DELTA_LO]) * u_delta
    T = cfg[TK.T_LO] + (cfg[TK.T_HI] - cfg[TK.T_LO]) * u_T
    return truck, L, W, v0, dlt, T


@numba.njit(cache=True, inline='always')
def idm_free_acceleration(v: float, v0: float, delta: float, cfg: np.ndarray) -> float:
    """The free-road part of :func:`idm_acceleration`, a_max [1 − (v / v0)^δ] (not clipped)."""
    return cfg[TK.MAX_ACCELERATION] * (1.0 - (max(v, 0.0) / v0) ** delta)


@numba.njit(cache=True, inline='always')
def idm_from_free(a_free: float, v: float, T: float, gap: float, v_lead: float, has_lead: bool,
                  cfg: np.ndarray) -> float:
    """:func:`idm_acceleration` given its free-road part ``a_free`` (:func:`idm_free_acceleration`)."""
    a = a_free
    if has_lead:
        a_max = cfg[TK.MAX_ACCELERATION]
        b = cfg[TK.COMFORTABLE_DECELERATION]
        s_star = cfg[TK.MIN_GAP] + max(0.0, v * T + v * (v - v_lead) / (2.0 * math.sqrt(a_max * b)))
        a -= a_max * (s_star / max(gap, 1e-3)) ** 2
    lim = cfg[TK.ACCELERATION_LIMIT]
    return min(max(a, -lim), lim)


@numba.njit(cache=True, inline='always')
def idm_acceleration(v: float, v0: float, delta: float, T: float, gap: float, v_lead: float,
                     has_lead: bool, cfg: np.ndarray) -> float:
    """IDM: a = a_max [1 − (v / v0)^δ − (s* / s)²], s* = s0 + max(0, v T + v Δv / (2 sqrt(a_max b))).

    :param v: own speed [m/s] (≥ 0); ``v0`` desired speed [m/s]; ``delta`` δ; ``T`` headway [s].
    :param gap: bumper-to-bumper gap s to the leader [m] (≤ 0 means overlap: full braking).
    :param v_lead: leader speed along the own direction of travel [m/s] (negative if it comes
        toward us); Δv = v − v_lead.
    :return: acceleration [m/s²], clipped to ±``acceleration_limit``.
    """
    return idm_from_free(idm_free_acceleration(v, v0, delta, cfg), v, T, gap, v_lead, has_lead, cfg)


@numba.njit(cache=True, inline='always')
def _pair_acc(j: int, lead: int, ps: np.ndarray, pv: np.ndarray, pdir: np.ndarray,
              plen: np.ndarray, pfree: np.ndarray, pT: np.ndarray, cfg: np.ndarray) -> float:
    """IDM acceleration of participant j behind participant ``lead`` (−1: free road); ``pfree``
    holds the participants' free-road terms (:func:`idm_free_acceleration`: one power each per
    step, however many pairs a participant is judged in)."""
    if lead < 0:
        return idm_from_free(pfree[j], pv[j], pT[j], 1e9, 0.0, False, cfg)
    gap = abs(ps[lead] - ps[j]) - 0.5 * (plen[j] + plen[lead])
    v_lead = pdir[j] * pdir[lead] * pv[lead]
    return idm_from_free(pfree[j], pv[j], pT[j], gap, v_lead, True, cfg)


@numba.njit(cache=True, inline='always')
def insertion_sort(keys: np.ndarray, idx: np.ndarray, n: int) -> None:
    """Sort ``keys[:n]`` ascending in place, carrying ``idx`` along; stable (the order of a stable
    argsort), and fast on the short lists of one lane."""
    for m in range(1, n):
        key = keys[m]
        j = idx[m]
        q = m - 1
        while q >= 0 and keys[q] > key:
            keys[q + 1] = keys[q]
            idx[q + 1] = idx[q]
            q -= 1
        keys[q + 1] = key
        idx[q + 1] = j


@numba.njit(cache=True, inline='always')
def _insertion_sort_row(keys: np.ndarray, idx: np.ndarray, k: int, n: int) -> None:
    """:func:`insertion_sort` of row k of 2-D ``keys`` / ``idx`` (no array views: each costs
    atomic reference counting in the compiled code)."""
    for m in range(1, n):
        key = keys[k, m]
        j = idx[k, m]
        q = m - 1
        while q >= 0 and keys[k, q] > key:
            keys[k, q + 1] = keys[k, q]
            idx[k, q + 1] = idx[k, q]
            q -= 1
        keys[k, q + 1] = key
        idx[k, q + 1] = j


@numba.njit(cache=True, inline='always')
def _quintic(tau: float) -> float:
    """Minimum-jerk profile 10τ³ − 15τ⁴ + 6τ⁵ from 0 to 1."""
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


@numba.njit(cache=True, inline='always')
def _quintic_rate(tau: float) -> float:
    """d/dτ of :func:`_quintic`: 30τ² − 60τ³ + 30τ⁴."""
    return 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau)


@numba.njit(cache=True, inline='always')
def _ego_lanes_overlap(ego_d: float, ego_psi: float, ego_L: float, ego_W: float, k: int,
                       lane_c: np.ndarray, lane_w: float, cfg: np.ndarray) -> bool:
    """Does the ego reach into lane k by more than ``ego_lane_overlap``?"""
    half_lat = 0.5 * ego_L * abs(math.sin(ego_psi)) + 0.5 * ego_W * abs(math.cos(ego_psi))
    return abs(ego_d - lane_c[k]) < 0.5 * lane_w + half_lat - cfg[TK.EGO_LANE_OVERLAP]


@numba.njit(cache=True)
def step_kernel(tf, ti, tb, eg, lane_c, lane_dir, lane_w, cfg, uniforms, dt, skip):  # pragma: no cover
    """Advance E environments by dt [s], in place: the traffic tables ``tf``, ``ti``, ``tb``
    (columns :class:`TF`, :class:`TI`, :class:`TB`, each (E, N)) with the ego table ``eg``
    (columns :class:`EG`, each (E,)); the environments where ``skip`` (E,) is True are left as they
    are.

    Order within a step: lane occupancy and sorting, IDM accelerations (the minimum over the lanes
    a vehicle occupies; a lane-changing vehicle occupies its source and target lanes), MOBIL
    decisions, integration (v ← max(v + a dt, 0), s ← s + dir (v + v') dt / 2, quintic lateral
    profile), then recycling of vehicles out of range and up to ``uniforms.shape[1]`` spawns.
    """
    s, d, v = tf[TF.S], tf[TF.D], tf[TF.SPEED]
    lc_time, lc_from, d_dot = tf[TF.LANE_CHANGE_TIME], tf[TF.LANE_CHANGE_FROM], tf[TF.D_DOT]
    cooldown, length, width = tf[TF.COOLDOWN], tf[TF.LENGTH], tf[TF.WIDTH]
    desired_speed, delta, time_headway = tf[TF.DESIRED_SPEED], tf[TF.DELTA], tf[TF.TIME_HEADWAY]
    acceleration = tf[TF.ACCELERATION]
    direction, lane, target_lane = ti[TI.DIRECTION], ti[TI.LANE], ti[TI.TARGET_LANE]
    vehicle_class, spawn_end = ti[TI.VEHICLE_CLASS], ti[TI.SPAWN_END]
    active = tb[TB.ACTIVE]
    ego_s, ego_d, ego_v, ego_psi = eg[EG.S], eg[EG.D], eg[EG.SPEED], eg[EG.HEADING]
    ego_L, ego_W = eg[EG.LENGTH], eg[EG.WIDTH]
    E, N = s.shape
    n_lanes = lane_c.shape[0]
    NP = N + 1
    ego = N
    members = np.empty((n_lanes, NP), dtype=np.int64)
    keys = np.empty((n_lanes, NP), dtype=np.float64)
    pos = np.empty((n_lanes, NP), dtype=np.int64)
    cnt = np.zeros(n_lanes, dtype=np.int64)
    ps = np.empty(NP)
    pv = np.empty(NP)
    pdir = np.empty(NP, dtype=np.int64)
    plen = np.empty(NP)
    pv0 = np.empty(NP)
    pdelta = np.empty(NP)
    pT = np.empty(NP)
    pfree = np.empty(NP)
    acc = np.empty(N)
    commit_lane = np.empty(N, dtype=np.int64)
    commit_idx = np.empty(N, dtype=np.int64)
    occ_s = np.empty(N + 1)
    occ_j = np.empty(N + 1, dtype=np.int64)
    p_pol = cfg[TK.POLITENESS]
    th = cfg[TK.LANE_CHANGE_THRESHOLD]
    b_safe = cfg[TK.MAX_IMPOSED_BRAKING]
    bias = cfg[TK.KEEP_RIGHT_BIAS]
    min_gap_lc = cfg[TK.LANE_CHANGE_MIN_GAP]
    T_lc = cfg[TK.LANE_CHANGE_DURATION]
    allow_opposite = cfg[TK.OVERTAKING_IN_ONCOMING_LANE] > 0.5
    sight = cfg[TK.OVERTAKE_SIGHT_DISTANCE]
    tau_respawn = cfg[TK.ONCOMING_RESPAWN_DELAY]
    respawn_p = 1.0 - np.exp(-dt / tau_respawn) if tau_respawn > 0.0 else 1.0
    s0 = cfg[TK.MIN_GAP]
    for e in range(E):
        if skip[e]:
            continue
        # ---------------------------------------------------------------- participants
        for i in range(N):
            ps[i] = s[e, i]
            pv[i] = v[e, i]
            pdir[i] = direction[e, i]
            plen[i] = length[e, i]
            pv0[i] = desired_speed[e, i]
            pdelta[i] = delta[e, i]
            pT[i] = time_headway[e, i]
        ps[ego] = ego_s[e]
        pv[ego] = max(ego_v[e] * math.cos(ego_psi[e]), 0.0)
        pdir[ego] = 1
        plen[ego] = ego_L[e]
        pv0[ego] = max(pv[ego], 1.0)
        pdelta[ego] = EGO_DELTA
        pT[ego] = cfg[TK.T_LO]
        pfree[ego] = idm_free_acceleration(pv[ego], pv0[ego], pdelta[ego], cfg)
        # ---------------------------------------------------------------- occupancy, sorted by s
        for k in range(n_lanes):
            cnt[k] = 0
        for i in range(N):
            if not active[e, i]:
                continue
            k = lane[e, i]
            members[k, cnt[k]] = i
            cnt[k] += 1
            k2 = target_lane[e, i]
            if k2 != k:
                members[k2, cnt[k2]] = i
                cnt[k2] += 1
        for k in range(n_lanes):
            if _ego_lanes_overlap(ego_d[e], ego_psi[e], ego_L[e], ego_W[e], k, lane_c, lane_w, cfg):
                members[k, cnt[k]] = ego
                cnt[k] += 1
        for k in range(n_lanes):
            c = cnt[k]
            for m in range(c):
                keys[k, m] = ps[members[k, m]]
            _insertion_sort_row(keys, members, k, c)
        # pos[k, j]: position of participant j in lane k's sorted list (−1 if absent)
        for k in range(n_lanes):
            for j in range(NP):
                pos[k, j] = -1
            for m in range(cnt[k]):
                pos[k, members[k, m]] = m
        # ---------------------------------------------------------------- IDM
        for i in range(N):
            if not active[e, i]:
                acc[i] = 0.0
                continue
            pfree[i] = idm_free_acceleration(pv[i], pv0[i], pdelta[i], cfg)  # for every pair below
            a_i = 1e9
            for rep in range(2):
                k = lane[e, i] if rep == 0 else target_lane[e, i]
                if rep == 1 and k == lane[e, i]:
                    break
                q = pos[k, i] + pdir[i]
                lead = members[k, q] if 0 <= q < cnt[k] else -1
                a_i = min(a_i, _pair_acc(i, lead, ps, pv, pdir, plen, pfree, pT, cfg))
            acc[i] = a_i
        # ---------------------------------------------------------------- MOBIL
        n_commit = 0
        for i in range(N):
            if (not active[e, i]) or lc_time[e, i] >= 0.0 or cooldown[e, i] > 0.0:
                continue
            k0 = lane[e, i]
            di = pdir[i]
            q = pos[k0, i] + di
            old_lead = members[k0, q] if 0 <= q < cnt[k0] else -1
            q = pos[k0, i] - di
            old_foll = members[k0, q] if 0 <= q < cnt[k0] else -1
            gain_old = 0.0
            if old_foll >= 0 and old_foll != ego and pdir[old_foll] == di:
                gain_old = (_pair_acc(old_foll, old_lead, ps, pv, pdir, plen, pfree, pT, cfg)
                            - _pair_acc(old_foll, i, ps, pv, pdir, plen, pfree, pT, cfg))
            a_c = acc[i]
            best_k = -1
            best_margin = 0.0
            for step in (-1, 1):
                k = k0 + step
                if k < 0 or k >= n_lanes:
                    continue
                if lane_dir[k] != di and lane_dir[k0] == di and not allow_opposite:
                    continue
                c = cnt[k]
                ins = 0  # np.searchsorted(keys[k, :c], ps[i]) (side "left")
                while ins < c and keys[k, ins] < ps[i]:
                    ins += 1
                if di > 0:
                    lead = members[k, ins] if ins < c else -1
                    foll = members[k, ins - 1] if ins > 0 else -1
                else:
                    lead = members[k, ins - 1] if ins > 0 else -1
                    foll = members[k, ins] if ins < c else -1
                if lead >= 0 and abs(ps[lead] - ps[i]) - 0.5 * (plen[lead] + plen[i]) < min_gap_lc:
                    continue
                if foll >= 0 and abs(ps[foll] - ps[i]) - 0.5 * (plen[foll] + plen[i]) < min_gap_lc:
                    continue
                if lane_dir[k] != di:
                    # Passing through an oncoming lane: it must be free over the sight distance.
                    blocked = False
                    q = ins if di > 0 else ins - 1
                    while 0 <= q < c:
                        j = members[k, q]
                        if abs(ps[j] - ps[i]) > sight:
                            break
                        if pdir[j] != di:
                            blocked = True
                            break
                        q += di
                    if blocked:
                        continue
                a_new = _pair_acc(i, lead, ps, pv, pdir, plen, pfree, pT, cfg)
                if a_new < -b_safe:
                    continue
                gain_new = 0.0
                if foll >= 0 and pdir[foll] == di:
                    a_n_new = _pair_acc(foll, i, ps, pv, pdir, plen, pfree, pT, cfg)
                    if a_n_new < -b_safe:
                        continue
                    if foll != ego:
                        gain_new = a_n_new - _pair_acc(foll, lead, ps, pv, pdir, plen, pfree, pT, cfg)
                incentive = a_new - a_c + p_pol * (gain_new + gain_old)
                to_right = step == -di
                threshold = th - bias if to_right else th + bias
                margin = incentive - threshold
                if margin <= best_margin:
                    continue
                # Two vehicles may not start into the same stretch of a lane in the same step.
                conflict = False
                for m in range(n_commit):
                    j = commit_idx[m]
                    if commit_lane[m] == k:
                        need = (0.5 * (plen[i] + plen[j]) + s0
                                + max(pv[i], pv[j]) * max(pT[i], pT[j]))
                        if abs(ps[j] - ps[i]) < need:
                            conflict = True
                            break
                if conflict:
                    continue
                best_k = k
                best_margin = margin
            if best_k >= 0:
                target_lane[e, i] = best_k
                lc_time[e, i] = 0.0
                lc_from[e, i] = d[e, i]
                commit_lane[n_commit] = best_k
                commit_idx[n_commit] = i
                n_commit += 1
        # ---------------------------------------------------------------- integration
        for i in range(N):
            if not active[e, i]:
                continue
            a_i = acc[i]
            v_old = v[e, i]
            v_new = max(v_old + a_i * dt, 0.0)
            s[e, i] += direction[e, i] * 0.5 * (v_old + v_new) * dt
            v[e, i] = v_new
            acceleration[e, i] = a_i
            if lc_time[e, i] >= 0.0:
                t = lc_time[e, i] + dt
                tau = min(t / T_lc, 1.0)
                d_to = lane_c[target_lane[e, i]]
                d[e, i] = lc_from[e, i] + (d_to - lc_from[e, i]) * _quintic(tau)
                d_dot[e, i] = (d_to - lc_from[e, i]) * _quintic_rate(tau) / T_lc
                if tau >= 1.0:
                    lane[e, i] = target_lane[e, i]
                    lc_time[e, i] = -1.0
                    d[e, i] = d_to
                    d_dot[e, i] = 0.0
                    cooldown[e, i] = cfg[TK.LANE_CHANGE_COOLDOWN]
                else:
                    lc_time[e, i] = t
            else:
                cooldown[e, i] = max(cooldown[e, i] - dt, 0.0)
        # ---------------------------------------------------------------- recycling
        for i in range(N):
            if not active[e, i]:
                continue
            rel = s[e, i] - ego_s[e]
            if rel < -cfg[TK.RANGE_BEHIND]:
                active[e, i] = False
                spawn_end[e, i] = 1
            elif rel > cfg[TK.RANGE_AHEAD]:
                active[e, i] = False
                spawn_end[e, i] = -1
        n_try = 0
        es = ego_s[e]
        ev = pv[ego]
        eL = ego_L[e]
        first = min(int(uniforms[e, 0, N_SPAWN_UNIFORMS - 1] * N), N - 1)
        for m in range(N):
            if n_try >= uniforms.shape[1]:
                break
            i = (first + m) % N  # random start: no pending vehicle waits for ever
            if active[e, i] or spawn_end[e, i] == 0:
                continue
            # Place the inactive vehicle (e, i) near the end spawn_end of the range, if admissible
            # (written out here rather than called: a call passing ~30 arrays costs more, in
            # reference counting, than the placement itself). Draws its class, v0, δ, T, a first
            # lane (among the lanes of its direction) and a position in the spawn zone
            # [r_end − margin − jitter, r_end − margin] from uniforms[e, n_try]. In each lane of its
            # direction, starting with the drawn one, it tries the drawn position, then the middle of
            # the widest free stretch of the zone; the first admissible one (see _spawn_speed) is
            # taken. Otherwise the vehicle stays inactive and is retried at a later step.
            di = direction[e, i]
            u_lane = uniforms[e, n_try, 0]
            if di < 0 and respawn_p < 1.0:
                # a recycled oncoming vehicle waits, Exp(τ): it may reappear with probability p per
                # step; u < p decides it and u / p, again uniform on [0, 1), picks the lane
                if u_lane >= respawn_p:
                    n_try += 1
                    continue
                u_lane = u_lane / respawn_p
            n_same = 0
            for k in range(n_lanes):
                if lane_dir[k] == di:
                    n_same += 1
            if n_same > 0:
                oncoming = di < 0
                truck, L, W, v0, dlt, T = sample_vehicle(uniforms[e, n_try, 1], uniforms[e, n_try, 2],
                                                         uniforms[e, n_try, 3], uniforms[e, n_try, 4],
                                                         oncoming, cfg)
                end = spawn_end[e, i]
                r_end = cfg[TK.RANGE_AHEAD] if end > 0 else cfg[TK.RANGE_BEHIND]
                z_far = es + end * (r_end - cfg[TK.SPAWN_MARGIN])
                z_near = es + end * (r_end - cfg[TK.SPAWN_MARGIN] - cfg[TK.SPAWN_JITTER])
                z_lo = min(z_far, z_near)
                z_hi = max(z_far, z_near)
                s_jit = es + end * (r_end - cfg[TK.SPAWN_MARGIN]
                                    - cfg[TK.SPAWN_JITTER] * uniforms[e, n_try, 5])
                first_lane = min(int(u_lane * n_same), n_same - 1)
                placed = False
                for attempt in range(n_same):
                    pick = (first_lane + attempt) % n_same
                    k = -1
                    for kk in range(n_lanes):
                        if lane_dir[kk] == di:
                            if pick == 0:
                                k = kk
                                break
                            pick -= 1
                    ego_here = _ego_lanes_overlap(ego_d[e], ego_psi[e], eL, ego_W[e], k, lane_c, lane_w, cfg)
                    n = _lane_occupants(e, i, k, s, lane, target_lane, length, active, es, eL,
                                        ego_here, occ_s, occ_j)
                    # Middle of the widest free stretch of the zone (bumper to bumper).
                    best_x = s_jit
                    best_gap = -1e18
                    for m2 in range(n + 1):
                        a = -1e18
                        if m2 > 0:
                            jm = occ_j[m2 - 1]
                            a = occ_s[m2 - 1] + 0.5 * (eL if jm == -2 else length[e, jm])
                        b = 1e18
                        if m2 < n:
                            jm = occ_j[m2]
                            b = occ_s[m2] - 0.5 * (eL if jm == -2 else length[e, jm])
                        lo_x = max(a, z_lo)
                        hi_x = min(b, z_hi)
                        if hi_x < lo_x:
                            continue
                        if b >= 1e17:
                            x = hi_x  # open toward +s: as far from the occupant below as the zone allows
                        elif a <= -1e17:
                            x = lo_x
                        else:
                            x = min(max(0.5 * (a + b), lo_x), hi_x)
                        g = min(x - a, b - x)
                        if g > best_gap:
                            best_gap = g
                            best_x = x
                    for cand in range(2):
                        s_c = s_jit if cand == 0 else best_x
                        v_c = _spawn_speed(e, s_c, L, v0, dlt, T, di, n, occ_s, occ_j, s, v, direction,
                                           length, desired_speed, delta, time_headway, es, ev, eL, cfg)
                        if v_c < 0.0:
                            continue
                        s[e, i] = s_c
                        d[e, i] = lane_c[k]
                        v[e, i] = v_c
                        lane[e, i] = k
                        target_lane[e, i] = k
                        lc_time[e, i] = -1.0
                        lc_from[e, i] = lane_c[k]
                        d_dot[e, i] = 0.0
                        cooldown[e, i] = 0.0
                        vehicle_class[e, i] = 1 if truck else 0
                        length[e, i] = L
                        width[e, i] = W
                        desired_speed[e, i] = v0
                        delta[e, i] = dlt
                        time_headway[e, i] = T
                        acceleration[e, i] = 0.0
                        active[e, i] = True
                        spawn_end[e, i] = 0
                        placed = True
                        break
                    if placed:
                        break
            n_try += 1


@numba.njit(cache=True, inline='always')
def _lane_occupants(e, i, k, s, lane, target_lane, length, active, ego_s, ego_L, ego_here,
                    occ_s, occ_j):  # pragma: no cover - compiled
    """Fill occ_s / occ_j with the occupants of lane k (ego as −2), sorted by s; return count."""
    N = s.shape[1]
    n = 0
    for j in range(N):
        if j == i or not active[e, j]:
            continue
        if lane[e, j] != k and target_lane[e, j] != k:
            continue
        occ_s[n] = s[e, j]
        occ_j[n] = j
        n += 1
    if ego_here:
        occ_s[n] = ego_s
        occ_j[n] = -2
        n += 1
    insertion_sort(occ_s, occ_j, n)
    return n


@numba.njit(cache=True, inline='always')
def _spawn_speed(e, s_c, L, v0, dlt, T, di, n, occ_s, occ_j, s, v, direction, length,
                 desired_speed, delta, time_headway, ego_s, ego_v, ego_L, cfg
                 ):  # pragma: no cover - compiled
    """Speed [m/s] at which a vehicle may appear at s_c among the sorted occupants, or −1.

    Admissible: bumper gaps ≥ s0 to both neighbours; its own IDM braking behind its leader and
    that of its new follower (same direction) at most ``spawn_max_braking``. The speed starts at v0
    (or the follower's speed, up to 1.1 v0) and is lowered in 5 % steps until its own braking is
    admissible.
    """
    s0 = cfg[TK.MIN_GAP]
    max_brake = cfg[TK.SPAWN_MAX_BRAKING]
    ins = 0  # np.searchsorted(occ_s[:n], s_c) (side "left")
    while ins < n and occ_s[ins] < s_c:
        ins += 1
    up = occ_j[ins] if ins < n else -1
    dn = occ_j[ins - 1] if ins > 0 else -1
    lead = up if di > 0 else dn
    foll = dn if di > 0 else up
    for j in (lead, foll):
        if j == -1:
            continue
        sj = ego_s if j == -2 else s[e, j]
        Lj = ego_L if j == -2 else length[e, j]
        if abs(sj - s_c) - 0.5 * (L + Lj) < s0:
            return -1.0
    # Start at v0, or up to 1.1 v0 to keep pace with a faster follower (IDM then eases off
    # gently: a = a_max (1 − 1.1^δ) ≈ −1.5 m/s² at most).
    v_start = v0
    same_foll = False
    if foll != -1:
        dir_f = 1 if foll == -2 else direction[e, foll]
        same_foll = dir_f == di
        if same_foll:
            vf = ego_v if foll == -2 else v[e, foll]
            v_start = max(v0, min(vf, 1.1 * v0))
    v_c = v_start
    has_lead = lead != -1
    gap = 1e9
    v_lead = 0.0
    if has_lead:
        sj = ego_s if lead == -2 else s[e, lead]
        Lj = ego_L if lead == -2 else length[e, lead]
        dir_j = 1 if lead == -2 else direction[e, lead]
        vj = ego_v if lead == -2 else v[e, lead]
        gap = abs(sj - s_c) - 0.5 * (L + Lj)
        v_lead = di * dir_j * vj
    ok = False
    for m in range(21):
        v_c = v_start * (1.0 - 0.05 * m)
        if idm_acceleration(v_c, v0, dlt, T, gap, v_lead, has_lead, cfg) >= -max_brake:
            ok = True
            break
    if not ok:
        return -1.0
    if foll != -1 and same_foll:
        sf = ego_s if foll == -2 else s[e, foll]
        Lf = ego_L if foll == -2 else length[e, foll]
        vf = ego_v if foll == -2 else v[e, foll]
        v0f = max(ego_v, 1.0) if foll == -2 else desired_speed[e, foll]
        dlf = EGO_DELTA if foll == -2 else delta[e, foll]
        Tf = cfg[TK.T_LO] if foll == -2 else time_headway[e, foll]
        gap = abs(sf - s_c) - 0.5 * (L + Lf)
        if idm_acceleration(vf, v0f, dlf, Tf, gap, v_c, True, cfg) < -max_brake:
            return -1.0
    return v_c
