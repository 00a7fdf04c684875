"""The road: a reference line of straight segments and constant-curvature arcs, with lanes.

Frenet coordinates (``overtaking-task.md``, Roads): ``s`` [m] is the arc length along the reference
line, ``d`` [m] the signed lateral offset, positive to the LEFT of it. The reference line is the middle
of the lanes: on the rural road (one lane each way) it is the centre line between the two lanes, on
the highway (lanes in one direction only) it is the middle of the carriageway.

Lanes are numbered from the right as seen by the ego (who drives toward +s): ``0 .. lanes_forward - 1``
are the lanes of the ego's direction (0 the rightmost, the home lane), then ``lanes_forward ..
n_lanes - 1`` are the oncoming lanes (direction −1), from the centre outward. All lanes have the same
width w, so lane k has its centre at d_k = (k + 0.5 − n_lanes / 2) w. The rural road thus has the home
lane at d = −1.75 m and the oncoming lane at d = +1.75 m.

Before s = 0 and after the last segment the reference line is extended by straight lines along its
end tangents, so that every s (and any point in the plane near the road) has a pose.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from overtake_env.config import ConfigError, ConfigMapping, build, spec
from overtake_env.traffic import geometry

__all__ = ["Road", "RoadConfig", "load_road_config"]


@dataclass(frozen=True, kw_only=True)
class RoadConfig(ConfigMapping):
    """Geometry of one road (the ``road:`` section of ``configs/env/<scenario>.yaml``)."""

    kind: Literal["rural", "highway"] = spec(doc="scenario family (informative)")
    lanes_forward: int = spec(lo=1, hi=4, doc="lanes in the ego's direction (0 = rightmost)")
    lanes_oncoming: int = spec(lo=0, hi=2, doc="lanes of oncoming traffic (direction −1)")
    lane_width: float = spec(lo=2.5, hi=5.0, unit="m", doc="w, width of every lane")
    shoulder_width: float = spec(lo=0.0, hi=3.0, unit="m", doc="paved shoulder on each side")
    speed_limit: float = spec(lo=0.0, lo_open=True, hi=70.0, unit="m/s", doc="v_lim")
    segment_lengths: tuple[float, ...] = spec(lo=0.0, lo_open=True, unit="m",
                                              doc="length of each reference-line segment")
    segment_curvatures: tuple[float, ...] = spec(lo=-0.1, hi=0.1, unit="1/m",
                                                 doc="κ of each segment (0 straight, > 0 turns left)")
    origin: tuple[float, ...] = spec(length=3,
                                     doc="X [m], Y [m], heading [rad] of the line at s = 0")

    @property
    def n_lanes(self) -> int:
        """Total number of lanes, both directions."""
        return self.lanes_forward + self.lanes_oncoming

    @property
    def half_width(self) -> float:
        """Half of the paved width, lanes and shoulders [m]."""
        return 0.5 * self.n_lanes * self.lane_width + self.shoulder_width

    def _check(self) -> None:
        if len(self.segment_lengths) != len(self.segment_curvatures):
            raise ConfigError("one curvature per segment is needed", key="segment_curvatures",
                              value=list(self.segment_curvatures),
                              expected=f"a list of {len(self.segment_lengths)} numbers")
        if len(self.segment_lengths) == 0:
            raise ConfigError("the road needs at least one segment", key="segment_lengths",
                              value=[], expected="a non-empty list")
        for i, kappa in enumerate(self.segment_curvatures):
            if abs(kappa) * self.half_width >= 0.9:
                raise ConfigError("the arc is tighter than the road is wide",
                                  key=f"segment_curvatures[{i}]", value=kappa,
                                  expected=f"|κ| < {0.9 / self.half_width:.4f} 1/m")


def load_road_config(data: Mapping[str, Any] | None, source: str = "<dict>") -> RoadConfig:
    """Build and validate the ``road:`` section of a scenario file.

    :param data: the mapping under ``road:`` (every key is required: the values live in the scenario files).
    :param source: the file it came from, named in errors.
    :raises ConfigError: on unknown keys, values out of range, inconsistent segments.
    """
    return build(RoadConfig, data, source=source, prefix="road")


#: Length of the straight continuation added after (before) a road that ends (starts) with an arc [m].
EXTENSION = 100_000.0


class Road:
    """A road built from a :class:`RoadConfig`; all methods accept numpy arrays of any shape.

    Attributes (SI units): ``n_lanes``, ``lanes_forward``, ``lanes_oncoming``, ``lane_width`` w [m],
    ``lane_centers`` d_k [m] (shape ``(n_lanes,)``), ``lane_directions`` (+1 the ego's direction, −1
    oncoming), ``home_lane`` (0), ``oncoming_lanes``, ``speed_limit`` v_lim [m/s], ``half_width`` [m]
    (half the paved width), ``length`` [m] (of the configured segments).
    """

    def __init__(self, config: RoadConfig) -> None:
        self.config = config
        self.kind = config.kind
        self.lanes_forward = config.lanes_forward
        self.lanes_oncoming = config.lanes_oncoming
        self.n_lanes = config.n_lanes
        self.lane_width = config.lane_width
        self.shoulder_width = config.shoulder_width
        self.speed_limit = config.speed_limit
        self.half_width = config.half_width
        self.home_lane = 0
        k = np.arange(self.n_lanes)
        self.lane_centers = (k + 0.5 - 0.5 * self.n_lanes) * self.lane_width
        self.lane_directions = np.where(k < self.lanes_forward, 1, -1).astype(np.int64)
        self.oncoming_lanes = tuple(range(self.lanes_forward, self.n_lanes))
        # Segment table: start s, length, curvature, start X, Y, heading.
        lengths = np.asarray(config.segment_lengths, dtype=np.float64)
        kappas = np.asarray(config.segment_curvatures, dtype=np.float64)
        n = len(lengths)
        s0 = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        x0 = np.empty(n)
        y0 = np.empty(n)
        th0 = np.empty(n)
        x, y, th = (float(v) for v in config.origin)
        for i in range(n):
            x0[i], y0[i], th0[i] = x, y, th
            x, y, th = self._advance(x, y, th, lengths[i], kappas[i])
        self.length = float(lengths.sum())
        # The line continues straight before s = 0 and after the end. When an end segment is an
        # arc, that straight continuation is an explicit segment of its own, so that a point on it
        # is never projected onto the arc's full circle.
        if kappas[-1] != 0.0:
            xe, ye, the = self._advance(x0[-1], y0[-1], th0[-1], lengths[-1], kappas[-1])
            s0, lengths, kappas = (np.append(s0, self.length), np.append(lengths, EXTENSION),
                                   np.append(kappas, 0.0))
            x0, y0, th0 = np.append(x0, xe), np.append(y0, ye), np.append(th0, the)
        if kappas[0] != 0.0:
            xb, yb, thb = x0[0] - EXTENSION * math.cos(th0[0]), y0[0] - EXTENSION * math.sin(th0[0]), th0[0]
            s0, lengths, kappas = (np.insert(s0, 0, -EXTENSION), np.insert(lengths, 0, EXTENSION),
                                   np.insert(kappas, 0, 0.0))
            x0, y0, th0 = np.insert(x0, 0, xb), np.insert(y0, 0, yb), np.insert(th0, 0, thb)
        self._s0, self._len, self._kappa = s0, lengths, kappas
        self._x0, self._y0, self._th0 = x0, y0, th0
        self._seg = np.ascontiguousarray(self.segment_table)

    @property
    def segment_table(self) -> np.ndarray:
        """(6, n) table of the reference-line segments, rows s0 [m], length [m], κ [1/m], X0 [m],
        Y0 [m], θ0 [rad] (read by the compiled kernels of the environment)."""
        return np.vstack([self._s0, self._len, self._kappa, self._x0, self._y0, self._th0])

    @staticmethod
    def _advance(x: float, y: float, th: float, u: float, kappa: float) -> tuple[float, float, float]:
        if kappa == 0.0:
            return x + u * math.cos(th), y + u * math.sin(th), th
        th1 = th + kappa * u
        return (x + (math.sin(th1) - math.sin(th)) / kappa,
                y - (math.cos(th1) - math.cos(th)) / kappa, th1)

    # ------------------------------------------------------------------ Frenet ↔ global
    def to_global(self, s: Any, d: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Global pose of the Frenet point (s, d).

        :param s: arc length along the reference line [m] (any shape; outside [0, length] the line
            continues straight).
        :param d: lateral offset, positive to the left [m] (broadcast with ``s``).
        :return: X [m], Y [m] and the heading of the reference line at s [rad] (an oncoming vehicle
            faces heading + π).
        """
        s, d = np.broadcast_arrays(np.asarray(s, dtype=np.float64), np.asarray(d, dtype=np.float64))
        flat_s, flat_d = np.ascontiguousarray(s).reshape(-1), np.ascontiguousarray(d).reshape(-1)
        X, Y, th = (np.empty(flat_s.shape) for _ in range(3))
        geometry.to_global_many(flat_s, flat_d, self._seg, X, Y, th)
        return X.reshape(s.shape), Y.reshape(s.shape), th.reshape(s.shape)

    def to_frenet(self, X: Any, Y: Any, yaw: Any = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project global poses onto the road.

        :param X: global position [m] (any shape).
        :param Y: global position [m] (same shape).
        :param yaw: heading of the body in the global frame [rad].
        :return: s [m], d [m] (left positive) and the heading error yaw − θ_road(s) wrapped to
            [−π, π) [rad]. The nearest point of the reference line is taken; points must lie closer
            to the road than the smallest arc radius.
        """
        X, Y, yaw = np.broadcast_arrays(np.asarray(X, dtype=np.float64), np.asarray(Y, dtype=np.float64),
                                        np.asarray(yaw, dtype=np.float64))
        fx, fy, fyaw = (np.ascontiguousarray(a).reshape(-1) for a in (X, Y, yaw))
        s, d, he = (np.empty(fx.shape) for _ in range(3))
        geometry.to_frenet_many(fx, fy, fyaw, self._seg, s, d, he)
        return s.reshape(X.shape), d.reshape(X.shape), he.reshape(X.shape)

    def heading(self, s: Any) -> np.ndarray:
        """Heading θ of the reference line at s [rad]."""
        return self.to_global(s, 0.0)[2]

    def curvature(self, s: Any) -> np.ndarray:
        """Curvature κ of the reference line at s [1/m] (0 on the straight extensions)."""
        s = np.asarray(s, dtype=np.float64)
        out = np.empty(s.size)
        geometry.curvature_many(np.ascontiguousarray(s).reshape(-1), self._seg, out)
        return out.reshape(s.shape)

    # ------------------------------------------------------------------ lanes
    def lane_center(self, lane_index: Any) -> np.ndarray:
        """Lateral offset d_k of the centre of lane k [m]."""
        return self.lane_centers[np.asarray(lane_index, dtype=np.int64)]

    def lane_index(self, d: Any) -> np.ndarray:
        """Index of the lane containing the lateral offset d [m] (clipped to 0 .. n_lanes − 1)."""
        d = np.asarray(d, dtype=np.float64)
        return np.array([geometry.lane_of(float(v), self.n_lanes, self.lane_width) for v in d.reshape(-1)],
                        dtype=np.int64).reshape(d.shape)

    def lane_direction(self, lane_index: Any) -> np.ndarray:
        """+1 for a lane of the ego's direction, −1 for an oncoming lane."""
        return self.lane_directions[np.asarray(lane_index, dtype=np.int64)]

    def on_paved_road(self, d: Any, half_width: Any = 0.0) -> np.ndarray:
        """Whether a body of lateral half extent ``half_width`` [m] centred at d [m] lies on the
        paved surface (lanes and shoulders): |d| + half_width ≤ n_lanes w / 2 + shoulder."""
        d = np.asarray(d, dtype=np.float64)
        return np.abs(d) + np.asarray(half_width, dtype=np.float64) <= self.half_width

    def __repr__(self) -> str:
        return (f"Road({self.kind}, lanes={self.lanes_forward}+{self.lanes_oncoming}, "
                f"w={self.lane_width} m, v_lim={self.speed_limit} m/s, length={self.length:.0f} m)")
