"""Tests of the top-down renderer: frame format, content at the expected pixels, edge cases, lazy pygame
import, and the video path (gymnasium's RecordVideo with a tiny env that draws through the Renderer)."""

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"

import math
import subprocess
import sys
from typing import ClassVar

import gymnasium as gym
import numpy as np
import pytest

from overtake_env import render
from overtake_env.render import Renderer, RoadGeometry, Scene, offset_polyline, polyline_from_xy

W, H, SCALE, LOOK_AHEAD = 800, 300, 6.0, 0.3
EGO_COL = round(LOOK_AHEAD * W)  # the ego's centre column


def car(x: float, y: float, yaw: float = 0.0) -> list[float]:
    return [x, y, yaw, 4.5, 1.8]


def make_scene(vehicles: list[list[float]] | None = None, oncoming: list[bool] | None = None,
               trucks: list[bool] | None = None, ego: list[float] | None = None, **kwargs) -> Scene:
    vehicles = vehicles or []
    n = len(vehicles)
    return Scene(ego=np.array(ego or car(0.0, -1.75)), vehicles=np.array(vehicles).reshape(n, 5),
                 oncoming=np.array(oncoming or [False] * n, dtype=bool),
                 is_truck=np.array(trucks or [False] * n, dtype=bool),
                 hud={"speed km/h": 83.2, "steer": 0.02, "pedal": 0.4, "r_overtake": 1.0}, **kwargs)


@pytest.fixture(scope="module")
def renderer():
    r = Renderer(render.rural_demo_road(), width=W, height=H, scale=SCALE, look_ahead=LOOK_AHEAD)
    yield r
    r.close()


def pixel_of(x: float, y: float, ego_x: float = 0.0) -> tuple[int, int]:
    """(row, col) of a world point on the straight rural road (road middle y = 0 on the mid row)."""
    return round(H / 2 - SCALE * y), round(EGO_COL + SCALE * (x - ego_x))


def has_colour(frame: np.ndarray, colour: tuple[int, int, int], row: int, col: int, r: int = 3) -> bool:
    patch = frame[max(0, row - r):row + r + 1, max(0, col - r):col + r + 1]
    return bool(np.all(patch == np.array(colour, dtype=np.uint8), axis=-1).any())


def test_frame_shape_and_dtype(renderer):
    frame = renderer.render(make_scene())
    assert frame.shape == (H, W, 3)
    assert frame.dtype == np.uint8
    assert frame.flags.c_contiguous and frame.flags.writeable


def test_frame_is_not_blank_and_vehicles_are_where_they_should_be(renderer):
    frame = renderer.render(make_scene([car(62.0, 1.75, math.pi), car(30.0, -1.75)], oncoming=[True, False]))
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) >= 8
    for colour in (render.GRASS, render.ASPHALT, render.MARKING):
        assert np.all(frame == np.array(colour, dtype=np.uint8), axis=-1).any(), colour
    # the ego at its pixel (it is 1.75 m right of the middle), not the oncoming colour there
    ego_px = pixel_of(-1.5, -1.75)  # rear part of the body, away from the windows
    assert has_colour(frame, render.EGO, *ego_px)
    assert not has_colour(frame, render.ONCOMING_CAR, *ego_px, r=8)
    # the oncoming car 62 m ahead in the left lane, the same-direction car 30 m ahead in the ego's lane
    assert has_colour(frame, render.ONCOMING_CAR, *pixel_of(60.5, 1.75))
    assert not has_colour(frame, render.ONCOMING_CAR, *pixel_of(60.5, -1.75), r=5)
    assert has_colour(frame, render.SAME_CAR, *pixel_of(28.5, -1.75))
    # grass outside the paved road (4 m from the middle), asphalt in the lane
    assert tuple(frame[pixel_of(20.0, 8.0)]) == render.GRASS
    assert tuple(frame[pixel_of(20.0, 3.0)]) == render.ASPHALT


def test_trucks_and_collided_vehicle_are_highlighted(renderer):
    frame = renderer.render(make_scene([car(30.0, -1.75), [60.0, 1.75, math.pi, 12.0, 2.5]],
                                       oncoming=[False, True], trucks=[False, True], collided_with=0))
    assert has_colour(frame, render.COLLIDED, *pixel_of(28.5, -1.75))
    assert not has_colour(frame, render.SAME_CAR, *pixel_of(28.5, -1.75), r=5)
    assert has_colour(frame, render.ONCOMING_TRUCK, *pixel_of(58.0, 1.75))


def test_camera_follows_the_ego(renderer):
    far = renderer.render(make_scene([car(1030.0, -1.75)], ego=car(1000.0, -1.75)))
    assert has_colour(far, render.EGO, *pixel_of(998.5, -1.75, ego_x=1000.0))
    assert has_colour(far, render.SAME_CAR, *pixel_of(1028.5, -1.75, ego_x=1000.0))


def test_vehicles_outside_the_view_and_an_ego_off_the_road(renderer):
    scene = make_scene([car(1e4, 0.0), car(-3e3, 50.0), car(0.0, 500.0)], oncoming=[True, False, True],
                       collided_with=2)
    frame = renderer.render(scene)
    assert frame.shape == (H, W, 3)
    assert not np.all(frame == np.array(render.ONCOMING_CAR, dtype=np.uint8), axis=-1).any()
    beside = renderer.render(make_scene(ego=car(0.0, 30.0)))  # off the road: the view keeps it in sight
    assert np.all(beside == np.array(render.EGO, dtype=np.uint8), axis=-1).any()
    lost = renderer.render(make_scene(ego=car(0.0, 200.0)))  # far off the road: the view centres on it
    assert np.all(lost == np.array(render.EGO, dtype=np.uint8), axis=-1).any()
    assert not np.all(lost == np.array(render.ASPHALT, dtype=np.uint8), axis=-1).any()


def test_the_look_ahead_strip_shows_the_oncoming_gap_beyond_the_main_view():
    """An oncoming truck 300 m ahead is outside the main view (about 93 m ahead) but in the strip
    along the bottom, at its distance and in its lane; ``strip_ahead=0`` removes the strip."""
    scene = render.demo_scene()
    far = Renderer(render.rural_demo_road(), width=W, height=H, scale=SCALE, look_ahead=LOOK_AHEAD,
                   strip_ahead=400.0, strip_behind=60.0)
    frame = far.render(scene)
    strip_h = far._strip_height()
    assert strip_h > 0
    truck = np.all(frame == np.array(render.ONCOMING_TRUCK, dtype=np.uint8), axis=-1)
    rows, cols = np.nonzero(truck)
    assert len(rows) and rows.min() >= H - strip_h  # drawn in the strip only
    m = Renderer.STRIP_MARGIN
    x_expected = m + (300.0 + 60.0) * (W - 2 * m) / 460.0
    assert abs(cols.mean() - x_expected) < 2.0
    lane_px = Renderer.STRIP_LANE_PX
    assert rows.max() < H - strip_h + m + lane_px  # the upper lane of the strip: the oncoming lane
    ego = np.all(frame[H - strip_h:] == np.array(render.EGO, dtype=np.uint8), axis=-1)
    assert np.nonzero(ego)[0].min() >= m + lane_px  # the ego in the lower lane of the strip
    far.close()
    off = Renderer(render.rural_demo_road(), width=W, height=H, scale=SCALE, look_ahead=LOOK_AHEAD,
                   strip_ahead=0.0)
    assert not np.all(off.render(scene) == np.array(render.ONCOMING_TRUCK, dtype=np.uint8), axis=-1).any()
    off.close()


def test_render_view_configures_the_frames_of_every_env_kind():
    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    view = {"width": 640, "height": 240, "strip_ahead": 250.0}
    single = gym.make("overtake/Rural-v0", render_mode="rgb_array", render_view=view)
    single.reset(seed=0)
    assert single.render().shape == (240, 640, 3)
    vector = gym.make_vec("overtake/Rural-v0", num_envs=2, render_mode="rgb_array", render_view=view)
    vector.reset(seed=0)
    assert [f.shape for f in vector.render()] == [(240, 640, 3)] * 2
    sb3 = OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=1, render_mode="rgb_array", render_view=view)
    sb3.reset()
    assert sb3.get_images()[0].shape == (240, 640, 3)
    from types import MappingProxyType

    assert gym.make("overtake/Rural-v0", render_view=MappingProxyType(
        {"width": np.int64(320), "scale": np.float32(4.0)})).unwrapped.render_view.width == 320
    for bad, match in (({"zoom": 2}, r"render_view\.zoom = 2: unknown key"),
                       ({"scale": 0}, r"render_view\.scale = 0"),
                       ({"strip_ahead": float("nan")}, "strip_ahead")):
        with pytest.raises(ValueError, match=match):
            gym.make("overtake/Rural-v0", render_view=bad)


def test_no_vehicles(renderer):
    scene = Scene(ego=np.array(car(5.0, -1.75)), vehicles=np.zeros((0, 5)), oncoming=np.zeros(0, bool),
                  is_truck=np.zeros(0, bool), hud={})
    frame = renderer.render(scene)
    assert frame.shape == (H, W, 3)
    assert has_colour(frame, render.EGO, *pixel_of(3.5, -1.75, ego_x=5.0))


def curved_road(radius: float = 150.0, half: float = 4.0) -> tuple[RoadGeometry, np.ndarray]:
    """A left-hand arc (centre at (0, radius)) of 270°, starting at the origin heading +X."""
    phi = np.linspace(-math.pi / 2, math.pi, 400)
    centre = polyline_from_xy(radius * np.cos(phi), radius + radius * np.sin(phi))
    road = RoadGeometry(left_edge=offset_polyline(centre, half), right_edge=offset_polyline(centre, -half),
                        lines=((centre, "dashed"), (offset_polyline(centre, 3.5), "edge"),
                               (offset_polyline(centre, -3.5), "solid")),
                        shoulder_left=offset_polyline(centre, 3.5),
                        shoulder_right=offset_polyline(centre, -3.5))
    return road, centre


def test_curved_road_turns_the_view():
    road, _ = curved_road()
    r = Renderer(road, width=W, height=H, scale=SCALE, look_ahead=LOOK_AHEAD)
    theta = 1.0  # the ego a quarter of the way round, on the home lane, heading along the road
    radius = 150.0 + 1.75
    ego = car(radius * math.sin(theta), 150.0 - radius * math.cos(theta), theta)
    frame = r.render(make_scene(ego=ego))
    r.close()
    # the view is turned so that the road runs to the right: the ego at its usual pixel, asphalt ahead
    # of and behind it in its lane (the arc is 0.3 m off a straight row at ±10 m), grass beside the road
    assert has_colour(frame, render.EGO, *pixel_of(-1.5, -1.75))
    assert tuple(frame[pixel_of(-10.0, -1.75)]) == render.ASPHALT
    assert tuple(frame[pixel_of(10.0, -1.75)]) == render.ASPHALT
    assert tuple(frame[pixel_of(0.0, 10.0)]) == render.GRASS
    assert tuple(frame[pixel_of(0.0, -10.0)]) == render.GRASS


def test_polyline_helpers():
    line = polyline_from_xy([0.0, 10.0, 20.0], 1.0)
    assert line.shape == (3, 2) and np.all(line[:, 1] == 1.0)
    np.testing.assert_allclose(offset_polyline(line, 2.0)[:, 1], 3.0)  # left of +X is +Y


def test_bad_inputs_are_refused():
    road = render.rural_demo_road()
    with pytest.raises(ValueError, match="render mode"):
        Renderer(road, mode="video")
    with pytest.raises(ValueError, match="line style"):
        Renderer(RoadGeometry(road.left_edge, road.right_edge, ((road.left_edge, "dotted"),)))


def test_human_mode_under_the_dummy_driver():
    r = Renderer(render.rural_demo_road(), width=200, height=100, render_fps=1000, mode="human")
    frame = r.render(make_scene())
    assert frame.shape == (100, 200, 3)
    r.close()
    with pytest.raises(RuntimeError, match="closed"):
        r.render(make_scene())


def test_import_does_not_load_pygame_until_a_renderer_is_made():
    code = ("import sys, os\n"
            "os.environ['SDL_VIDEODRIVER'] = 'dummy'\n"
            "import overtake_env, overtake_env.render as r\n"
            "assert 'pygame' not in sys.modules, 'imported at module load'\n"
            "r.Renderer(r.rural_demo_road())\n"
            "assert 'pygame' in sys.modules\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr


class _DrivingEnv(gym.Env):
    """The ego driving past a truck: the smallest env that renders through the Renderer."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str = "rgb_array") -> None:
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (1,))
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,))
        self._renderer = Renderer(render.rural_demo_road(), width=320, height=120, scale=4.0)
        self._x = 0.0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._x = 0.0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self._x += 2.5
        return np.zeros(1, np.float32), 0.0, False, self._x > 20.0, {}

    def render(self):
        return self._renderer.render(make_scene([[30.0 + self._x / 2, -1.75, 0.0, 12.0, 2.5]], trucks=[True],
                                                ego=car(self._x, -1.75)))

    def close(self):
        self._renderer.close()


def test_record_video_writes_an_mp4(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(_DrivingEnv(), str(tmp_path / "videos"), episode_trigger=lambda _: True,
                                   disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
