"""The overtaking environment: ``overtake/Rural-v0`` and ``overtake/Highway-v0``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from overtake_env.config import apply_overrides, config_to_dict
from overtake_env.envs.config import EnvConfig, as_overrides, load_env_config
from overtake_env.envs.controllers import MANOEUVRES
from overtake_env.envs.core import META_ACTIONS, OvertakeSim, observation_dim
from overtake_env.envs.reward import REWARD_TERMS

if TYPE_CHECKING:  # pygame is imported only when rendering
    from overtake_env.render import Renderer

__all__ = ["OvertakeEnv", "make_spaces"]


def make_spaces(cfg: EnvConfig) -> tuple[spaces.Space, spaces.Box]:
    """Action and observation spaces of a configuration."""
    if cfg.action.type == "discrete":
        action_space: spaces.Space = spaces.Discrete(len(META_ACTIONS))
    elif cfg.action.type == "manoeuvre":
        action_space = spaces.Discrete(len(MANOEUVRES))
    else:
        action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    dim = observation_dim(cfg)
    return action_space, spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)


class OvertakeEnv(gym.Env):
    r"""Overtaking slow traffic on a two-way rural road or a multi-lane highway, on vehicle dynamics.

    ## Description

    The ego car starts in the home lane (the rightmost lane of its direction) behind slow traffic,
    mostly trucks. On the rural road (``overtake/Rural-v0``, one lane per direction) it can only
    overtake through the oncoming lane, where traffic comes the other way; on the highway
    (``overtake/Highway-v0``, three lanes one way) it overtakes on the left and should keep right.
    The ego is driven by the DSTP vehicle model (dynamic single track with simplified Pacejka tyres,
    3 DOF) at 100 Hz, or by the full 10-DOF model (``vehicle_model: full``); traffic follows IDM
    and MOBIL (highway-env's models) and reacts to the ego. The agent decides at 10 Hz.

    ## Action space

    ``action.type: continuous`` (default): ``Box(-1, 1, (2,), float32)``

    | index | action | mapping |
    |---|---|---|
    | 0 | steering | road-wheel angle command = a₀ · ``steer_scale`` (0.06 rad) [rad], left positive |
    | 1 | pedal | a₁ ∈ [−1, 1]: +1 full motor torque, −1 full braking |

    Values outside [−1, 1] are clipped; NaN or inf raise ``ValueError``. The command goes through the
    steering actuator (rate limit 0.5 rad/s, |δ| ≤ 0.5 rad) and the powertrain, as on the real car.

    ``action.type: lateral``: ``Box(-1, 1, (2,), float32)``, the lane as a continuous command and the
    pedal

    | index | action | mapping |
    |---|---|---|
    | 0 | lane change | a₀ > ½ (< −½): d* = the centre of the lane left (right) of the ego's; else d* kept |
    | 1 | pedal | as above |

    So one a₀ > ½ starts a lane change, which completes unless a₀ < −½ calls it back; d* stays
    between the centres of the home lane and of the passing lane furthest left (rural: the oncoming
    lane; highway: the leftmost lane). The lane controller
    (:func:`~overtake_env.envs.controllers.lateral_kernel`) steers toward d* at 20 Hz, at most
    ``max_lateral_speed`` sideways and ``max_lateral_accel``; the pedal is the agent's (unlike the
    meta-actions, whose speed controller brakes at most ``max_brake_pedal``).

    ``action.type: discrete``: ``Discrete(5)`` meta-actions, 0 LANE_LEFT, 1 IDLE, 2 LANE_RIGHT,
    3 FASTER, 4 SLOWER. They set a target lane and a target speed (``target_speeds``); a lane
    controller and a speed controller (:mod:`overtake_env.envs.controllers`) turn them into steering
    and pedal at 20 Hz through the same vehicle model. LANE_LEFT on the rural road targets the
    oncoming lane.

    ``action.type: manoeuvre``: ``Discrete(2)`` decisions, 0 FOLLOW, 1 PASS, executed by competent
    controllers through the same vehicle model (:func:`~overtake_env.envs.controllers.manoeuvre_kernel`):
    FOLLOW drives the home lane with IDM car-following (from the passing lane: back into the nearest
    free slot, completing the pass or aborting behind the vehicle beside); PASS closes up on a slower
    leader at full acceleration (a flying start), pulls out into the passing lane (one left of the home
    lane) and passes at v_lim + ``pass_overspeed``. Oncoming traffic is not avoided: when to pass,
    abort and go back is the agent's decision. The rule-based baseline on these actions succeeds in
    ~95 % of rural episodes without a collision.

    ## Observation space

    ``Box(-1, 1, (8 + 6 K + 15,), float32)`` with K = ``observation.vehicles_count`` (8). Every feature is
    scaled and clipped to [−1, 1]:

    | index | feature | scaling |
    |---|---|---|
    | 0 | ego forward speed V | / ``speed_scale`` (30 m/s) |
    | 1 | yaw rate r | / 0.5 rad/s |
    | 2 | sideslip β | / ``max_sideslip`` (0.35 rad) |
    | 3 | lateral offset to the centre of the current lane | / (w / 2) |
    | 4 | heading error to the road ψ − ψ_road | / (π / 4) |
    | 5 | road-wheel steering angle δ | / δ_max |
    | 6 | lane index (0 = home lane, rightmost) | / (n_lanes − 1) |
    | 7 | lateral position d on the road (left positive) | / half the paved width |
    | 8 + 6 i + 0 | vehicle i present (1) or empty row (0) | |
    | 8 + 6 i + 1 | Δs, along the road, > 0 ahead | / ``longitudinal_range`` (400 m) |
    | 8 + 6 i + 2 | Δd, across the road, > 0 left | / ``lateral_scale`` (10 m) |
    | 8 + 6 i + 3 | Δv, relative speed along the road | / ``relative_speed_scale`` (60 m/s) |
    | 8 + 6 i + 4 | length (car 4.5 m, truck 12 m) | / 15 m |
    | 8 + 6 i + 5 | oncoming (1) or same direction (0) | |

    Vehicles are the K nearest in |Δs| within ``longitudinal_range``, nearest first (with
    ``observation.oncoming_behind: false``, not the oncoming vehicles that have passed the ego: they
    are left out of these rows and of the lane features).

    With ``observation.lane_features: true`` (the default) 15 features follow, 5 for each of the
    ego's lane, the lane to its left and the lane to its right (in that order; all 0 where there is
    no such lane), from the nearest vehicle ahead and behind in that lane within ``longitudinal_range``
    (a vehicle changing lanes counts in both):

    | index | feature | scaling |
    |---|---|---|
    | b + 5 l + 0 | the lane exists (1) or not (0) | |
    | b + 5 l + 1 | bumper gap g to the one ahead (< 0: alongside) | g / (abs(g) + ``gap_scale``), 1: none |
    | b + 5 l + 2 | its closing rate (V_ego − V_j along the road) / max(g, 1 m) | × ``ttc_scale`` (2 s) |
    | b + 5 l + 3 | bumper gap to the vehicle behind | as above |
    | b + 5 l + 4 | its closing rate (V_j − V_ego) / max(g, 1 m) | × ``ttc_scale`` |

    with b = 8 + 6 K. The closing rates are inverse times-to-collision: 1 means TTC ≤ ``ttc_scale``.
    They resolve what Δs / 400 m cannot (5 m and 20 m behind a truck differ by 0.04 there) and made
    the difference between cloning the baseline with 27 % and with 95 % collisions (README).

    ## Rewards

    The sum of the terms of ``info["rewards"]`` (weights in ``reward:`` of the config;
    :mod:`overtake_env.envs.reward`): ``overtake`` +K_overtake per vehicle passed, at the pass;
    ``goback`` +K_goback on going back after a pass (once per manoeuvre), at the return;
    ``collision`` −K_collision; ``offroad`` −K_offroad; ``lost_control`` −K_lost_control; ``speed``
    +K_speed × clip(1 − |V − v_lim| / v_lim, 0, 1) per second; ``oncoming`` −K_oncoming per second in
    the oncoming lane; ``comfort`` −K_comfort per second × (excess |a_y| / threshold + excess |jerk| /
    threshold); ``progress`` the optional potential-based shaping γ K_progress Φ(s') − K_progress Φ(s)
    (0 by default; Φ(terminal) = 0, so it leaves the optimal policy unchanged).

    Two events, paid each at its own step. A pass of vehicle j starts when the ego, following j in j's
    lane (within ``overtake_start_distance``), leaves that lane; it completes, and pays K_overtake,
    when the ego's rear bumper is ``overtake_margin`` ahead of j's front bumper, in whatever lane.
    Falling back behind j in j's lane aborts it (nothing paid). Going back completes, and pays
    K_goback once per manoeuvre, when the ego is back in the home lane (on the highway: a lane right
    of the one it passed in) after at least one completed pass.

    ## Starting state

    The ego in the centre of the home lane, aligned with the road, at a speed uniform in
    ``episode.initial_speed`` ([18, 24] m/s), with traffic at IDM equilibrium gaps around it. With
    ``episode.start_in_passing_lane`` p > 0 (a curriculum's start state), an episode starts with
    probability p in the passing lane instead, the passes of the same-direction vehicles ahead under way.

    ## Episode end

    Terminates on a collision (oriented rectangles), when the ego's centre leaves the paved road, or
    on loss of control (|β| > ``max_sideslip`` or |ψ − ψ_road| > ``max_heading_error``). Truncates at
    ``episode.duration`` (60 s).

    ## Info

    ``rewards`` (the terms of this step), ``episode_rewards`` (the terms summed over the episode),
    ``overtakes`` (completed passes), ``returns_home`` (returns after a pass), ``manoeuvres``
    (manoeuvres with at least one completed pass; go-back rate = returns_home / manoeuvres),
    ``success`` (≥ 1 pass followed by going back, no collision, off-road or loss of control), ``collision``,
    ``collision_kind`` (``rear-end``, ``head-on``, ``side``, or ``none``), ``offroad``,
    ``lost_control``, ``time_in_oncoming`` [s], ``time_out_of_home`` [s], ``distance`` [m],
    ``min_ttc`` [s] (capped at 100), ``speed``, ``lane``, ``s``, ``d``, ``lateral_accel``,
    ``peak_lateral_accel``, ``peak_jerk``, ``pass_durations`` [s], ``steer``, ``pedal``.

    ## Arguments

    ``gymnasium.make("overtake/Rural-v0", config={...}, render_mode=None | "rgb_array" | "human",
    render_view={...})``. ``render_view`` sets what a frame shows (:class:`~overtake_env.render.View`:
    ``width``, ``height`` [px], ``scale`` [px/m], ``look_ahead``, and the look-ahead strip along the bottom,
    ``strip_ahead`` / ``strip_behind`` [m], default 400 m ahead: the oncoming gap of a pass is in the
    frame although the main view shows about 93 m ahead).
    ``config`` is merged over ``configs/env/<scenario>.yaml`` (dotted keys allowed:
    ``{"reward.K_overtake": 2.0}``) and validated: a bad value raises ``ConfigError``; highway-env's
    keys (``duration``, ``policy_frequency``, ...) are read as ours where they mean the same, with a
    notice, and refused naming our nearest key otherwise (:mod:`overtake_env.envs.highway_compat`).
    ``reset(options={"config": {...}})`` merges more overrides over those for this and the next
    episodes (they may not change the spaces); ``configure({...})`` does the same at the next reset.
    ``env.unwrapped.config`` is the validated :class:`~overtake_env.envs.EnvConfig`, readable as
    attributes or as a nested mapping (``config["episode"]["duration"]``); ``config_dict()`` is a plain
    nested dict of it.
    """

    # not a ClassVar: gymnasium declares Env.metadata an instance attribute (__init__ sets render_fps)
    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(self, scenario: str = "rural", config: Mapping[str, Any] | None = None,
                 render_mode: str | None = None, render_view: Mapping[str, Any] | None = None) -> None:
        from overtake_env.render import View  # numpy only: pygame is imported by the Renderer

        self.scenario = scenario
        self.render_view = View.from_mapping(render_view)
        self._overrides: dict[str, Any] = as_overrides(config)
        self.config = load_env_config(scenario, self._overrides)
        #: from configure(): (its overrides, and what _prepare made of them), taken over by reset()
        self._pending: tuple[dict[str, Any], dict[str, Any], EnvConfig, OvertakeSim] | None = None
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, "
                             f"got {render_mode!r}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.config.simulation.policy_frequency}
        self.action_space, self.observation_space = make_spaces(self.config)
        self.sim = OvertakeSim(self.config, n_envs=1)
        self._renderer: Renderer | None = None
        self._last_terms: dict[str, float] = dict.fromkeys(REWARD_TERMS, 0.0)
        self._warned_after_end = False

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode.

        :param seed: the episode's seed (the same seed gives the same episode, bit for bit); None
            draws one from the env's generator.
        :param options: ``{"config": {...}}`` overrides for this and the next episodes, merged over the
            ones given so far (``config=`` of ``gymnasium.make``, earlier resets and :meth:`configure`);
            they may not change the spaces, and a rejected one changes nothing.
        :return: (observation, info) as in the class docstring.
        """
        super().reset(seed=seed)
        prepared = self._pending[1:] if self._pending else None
        if options and "config" in options:
            extra = apply_overrides(self._pending[0] if self._pending else {},
                                    as_overrides(options["config"], "options['config']"))
            prepared = self._prepare(extra)
        if prepared is not None:
            self._overrides, self.config, self.sim = prepared
            self.metadata = {**self.metadata, "render_fps": self.config.simulation.policy_frequency}
            self._pending = None
        # The episode's generator: from the seed when given, else drawn from the env's np_random.
        ep_seed = seed if seed is not None else int(self.np_random.integers(2**63 - 1))
        obs = self.sim.reset(seeds=[ep_seed])
        #: (observation, terminated, truncated) of the step that ended the episode
        self._ended: tuple[np.ndarray, bool, bool] | None = None
        self._last_terms = dict.fromkeys(REWARD_TERMS, 0.0)
        info = self.sim.info(0)
        info["rewards"] = dict(self._last_terms)
        if self.render_mode == "human":
            self.render()
        return obs[0], info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advance one policy step (``1 / simulation.policy_frequency`` s) under ``action``.

        :return: (observation, reward, terminated, truncated, info). Once the episode has ended, a
            further step changes nothing: it returns the last observation, reward 0 and the same
            terminated / truncated flags (with a warning) until :meth:`reset`.
        """
        if not hasattr(self, "_ended"):
            raise RuntimeError("call reset() before step()")
        if self._ended is not None:
            if not self._warned_after_end:
                gym.logger.warn("step() after the episode ended: nothing changes until reset()")
                self._warned_after_end = True
            obs, terminated, truncated = self._ended
            info = self.sim.info(0)
            info["rewards"] = dict.fromkeys(REWARD_TERMS, 0.0)
            return obs.copy(), 0.0, terminated, truncated, info
        if self.sim.discrete:
            res = self.sim.step(self._check_action(action)[None])
        elif self.sim.lateral:
            res = self.sim.step(np.array([self._check_action(action)]))
        else:
            steer, pedal = self._check_action(action)
            self.sim.set_commands(0, steer, pedal)
            res = self.sim.step(None)
        self._last_terms = dict(zip(REWARD_TERMS, res.terms[0].tolist(), strict=True))
        info = self.sim.info(0)
        info["rewards"] = dict(self._last_terms)
        if self.render_mode == "human":
            self.render()
        terminated, truncated = bool(res.terminated[0]), bool(res.truncated[0])
        if terminated or truncated:
            self._ended = (res.observation[0].copy(), terminated, truncated)
        return res.observation[0], float(res.reward[0]), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from overtake_env.envs.rendering import render_frame

        frame, self._renderer = render_frame(self.sim, self._last_terms, self._renderer,
                                             mode=self.render_mode, fps=self.metadata["render_fps"],
                                             view=self.render_view)
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ helpers
    def _check_action(self, action: Any) -> Any:
        if self.sim.discrete:
            names = MANOEUVRES if self.sim.manoeuvre else META_ACTIONS
            a = np.asarray(action)
            if a.size != 1 or not (np.issubdtype(a.dtype, np.integer) or float(a).is_integer()):
                raise ValueError(f"action must be an integer in 0..{len(names) - 1}, got {action!r}")
            value = int(a.reshape(()))
            if not 0 <= value < len(names):
                raise ValueError(f"action must be in 0..{len(names) - 1} ({', '.join(names)}), got {value}")
            return np.array([value])
        if type(action) is np.ndarray and action.shape == (2,) and action.dtype.kind == "f":
            steer, pedal = action.tolist()  # the common case (a policy's output), without the checks
            if not (math.isfinite(steer) and math.isfinite(pedal)):
                raise ValueError(f"action must be finite, got {action!r}")
            return steer, pedal
        try:
            steer, pedal = (float(v) for v in np.asarray(action).reshape(-1))
        except (TypeError, ValueError):
            raise ValueError(f"action must be two numbers [steer, pedal] (shape (2,)), got {action!r} "
                             f"of shape {np.shape(action)}") from None
        if not (math.isfinite(steer) and math.isfinite(pedal)):
            raise ValueError(f"action must be finite, got {action!r}")
        return steer, pedal

    def configure(self, config: Mapping[str, Any]) -> None:
        """highway-env's ``configure()``: overrides applied by the next :meth:`reset`, exactly as
        ``reset(options={"config": config})`` would apply them (merged over the ones given so far;
        several calls before a reset accumulate, and ``reset(options=...)`` merges over them). Checked
        now: a rejected one raises here and changes nothing. Unlike highway-env's, it may not change
        the spaces (``action.type``, ``observation.vehicles_count``: make a new env for that).

        :raises ConfigError: a bad key or value; ValueError: a change of the spaces.
        """
        extra = apply_overrides(self._pending[0] if self._pending else {},
                                as_overrides(config, "configure()"))
        self._pending = (extra, *self._prepare(extra))

    def config_dict(self) -> dict[str, Any]:
        """The env's configuration as a plain nested dict (every key, defaults included; lists for
        tuples), e.g. to save with a run or to compare two envs."""
        return config_to_dict(self.config)

    def _prepare(self, extra: Mapping[str, Any]) -> tuple[dict[str, Any], EnvConfig, OvertakeSim]:
        """Validate the overrides ``extra`` merged over the current ones and build their simulation,
        changing nothing; returns (all overrides, config, sim) for :meth:`reset` to take over."""
        merged = apply_overrides(self._overrides, extra)
        config = load_env_config(self.scenario, merged)
        action_space, observation_space = make_spaces(config)
        if action_space != self.action_space or observation_space != self.observation_space:
            raise ValueError("options['config'] and configure() may not change the action or observation "
                             "space (action.type, observation.vehicles_count); make a new env instead")
        sim = OvertakeSim(config, n_envs=1)  # may still refuse (e.g. an unknown vehicle): nothing changed
        return merged, config, sim
