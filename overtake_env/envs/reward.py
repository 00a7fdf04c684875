"""The reward of the overtaking task: its terms, their weights, the progress potential and success.

The terms (``overtaking-task.md``, Reward), in the column order of ``StepResult.terms`` and of
``info["rewards"]``:

=============  ======================================================================================
overtake       +K_overtake per vehicle passed, at the step the pass completes (the ego's rear bumper
               ``overtake_margin`` ahead of the passed vehicle's front bumper, in whatever lane)
goback         +K_goback once per manoeuvre, at the step the ego is back in the home lane (highway: a
               lane right of the one it passed in) after at least one completed pass
collision      −K_collision, terminates
offroad        −K_offroad, terminates
lost_control   −K_lost_control, terminates
speed          +K_speed · clip(1 − |u − v_lim| / v_lim, 0, 1) per second
oncoming       −K_oncoming per second in the oncoming lane
comfort        −K_comfort per second · (excess |a_y| / a_th + excess |jerk| / j_th)
progress       optional potential-based shaping (Ng, Harada and Russell 1999), 0 unless K_progress > 0:
               F = γ Φ(s') − Φ(s) per policy step with Φ(terminal) = 0, so it leaves the optimal
               policy unchanged (see :func:`progress_potential_kernel` for Φ)
headway        optional, 0 unless K_headway > 0: −K_headway per second · clip(1 − h / h_min, 0, 1),
               h = g / u_s the time headway to the nearest same-direction vehicle ahead that overlaps
               the ego laterally (bumper gap g [m], the ego's speed along the road u_s [m/s]),
               h_min = ``headway_threshold`` [s]: a cost of following closer than h_min
ttc            optional, 0 unless K_ttc > 0: −K_ttc per second · clip(1 − TTC / TTC_min, 0, 1), TTC
               the time to collision [s] with the nearest *oncoming* vehicle that overlaps the ego
               laterally and closes in on it (bumper gap / closing speed), TTC_min = ``ttc_threshold``
               [s]: a cost of near misses with oncoming traffic while the ego overlaps an oncoming
               vehicle laterally, i.e. drives in its lane (gap acceptance); same-direction vehicles
               are the headway term's. ``ttc_threshold`` ≤ 20 s stays below :data:`TTC_CAP`, so
               "nothing closing" costs nothing
=============  ======================================================================================

The overtake and go-back events are tracked in :func:`overtake_env.envs.kernels.evaluate_kernel`
(pass start, completion, abort per vehicle; the manoeuvre's return per environment); this module
owns the names, the packing of the weights into the kernels' vector (:class:`RW`) and the definition
of an episode's success (:func:`is_success`).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from overtake_env.tables import pack

__all__ = ["REWARD_TERMS", "RW", "TTC_CAP", "Term", "is_success", "progress_potential_kernel",
           "reward_vector", "success_scalar"]

#: Names of the reward terms reported in ``info["rewards"]``, in column order.
REWARD_TERMS = ("overtake", "goback", "collision", "offroad", "lost_control", "speed", "oncoming",
                "comfort", "progress", "headway", "ttc")
#: Time-to-collision reported when nothing is closing in [s].
TTC_CAP = 100.0
#: [m] a vehicle whose s jumps by more than this in one traffic step was recycled.
RECYCLE_JUMP = 30.0


class Term(enum.IntEnum):
    """Columns of the (E, 11) reward-term array (order of :data:`REWARD_TERMS`)."""

    OVERTAKE = 0
    GOBACK = 1
    COLLISION = 2
    OFFROAD = 3
    LOST_CONTROL = 4
    SPEED = 5
    ONCOMING = 6
    COMFORT = 7
    PROGRESS = 8
    HEADWAY = 9
    TTC = 10


class RW(enum.IntEnum):
    """Entries of the reward vector the evaluation kernel reads (:func:`reward_vector`)."""

    K_OVERTAKE = 0
    K_GOBACK = 1
    K_COLLISION = 2
    K_OFFROAD = 3
    K_LOST_CONTROL = 4
    K_SPEED = 5
    K_ONCOMING = 6
    K_COMFORT = 7
    ACCEL_THRESHOLD = 8      # a_th [m/s²]
    JERK_THRESHOLD = 9       # j_th [m/s³]
    OVERTAKE_MARGIN = 10     # [m]
    START_DISTANCE = 11      # [m]
    MAX_SIDESLIP = 12        # [rad]
    MAX_HEADING_ERROR = 13   # [rad]
    SPEED_LIMIT = 14         # v_lim [m/s]
    TTC_CAP = 15             # [s]
    RECYCLE_JUMP = 16        # [m]
    K_HEADWAY = 17
    HEADWAY_THRESHOLD = 18   # h_min [s]
    K_TTC = 19
    TTC_THRESHOLD = 20       # TTC_min [s]


#: Where each :class:`RW` entry comes from: a path into the env config, or a module constant.
_RW_SOURCE: dict[RW, str | float] = {
    RW.K_OVERTAKE: "reward.K_overtake", RW.K_GOBACK: "reward.K_goback",
    RW.K_COLLISION: "reward.K_collision", RW.K_OFFROAD: "reward.K_offroad",
    RW.K_LOST_CONTROL: "reward.K_lost_control", RW.K_SPEED: "reward.K_speed",
    RW.K_ONCOMING: "reward.K_oncoming", RW.K_COMFORT: "reward.K_comfort",
    RW.ACCEL_THRESHOLD: "reward.comfort_accel_threshold",
    RW.JERK_THRESHOLD: "reward.comfort_jerk_threshold",
    RW.OVERTAKE_MARGIN: "reward.overtake_margin",
    RW.START_DISTANCE: "reward.overtake_start_distance",
    RW.MAX_SIDESLIP: "episode.max_sideslip", RW.MAX_HEADING_ERROR: "episode.max_heading_error",
    RW.SPEED_LIMIT: "road.speed_limit", RW.TTC_CAP: TTC_CAP, RW.RECYCLE_JUMP: RECYCLE_JUMP,
    RW.K_HEADWAY: "reward.K_headway", RW.HEADWAY_THRESHOLD: "reward.headway_threshold",
    RW.K_TTC: "reward.K_ttc", RW.TTC_THRESHOLD: "reward.ttc_threshold",
}


def reward_vector(cfg: Any) -> np.ndarray:
    """The vector of :class:`RW` entries of an :class:`~overtake_env.envs.config.EnvConfig`."""
    return pack(RW, _RW_SOURCE, cfg)


@njit(cache=True)
def progress_potential_kernel(fs, fd, ego_L, tr_s, tr_len, tr_dir, tr_active, overtakes, passes_excursion,
                              home_d, lane_width, margin, distance, w_out, w_back, out, rows):
    """Φ of the progress shaping, per environment of ``rows``, into ``out`` (E,) [passes].

    Φ = n_passed + Σ_j clip(1 − g_j / D, 0, 1) over the active same-direction vehicles j not yet
    passed (g_j ≥ 0), where g_j = s_j + L_j / 2 + margin − (s_ego − L_ego / 2) [m] is the distance the
    ego still has to gain on j until its pass completes and D = ``distance`` [m]. Closing up on a
    vehicle ahead and driving past it raise Φ smoothly to the next integer, where the pass event takes
    over the unit (Φ is continuous through a counted pass); an aborted pass gives the gain back.
    A vehicle left behind without a counted pass (the ego was never behind it in its lane) drops out
    and takes its unit with it, as the pass definition says it earned nothing.

    Two optional lateral terms measure the rest of the manoeuvre, with y = clip((d − d_home) / w, 0, 1)
    the ego's way from the home lane's centre ``home_d`` [m] to the next lane's (w = ``lane_width``):
    ``w_out`` · y · max_j clip(1 − g_j / D, 0, 1) (pulling out, weighted by how close the nearest
    vehicle still to pass is) and ``w_back`` · (1 − y) while a pass of this excursion has not yet gone
    back (``passes_excursion`` > 0). Both are potentials of the state, so the optimal policy is
    unchanged (Ng et al. 1999); both vanish when their event (the pass, the return) is counted.
    """
    N = tr_s.shape[1]
    for e in rows:
        phi = float(overtakes[e])
        s_rear = fs[e] - 0.5 * ego_L[e]
        closest = 0.0
        for j in range(N):
            if not tr_active[e, j] or tr_dir[e, j] < 0:
                continue
            g = tr_s[e, j] + 0.5 * tr_len[e, j] + margin - s_rear
            if 0.0 <= g < distance:
                phi += 1.0 - g / distance
                closest = max(closest, 1.0 - g / distance)
        if w_out > 0.0 or w_back > 0.0:
            y = min(max((fd[e] - home_d) / lane_width, 0.0), 1.0)
            if w_out > 0.0:
                phi += w_out * y * closest
            if w_back > 0.0 and passes_excursion[e] > 0:
                phi += w_back * (1.0 - y)
        out[e] = phi


@njit(cache=True, inline="always")
def success_scalar(overtakes, returns_home, collided, offroad, lost_control):
    """A whole, clean manoeuvre so far (see :func:`is_success`): at least one completed pass
    (``overtakes``) and one return (``returns_home``), and neither ``collided``, ``offroad`` nor
    ``lost_control``; compiled (the info kernel's), callable from Python with numbers."""
    return overtakes >= 1 and returns_home >= 1 and not (collided or offroad or lost_control)


def is_success(info: Mapping[str, Any]) -> bool:
    """Overtake success of an episode from its final ``info``: at least one completed pass followed
    by going back (``returns_home`` ≥ 1 counts only returns after a pass), and the episode ended by
    neither a collision, leaving the road, nor loss of control (``overtaking-task.md``, Evaluation
    metrics). The one definition every report uses."""
    if "success" in info:
        return bool(info["success"])
    return bool(success_scalar(int(info.get("overtakes", 0)), int(info.get("returns_home", 0)),
                               bool(info.get("collision", False)), bool(info.get("offroad", False)),
                               bool(info.get("lost_control", False))))
