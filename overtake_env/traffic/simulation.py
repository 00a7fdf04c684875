"""Traffic state, initial placement and the step: pure functions over (E, N) arrays.

Conventions (``overtaking-task.md``, Traffic):

- ``speed`` v ≥ 0 [m/s] is the magnitude along the vehicle's direction of travel; ``direction`` is
  +1 (toward +s, the ego's direction) or −1 (oncoming, toward −s). The velocity along s is
  ``direction * speed``.
- ``lane`` is the lane a vehicle is in; ``target_lane`` differs from it during a lane change, when the
  vehicle occupies both lanes (its followers in both lanes react to it) and ``d`` follows a quintic
  (minimum-jerk) profile over ``lane_change_duration``; ``lane`` switches to the target at the end.
- Traffic moves along the reference line: ``s`` advances by the speed, whatever the lane's offset
  (on an arc of radius R a lane at offset d is (1 − d / R) as long: a relative error below 2 % for
  R ≥ 200 m).
- Vehicles out of range are made inactive and placed again at the other end of the range when an
  admissible gap is found (usually in the same step); ``active`` marks vehicles on the road.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from overtake_env.tables import Column, new_table
from overtake_env.traffic import kernels
from overtake_env.traffic.columns import EG, TB, TF, TI
from overtake_env.traffic.geometry import traffic_heading
from overtake_env.traffic.params import CAR, TK, TRUCK, TrafficConfig
from overtake_env.traffic.road import Road

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["EG", "TB", "TF", "TI", "EgoRelative", "EgoState", "TrafficState", "equilibrium_gap",
           "equilibrium_speed", "init_traffic", "relative_to_ego", "step_traffic"]


class TrafficState:
    """Traffic of E environments with N vehicles each, as three state tables
    (:mod:`overtake_env.tables`): ``f`` (len(TF), E, N) float64, ``i`` (len(TI), E, N) int64 and
    ``b`` (len(TB), E, N) bool. Each column is also an attribute, an (E, N) view:

    :ivar s: arc length of the vehicle centre [m].
    :ivar d: lateral offset of the centre, left positive [m].
    :ivar speed: v ≥ 0 along the direction of travel [m/s].
    :ivar direction: +1 (ego's direction) or −1 (oncoming) [int].
    :ivar lane: current lane index [int]; ``target_lane`` the lane being changed to [int].
    :ivar lane_change_time: time since the lane change started [s]; −1 when not changing.
    :ivar lane_change_from: d at the start of the lane change [m].
    :ivar d_dot: lateral speed ḋ [m/s]; ``cooldown`` time before the next lane change [s].
    :ivar vehicle_class: ``CAR`` (0) or ``TRUCK`` (1); ``length``, ``width`` [m].
    :ivar desired_speed: IDM v0 [m/s]; ``delta`` IDM δ; ``time_headway`` IDM T [s].
    :ivar acceleration: last IDM acceleration [m/s²].
    :ivar active: on the road (False: waiting to be recycled); ``spawn_end`` +1 / −1: to be placed
        ahead of / behind the ego, 0: nothing pending.
    """

    #: every column's attribute name, in the order of the former per-field arrays
    FIELDS = ("s", "d", "speed", "direction", "lane", "target_lane", "lane_change_time",
              "lane_change_from", "d_dot", "cooldown", "vehicle_class", "length", "width",
              "desired_speed", "delta", "time_headway", "acceleration", "active", "spawn_end")

    s = Column("f", TF.S)
    d = Column("f", TF.D)
    speed = Column("f", TF.SPEED)
    lane_change_time = Column("f", TF.LANE_CHANGE_TIME)
    lane_change_from = Column("f", TF.LANE_CHANGE_FROM)
    d_dot = Column("f", TF.D_DOT)
    cooldown = Column("f", TF.COOLDOWN)
    length = Column("f", TF.LENGTH)
    width = Column("f", TF.WIDTH)
    desired_speed = Column("f", TF.DESIRED_SPEED)
    delta = Column("f", TF.DELTA)
    time_headway = Column("f", TF.TIME_HEADWAY)
    acceleration = Column("f", TF.ACCELERATION)
    direction = Column("i", TI.DIRECTION)
    lane = Column("i", TI.LANE)
    target_lane = Column("i", TI.TARGET_LANE)
    vehicle_class = Column("i", TI.VEHICLE_CLASS)
    spawn_end = Column("i", TI.SPAWN_END)
    active = Column("b", TB.ACTIVE)

    def __init__(self, f: np.ndarray, i: np.ndarray, b: np.ndarray) -> None:
        shape = f.shape[1:]
        for name, table, cols, dtype in (("f", f, TF, np.float64), ("i", i, TI, np.int64),
                                         ("b", b, TB, np.bool_)):
            if table.shape != (len(cols), *shape) or table.dtype != dtype or table.ndim != 3:
                raise ValueError(f"TrafficState.{name}: expected a {np.dtype(dtype)} table of shape "
                                 f"{(len(cols), *shape)}, got {table.dtype} {table.shape}")
        self.f = np.ascontiguousarray(f)
        self.i = np.ascontiguousarray(i)
        self.b = np.ascontiguousarray(b)

    @classmethod
    def empty(cls, n_envs: int, n_vehicles: int) -> TrafficState:
        """E × N vehicles, all inactive, not changing lanes (lane_change_time −1)."""
        shape = (int(n_envs), int(n_vehicles))
        return cls(new_table(TF, shape, fill={TF.LANE_CHANGE_TIME: -1.0}),
                   new_table(TI, shape, np.int64), new_table(TB, shape, np.bool_))

    @property
    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f, i, b)."""
        return self.f, self.i, self.b

    def columns(self) -> list[np.ndarray]:
        """The (E, N) views of every column, in :attr:`FIELDS` order."""
        return [getattr(self, name) for name in self.FIELDS]

    @property
    def n_envs(self) -> int:
        """E."""
        return self.f.shape[1]

    @property
    def n_vehicles(self) -> int:
        """N (fixed for an episode)."""
        return self.f.shape[2]

    @property
    def heading(self) -> np.ndarray:
        """Heading relative to the road, ψ = atan2(ḋ, direction · v) [rad] (≈ π when oncoming)."""
        return traffic_heading(self.d_dot, self.direction, self.speed)

    @property
    def changing_lane(self) -> np.ndarray:
        """(E, N) bool: the vehicle is in a lane change."""
        return self.lane_change_time >= 0.0

    def copy(self) -> TrafficState:
        """Deep copy."""
        return TrafficState(self.f.copy(), self.i.copy(), self.b.copy())

    def where(self, env_mask: np.ndarray, other: TrafficState) -> TrafficState:
        """Rows of ``other`` for the environments where ``env_mask`` (E,) is True, else own rows
        (for resetting some environments of a batch; both must have the same N)."""
        m = np.asarray(env_mask, dtype=bool)[None, :, None]
        return TrafficState(*(np.where(m, a, b) for a, b in zip(other.tables, self.tables, strict=True)))

    def set_rows(self, rows: np.ndarray, other: TrafficState) -> None:
        """Environments ``rows`` of this state := the environments of ``other`` (in order)."""
        for mine, theirs in zip(self.tables, other.tables, strict=True):
            mine[:, rows] = theirs


class EgoState:
    """The ego as the traffic sees it: one table ``t`` (len(EG), E) float64; each column is an (E,)
    attribute:

    :ivar s: arc length of the ego's centre [m]; ``d`` its lateral offset, left positive [m].
    :ivar speed: speed [m/s]; its component along the road is speed · cos(heading).
    :ivar heading: heading error ψ relative to the road [rad].
    :ivar length: body length [m]; ``width`` body width [m].
    """

    FIELDS = ("s", "d", "speed", "heading", "length", "width")

    s = Column("t", EG.S)
    d = Column("t", EG.D)
    speed = Column("t", EG.SPEED)
    heading = Column("t", EG.HEADING)
    length = Column("t", EG.LENGTH)
    width = Column("t", EG.WIDTH)

    def __init__(self, t: np.ndarray) -> None:
        if t.ndim != 2 or t.shape[0] != len(EG) or t.dtype != np.float64:
            raise ValueError(f"EgoState.t: expected a float64 table of shape ({len(EG)}, E), "
                             f"got {t.dtype} {t.shape}")
        self.t = np.ascontiguousarray(t)

    @classmethod
    def make(cls, s: ArrayLike, d: ArrayLike, speed: ArrayLike, heading: ArrayLike = 0.0,
             length: ArrayLike = 4.5, width: ArrayLike = 1.8, n_envs: int | None = None) -> EgoState:
        """Build from scalars or (E,) arrays (broadcast to ``n_envs`` if given)."""
        vals = [np.atleast_1d(np.asarray(x, dtype=np.float64))
                for x in (s, d, speed, heading, length, width)]
        E = n_envs if n_envs is not None else max(v.shape[0] for v in vals)
        return cls(np.array([np.broadcast_to(v, (E,)) for v in vals], dtype=np.float64))

    def columns(self) -> list[np.ndarray]:
        """The (E,) views of every column, in :attr:`FIELDS` order."""
        return [getattr(self, name) for name in self.FIELDS]


@dataclass
class EgoRelative:
    """Traffic seen from the ego, (E, N) arrays for the observation.

    :ivar ds: Δs = s − s_ego [m]; ``dd`` Δd = d − d_ego [m].
    :ivar dv: Δv = direction · v − v_ego cos ψ_ego, relative speed along s [m/s].
    :ivar length: [m]; ``width`` [m]; ``oncoming`` bool; ``active`` bool (inactive rows are not on
        the road and must be masked).
    :ivar heading: vehicle heading relative to the road [rad].
    """

    ds: np.ndarray
    dd: np.ndarray
    dv: np.ndarray
    length: np.ndarray
    width: np.ndarray
    oncoming: np.ndarray
    active: np.ndarray
    heading: np.ndarray


@functools.lru_cache(maxsize=64)
def _cfg_array(cfg: TrafficConfig) -> np.ndarray:
    return cfg.to_array()


@njit(cache=True, inline='always')
def equilibrium_gap_scalar(v, v0, delta, T, s0):
    """IDM equilibrium gap for Δv = 0: s_e(v) = (s0 + v T) / sqrt(1 − (v / v0)^δ) [m] (bumper to
    bumper; infinite for v ≥ v0)."""
    free = 1.0 - (v / v0) ** delta
    if free > 0.0:
        return (s0 + v * T) / math.sqrt(max(free, 1e-300))
    return np.inf


#: Slack of the certain-outcome tests of :func:`equilibrium_speed_scalar` (≈ 90 units in the last
#: place: more than the rounding error of :func:`equilibrium_gap_scalar` for δ ≤ 10).
_SLACK = 1e-14


@njit(cache=True, inline='always')
def _surely_below(v, gap, v0, delta, T, s0):
    """Is the computed :func:`equilibrium_gap_scalar` of every speed ≤ v certainly ≤ ``gap``?

    The true s_e increases with v, and its computed value differs from it by less than the slack
    (for δ ≤ 10 the power's relative error is below 12 units in the last place, so 1 − (v/v0)^δ is
    off by less than 1e-14 absolute, the rest by a few units relative)."""
    f = 1.0 - (v / v0) ** delta
    return f > _SLACK and (s0 + v * T) * (1.0 + _SLACK) < gap * math.sqrt(f - _SLACK)


@njit(cache=True, inline='always')
def _surely_above(v, gap, v0, delta, T, s0):
    """Is the computed :func:`equilibrium_gap_scalar` of every speed ≥ v certainly > ``gap``?"""
    f = 1.0 - (v / v0) ** delta
    return (s0 + v * T) * (1.0 - _SLACK) > gap * math.sqrt(max(f, 0.0) + _SLACK)


@njit(cache=True)
def equilibrium_speed_scalar(gap, v0, delta, T, s0):
    """Inverse of :func:`equilibrium_gap_scalar`: the speed v_e [m/s] at which ``gap`` [m] is the
    IDM equilibrium gap (0 for gap ≤ s0), by bisection to 1e-9 relative.

    The result is that of 60 plain halvings of [0, v0] (keep the lower half where the computed
    s_e(mid) ≤ gap), bit for bit, with far fewer evaluations of s_e: Newton's method on
    gap² (1 − (v/v0)^δ) − (s0 + v T)² (concave and decreasing, so from v0 it approaches the root
    from above) finds a bracket [a, b] a few hundred ulps wide around the root, outside which the
    outcome of a halving is certain (:func:`_surely_below`, :func:`_surely_above`); only the mids
    inside it are evaluated, and the halvings stop once they no longer change the interval (the
    rest would repeat the same step). Without a certain bracket every mid is evaluated.
    """
    a = -1.0  # mids ≤ a: s_e(mid) ≤ gap for certain; mids ≥ b: s_e(mid) > gap for certain
    b = np.inf
    if gap > s0 and v0 > 0.0 and 1.0 <= delta <= 10.0 and T >= 0.0 and gap < 1e150:
        g2 = gap * gap
        r = v0
        for _ in range(40):
            p = (r / v0) ** delta
            n = s0 + r * T
            step = (g2 * (1.0 - p) - n * n) / (-g2 * delta * p / r - 2.0 * T * n)
            r -= step
            if not (abs(step) > 1e-9 * r):  # quadratic convergence: r is now exact to ~1e-18
                break
        for w in (4e-14, 1e-12):
            a_c = r * (1.0 - w)
            b_c = r * (1.0 + w)
            if (a_c > 0.0 and b_c < v0 and _surely_below(a_c, gap, v0, delta, T, s0)
                    and _surely_above(b_c, gap, v0, delta, T, s0)):
                a = a_c
                b = b_c
                break
    lo = 0.0
    hi = v0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid <= a:
            below = True
        elif mid >= b:
            below = False
        else:
            below = equilibrium_gap_scalar(mid, v0, delta, T, s0) <= gap
        if below:
            if lo == mid:
                break  # (lo, hi) unchanged: every further halving is this one again
            lo = mid
        else:
            if hi == mid:
                break
            hi = mid
    return lo


_gap_vec = np.vectorize(equilibrium_gap_scalar, otypes=[np.float64])
_speed_vec = np.vectorize(equilibrium_speed_scalar, otypes=[np.float64])


def equilibrium_gap(v: np.ndarray | float, v0: np.ndarray | float, delta: np.ndarray | float,
                    T: np.ndarray | float, cfg: TrafficConfig) -> np.ndarray:
    """:func:`equilibrium_gap_scalar` over arrays (broadcast) [m]."""
    return _gap_vec(v, v0, delta, T, cfg.min_gap)


def equilibrium_speed(gap: np.ndarray | float, v0: np.ndarray | float, delta: np.ndarray | float,
                      T: np.ndarray | float, cfg: TrafficConfig) -> np.ndarray:
    """:func:`equilibrium_speed_scalar` over arrays (broadcast) [m/s]."""
    return _speed_vec(gap, v0, delta, T, cfg.min_gap)


def traffic_size(road: Road, cfg: TrafficConfig, n_vehicles: int | None = None) -> int:
    """N of :func:`init_traffic`: the vehicles of one environment."""
    return int(_lane_counts(road, cfg, n_vehicles).sum())


def _lane_counts(road: Road, cfg: TrafficConfig, n_vehicles: int | None) -> np.ndarray:
    counts = np.array([cfg.vehicles_per_lane(oncoming=bool(road.lane_directions[k] < 0))
                       for k in range(road.n_lanes)], dtype=np.int64)
    if n_vehicles is None:
        return counts
    weights = counts.astype(np.float64) if counts.sum() > 0 else np.ones(road.n_lanes)
    exact = weights / weights.sum() * n_vehicles
    out = np.floor(exact).astype(np.int64)
    rest = n_vehicles - out.sum()
    out[np.argsort(-(exact - out), kind="stable")[:rest]] += 1
    return out


def init_traffic(road: Road, cfg: TrafficConfig, rng: np.random.Generator | None, ego_s: ArrayLike = 0.0,
                 ego_speed: ArrayLike = 20.0, n_envs: int = 1, ego_d: ArrayLike | None = None,
                 ego_length: float = 4.5,
                 n_vehicles: int | None = None, uniforms: np.ndarray | None = None) -> TrafficState:
    """Initial traffic around the ego, each vehicle at an IDM equilibrium gap behind its leader.

    Per lane, ``density × (range_behind + range_ahead)`` vehicles (oncoming lanes:
    ``oncoming_density``) are spread evenly with ±30 % jitter over the range; going from the front
    of the lane (in its direction of travel) to the back, each one gets the speed
    v = min(v0, v_leader, v_e(gap)), v_e the equilibrium speed of its gap, so that no one starts
    braking. A vehicle that would sit closer than s0 to its leader, or in front of the ego closer
    than s0 + v_ego T, starts inactive and is placed by the recycling later.

    :param road: the road (lanes, directions).
    :param cfg: traffic configuration.
    :param rng: the environment's seeded generator (the only source of randomness).
    :param ego_s: ego arc length [m], scalar or (E,).
    :param ego_speed: ego speed [m/s], scalar or (E,).
    :param n_envs: E.
    :param ego_d: ego lateral offset [m] (default: centre of the home lane).
    :param ego_length: ego body length [m].
    :param n_vehicles: N; by default from the densities. Given, it is split over the lanes in
        proportion to the densities.
    :param uniforms: (E, N, 5) numbers in [0, 1) to use instead of drawing ``rng.random((E, N, 5))``
        (a batch of environments with one generator each draws its own rows).
    """
    E = int(n_envs)
    ego_s = np.ascontiguousarray(np.broadcast_to(np.asarray(ego_s, dtype=np.float64), (E,)))
    ego_v = np.ascontiguousarray(np.broadcast_to(np.asarray(ego_speed, dtype=np.float64), (E,)))
    if ego_d is None:
        ego_d = road.lane_centers[road.home_lane]
    ego_d = np.ascontiguousarray(np.broadcast_to(np.asarray(ego_d, dtype=np.float64), (E,)))
    counts = _lane_counts(road, cfg, n_vehicles)
    N = int(counts.sum())
    # Five uniforms per vehicle, lane after lane, environment after environment.
    if uniforms is None:
        if rng is None:
            raise ValueError("init_traffic needs `rng` or `uniforms`")
        uniforms = rng.random((E, N, 5))
    elif uniforms.shape != (E, N, 5):
        raise ValueError(f"init_traffic: uniforms must have shape {(E, N, 5)}, got {uniforms.shape}")
    state = TrafficState.empty(E, N)
    _init_rows(state, np.arange(E), uniforms, counts,
               np.ascontiguousarray(road.lane_centers, dtype=np.float64),
               np.ascontiguousarray(road.lane_directions), float(road.lane_width), ego_s, ego_d, ego_v,
               float(ego_length), _cfg_array(cfg))
    return state


def _init_rows(state: TrafficState, rows: np.ndarray, uniforms: np.ndarray, counts: np.ndarray,
               lane_centers: np.ndarray, lane_dirs: np.ndarray, lane_width: float, ego_s: np.ndarray,
               ego_d: np.ndarray, ego_v: np.ndarray, ego_length: float, consts: np.ndarray) -> None:
    """Fill the rows ``rows`` of ``state`` (every field, in place) as :func:`init_traffic` does, the
    k-th from ``uniforms[k]`` and the k-th ego values; ``counts`` are the vehicles per lane
    (:func:`_lane_counts`), ``consts`` the traffic config vector (:class:`TK`)."""
    _init_kernel(uniforms, counts, lane_centers, lane_dirs, lane_width, ego_s, ego_d, ego_v, ego_length,
                 consts, rows, state.f, state.i, state.b)


@njit(cache=True)
def _init_kernel(U, counts, lane_centers, lane_dirs, lane_width, ego_s, ego_d, ego_v, ego_length, c, rows,
                 tf, ti, tb):
    """Placement of :func:`init_traffic`, per environment and lane (see its docstring): environment
    e (row e of ``U`` and the ego arrays) fills row ``rows[e]`` of every column of the traffic
    tables ``tf``, ``ti``, ``tb`` (:class:`TrafficState`), all N vehicles."""
    s_out, d_out, lcf_out, v_out = tf[TF.S], tf[TF.D], tf[TF.LANE_CHANGE_FROM], tf[TF.SPEED]
    len_out, wid_out, v0_out = tf[TF.LENGTH], tf[TF.WIDTH], tf[TF.DESIRED_SPEED]
    delta_out, T_out, ddot_out = tf[TF.DELTA], tf[TF.TIME_HEADWAY], tf[TF.D_DOT]
    cool_out, acc_out, lct_out = tf[TF.COOLDOWN], tf[TF.ACCELERATION], tf[TF.LANE_CHANGE_TIME]
    dir_out, lane_out, target_out = ti[TI.DIRECTION], ti[TI.LANE], ti[TI.TARGET_LANE]
    cls_out, spawn_out = ti[TI.VEHICLE_CLASS], ti[TI.SPAWN_END]
    active_out = tb[TB.ACTIVE]
    E = U.shape[0]
    n_lanes = counts.shape[0]
    s0 = c[TK.MIN_GAP]
    lo_s = -c[TK.RANGE_BEHIND] + c[TK.SPAWN_MARGIN]
    hi_s = c[TK.RANGE_AHEAD] - c[TK.SPAWN_MARGIN]
    T_hi = c[TK.T_HI]
    for e in range(E):
        row = rows[e]
        for j in range(s_out.shape[1]):
            ddot_out[row, j] = 0.0
            cool_out[row, j] = 0.0
            acc_out[row, j] = 0.0
            lct_out[row, j] = -1.0
        start = 0
        for k in range(n_lanes):
            n = counts[k]
            if n == 0:
                continue
            dl = lane_dirs[k]
            spacing = (hi_s - lo_s) / n
            ego_here = dl > 0 and abs(ego_d[e] - lane_centers[k]) < 0.5 * lane_width
            s = np.empty(n)
            v0 = np.empty(n)
            delta = np.empty(n)
            T = np.empty(n)
            length = np.empty(n)
            for m in range(n):
                u = U[e, start + m]  # class, v0, δ, T, position jitter
                truck, L, W, v0m, dm, Tm = kernels.sample_vehicle(u[0], u[1], u[2], u[3], dl < 0, c)
                cls = TRUCK if truck else CAR
                jit = u[4]
                s[m] = ego_s[e] + lo_s + (m + 0.5 + 0.6 * (jit - 0.5)) * spacing
                v0[m] = v0m
                delta[m] = dm
                T[m] = Tm
                length[m] = L
                j = start + m
                cls_out[row, j] = cls
                len_out[row, j] = L
                wid_out[row, j] = W
                v0_out[row, j] = v0m
                delta_out[row, j] = dm
                T_out[row, j] = Tm
                s_out[row, j] = s[m]
                d_out[row, j] = lane_centers[k]
                lcf_out[row, j] = lane_centers[k]
                dir_out[row, j] = dl
                lane_out[row, j] = k
                target_out[row, j] = k
            # Front of the lane first (in its direction of travel).
            order = np.argsort(-dl * s, kind="mergesort")
            has_lead = False
            lead_s = 0.0
            lead_L = 0.0
            lead_v = 0.0
            for m in order:
                # The nearest of the leader and (in the ego's lane, ahead of m) the ego.
                have = False
                ls = 0.0
                lL = 0.0
                lv = 0.0
                if has_lead:
                    have, ls, lL, lv = True, lead_s, lead_L, lead_v
                ego_ahead = ego_here and dl * (ego_s[e] - s[m]) > 0
                if ego_ahead and (not have or abs(ego_s[e] - s[m]) < abs(ls - s[m])):
                    have, ls, lL, lv = True, ego_s[e], ego_length, ego_v[e]
                vm = v0[m]
                ok = True
                if have:
                    gap = abs(ls - s[m]) - 0.5 * (lL + length[m])
                    if gap < s0:
                        ok = False
                    else:
                        v_e = equilibrium_speed_scalar(gap, v0[m], delta[m], T[m], s0)
                        vm = min(v0[m], v_e, max(lv, 0.0))
                if ok and ego_here and dl * (s[m] - ego_s[e]) > 0:
                    gap_ego = abs(s[m] - ego_s[e]) - 0.5 * (ego_length + length[m])
                    if gap_ego < s0 + ego_v[e] * T_hi:
                        ok = False
                j = start + m
                if ok:
                    v_out[row, j] = vm
                    active_out[row, j] = True
                    spawn_out[row, j] = 0
                    has_lead = True
                    lead_s, lead_L, lead_v = s[m], length[m], vm
                else:
                    v_out[row, j] = 0.0
                    active_out[row, j] = False
                    spawn_out[row, j] = 1
            start += n


def step_traffic(state: TrafficState, road: Road, cfg: TrafficConfig, ego: EgoState, dt: float,
                 rng: np.random.Generator | None, inplace: bool = False,
                 uniforms: np.ndarray | None = None) -> TrafficState:
    """Advance the traffic of every environment by dt.

    IDM accelerations (leader per lane by sorting), MOBIL lane changes (keep-right bias, b_safe),
    quintic lateral profiles, integration, then recycling of vehicles out of
    [s_ego − range_behind, s_ego + range_ahead] to the other end. The ego takes part as a vehicle:
    followers in every lane it reaches into brake for it, oncoming ones included.

    :param state: traffic at time t.
    :param road: the road.
    :param cfg: traffic configuration.
    :param ego: the ego at time t (its s, d, speed, heading error, length, width per environment).
    :param dt: time step [s].
    :param rng: seeded generator; each call draws E × ``max_spawns_per_step`` × 6 uniforms.
    :param inplace: update ``state``'s arrays instead of copying them first (faster).
    :param uniforms: (E, ``max_spawns_per_step``, ``N_SPAWN_UNIFORMS``) numbers in [0, 1) to use
        instead of drawing from ``rng`` (a batch of environments with one generator each draws its
        own rows).
    :return: traffic at t + dt (``state`` itself when ``inplace``).
    """
    new = state if inplace else state.copy()
    if uniforms is None:
        if rng is None:
            raise ValueError("step_traffic needs `rng` or `uniforms`")
        uniforms = rng.random((new.n_envs, cfg.max_spawns_per_step, kernels.N_SPAWN_UNIFORMS))
    kernels.step_kernel(new.f, new.i, new.b, ego.t, road.lane_centers, road.lane_directions,
                        float(road.lane_width), _cfg_array(cfg), uniforms, float(dt),
                        np.zeros(new.n_envs, dtype=np.bool_))
    return new


def relative_to_ego(state: TrafficState, ego: EgoState) -> EgoRelative:
    """Every vehicle relative to the ego (for the observation); (E, N) arrays, see
    :class:`EgoRelative`."""
    v_ego = (ego.speed * np.cos(ego.heading))[:, None]
    return EgoRelative(
        ds=state.s - ego.s[:, None],
        dd=state.d - ego.d[:, None],
        dv=state.direction * state.speed - v_ego,
        length=state.length,
        width=state.width,
        oncoming=state.direction < 0,
        active=state.active,
        heading=state.heading,
    )
