"""A rule-based overtaking driver: follow, accept a gap, pass, return, or abort.

:class:`RuleBasedAgent` drives the same env through the same action space as a learning agent, and
reads only the observation vector (decoded with the scales of ``env.unwrapped.config``; the layout
is the one documented in :class:`overtake_env.envs.OvertakeEnv`). It works with every action type:

- ``continuous``: a target lane and a target speed become ``[steer / steer_scale, pedal]`` through
  :func:`~overtake_env.envs.controllers.lane_steering` and :func:`~overtake_env.envs.controllers.speed_pedal`;
- ``lateral``: the target lane becomes the lateral target a₀ (+1 / −1 one lane left / right of the
  current lane, 0 stay) and the target speed the pedal of :func:`~overtake_env.envs.controllers.speed_pedal`;
- ``manoeuvre``: its PASS state is PASS, every other state FOLLOW;
- ``discrete``: the same targets become meta-actions (0 LANE_LEFT, 1 IDLE, 2 LANE_RIGHT, 3 FASTER,
  4 SLOWER), the agent keeping track of the env's target lane and speed index itself.

States:

``follow``
    Home lane, IDM car-following (a = a_max [1 − (V/v_des)^4 − (s*/s)²]) at the speed limit. Behind a
    leader slower than ``v_des − slow_margin`` within ``consider_distance`` it checks the gap.
``pass``
    Out in the passing lane (the oncoming lane on the rural road) at ``v_pass``, until the ego's rear
    bumper is ``return_margin`` ahead of the passed vehicle's front bumper, then ``return``.
    A platoon of leaders closer together than ``platoon_gap`` is passed as one.
``return``
    Back to the home lane, IDM following again; ``follow`` once in it.
``abort``
    The gap closed during the pass (see below) while the ego is still behind the vehicle it passes:
    back to the home lane behind it, braking to ``leader speed − abort_speed_drop``.

Gap acceptance: the pass is simulated forward in time (ego accelerating at ``pass_accel`` up to
``v_pass``, everyone else at constant speed): it takes T_pass until the ego is ``return_margin`` ahead,
plus ``lane_change_time`` to return. It is accepted if every oncoming vehicle in the passing lane
(and a virtual one just beyond the observation range moving at ``unseen_speed``, since the ego cannot
see further) is still more than ``safety_gap`` away from the ego at T_pass + lane_change_time +
``safety_time``, i.e. time to pass < time to meet the nearest oncoming vehicle. Same-direction
vehicles in the passing lane (highway) must leave ``safety_gap`` in front and behind. During the
pass the check is repeated each step with the remaining distance; when it fails and the ego is not
yet alongside the passed vehicle, it aborts; when already alongside it completes the pass.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from overtake_env.config import ConfigError, build, find_config, load_yaml, spec
from overtake_env.envs import EnvConfig
from overtake_env.envs.controllers import lane_steering, speed_pedal
from overtake_env.envs.observation import decode as decode_observation
from overtake_env.traffic.geometry import lane_of
from overtake_env.vehicle import load_vehicle

from .base import Agent

__all__ = ["SHARED_WITH_ACTION", "BaselineParams", "RuleBasedAgent", "load_baseline_params"]

LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)
FOLLOW, PASS = range(2)


@dataclass(frozen=True, kw_only=True)
class BaselineParams:
    """Constants of the rule-based driver (SI units): its own in ``configs/baseline/default.yaml``,
    the car-following and pass constants those of the env's ``action`` block
    (:func:`load_baseline_params`). No defaults here."""

    time_headway: float = spec(lo=0.1, hi=10.0, unit="s", doc="IDM headway T while following")
    ready_headway: float = spec(lo=0.1, hi=10.0, unit="s", doc="headway behind a slow leader, waiting to "
                                "pass (action.follow_time_headway)")
    pull_out_time: float = spec(lo=0.0, hi=10.0, unit="s", doc="action.pull_out_time")
    pull_out_gap: float = spec(lo=0.0, hi=100.0, unit="m", doc="action.pull_out_gap")
    min_gap: float = spec(lo=0.0, hi=50.0, unit="m", doc="IDM s0 (action.follow_min_gap)")
    max_accel: float = spec(lo=0.1, hi=10.0, unit="m/s²", doc="IDM a_max (action.follow_max_accel)")
    comfortable_decel: float = spec(lo=0.1, hi=10.0, unit="m/s²",
                                    doc="IDM b (action.follow_comfortable_decel)")
    speed_horizon: float = spec(lo=0.01, hi=10.0, unit="s", doc="action.speed_horizon")
    overspeed: float = spec(lo=-20.0, hi=20.0, unit="m/s", doc="v_des = speed limit + overspeed")
    pass_overspeed: float = spec(lo=0.0, hi=30.0, unit="m/s", doc="action.pass_overspeed")
    pass_accel: float = spec(lo=0.1, hi=10.0, unit="m/s²", doc="ego acceleration assumed by the gap check")
    slow_margin: float = spec(lo=0.0, hi=20.0, unit="m/s", doc="a leader slower than v_des − this is passed")
    consider_distance: float = spec(lo=0.0, hi=500.0, unit="m", doc="bumper gap under which a leader counts")
    return_margin: float = spec(lo=0.0, hi=50.0, unit="m", doc="rear ahead of the passed front before return")
    platoon_gap: float = spec(lo=0.0, hi=200.0, unit="m", doc="vehicles closer than this are passed together")
    lane_change_time: float = spec(lo=0.1, hi=10.0, unit="s", doc="until out of the passing lane")
    safety_time: float = spec(lo=0.0, hi=10.0, unit="s", doc="extra time margin of the gap check")
    safety_gap: float = spec(lo=0.0, hi=200.0, unit="m", doc="left to an oncoming vehicle at the end")
    committed_lane_change_share: float = spec(lo=0.0, hi=1.0, doc="of lane_change_time once under way")
    committed_gap: float = spec(lo=0.0, hi=200.0, unit="m", doc="safety_gap once under way")
    oncoming_brake: float = spec(lo=0.0, hi=15.0, unit="m/s²", doc="braking assumed of oncoming vehicles")
    committed_oncoming_brake: float = spec(lo=0.0, hi=15.0, unit="m/s²", doc="the same once under way")
    max_brake: float = spec(lo=0.0, hi=1.0, doc="pedal ≥ −max_brake (continuous actions)")
    check_unseen: bool = spec(doc="assume an oncoming vehicle just beyond the observation range")
    abort_speed_drop: float = spec(lo=0.0, hi=30.0, unit="m/s", doc="action.abort_speed_drop")


#: The baseline constants that are the env's: BaselineParams key -> ``action`` key.
SHARED_WITH_ACTION = {"ready_headway": "follow_time_headway", "pull_out_time": "pull_out_time",
                      "pull_out_gap": "pull_out_gap", "min_gap": "follow_min_gap",
                      "max_accel": "follow_max_accel", "comfortable_decel": "follow_comfortable_decel",
                      "speed_horizon": "speed_horizon", "pass_overspeed": "pass_overspeed",
                      "abort_speed_drop": "abort_speed_drop"}


def load_baseline_params(action: Any, name: str | os.PathLike[str] = "default") -> BaselineParams:
    """The driver's constants: ``configs/baseline/<name>.yaml`` (or a path) and the shared ones
    (:data:`SHARED_WITH_ACTION`) from the env config's ``action`` block.

    :raises ConfigError: on a missing, unknown or out-of-range key, or a shared key set in the file.
    """
    path = find_config("baseline", name)
    data = load_yaml(path)
    for key in SHARED_WITH_ACTION:
        if key in data:
            raise ConfigError("this constant is the env's: set it in the env config", source=str(path),
                              key=key, value=data[key], expected=f"action.{SHARED_WITH_ACTION[key]}")
    data.update({key: getattr(action, name) for key, name in SHARED_WITH_ACTION.items()})
    return build(BaselineParams, data, source=str(path))


@dataclass
class _Vehicle:
    ds: float      # centre to centre along the road [m], > 0 ahead
    d: float       # lateral position on the road [m]
    v: float       # speed along the road [m/s], < 0 oncoming
    length: float  # [m]
    lane: int
    oncoming: bool


class RuleBasedAgent(Agent):
    """Gap-acceptance overtaking baseline (see the module docstring).

    :param env: the env to drive (its ``unwrapped.config`` gives the scales, lanes and action type).
    :param params: the driver's constants.
    """

    name = "baseline"

    def __init__(self, env: gym.Env, params: BaselineParams | None = None) -> None:
        super().__init__(env)
        inner: Any = env.unwrapped  # an OvertakeEnv, or evaluate's stub of one: read for its config
        self.p = params or load_baseline_params(inner.config.action)
        self.cfg: EnvConfig = inner.config
        road = self.cfg.road
        self.n_lanes = road.lanes_forward + road.lanes_oncoming
        self.lanes_forward = road.lanes_forward
        self.lane_width = road.lane_width
        self.lane_centers = (np.arange(self.n_lanes) + 0.5 - 0.5 * self.n_lanes) * road.lane_width
        curv = tuple(road.segment_curvatures)
        self.curvature = float(curv[0]) if len(set(curv)) == 1 else 0.0  # cannot see s: straight assumed
        self.speed_limit = road.speed_limit
        self.oncoming_max_speed = float(max(self.cfg.traffic.oncoming_car_desired_speed))
        self.v_des = road.speed_limit + self.p.overspeed
        self.v_pass = road.speed_limit + self.p.pass_overspeed
        self.discrete = self.cfg.action.type == "discrete"
        self.manoeuvre = self.cfg.action.type == "manoeuvre"
        self.lateral = self.cfg.action.type == "lateral"
        self.target_speeds = np.asarray(self.cfg.action.target_speeds)
        if self.manoeuvre:  # the env's controllers pass at v_lim + pass_overspeed
            self.v_pass = road.speed_limit + self.cfg.action.pass_overspeed
        if self.discrete:  # lane changes start at a meta-action and run at the controller's pace
            self.v_pass = min(self.v_pass, float(self.target_speeds[-1]))
            lc = road.lane_width / self.cfg.action.max_lateral_speed + self.cfg.action.lateral_time_constant
            self.p = dataclasses.replace(self.p, lane_change_time=max(self.p.lane_change_time, lc))
        self.vehicle = load_vehicle(self.cfg.vehicle, self.cfg.vehicle_overrides or None)
        self.ego_length = self.vehicle.length
        self.reset()

    # ------------------------------------------------------------------ interface
    def reset(self) -> None:
        self.state = "follow"
        self.home = 0
        self.pass_lane = 0
        self.passing_ds: float | None = None  # ds of the last vehicle of the platoon being passed
        self.passing_v = 0.0
        self.passing_len = 0.0
        self._belief: tuple[int, int] | None = None  # discrete: (target lane, target speed index)

    def act(self, obs: np.ndarray) -> Any:
        ego, vehicles = self.decode(obs)
        lane_target, speed_target = self.plan(ego, vehicles)
        if self.manoeuvre:  # the env's controllers follow, pass, return or abort: only the decision
            return PASS if self.state == "pass" else FOLLOW
        if self.discrete:
            return self._meta_action(ego, lane_target, speed_target)
        if self.lateral:
            pedal = speed_pedal(np.array([ego["V"]]), np.array([speed_target]), self.vehicle, self.cfg.action)
            a0 = float(np.clip(lane_target - ego["lane"], -1, 1))  # one lane left / right / stay
            return np.array([a0, max(pedal[0], -self.p.max_brake)], dtype=np.float32)
        d_target = self.lane_centers[lane_target]
        steer = lane_steering(np.array([ego["d"]]), np.array([d_target]), np.array([ego["heading_error"]]),
                              np.array([ego["V"]]), np.array([self.curvature]), self.vehicle, self.cfg.action)
        pedal = speed_pedal(np.array([ego["V"]]), np.array([speed_target]), self.vehicle, self.cfg.action)
        return np.array([np.clip(steer[0] / self.cfg.action.steer_scale, -1, 1),
                         max(pedal[0], -self.p.max_brake)], dtype=np.float32)

    def would_pull_out(self, obs: np.ndarray) -> bool:
        """Whether the driver, following in its home lane with this observation, would steer out into
        the passing lane now: the gap check of its ``follow`` state passes (a slow leader within
        ``consider_distance``, the simulated pass clear of oncoming traffic) and the leader is close
        enough to pull out (not a flying start still accelerating in the lane). The driver's own state
        is left as it was, so this can judge another agent's observations
        (``docs/learning/gap_acceptance.py``)."""
        return self.gap_verdict(obs) == "now"

    def gap_verdict(self, obs: np.ndarray) -> str:
        """What the driver, following in its home lane with this observation, would do: ``"now"``
        steer out (:meth:`would_pull_out`), ``"approach"`` pass but first close up in its lane (a
        flying start), ``"no gap"`` keep following behind a slow leader close enough to pass (the
        simulated pass is not clear), ``"no"`` keep following for want of such a leader (also when the
        ego is not in its home lane). Its own state is left as it was."""
        saved = (self.state, self.home, self.pass_lane, self.passing_ds, self.passing_v, self.passing_len)
        try:
            self.state = "follow"
            ego, vehicles = self.decode(obs)
            if ego["lane"] != self.home:
                return "no"
            lane_target, _ = self.plan(ego, vehicles)
            if self.state != "pass":
                leader = self._leader(vehicles, self.home)
                gap = math.inf if leader is None else leader.ds - 0.5 * (leader.length + self.ego_length)
                slow_and_close = (leader is not None and self.n_lanes >= 2 and gap < self.p.consider_distance
                                  and leader.v < self.v_des - self.p.slow_margin)
                return "no gap" if slow_and_close else "no"
            return "now" if lane_target != self.home else "approach"
        finally:
            (self.state, self.home, self.pass_lane, self.passing_ds, self.passing_v,
             self.passing_len) = saved

    # ------------------------------------------------------------------ perception
    def decode(self, obs: np.ndarray) -> tuple[dict[str, float], list[_Vehicle]]:
        """Ego quantities and the observed vehicles, in SI units, from the observation vector."""
        ego, rows = decode_observation(obs, self.cfg)
        vehicles = []
        for ds, dd, dv, length, oncoming, dv_clipped in rows:
            d = ego["d"] + dd
            lane = int(lane_of(d, self.n_lanes, self.lane_width))
            v = ego["V"] + dv
            if dv_clipped:  # Δv clipped at ±relative_speed_scale: assume the fastest the config allows
                v = -self.oncoming_max_speed if oncoming > 0.5 else (v if dv < 0 else self.v_des + 5.0)
            vehicles.append(_Vehicle(ds, d, v, length, lane, oncoming > 0.5))
        return ego, vehicles

    # ------------------------------------------------------------------ decisions
    def _idm_speed(self, V: float, leader: _Vehicle | None, v_des: float, headway: float | None = None
                   ) -> float:
        p = self.p
        headway = p.time_headway if headway is None else headway
        acc = p.max_accel * (1 - (V / max(v_des, 1.0)) ** 4)
        if leader is not None:
            gap = max(leader.ds - 0.5 * (leader.length + self.ego_length), 0.1)
            closing = V - leader.v
            s_star = p.min_gap + max(0.0, V * headway + V * closing / (2 * math.sqrt(p.max_accel *
                                                                                      p.comfortable_decel)))
            acc -= p.max_accel * (s_star / gap) ** 2
        return float(np.clip(V + acc * p.speed_horizon, 0.0, v_des))

    def _leader(self, vehicles: list[_Vehicle], lane: int, after: float = 0.0) -> _Vehicle | None:
        ahead = [v for v in vehicles if v.lane == lane and not v.oncoming and v.ds > after]
        return min(ahead, key=lambda v: v.ds) if ahead else None

    def _platoon_end(self, vehicles: list[_Vehicle], first: _Vehicle) -> _Vehicle:
        """The last vehicle of the platoon that starts with ``first`` (gaps < platoon_gap)."""
        last = first
        for _ in range(3):
            nxt = self._leader(vehicles, first.lane, after=last.ds + 0.1)
            if nxt is None or nxt.ds - 0.5 * nxt.length - (last.ds + 0.5 * last.length) > \
                    self.p.platoon_gap + self.ego_length:
                break
            last = nxt
        return last

    def _pass_time(self, V: float, target_ds: float, target_v: float, target_len: float
                   ) -> tuple[float, float, float]:
        """Time until the ego's rear is ``return_margin`` ahead of the target's front, with the ego's
        travelled distance and its speed then (ego accelerating at ``pass_accel`` up to ``v_pass``)."""
        p, dt = self.p, 0.1
        need = target_ds + 0.5 * (target_len + self.ego_length) + p.return_margin
        t = x = 0.0
        v = V
        while x - target_v * t < need:
            v = min(v + p.pass_accel * dt, self.v_pass)
            x += v * dt
            t += dt
            if t > 30.0 or (v <= target_v + 0.1 and v >= self.v_pass):
                return math.inf, x, v
        return t, x, v

    def _lane_clear(self, V: float, vehicles: list[_Vehicle], lane: int, t_pass: float, x_pass: float,
                    v_end: float, check_unseen: bool, committed: bool = False) -> bool:
        """Whether ``lane`` stays clear for the pass (see the module docstring); ``committed``: a pass
        under way, checked without ``safety_time`` and with half the ``safety_gap``."""
        p = self.p
        if committed:  # under way: only what is needed to be back before meeting it
            horizon, safety_gap = t_pass + p.committed_lane_change_share * p.lane_change_time, p.committed_gap
        else:
            horizon, safety_gap = t_pass + p.lane_change_time + p.safety_time, p.safety_gap
        x_end = x_pass + v_end * (horizon - t_pass)
        oncoming_lane = lane >= self.lanes_forward
        others = [v for v in vehicles if v.lane == lane]
        if oncoming_lane and check_unseen:
            others.append(_Vehicle(self.cfg.observation.longitudinal_range + 5.0, 0.0,
                                   -self.oncoming_max_speed, 4.5, lane, True))
        for v in others:
            half = 0.5 * (v.length + self.ego_length)
            if v.oncoming or v.v < 0:
                if v.ds + half < -2.0:  # already behind the ego
                    continue
                # it brakes for the ego in its lane (IDM reacts to the ego as to a leader) at b_assumed
                b = p.committed_oncoming_brake if committed else p.oncoming_brake
                speed = -v.v
                t_stop = speed / b if b > 0 else math.inf
                t = min(horizon, t_stop)
                travelled = speed * t - 0.5 * b * t * t
                if v.ds - travelled - x_end - half < safety_gap:
                    return False
            else:  # same direction in the passing lane (highway): room ahead and behind
                if v.ds > 0 and v.ds - half + (v.v - v_end) * horizon < p.safety_gap * 0.5:
                    return False
                if v.ds <= 0 and -v.ds - half + (V - v.v) * 2.0 < p.safety_gap:
                    return False
        return True

    def plan(self, ego: dict[str, float], vehicles: list[_Vehicle]) -> tuple[int, float]:
        """Target lane index and target speed [m/s] for this step (updates the state machine)."""
        p = self.p
        V, lane = ego["V"], ego["lane"]
        home = self.home
        if self.state == "follow":
            leader = self._leader(vehicles, home)
            speed = self._idm_speed(V, leader, self.v_des)
            if lane != home:
                return home, speed
            if leader is None or self.n_lanes < 2:
                return home, speed
            gap = leader.ds - 0.5 * (leader.length + self.ego_length)
            if leader.v < self.v_des - p.slow_margin and gap < p.consider_distance:
                speed = self._idm_speed(V, leader, self.v_des, p.ready_headway)
                last = self._platoon_end(vehicles, leader)
                t, x, v_end = self._pass_time(V, last.ds, last.v, last.length)
                pass_lane = home + 1
                if math.isfinite(t) and self._lane_clear(V, vehicles, pass_lane, t, x, v_end, p.check_unseen):
                    self.state, self.pass_lane = "pass", pass_lane
                    self.passing_ds, self.passing_v, self.passing_len = last.ds, last.v, last.length
                    return self.plan(ego, vehicles)
            return home, speed
        if self.state == "pass":
            # the vehicle being passed: the nearest same-direction home-lane vehicle to where we expect it
            target = self._track_passed(vehicles, V)
            if target is None:  # lost (recycled or out of sight behind): go back
                self.state = "return"
                return home, self._idm_speed(V, self._leader(vehicles, home), self.v_des)
            rear_ahead = -target.ds - 0.5 * (target.length + self.ego_length)  # ego rear − target front
            if rear_ahead >= p.return_margin:
                nxt = self._leader(vehicles, home, after=0.0)
                if nxt is not None and nxt.ds - 0.5 * (nxt.length + self.ego_length) < p.platoon_gap * 0.5:
                    # no room in front of the passed vehicle: keep passing the next one if clear
                    t, x, v_end = self._pass_time(V, nxt.ds, nxt.v, nxt.length)
                    if self._lane_clear(V, vehicles, self.pass_lane, t, x, v_end, False, committed=True):
                        self.passing_ds, self.passing_v, self.passing_len = nxt.ds, nxt.v, nxt.length
                        return self.pass_lane, self.v_pass
                self.state = "return"
                return home, self._idm_speed(V, nxt, self.v_des)
            t, x, v_end = self._pass_time(V, target.ds, target.v, target.length)
            pulled_out = lane != home or abs(ego["d"] - self.lane_centers[home]) > 0.5
            if not self._lane_clear(V, vehicles, self.pass_lane, t, x, v_end, False, committed=pulled_out):
                alongside = -target.ds > -0.2 * target.length  # ego centre past the target's centre area
                if not alongside:
                    self.state = "abort"
                    return home, max(target.v - p.abort_speed_drop, 0.0)
            if lane == home and rear_ahead < 0:  # flying start: pull out only when close enough
                gap = target.ds - 0.5 * (target.length + self.ego_length)
                if gap > max(V - target.v, 0.0) * p.pull_out_time + p.pull_out_gap:
                    return home, self.v_pass
            return self.pass_lane, self.v_pass
        if self.state == "abort":
            target = self._track_passed(vehicles, V)
            if (lane == home and target is not None and target.ds > 0) or (lane == home and target is None):
                self.state = "follow"
            v = max((target.v if target is not None else V) - p.abort_speed_drop, 0.0)
            return home, v
        # return
        leader = self._leader(vehicles, home)
        if lane == home and abs(ego["d"] - self.lane_centers[home]) < 0.5:
            self.state = "follow"
        return home, self._idm_speed(V, leader, self.v_des)

    def _track_passed(self, vehicles: list[_Vehicle], V: float) -> _Vehicle | None:
        if self.passing_ds is None:
            return None
        self.passing_ds += (self.passing_v - V) * self.cfg.policy_dt  # where it should be now
        passing_ds = self.passing_ds
        same = [v for v in vehicles if not v.oncoming and v.lane == self.home]
        if not same:
            return None
        # predicted position relative to the ego: follow by nearest match
        best = min(same, key=lambda v: abs(v.ds - passing_ds) + 2.0 * abs(v.v - self.passing_v))
        if abs(best.ds - passing_ds) > 15.0:
            return None
        self.passing_ds, self.passing_v, self.passing_len = best.ds, best.v, best.length
        return best

    # ------------------------------------------------------------------ discrete actions
    def _meta_action(self, ego: dict[str, float], lane_target: int, speed_target: float) -> int:
        if self._belief is None:  # the env starts from the current lane and the nearest target speed
            self._belief = (int(ego["lane"]), int(np.argmin(np.abs(self.target_speeds - ego["V"]))))
        lane_b, speed_b = self._belief
        if lane_target > lane_b:
            self._belief = (lane_b + 1, speed_b)
            return LANE_LEFT
        if lane_target < lane_b:
            self._belief = (lane_b - 1, speed_b)
            return LANE_RIGHT
        fits = np.flatnonzero(self.target_speeds <= speed_target + 1.0)
        want = int(fits[-1]) if fits.size else 0
        if want > speed_b:
            self._belief = (lane_b, speed_b + 1)
            return FASTER
        if want < speed_b and abs(ego["d"] - self.lane_centers[lane_b]) < 0.7:
            # (no slowing down during a lane change: the env's controller brakes hard and the car spins)
            self._belief = (lane_b, speed_b - 1)
            return SLOWER
        return IDLE
