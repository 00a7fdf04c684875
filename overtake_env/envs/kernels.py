"""Compiled kernels of the environment step, looping over E environments and N vehicles.

Numpy over a batch of one costs about a microsecond per operation; an environment step made of
a few hundred of them would cost a millisecond. These numba kernels do the work of one traffic
interval (Frenet projection of the ego, collisions, road departure, loss of control, overtake
events, time-to-collision, reward terms) and the observation in a handful of calls, for one
environment or a thousand alike. No fastmath: the results are the same bit for bit whatever E.

Contract with the vehicle models: the first six states are X, Y, ψ, u, v, r (global position [m],
yaw [rad], longitudinal and lateral velocity [m/s], yaw rate [rad/s]); the derivative's index 4 is
v̇, so a_y = v̇ + r u.

The road is a segment table ``seg`` of shape (6, n): rows s0, length, κ, X0, Y0, θ0 (see
:attr:`overtake_env.traffic.Road.segment_table`); before s = 0 and after the last segment the
reference line continues straight, exactly as :class:`~overtake_env.traffic.Road` does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from overtake_env.envs.reward import RW, Term
from overtake_env.traffic.collision import HEAD_ON, REAR_END, SIDE
from overtake_env.traffic.kernels import insertion_sort
from overtake_env.traffic.kernels import step_kernel as traffic_step_kernel

__all__ = ["evaluate_kernel", "frenet_point", "interval_kernel", "observe_kernel", "project_kernel",
           "to_global_point"]

TWO_PI = 2.0 * math.pi


@njit(cache=True, inline='always')
def _wrap(a):
    """Wrap to [−π, π) [rad] (the same arithmetic as the Road's)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True, inline='always')
def _segment(s, seg):
    n = seg.shape[1]
    i = 0
    for j in range(n):
        if seg[0, j] <= s:
            i = j
    return i


@njit(cache=True, inline='always')
def to_global_point(s, d, seg):
    """Global (X, Y, θ) of the Frenet point (s, d) [m, m, rad]; the Road's ``to_global`` for one point."""
    n = seg.shape[1]
    i = _segment(s, seg)
    u = s - seg[0, i]
    L = seg[1, i]
    kappa = seg[2, i]
    x0 = seg[3, i]
    y0 = seg[4, i]
    th0 = seg[5, i]
    if u < 0.0:
        u_arc = 0.0
    elif i == n - 1 and u > L:
        u_arc = L
    else:
        u_arc = u
    th = th0 + kappa * u_arc
    if kappa == 0.0:
        xa = x0 + u_arc * math.cos(th0)
        ya = y0 + u_arc * math.sin(th0)
    else:
        xa = x0 + (math.sin(th) - math.sin(th0)) / kappa
        ya = y0 - (math.cos(th) - math.cos(th0)) / kappa
    rest = u - u_arc
    c, sn = math.cos(th), math.sin(th)
    return xa + rest * c - d * sn, ya + rest * sn + d * c, _wrap(th)


@njit(cache=True, inline='always')
def frenet_point(X, Y, yaw, seg):
    """(s, d, ψ − θ_road) of one global pose; the Road's ``to_frenet`` for one point."""
    n = seg.shape[1]
    best_dist = np.inf
    best_s = 0.0
    best_d = 0.0
    for i in range(n):
        kappa = seg[2, i]
        th0 = seg[5, i]
        dx = X - seg[3, i]
        dy = Y - seg[4, i]
        if kappa == 0.0:
            u = dx * math.cos(th0) + dy * math.sin(th0)
            d = -dx * math.sin(th0) + dy * math.cos(th0)
        else:
            R = 1.0 / kappa
            rx = dx + R * math.sin(th0)
            ry = dy - R * math.cos(th0)
            sgn = 1.0 if kappa > 0 else -1.0
            th = math.atan2(sgn * rx, -sgn * ry)
            u = _wrap(th - th0) / kappa
            period = TWO_PI / abs(kappa)
            u = u + np.rint((0.5 * seg[1, i] - u) / period) * period
            d = R - sgn * math.hypot(rx, ry)
        lo = -np.inf if i == 0 else 0.0
        hi = np.inf if i == n - 1 else seg[1, i]
        u_c = min(max(u, lo), hi)
        if lo - 1e-9 <= u <= hi + 1e-9:
            dist = abs(d)
        else:
            Xc, Yc, _ = to_global_point(seg[0, i] + u_c, 0.0, seg)
            dist = math.hypot(X - Xc, Y - Yc)
        if dist < best_dist:
            best_dist = dist
            best_s = seg[0, i] + u_c
            best_d = d
    _, _, theta = to_global_point(best_s, 0.0, seg)
    return best_s, best_d, _wrap(yaw - theta)


@njit(cache=True, inline='always')
def curvature_at(s, seg):
    """κ of the reference line at s [1/m] (0 on the straight extensions)."""
    i = _segment(s, seg)
    u = s - seg[0, i]
    if u < 0.0 or u > seg[1, i]:
        return 0.0
    return seg[2, i]


@njit(cache=True, inline='always')
def lane_of(d, n_lanes, lane_width):
    """Lane index of lateral offset d [m] (lanes numbered from the right, clipped)."""
    k = math.floor(d / lane_width + 0.5 * n_lanes)
    return min(max(k, 0), n_lanes - 1)


@njit(cache=True)
def project_kernel(x, seg, n_lanes, lane_width, ego_length, ego_width,
                   fs, fd, fhe, lane, ego_s, ego_d, ego_v, ego_psi, ego_L, ego_W, skip):
    """Project every ego onto the road and fill the ego arrays the traffic step reads.

    Writes the Frenet pose (``fs``, ``fd``, ``fhe``), the lane, and the traffic's view of the ego:
    s, d, speed, the direction of its velocity relative to the road (ψ − θ + β), length, width;
    not in the environments where ``skip`` (E,) is True.
    """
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


@njit(cache=True, inline='always')
def _overlap(s1, d1, psi1, L1, W1, s2, d2, psi2, L2, W2):
    """Separating-axis test of two oriented rectangles in the (s, d) plane (touching: separate)."""
    ds = s2 - s1
    dd = d2 - d1
    for k in range(4):
        if k == 0:
            alpha = psi1
        elif k == 1:
            alpha = psi1 + 0.5 * math.pi
        elif k == 2:
            alpha = psi2
        else:
            alpha = psi2 + 0.5 * math.pi
        ca, sa = math.cos(alpha), math.sin(alpha)
        dist = abs(ds * ca + dd * sa)
        r1 = 0.5 * L1 * abs(math.cos(psi1 - alpha)) + 0.5 * W1 * abs(math.sin(psi1 - alpha))
        r2 = 0.5 * L2 * abs(math.cos(psi2 - alpha)) + 0.5 * W2 * abs(math.sin(psi2 - alpha))
        if dist >= r1 + r2:
            return False
    return True


@njit(cache=True)
def evaluate_kernel(x, deriv, fs, fd, fhe, lane, ego_L, ego_W, ego_v, ego_psi,
                    tr_s, tr_d, tr_speed, tr_dir, tr_lane, tr_len, tr_wid, tr_ddot, tr_active,
                    old_s, old_active, follow, passing, pass_lane,
                    done, prev_lane, prev_ay, t, overtakes, returns_home, passes_excursion,
                    excursion_start, time_oncoming, time_out_of_home, min_ttc, peak_ay, peak_jerk,
                    collision_kind, collided_with, offroad, lost_control, returned_now, pass_time,
                    manoeuvres, return_lane, terms, rp, dt, half_width, lanes_forward, home_lane, skip):
    """Everything evaluated once per traffic interval ``dt`` [s], for every environment.

    Collisions (oriented rectangles; kind rear-end, head-on or side), road departure, loss of
    control, the per-second reward terms, time-to-collision and the overtake and go-back events of
    ``overtaking-task.md``; termination latches in ``done``. ``terms`` (E, 8) accumulates the reward
    terms of the policy step; ``returned_now`` / ``pass_time`` flag a return home and its duration.
    Returns the number of environments that returned home in this interval. The environments
    where ``skip`` (E,) is True are left as they are.
    """
    E = x.shape[0]
    N = tr_s.shape[1]
    n_returned = 0
    for e in range(E):
        if skip[e]:
            continue
        live = not done[e]
        t[e] += dt
        u = x[e, 3]
        v = x[e, 4]
        r = x[e, 5]
        beta = math.atan2(v, max(u, 1e-9))
        ay = deriv[e, 4] + r * u
        s_e = fs[e]
        d_e = fd[e]
        psi_body = fhe[e]
        L_e = ego_L[e]
        W_e = ego_W[e]
        v_along = ego_v[e] * math.cos(ego_psi[e])
        lane_e = lane[e]
        # ---- collision: the nearest overlapping active vehicle
        hit = -1
        hit_dist = np.inf
        reach_e = 0.5 * (L_e + W_e) + 1.0
        for j in range(N):
            if not tr_active[e, j]:
                continue
            # Farther apart than the half-diagonals plus 1 m: the rectangles are at least 0.7 m apart
            # along one of the four test axes, so _overlap would say False (skipping it changes nothing).
            reach = reach_e + 0.5 * (tr_len[e, j] + tr_wid[e, j])
            if abs(tr_s[e, j] - s_e) > reach or abs(tr_d[e, j] - d_e) > reach:
                continue
            psi_j = math.atan2(tr_ddot[e, j], tr_dir[e, j] * max(tr_speed[e, j], 0.1))
            if _overlap(s_e, d_e, psi_body, L_e, W_e, tr_s[e, j], tr_d[e, j], psi_j, tr_len[e, j],
                        tr_wid[e, j]):
                dist = math.hypot(tr_s[e, j] - s_e, tr_d[e, j] - d_e)
                if dist < hit_dist:
                    hit_dist = dist
                    hit = j
        collided = live and hit >= 0
        if collided:
            psi_j = math.atan2(tr_ddot[e, hit], tr_dir[e, hit] * max(tr_speed[e, hit], 0.1))
            rel = _wrap(psi_body - psi_j)
            pen_long = 0.5 * (L_e + tr_len[e, hit]) - abs(tr_s[e, hit] - s_e)
            pen_lat = 0.5 * (W_e + tr_wid[e, hit]) - abs(tr_d[e, hit] - d_e)
            if abs(rel) > 0.5 * math.pi:
                collision_kind[e] = HEAD_ON
            elif pen_long < pen_lat:
                collision_kind[e] = REAR_END
            else:
                collision_kind[e] = SIDE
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
def observe_kernel(x, steer_index, fs, fd, fhe, lane, ego_v, ego_psi, tr_s, tr_d, tr_speed, tr_dir,
                   tr_len, tr_active, K, obs_range, lat_scale, speed_scale, rel_speed_scale, max_beta,
                   max_steer, lane_width, n_lanes, half_width, lane_centers, out, rows):
    """Fill the ``rows`` of ``out`` (E, 8 + 6 K) with the observation (see :class:`OvertakeEnv` for
    the features); the other rows are left as they are."""
    N = tr_s.shape[1]
    W = out.shape[1]
    n_obs = min(8 + 6 * K, W)
    cand_d = np.empty(N)
    cand_j = np.empty(N, dtype=np.int64)
    for e in rows:
        u = x[e, 3]
        v = x[e, 4]
        for i in range(W):
            out[e, i] = 0.0
        out[e, 0] = u / speed_scale
        out[e, 1] = x[e, 5] / 0.5
        out[e, 2] = math.atan2(v, max(u, 1e-9)) / max_beta
        out[e, 3] = (fd[e] - lane_centers[lane[e]]) / (0.5 * lane_width)
        out[e, 4] = fhe[e] / (0.25 * math.pi)
        out[e, 5] = x[e, steer_index] / max_steer
        out[e, 6] = lane[e] / max(n_lanes - 1, 1)
        out[e, 7] = fd[e] / half_width
        v_along = ego_v[e] * math.cos(ego_psi[e])
        # The K nearest active vehicles within obs_range, nearest first, ties in index order: a
        # stable sort of the candidates by distance (what K passes of "the nearest one not yet
        # chosen" pick).
        s_e = fs[e]
        n = 0
        for j in range(N):
            if not tr_active[e, j]:
                continue
            dist = abs(tr_s[e, j] - s_e)
            if dist <= obs_range:
                cand_d[n] = dist
                cand_j[n] = j
                n += 1
        insertion_sort(cand_d, cand_j, n)
        for k in range(min(K, n)):
            best = cand_j[k]
            base = 8 + 6 * k
            out[e, base] = 1.0
            out[e, base + 1] = (tr_s[e, best] - s_e) / obs_range
            out[e, base + 2] = (tr_d[e, best] - fd[e]) / lat_scale
            out[e, base + 3] = (tr_dir[e, best] * tr_speed[e, best] - v_along) / rel_speed_scale
            out[e, base + 4] = tr_len[e, best] / 15.0
            out[e, base + 5] = 1.0 if tr_dir[e, best] < 0 else 0.0
        for i in range(n_obs):  # the other columns are 0
            value = out[e, i]
            if not math.isfinite(value):
                value = 0.0
            out[e, i] = min(max(value, -1.0), 1.0)


@njit(cache=True)
def interval_kernel(x, deriv, seg, n_lanes, lane_width, ego_length, ego_width, fs, fd, fhe, lane,
                    ego_s, ego_d, ego_v, ego_psi, ego_L, ego_W,
                    tr_s, tr_d, tr_speed, tr_dir, tr_lane, tr_target, tr_lc_time, tr_lc_from, tr_ddot,
                    tr_cooldown, tr_class, tr_len, tr_wid, tr_v0, tr_delta, tr_T, tr_acc, tr_active,
                    tr_spawn_end, lane_centers, lane_dirs, traffic_cfg, uniforms,
                    old_s, old_active, follow, passing, pass_lane,
                    done, prev_lane, prev_ay, t, overtakes, returns_home, passes_excursion,
                    excursion_start, time_oncoming, time_out_of_home, min_ttc, peak_ay, peak_jerk,
                    collision_kind, collided_with, offroad, lost_control, returned_now, pass_time,
                    manoeuvres, return_lane, terms, rp, dt, half_width, lanes_forward, home_lane, skip):
    """One traffic interval after the vehicle-model steps: :func:`project_kernel`, the traffic's
    IDM/MOBIL step (:func:`overtake_env.traffic.kernels.step_kernel`) and :func:`evaluate_kernel`
    in a single compiled call, none of which touches the environments where ``skip`` (E,) is True.
    Returns the number of environments that returned home."""
    project_kernel(x, seg, n_lanes, lane_width, ego_length, ego_width, fs, fd, fhe, lane,
                   ego_s, ego_d, ego_v, ego_psi, ego_L, ego_W, skip)
    old_s[:] = tr_s
    old_active[:] = tr_active
    traffic_step_kernel(tr_s, tr_d, tr_speed, tr_dir, tr_lane, tr_target, tr_lc_time, tr_lc_from,
                        tr_ddot, tr_cooldown, tr_class, tr_len, tr_wid, tr_v0, tr_delta, tr_T, tr_acc,
                        tr_active, tr_spawn_end, ego_s, ego_d, ego_v, ego_psi, ego_L, ego_W,
                        lane_centers, lane_dirs, lane_width, traffic_cfg, uniforms, dt, skip)
    return evaluate_kernel(x, deriv, fs, fd, fhe, lane, ego_L, ego_W, ego_v, ego_psi,
                           tr_s, tr_d, tr_speed, tr_dir, tr_lane, tr_len, tr_wid, tr_ddot, tr_active,
                           old_s, old_active, follow, passing, pass_lane,
                           done, prev_lane, prev_ay, t, overtakes, returns_home, passes_excursion,
                           excursion_start, time_oncoming, time_out_of_home, min_ttc, peak_ay, peak_jerk,
                           collision_kind, collided_with, offroad, lost_control, returned_now, pass_time,
                           manoeuvres, return_lane, terms, rp, dt, half_width, lanes_forward, home_lane,
                           skip)


#: Lanes described by the lane features, in order: the ego's lane, the one to its left, to its right.
LANE_SLOTS = 3
#: Features of each described lane, in order (see :class:`~overtake_env.envs.OvertakeEnv`).
LANE_FEATURE_COUNT = 5


@njit(cache=True)
def lane_features_kernel(fs, lane, ego_v, ego_psi, ego_L, tr_s, tr_speed, tr_dir, tr_lane, tr_target,
                         tr_len, tr_active, n_lanes, obs_range, gap_scale, ttc_scale, out, rows):
    """Fill the ``rows`` of ``out`` (E, 15) with the gap and closing-rate features of the ego's lane and
    its neighbours.

    For the ego's lane ℓ, ℓ + 1 (left) and ℓ − 1 (right), five features each: the lane exists (1 / 0);
    the bumper gap g to the nearest vehicle ahead as g / (|g| + g₀) (1: nothing within
    ``obs_range``; < 0: overlapping, i.e. alongside); its closing rate as ``ttc_scale`` / TTC
    = (V_ego − V_j) · ttc_scale / max(g, 1 m), where V are velocities along the road (oncoming vehicles
    close at V_ego + V_j); the same two for the nearest vehicle behind (closing = V_j − V_ego). A
    vehicle changing lanes counts in both lanes. Everything is clipped to [−1, 1].

    :param gap_scale: g₀ [m]. :param ttc_scale: [s].
    """
    N = tr_s.shape[1]
    for e in rows:
        v_ego = ego_v[e] * math.cos(ego_psi[e])
        half_ego = 0.5 * ego_L[e]
        for slot in range(3):
            lane_k = lane[e] + (0, 1, -1)[slot]
            base = 5 * slot
            if lane_k < 0 or lane_k >= n_lanes:
                for i in range(5):
                    out[e, base + i] = 0.0
                continue
            front_gap = np.inf
            front_v = 0.0
            rear_gap = np.inf
            rear_v = 0.0
            for j in range(N):
                if not tr_active[e, j] or (tr_lane[e, j] != lane_k and tr_target[e, j] != lane_k):
                    continue
                ds = tr_s[e, j] - fs[e]
                if abs(ds) > obs_range:
                    continue
                if ds >= 0.0:
                    gap = ds - 0.5 * tr_len[e, j] - half_ego
                    if gap < front_gap:
                        front_gap = gap
                        front_v = tr_dir[e, j] * tr_speed[e, j]
                else:
                    gap = -ds - 0.5 * tr_len[e, j] - half_ego
                    if gap < rear_gap:
                        rear_gap = gap
                        rear_v = tr_dir[e, j] * tr_speed[e, j]
            out[e, base] = 1.0
            if math.isfinite(front_gap):
                out[e, base + 1] = front_gap / (abs(front_gap) + gap_scale)
                out[e, base + 2] = (v_ego - front_v) * ttc_scale / max(front_gap, 1.0)
            else:
                out[e, base + 1] = 1.0
                out[e, base + 2] = 0.0
            if math.isfinite(rear_gap):
                out[e, base + 3] = rear_gap / (abs(rear_gap) + gap_scale)
                out[e, base + 4] = (rear_v - v_ego) * ttc_scale / max(rear_gap, 1.0)
            else:
                out[e, base + 3] = 1.0
                out[e, base + 4] = 0.0
            for i in range(5):
                value = out[e, base + i]
                if not math.isfinite(value):
                    value = 0.0
                out[e, base + i] = min(max(value, -1.0), 1.0)
