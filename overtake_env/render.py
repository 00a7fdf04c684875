"""Top-down renderer of the overtaking environment (pygame, imported only when a Renderer is made).

The environment describes the road once (:class:`RoadGeometry`, polylines in the global frame) and each
frame as a :class:`Scene` (the ego, the traffic, the HUD values); :class:`Renderer` draws it into an
offscreen ``pygame.Surface`` and returns an ``(height, width, 3)`` uint8 array. In ``"human"`` mode it
also shows the frame in a window and ticks a clock at ``render_fps``.

Camera. The view is centred laterally on the road and follows the ego along it:

- orientation: the heading of the road (tangent of the left edge) at the point nearest to the ego,
  smoothed from frame to frame by an exponential filter (factor :data:`HEADING_SMOOTHING`), and snapped
  on the first frame or after a jump of the ego (a reset). A straight road along +X thus gives a fixed
  view with +X to the right; on a curve the view turns with the road, not with the ego's yaw, so the
  ego's own yaw and lane changes stay visible.
- position: the middle of the paved road near the ego is placed on the horizontal mid-line of the
  image, the ego at ``look_ahead`` of the width from the left. The ego thus moves up and down the image
  as it changes lanes; if it strays further than the image allows (off road), the view follows it.

Drawing order: grass, paved road (shoulders in a lighter grey when the lane edges are given), lane
markings, vehicles (same-direction light grey cars and darker trucks, oncoming orange cars and red
trucks, the ego blue, the vehicle the ego hit yellow with a red outline), scale bar, HUD.

    python -m overtake_env.render      # draws a synthetic rural scene into runs/render_demo.png
"""

from __future__ import annotations

import itertools
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from overtake_env.config import build, spec

__all__ = ["Renderer", "RoadGeometry", "Scene", "View", "offset_polyline", "polyline_from_xy"]

# Colours (RGB).
GRASS = (92, 134, 70)
ASPHALT = (64, 65, 70)
SHOULDER = (92, 93, 98)
MARKING = (238, 238, 232)
EGO = (33, 103, 226)
EGO_OUTLINE = (12, 40, 110)
SAME_CAR = (222, 222, 218)
SAME_TRUCK = (168, 172, 182)
ONCOMING_CAR = (245, 130, 32)
ONCOMING_TRUCK = (196, 52, 40)
COLLIDED = (255, 222, 0)
COLLIDED_OUTLINE = (230, 0, 0)
GLASS = (38, 46, 58)
WHEEL = (20, 20, 20)
HUD_TEXT = (240, 240, 240)
HUD_KEY = (185, 190, 200)
HUD_PANEL = (16, 18, 24, 170)
BAR_BACK = (70, 72, 80)
BAR_SPEED = (90, 170, 255)
BAR_THROTTLE = (80, 200, 110)
BAR_BRAKE = (235, 80, 70)

#: Painted markings [m]: line width, and the dash and gap lengths of dashed lines.
MARKING_WIDTH = 0.15
DASH_LENGTH = 3.0
DASH_GAP = 6.0
#: Polylines are resampled to segments no longer than this [m] (clipping and dashes work on points).
MAX_SEGMENT = 4.0
#: Weight of the new road heading in the exponential filter of the view orientation, per frame.
HEADING_SMOOTHING = 0.3
#: A move of the ego further than this between two frames [m] snaps the camera (an env reset).
CAMERA_SNAP_DISTANCE = 30.0
#: Full scale of the HUD speed bar [km/h]; the steer and pedal bars span −1 .. 1 (the normalised action).
SPEED_BAR_MAX_KMH = 150.0
HUD_FONT_SIZE = 18
_CHUNK = 64  # points per bounding circle in the visible-range search


def polyline_from_xy(x: Any, y: Any) -> np.ndarray:
    """Stack two coordinate sequences into an ``(M, 2)`` float polyline.

    :param x: X coordinates [m], length M.
    :param y: Y coordinates [m], length M (a scalar is broadcast).
    :return: the polyline, ``float64``, shape ``(M, 2)``.
    """
    x = np.asarray(x, dtype=float)
    y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
    return np.column_stack([x, y])


def offset_polyline(polyline: np.ndarray, d: float) -> np.ndarray:
    """Shift a polyline by ``d`` [m] to its left (normal of the local tangent), e.g. centreline → lane edge.

    :param polyline: ``(M, 2)`` points, M ≥ 2, consecutive points distinct.
    :param d: lateral offset [m], positive to the left of the direction of travel along the points.
    :return: the offset polyline, ``(M, 2)``.
    """
    p = np.asarray(polyline, dtype=float)
    tangent = np.gradient(p, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return p + d * np.column_stack([-tangent[:, 1], tangent[:, 0]])


@dataclass(frozen=True)
class RoadGeometry:
    """Static drawing data of a road, in global coordinates [m].

    :param left_edge: ``(M, 2)`` polyline X, Y of the left edge of the paved road.
    :param right_edge: ``(M, 2)`` polyline of the right edge of the paved road (same direction of travel).
    :param lines: lane markings, ``(polyline (M, 2), style)`` with style ``"solid"``, ``"dashed"`` or
        ``"edge"`` (a solid edge line).
    :param shoulder_left: ``(M, 2)`` polyline where the lanes end and the left shoulder starts; optional.
    :param shoulder_right: the same on the right; optional.
    :param lane_bounds: lateral offsets d [m] of the lane boundaries, right edge to left edge (n + 1
        values for n lanes), for the look-ahead strip; empty: no strip.
    """

    left_edge: np.ndarray
    right_edge: np.ndarray
    lines: tuple[tuple[np.ndarray, str], ...]
    shoulder_left: np.ndarray | None = None
    shoulder_right: np.ndarray | None = None
    lane_bounds: tuple[float, ...] = ()


@dataclass(frozen=True)
class Scene:
    """One frame's dynamic content, global coordinates [m], angles [rad] CCW from +X.

    :param ego: ``(5,)`` X, Y, yaw, length, width of the ego.
    :param vehicles: ``(N, 5)`` X, Y, yaw, length, width of the traffic (N may be 0).
    :param oncoming: ``(N,)`` bool, True for oncoming traffic.
    :param is_truck: ``(N,)`` bool.
    :param hud: values shown top-left, in order, e.g. ``{"speed km/h": 83.2, "steer": 0.02,
        "pedal": 0.4}``; keys starting with ``r_`` or ``reward`` go to a second panel top-right.
    :param ego_steer: road-wheel angle [rad], the ego's front wheels are drawn turned by it.
    :param collided_with: index of the vehicle the ego hit, drawn highlighted; -1 for none.
    :param ego_sd: ``(2,)`` arc length s and lateral offset d of the ego [m], for the look-ahead strip.
    :param vehicles_sd: ``(N, 2)`` s, d of the traffic [m]; the strip is drawn when both are given.
    """

    ego: np.ndarray
    vehicles: np.ndarray
    oncoming: np.ndarray
    is_truck: np.ndarray
    hud: dict[str, float | str] = field(default_factory=dict)
    ego_steer: float = 0.0
    collided_with: int = -1
    ego_sd: np.ndarray | None = None
    vehicles_sd: np.ndarray | None = None


@dataclass(frozen=True, kw_only=True)
class View:
    """What a frame shows: the image, the main view's zoom and where the ego sits in it, and a strip
    along the bottom that maps the road from ``strip_behind`` behind the ego to ``strip_ahead`` ahead of
    it (straightened, every lane, every vehicle), so the oncoming gap that decides a pass is in the
    frame even when it is far beyond the main view (default 400 m, the sight distance the rule-based
    driver asks for). ``strip_ahead = 0`` turns the strip off. Fields are declared and validated as
    every config block is (:func:`overtake_env.config.spec`, :func:`~overtake_env.config.build`).
    """

    width: int = spec(800, lo=16, hi=8192, unit="px", doc="image width")
    height: int = spec(300, lo=16, hi=8192, unit="px", doc="image height")
    scale: float = spec(6.0, lo=0.05, hi=100.0, unit="px/m",
                        doc="main view zoom (800 px at 6 px/m: about 40 m behind to 93 m ahead of the ego)")
    look_ahead: float = spec(0.3, lo=0.0, hi=1.0,
                             doc="horizontal position of the ego, a fraction of the width")
    strip_ahead: float = spec(400.0, lo=0.0, hi=5000.0, unit="m",
                              doc="road drawn ahead of the ego in the strip (0: none)")
    strip_behind: float = spec(60.0, lo=0.0, hi=5000.0, unit="m", doc="road drawn behind it")

    @classmethod
    def from_mapping(cls, view: Any) -> View:
        """A :class:`View` from ``None`` (the defaults), a View, or a mapping of some of its fields;
        a bad key or value raises :class:`~overtake_env.config.ConfigError` naming ``render_view.<key>``."""
        if isinstance(view, View):
            return view
        return build(cls, view, source="render_view", prefix="render_view")


class _Polyline:
    """A resampled polyline with its arc length and bounding circles of chunks, for fast clipping."""

    def __init__(self, points: np.ndarray) -> None:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(p) < 2:
            raise ValueError(f"a road polyline needs at least 2 points, got {len(p)}")
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        n_sub = np.maximum(1, np.ceil(seg / MAX_SEGMENT).astype(int))
        if np.any(n_sub > 1):  # resample long segments linearly
            parts = [p[i] + np.linspace(0.0, 1.0, k, endpoint=False)[:, None] * (p[i + 1] - p[i])
                     for i, k in enumerate(n_sub)]
            p = np.vstack([*parts, p[-1:]])
        self.points = p
        self.s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        starts = np.arange(0, len(p), _CHUNK)
        self._chunk_start = starts
        self._chunk_centre = np.array([p[i:i + _CHUNK + 1].mean(axis=0) for i in starts])
        self._chunk_radius = np.array([np.linalg.norm(p[i:i + _CHUNK + 1] - c, axis=1).max()
                                       for i, c in zip(starts, self._chunk_centre, strict=True)])

    def _candidate_range(self, centre: np.ndarray, radius: float) -> tuple[int, int] | None:
        near = np.linalg.norm(self._chunk_centre - centre, axis=1) < radius + self._chunk_radius
        if not near.any():
            return None
        idx = np.flatnonzero(near)
        last = int(self._chunk_start[idx[-1]]) + _CHUNK + 1
        return int(self._chunk_start[idx[0]]), min(len(self.points), last)

    def visible(self, centre: np.ndarray, radius: float) -> tuple[int, int] | None:
        """Index range ``[i0, i1)`` of the points within ``radius`` of ``centre``, padded by one point."""
        rng = self._candidate_range(centre, radius)
        if rng is None:
            return None
        a, b = rng
        inside = np.flatnonzero(np.linalg.norm(self.points[a:b] - centre, axis=1) < radius)
        if len(inside) == 0:
            return None
        return max(0, a + int(inside[0]) - 1), min(len(self.points), a + int(inside[-1]) + 2)

    def nearest(self, point: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, float] | None:
        """Nearest point on the polyline to ``point`` within ``radius``: (point, unit tangent, distance)."""
        rng = self._candidate_range(point, radius)
        if rng is None:
            return None
        a, b = rng
        p0 = self.points[a:b - 1] if b - a > 1 else self.points[a - 1:b - 1]
        p1 = self.points[a + 1:b] if b - a > 1 else self.points[a:b]
        d = p1 - p0
        t = np.clip(np.einsum("ij,ij->i", point - p0, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        q = p0 + t[:, None] * d
        dist = np.linalg.norm(q - point, axis=1)
        k = int(np.argmin(dist))
        return q[k], d[k] / np.linalg.norm(d[k]), float(dist[k])


def _shade(colour: tuple[int, int, int], k: float) -> tuple[int, int, int]:
    """``colour`` with every channel scaled by ``k`` (truncated to int)."""
    r, g, b = colour
    return int(k * r), int(k * g), int(k * b)


def _body_outline(length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Corners (N, 4, 2) of rectangles centred on the origin, x forward, y left."""
    hl, hw = 0.5 * length, 0.5 * width
    return np.stack([np.stack([hl, hw], -1), np.stack([-hl, hw], -1),
                     np.stack([-hl, -hw], -1), np.stack([hl, -hw], -1)], axis=1)


def _quad(x0: np.ndarray, x1: np.ndarray, y_front: np.ndarray, y_back: np.ndarray) -> np.ndarray:
    """Trapezoids (N, 4, 2) from x0 (rear) to x1 (front), half-widths y_back at x0 and y_front at x1."""
    return np.stack([np.stack([x1, y_front], -1), np.stack([x0, y_back], -1),
                     np.stack([x0, -y_back], -1), np.stack([x1, -y_front], -1)], axis=1)


class Renderer:
    """Draws :class:`Scene` frames of one road, top-down, camera following the ego (see the module doc).

    :param road: the static road geometry.
    :param width: image width [px].
    :param height: image height [px].
    :param scale: pixels per metre.
    :param look_ahead: horizontal position of the ego, as a fraction of the width from the left.
    :param render_fps: frames per second of the clock in ``"human"`` mode.
    :param mode: ``"rgb_array"`` (offscreen, no display needed) or ``"human"`` (a window).
    :param strip_ahead: road shown ahead of the ego in the look-ahead strip [m] (:class:`View`; 0: none).
    :param strip_behind: road shown behind it [m].
    """

    def __init__(self, road: RoadGeometry, width: int = 800, height: int = 300, scale: float = 6.0,
                 look_ahead: float = 0.3, render_fps: int = 10, mode: str = "rgb_array",
                 strip_ahead: float = 400.0, strip_behind: float = 60.0) -> None:
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"render mode must be 'rgb_array' or 'human', got {mode!r}")
        View.from_mapping({"width": width, "height": height, "scale": scale, "look_ahead": look_ahead,
                           "strip_ahead": strip_ahead, "strip_behind": strip_behind})  # validates
        self.strip_ahead, self.strip_behind = float(strip_ahead), float(strip_behind)
        self._strip_drawn = 0  # [px] height of the strip in the last frame (the scale bar sits above it)
        has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or \
            sys.platform in ("win32", "darwin")
        if mode == "rgb_array" and not has_display:
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame  # lazy: `import overtake_env` must not load pygame

        self._pg = pygame
        self.width, self.height, self.scale = int(width), int(height), float(scale)
        self.look_ahead, self.render_fps, self.mode = float(look_ahead), int(render_fps), mode
        pygame.font.init()
        self._font = pygame.font.Font(None, HUD_FONT_SIZE)
        self._small_font = pygame.font.Font(None, HUD_FONT_SIZE - 3)
        self._surface = pygame.Surface((self.width, self.height), depth=32)
        # Byte of R, G, B inside a 32-bit pixel, from the channel shifts and the machine's byte order.
        shifts = self._surface.get_shifts()[:3]
        self._rgb_bytes = [sh // 8 if sys.byteorder == "little" else 3 - sh // 8 for sh in shifts]
        self._text_cache: dict[tuple[str, tuple[int, ...]], Any] = {}
        self._panel_cache: dict[tuple[int, int], Any] = {}
        self._window: Any = None
        self._clock: Any = None
        if mode == "human":
            pygame.display.init()
            self._window = pygame.display.set_mode((self.width, self.height))
            pygame.display.set_caption("overtake_env")
            self._clock = pygame.time.Clock()
        self._closed = False
        self.set_road(road)

    def set_road(self, road: RoadGeometry) -> None:
        """Replace the road (e.g. after a reset that draws a new one); the camera snaps on the next frame.

        :param road: the new static road geometry.
        """
        self.road = road
        self._left = _Polyline(road.left_edge)
        self._right = _Polyline(road.right_edge)
        self._shoulders = None
        if road.shoulder_left is not None and road.shoulder_right is not None:
            self._shoulders = (_Polyline(road.shoulder_left), _Polyline(road.shoulder_right))
        styles = ("solid", "dashed", "edge")
        for _, style in road.lines:
            if style not in styles:
                raise ValueError(f"line style must be one of {styles}, got {style!r}")
        self._lines = [(_Polyline(p), style) for p, style in road.lines]
        self._heading: float | None = None
        self._last_ego: np.ndarray | None = None

    # ---------------------------------------------------------------- camera
    def _update_camera(self, ego_xy: np.ndarray) -> None:
        """Set the view heading, the world point drawn at the anchor pixel, and the transform."""
        view_radius = 0.5 * math.hypot(self.width, self.height) / self.scale
        search = max(view_radius, 50.0)
        left = self._left.nearest(ego_xy, search)
        right = self._right.nearest(ego_xy, search)
        if left is not None and right is not None:
            middle = 0.5 * (left[0] + right[0])
            tangent = left[1]
            target = math.atan2(tangent[1], tangent[0])
        else:  # far from the road: keep the last heading, centre on the ego
            middle = ego_xy
            target = self._heading if self._heading is not None else 0.0
        snap = self._heading is None or self._last_ego is None or \
            float(np.linalg.norm(ego_xy - self._last_ego)) > CAMERA_SNAP_DISTANCE
        if snap:
            self._heading = target
        else:
            assert self._heading is not None  # not snapping: there is a last heading
            delta = (target - self._heading + math.pi) % (2 * math.pi) - math.pi
            self._heading += HEADING_SMOOTHING * delta
        self._last_ego = ego_xy.copy()
        c, s = math.cos(self._heading), math.sin(self._heading)
        normal = np.array([-s, c])
        d_ego = float((ego_xy - middle) @ normal)
        d_max = max(0.0, 0.5 * self.height / self.scale - 4.0)
        anchor = ego_xy - float(np.clip(d_ego, -d_max, d_max)) * normal
        # screen = offset + world @ M, with y pointing down on the screen.
        self._matrix = self.scale * np.array([[c, -s], [s, c]]) @ np.diag([1.0, -1.0])
        self._offset = np.array([self.look_ahead * self.width, 0.5 * self.height]) - anchor @ self._matrix
        self._view_centre = anchor + (0.5 - self.look_ahead) * self.width / self.scale * np.array([c, s])
        self._view_radius = view_radius + 2.0
        # screen row of the upper (left) edge of the road near the ego: the HUD panels stay above it
        self._road_top = float(self._to_screen(left[0])[1]) if left is not None else float(self.height)

    def _to_screen(self, world: np.ndarray) -> np.ndarray:
        return world @ self._matrix + self._offset

    # ---------------------------------------------------------------- road
    def _clipped(self, line: _Polyline) -> np.ndarray | None:
        rng = line.visible(self._view_centre, self._view_radius)
        return None if rng is None else line.points[rng[0]:rng[1]]

    def _draw_band(self, left: _Polyline, right: _Polyline, colour: tuple[int, int, int]) -> None:
        a, b = self._clipped(left), self._clipped(right)
        if a is None or b is None:
            return
        sa, sb = self._to_screen(a).tolist(), self._to_screen(b).tolist()
        self._pg.draw.polygon(self._surface, colour, sa + sb[::-1])
        self._pg.draw.aalines(self._surface, colour, False, sa)  # smooth the long edges
        self._pg.draw.aalines(self._surface, colour, False, sb)

    def _draw_lines(self) -> None:
        width = max(2, round(MARKING_WIDTH * self.scale))
        period = DASH_LENGTH + DASH_GAP
        for line, style in self._lines:
            rng = line.visible(self._view_centre, self._view_radius)
            if rng is None:
                continue
            pts, s = line.points[rng[0]:rng[1]], line.s[rng[0]:rng[1]]
            if style in ("solid", "edge"):
                screen = self._to_screen(pts).tolist()
                for p, q in itertools.pairwise(screen):
                    self._pg.draw.aaline(self._surface, MARKING, p, q, width)
                continue
            starts = np.arange(math.floor(s[0] / period) * period, s[-1], period)
            s_dash = np.stack([starts, starts + DASH_LENGTH], axis=1).clip(s[0], s[-1]).ravel()
            ends = np.column_stack([np.interp(s_dash, s, pts[:, 0]), np.interp(s_dash, s, pts[:, 1])])
            ends = self._to_screen(ends).reshape(-1, 2, 2)
            for p, q in ends.tolist():
                if p != q:
                    self._pg.draw.aaline(self._surface, MARKING, p, q, width)

    # ---------------------------------------------------------------- vehicles
    def _local_to_screen(self, pose: np.ndarray, local: np.ndarray) -> np.ndarray:
        """Vehicle-frame points (N, K, 2) of vehicles at pose (N, 3) → screen (N, K, 2)."""
        c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
        x = pose[:, None, 0] + c * local[..., 0] - s * local[..., 1]
        y = pose[:, None, 1] + s * local[..., 0] + c * local[..., 1]
        return self._to_screen(np.stack([x, y], axis=-1))

    def _draw_polys(self, polys: np.ndarray, colours: list[tuple[int, int, int]],
                    outlines: list[tuple[int, int, int]] | None = None) -> None:
        draw = self._pg.draw
        for i, poly in enumerate(polys.tolist()):
            draw.polygon(self._surface, colours[i], poly)
            if outlines is not None:
                draw.aalines(self._surface, outlines[i], True, poly)

    def _draw_vehicles(self, vehicles: np.ndarray, colours: list[tuple[int, int, int]],
                       trucks: np.ndarray) -> None:
        """Cars with a windscreen and a rear window, trucks as a trailer and a cab with a windscreen."""
        if len(vehicles) == 0:
            return
        pose, length, width = vehicles[:, :3], vehicles[:, 3], vehicles[:, 4]
        outlines = [_shade(c, 0.55) for c in colours]
        cars, lorries = ~trucks, trucks
        if cars.any():
            L, W = length[cars], width[cars]
            cc, oc = [c for c, k in zip(colours, cars, strict=True) if k], \
                [c for c, k in zip(outlines, cars, strict=True) if k]
            body = self._local_to_screen(pose[cars], _body_outline(L, W))
            self._draw_polys(body, cc, oc)
            front = self._local_to_screen(pose[cars], _quad(0.08 * L, 0.26 * L, 0.34 * W, 0.42 * W))
            rear = self._local_to_screen(pose[cars], _quad(-0.40 * L, -0.31 * L, 0.40 * W, 0.36 * W))
            glass = [GLASS] * int(cars.sum())
            self._draw_polys(front, glass)
            self._draw_polys(rear, glass)
        if lorries.any():
            L, W = length[lorries], width[lorries]
            tc = [c for c, k in zip(colours, lorries, strict=True) if k]
            to = [c for c, k in zip(outlines, lorries, strict=True) if k]
            cab = np.minimum(2.4, 0.3 * L)
            trailer = self._local_to_screen(pose[lorries],
                                            _quad(-0.5 * L, 0.5 * L - cab - 0.3, 0.5 * W, 0.5 * W))
            cab_poly = self._local_to_screen(pose[lorries], _quad(0.5 * L - cab, 0.5 * L, 0.46 * W, 0.46 * W))
            screen = self._local_to_screen(pose[lorries],
                                           _quad(0.5 * L - 0.75, 0.5 * L - 0.25, 0.4 * W, 0.4 * W))
            self._draw_polys(trailer, tc, to)
            self._draw_polys(cab_poly, [_shade(c, 0.8) for c in tc], to)
            self._draw_polys(screen, [GLASS] * int(lorries.sum()))

    def _draw_ego(self, ego: np.ndarray, steer: float) -> None:
        """The ego car, with its four wheels (the front ones turned by the road-wheel angle)."""
        L, W = float(ego[3]), float(ego[4])
        pose = ego[None, :3]
        wheel = _body_outline(np.array([0.68]), np.array([0.26]))[0]
        axle, track = 0.33 * L, 0.5 * W - 0.06
        c, s = math.cos(steer), math.sin(steer)
        turned = wheel @ np.array([[c, s], [-s, c]])
        centres = np.array([[axle, track], [axle, -track], [-axle, track], [-axle, -track]])
        wheels = np.stack([turned, turned, wheel, wheel]) + centres[:, None, :]
        for poly in self._local_to_screen(np.repeat(pose, 4, axis=0), wheels).tolist():
            self._pg.draw.polygon(self._surface, WHEEL, poly)
        inner = _body_outline(np.array([L]), np.array([W - 0.18]))
        self._draw_polys(self._local_to_screen(pose, inner), [EGO], [EGO_OUTLINE])
        one = np.ones(1)
        front = _quad(0.08 * L * one, 0.26 * L * one, 0.30 * W * one, 0.38 * W * one)
        rear = _quad(-0.40 * L * one, -0.31 * L * one, 0.36 * W * one, 0.32 * W * one)
        self._draw_polys(self._local_to_screen(pose, front), [GLASS])
        self._draw_polys(self._local_to_screen(pose, rear), [GLASS])

    # ---------------------------------------------------------------- HUD
    def _text(self, text: str, colour: tuple[int, ...], small: bool = False) -> Any:
        key = (text, (*colour, small))
        surf = self._text_cache.get(key)
        if surf is None:
            surf = (self._small_font if small else self._font).render(text, True, colour)
            if len(self._text_cache) > 512:
                self._text_cache.clear()
            self._text_cache[key] = surf
        return surf

    def _panel(self, x: int, y: int, w: int, h: int) -> None:
        panel = self._panel_cache.get((w, h))
        if panel is None:
            panel = self._pg.Surface((w, h), self._pg.SRCALPHA)
            panel.fill(HUD_PANEL)
            self._panel_cache[(w, h)] = panel
        self._surface.blit(panel, (x, y))

    @staticmethod
    def _format(value: float | str) -> str:
        if isinstance(value, str):
            return value
        if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            return f"{int(value):d}"
        v = float(value)
        if not math.isfinite(v):
            return str(v)
        return f"{v:.1f}" if abs(v) >= 10 else f"{v:+.3f}" if v < 0 else f"{v:.3f}"

    def _bar(self, x: int, y: int, key: str, value: float | str) -> None:
        """Speed bar (0 .. SPEED_BAR_MAX_KMH) or centred steer / pedal bar (−1 .. 1), if the key is one."""
        if isinstance(value, str) or not math.isfinite(float(value)):
            return
        name, v, w, h = key.lower(), float(value), 70, 8
        draw = self._pg.draw
        if name.startswith("speed"):
            draw.rect(self._surface, BAR_BACK, (x, y, w, h))
            fill = round(w * min(max(v / SPEED_BAR_MAX_KMH, 0.0), 1.0))
            draw.rect(self._surface, BAR_SPEED, (x, y, fill, h))
        elif name.startswith(("steer", "pedal")):
            draw.rect(self._surface, BAR_BACK, (x, y, w, h))
            f = min(max(v, -1.0), 1.0)
            half = w // 2
            colour = BAR_SPEED if name.startswith("steer") else BAR_THROTTLE if f >= 0 else BAR_BRAKE
            fill = round(half * abs(f))
            # steer > 0 turns left: the bar grows to the left, as the wheel turns.
            left_going = f > 0 if name.startswith("steer") else f < 0
            draw.rect(self._surface, colour, (x + half - fill if left_going else x + half, y, fill, h))
            draw.line(self._surface, HUD_TEXT, (x + half, y - 1), (x + half, y + h))

    def _draw_table(self, items: list[tuple[str, float | str]], right: bool, with_bars: bool,
                    max_height: int) -> None:
        """A panel of ``key value [bar]`` rows at the top-left (or top-right), in as many columns as it
        takes to keep it within ``max_height`` pixels."""
        if not items:
            return
        pad, gap, line_h = 6, 10, self._font.get_linesize()
        rows = max(1, min(len(items), (max_height - 2 * pad + 2) // line_h))
        columns = [items[i:i + rows] for i in range(0, len(items), rows)]
        min_value_w = self._font.size("+0.000")[0]
        layout = []  # per column: key surfaces, value surfaces, key width, value width, bars?
        for column in columns:
            keys = [self._text(k, HUD_KEY) for k, _ in column]
            values = [self._text(self._format(v), HUD_TEXT) for _, v in column]
            bars = with_bars and any(k.lower().startswith(("speed", "steer", "pedal")) for k, _ in column)
            layout.append((keys, values, max(s.get_width() for s in keys),
                           max(max(s.get_width() for s in values), min_value_w), bars))
        w = pad + sum(kw + gap + vw + (80 if bars else 0) for _, _, kw, vw, bars in layout) \
            + 2 * gap * (len(layout) - 1) + pad
        h = 2 * pad + line_h * rows - 2
        x0 = self.width - w - 6 if right else 6
        self._panel(x0, 6, w, h)
        x = x0 + pad
        for column, (keys, values, key_w, val_w, bars) in zip(columns, layout, strict=True):
            for i, (k, v) in enumerate(column):
                y = 6 + pad + i * line_h
                self._surface.blit(keys[i], (x, y))
                self._surface.blit(values[i], (x + key_w + gap + val_w - values[i].get_width(), y))
                if bars:
                    self._bar(x + key_w + gap + val_w + gap, y + (line_h - 10) // 2, k, v)
            x += key_w + gap + val_w + (80 if bars else 0) + 2 * gap

    def _draw_hud(self, hud: dict[str, float | str]) -> None:
        """Vehicle values top-left, reward terms (keys ``r_*``, ``reward*``) top-right, above the road."""
        state = [(k, v) for k, v in hud.items() if not k.lower().startswith(("r_", "reward"))]
        rewards = [(k, v) for k, v in hud.items() if k.lower().startswith(("r_", "reward"))]
        line_h = self._font.get_linesize()
        max_height = max(3 * line_h + 12, int(self._road_top) - 10)
        self._draw_table(state, right=False, with_bars=True, max_height=max_height)
        self._draw_table(rewards, right=True, with_bars=False, max_height=max_height)

    #: Look-ahead strip: pixels per lane, and the margin around the lanes.
    STRIP_LANE_PX = 8
    STRIP_MARGIN = 5

    def _strip_height(self) -> int:
        n = len(self.road.lane_bounds) - 1
        return 0 if self.strip_ahead <= 0 or n < 1 else n * self.STRIP_LANE_PX + 2 * self.STRIP_MARGIN + 10

    def _draw_strip(self, scene: Scene, oncoming: np.ndarray, trucks: np.ndarray) -> None:
        """The road from ``strip_behind`` behind the ego to ``strip_ahead`` ahead, straightened along
        its arc length, across the bottom: every lane (left of the road up), every vehicle at its s and
        d (the colours of the main view), the ego, and the extent of the main view as an outline."""
        h = self._strip_height()
        self._strip_drawn = 0
        if not h or scene.ego_sd is None or scene.vehicles_sd is None:
            return
        self._strip_drawn = h
        pg, surf = self._pg, self._surface
        bounds = np.asarray(self.road.lane_bounds, dtype=float)
        n = len(bounds) - 1
        lane_w = float(bounds[-1] - bounds[0]) / n
        m, lane_px = self.STRIP_MARGIN, self.STRIP_LANE_PX
        top = self.height - h
        self._panel(0, top, self.width, h)
        x0, x1 = m, self.width - m
        span = self.strip_ahead + self.strip_behind
        px_per_m = (x1 - x0) / span
        road_top = top + m
        s_ego, d_ego = (float(v) for v in np.asarray(scene.ego_sd, dtype=float).reshape(2))

        def x_of(ds: float) -> float:
            return x0 + (ds + self.strip_behind) * px_per_m

        def y_of(d: float) -> float:  # the left edge of the road at the top
            return road_top + (float(bounds[-1]) - d) / lane_w * lane_px

        pg.draw.rect(surf, ASPHALT, (x0, road_top, x1 - x0, n * lane_px))
        for k in range(1, n):
            y = int(road_top + k * lane_px)
            pg.draw.line(surf, MARKING, (x0, y), (x1, y), 1)
        # the main view's extent along the road
        a = x_of(-self.look_ahead * self.width / self.scale)
        b = x_of((1.0 - self.look_ahead) * self.width / self.scale)
        pg.draw.rect(surf, HUD_TEXT, (int(max(a, x0)), road_top - 2, int(min(b, x1) - max(a, x0)),
                                      n * lane_px + 4), 1)
        sd = np.asarray(scene.vehicles_sd, dtype=float).reshape(-1, 2)
        lengths = np.asarray(scene.vehicles, dtype=float).reshape(-1, 5)[:, 3]
        ds = sd[:, 0] - s_ego
        shown = np.flatnonzero((ds > -self.strip_behind - 10.0) & (ds < self.strip_ahead + 10.0))
        hit = int(scene.collided_with)
        for i in shown.tolist():
            colour = (COLLIDED if i == hit else (ONCOMING_TRUCK if trucks[i] else ONCOMING_CAR) if oncoming[i]
                      else (SAME_TRUCK if trucks[i] else SAME_CAR))
            self._strip_box(x_of(float(ds[i])), y_of(float(sd[i, 1])), lengths[i] * px_per_m, lane_px - 2,
                            colour, x0, x1)
        self._strip_box(x_of(0.0), y_of(d_ego), float(scene.ego[3]) * px_per_m, lane_px - 2, EGO, x0, x1)
        label = self._text(f"{self.strip_ahead:g} m ahead", HUD_TEXT, small=True)
        surf.blit(label, (x1 - label.get_width(), road_top + n * lane_px + 1))
        back = self._text(f"{self.strip_behind:g} m behind", HUD_KEY, small=True)
        surf.blit(back, (x0, road_top + n * lane_px + 1))

    def _strip_box(self, x: float, y: float, length_px: float, height_px: int,
                   colour: tuple[int, int, int], x0: int, x1: int) -> None:
        """A vehicle of the strip, centred at (x, y), at least 3 px long, clipped to [x0, x1]."""
        w = max(3.0, length_px)
        left, right = max(float(x0), x - 0.5 * w), min(float(x1), x + 0.5 * w)
        if right > left:
            self._pg.draw.rect(self._surface, colour,
                               (round(left), round(y - 0.5 * height_px), max(1, round(right - left)),
                                height_px))

    def _draw_scale_bar(self) -> None:
        """A bar of a round length (5, 10, 20, 50 m ...) bottom-left, about a tenth of the width."""
        target = 0.12 * self.width / self.scale
        length = min((m * 10 ** e for e in range(-1, 5) for m in (1, 2, 5) if m * 10 ** e <= target),
                     key=lambda v: target - v, default=target)
        px = round(length * self.scale)
        x, y = 10, self.height - 12 - self._strip_drawn
        draw = self._pg.draw
        draw.rect(self._surface, (20, 20, 20), (x - 1, y - 1, px + 2, 5))
        draw.rect(self._surface, HUD_TEXT, (x, y, px // 2, 3))
        draw.rect(self._surface, (20, 20, 20), (x + px // 2, y, px - px // 2, 3))
        label = self._text(f"{length:g} m", HUD_TEXT, small=True)
        self._surface.blit(label, (x + px + 5, y - label.get_height() // 2 + 1))

    # ---------------------------------------------------------------- public
    def render(self, scene: Scene) -> np.ndarray:
        """Draw one frame.

        :param scene: the dynamic content.
        :return: the frame, ``(height, width, 3)`` uint8. In ``"human"`` mode the frame is also shown in
            the window, and the call waits to keep ``render_fps``.
        :raises RuntimeError: after :meth:`close`.
        """
        if self._closed:
            raise RuntimeError("the renderer is closed")
        ego = np.asarray(scene.ego, dtype=float).reshape(5)
        vehicles = np.asarray(scene.vehicles, dtype=float).reshape(-1, 5)
        n = len(vehicles)
        oncoming = np.asarray(scene.oncoming, dtype=bool).reshape(n)
        trucks = np.asarray(scene.is_truck, dtype=bool).reshape(n)
        self._update_camera(ego[:2])
        self._surface.fill(GRASS)
        if self._shoulders is not None:
            self._draw_band(self._left, self._right, SHOULDER)
            self._draw_band(*self._shoulders, ASPHALT)
        else:
            self._draw_band(self._left, self._right, ASPHALT)
        self._draw_lines()

        # Cull the traffic to the view (a vehicle is at most its length from its centre).
        if n:
            distance = np.linalg.norm(vehicles[:, :2] - self._view_centre, axis=1)
            seen = distance < self._view_radius + vehicles[:, 3]
            index = np.flatnonzero(seen)
            hit = int(scene.collided_with)
            colours = [COLLIDED if i == hit else
                       (ONCOMING_TRUCK if trucks[i] else ONCOMING_CAR) if oncoming[i] else
                       (SAME_TRUCK if trucks[i] else SAME_CAR) for i in index.tolist()]
            self._draw_vehicles(vehicles[index], colours, trucks[index])
            if 0 <= hit < n and seen[hit]:
                corners = self._local_to_screen(vehicles[hit:hit + 1, :3],
                                                _body_outline(vehicles[hit:hit + 1, 3] + 0.6,
                                                              vehicles[hit:hit + 1, 4] + 0.6))[0]
                self._pg.draw.polygon(self._surface, COLLIDED_OUTLINE, corners.tolist(), 2)
        self._draw_ego(ego, float(scene.ego_steer))
        self._draw_strip(scene, oncoming, trucks)
        self._draw_scale_bar()
        self._draw_hud(scene.hud)

        frame = self._frame()
        if self.mode == "human":
            self._window.blit(self._surface, (0, 0))
            self._pg.event.pump()
            self._pg.display.flip()
            self._clock.tick(self.render_fps)
        return frame

    def _frame(self) -> np.ndarray:
        """The surface as an (height, width, 3) uint8 copy, read from its pixel buffer (3× faster than
        ``pygame.image.tobytes``)."""
        raw = np.frombuffer(self._surface.get_buffer().raw, dtype=np.uint8)
        rows = raw.reshape(self.height, self._surface.get_pitch())[:, :4 * self.width]
        pixels = rows.reshape(self.height, self.width, 4)
        frame = np.empty((self.height, self.width, 3), dtype=np.uint8)
        for channel, byte in enumerate(self._rgb_bytes):
            frame[:, :, channel] = pixels[:, :, byte]
        return frame

    def close(self) -> None:
        """Close the window (``"human"`` mode); further :meth:`render` calls raise."""
        if self._closed:
            return
        self._closed = True
        if self._window is not None:
            self._pg.display.quit()
            self._window = None


def rural_demo_road(length: float = 2000.0, lane_width: float = 3.5, shoulder: float = 0.5,
                    start: float = -500.0) -> RoadGeometry:
    """Straight rural road along +X, centreline y = 0, one lane each way, paved shoulders.

    :param length: length of the road [m].
    :param lane_width: width of each lane [m].
    :param shoulder: paved shoulder width on each side [m].
    :param start: X of the road's start [m].
    """
    x = np.array([start, start + length])
    half = lane_width + shoulder
    return RoadGeometry(
        left_edge=polyline_from_xy(x, half), right_edge=polyline_from_xy(x, -half),
        lines=((polyline_from_xy(x, 0.0), "dashed"), (polyline_from_xy(x, lane_width), "edge"),
               (polyline_from_xy(x, -lane_width), "edge")),
        shoulder_left=polyline_from_xy(x, lane_width), shoulder_right=polyline_from_xy(x, -lane_width),
        lane_bounds=(-lane_width, 0.0, lane_width))


def demo_scene() -> Scene:
    """The synthetic rural scene of the demo: the ego behind a truck, two oncoming cars in view and
    an oncoming truck 300 m ahead, in the look-ahead strip only (the road runs along +X, so s = X)."""
    vehicles = np.array([[28.0, -1.75, 0.0, 12.0, 2.5],
                         [62.0, 1.75, math.pi, 4.5, 1.8],
                         [88.0, 1.65, math.pi - 0.01, 4.5, 1.8],
                         [-35.0, -1.75, 0.0, 4.5, 1.8],
                         [300.0, 1.75, math.pi, 12.0, 2.5]])
    return Scene(
        ego=np.array([0.0, -1.75, 0.0, 4.5, 1.8]),
        vehicles=vehicles,
        oncoming=np.array([False, True, True, False, True]),
        is_truck=np.array([True, False, False, False, True]),
        ego_sd=np.array([0.0, -1.75]), vehicles_sd=vehicles[:, :2].copy(),
        hud={"speed km/h": 83.2, "steer": 0.12, "pedal": 0.4, "time s": 12.3,
             "r_overtake": 1.0, "r_goback": 0.0, "r_speed": 0.83, "r_oncoming": -0.05, "reward": 1.78},
        ego_steer=0.05)


def _main() -> None:
    """Draw the demo scene into runs/render_demo.png and print the cost of a frame."""
    import time
    from pathlib import Path

    renderer = Renderer(rural_demo_road())
    scene = demo_scene()
    frame = renderer.render(scene)
    n, times = 100, []
    for _ in range(5):  # best of 5 batches: the machine may be busy
        t0 = time.perf_counter()
        for _ in range(n):
            renderer.render(scene)
        times.append((time.perf_counter() - t0) / n * 1e3)
    ms = min(times)
    out = Path("runs/render_demo.png")
    out.parent.mkdir(parents=True, exist_ok=True)
    renderer._pg.image.save(renderer._pg.surfarray.make_surface(frame.swapaxes(0, 1)), str(out))
    renderer.close()
    print(f"{out}: {frame.shape[1]}x{frame.shape[0]}, {ms:.2f} ms per frame")


if __name__ == "__main__":
    _main()
