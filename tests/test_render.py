"""Rendering: rgb_array frames of every task and the vector env, their content for constructed
states, RecordVideo's mp4 read back, render_fps, and human mode without a display."""

import gymnasium as gym
import numpy as np
import pytest

import cubesat_env  # noqa: F401  (registers the ids)
from cubesat_env.rotations import quat_to_dcm
from cubesat_env.tasks import ENV_ID, ENV_IDS
from cubesat_env.viz import frame as F

IDS = list(ENV_IDS)  # every registered task (cubesat_env.tasks)
SHAPE = (F.HEIGHT, F.WIDTH, 3)
R, V = 6.9e6, 7.6e3  # circular-ish LEO [m], [m/s]


def count(frame, color, region=None):
    """Pixels of exactly this colour (arrows are drawn in their colour) in the region, by
    default the 3D view (the panel's legend carries every colour)."""
    f = frame[:, :F.HEIGHT] if region is None else frame[region]
    return int(np.all(f == np.asarray(color, dtype=np.uint8), axis=-1).sum())


def scene(sun_i, q_bi=(1.0, 0, 0, 0), sun_fraction=1.0, **kw):
    """A Scene at r_i = R x_i, v_i = V y_i: the orbit frame has x (along-track) = y_i,
    z (nadir) = -x_i, y = -z_i (against the orbit normal z_i). q_bi identity: body = ECI."""
    q = np.asarray(q_bi, dtype=np.float64)
    dcm_bi = quat_to_dcm(q)
    return F.Scene(10.0, 1.0, q, np.array([R, 0, 0]), np.array([0, V, 0]),
                   dcm_bi @ np.asarray(sun_i, dtype=np.float64), np.array([2e-5, 0, 3e-5]),
                   sun_fraction, **kw)


@pytest.fixture(scope="module")
def renderer():
    return F.FrameRenderer([0.1, 0.1, 0.34], "test")


def test_the_orbit_frame_of_a_known_orbit():
    np.testing.assert_allclose(F.dcm_lvlh_i([R, 0, 0], [0, V, 0]),
                               [[0, 1, 0], [0, 0, -1], [-1, 0, 0]], atol=1e-15)
    cam = F.camera_basis()
    np.testing.assert_allclose(cam @ cam.T, np.eye(3), atol=1e-15)
    assert cam[0] @ [0, 0, 1] == pytest.approx(0.0, abs=1e-15)  # nadir straight down...
    assert cam[1] @ [0, 0, 1] < -0.9  # ... and down
    assert cam[0] @ [1, 0, 0] > 0.8  # along-track to the right


def test_box_size_from_the_facets():
    from cubesat_env.disturbances import box_facets

    np.testing.assert_allclose(F.box_size_m(box_facets([0.1, 0.2, 0.34], [0.01, 0, -0.02])),
                               [0.1, 0.2, 0.34], atol=1e-15)


@pytest.mark.parametrize("sun_i, side", [((0, 1, 0), "right"), ((0, -1, 0), "left")])
def test_the_sun_marker_is_on_the_side_of_the_sun(renderer, sun_i, side):
    """Sun along-track (+y_i here) -> right of the body, against -> left."""
    img = renderer.render(scene(sun_i))
    assert img.shape == SHAPE and img.dtype == np.uint8
    cx = int(renderer.cx)
    view = renderer.view
    right = count(img, F.SUN_COLOR, (slice(0, view), slice(cx, view)))
    left = count(img, F.SUN_COLOR, (slice(0, view), slice(0, cx)))
    assert (right > 200 and left == 0) if side == "right" else (left > 200 and right == 0)


def test_nadir_points_down_and_the_eclipse_greys_the_sun(renderer):
    img = renderer.render(scene((0, 1, 0), sun_fraction=0.0))
    cx, cy = int(renderer.cx), int(renderer.cy)
    below = count(img, F.NADIR_COLOR, (slice(cy + 20, renderer.view), slice(cx - 6, cx + 7)))
    above = count(img, F.NADIR_COLOR, (slice(0, cy - 20), slice(0, renderer.view)))
    assert below > 100 and above == 0
    assert count(img, F.SUN_COLOR) == 0 and count(img, F.ECLIPSE_SUN) > 20


def test_body_axes_turn_with_the_attitude(renderer):
    """Body z (blue) to the right when z_b = along-track = y_i, to the left when z_b = -y_i."""
    c = np.sqrt(0.5)
    blue = F.AXIS_COLORS[2]
    sides = []
    for q in ((c, c, 0, 0), (c, -c, 0, 0)):  # 90 deg about x, both ways: z_b = -+ y_i
        z_b_i = quat_to_dcm(np.array(q)).T @ [0, 0, 1]  # body z in ECI components
        assert abs(abs(z_b_i[1]) - 1) < 1e-12
        side = "right" if z_b_i[1] > 0 else "left"
        sides.append(side)
        img = renderer.render(scene((0, 0, 1), q_bi=q))
        cx = int(renderer.cx)
        r = count(img, blue, (slice(0, renderer.view), slice(cx + 40, renderer.view)))
        ell = count(img, blue, (slice(0, renderer.view), slice(0, cx - 40)))
        assert (r > 50 and ell == 0) if side == "right" else (ell > 50 and r == 0)
    assert sorted(sides) == ["left", "right"]


def test_target_axes_appear_only_for_a_target(renderer):
    pale = F.TARGET_COLORS[0]
    assert count(renderer.render(scene((0, 1, 0))), pale) == 0
    with_target = renderer.render(scene((0, 1, 0), att_err_deg=3.0, q_ri=np.array([1.0, 0, 0, 0]),
                                        target="inertial"))
    assert count(with_target, pale) > 30


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_frames_of_every_task(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    assert env.metadata["render_modes"] == ["human", "rgb_array"]
    period = env.unwrapped.task_spec.control_period_s
    assert env.metadata["render_fps"] == pytest.approx(1.0 / period)
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.render()  # (gym.make's OrderEnforcing refuses before it gets there)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == SHAPE and first.dtype == np.uint8
    np.testing.assert_array_equal(env.render(), first)  # a pure function of the state
    for _ in range(6):
        env.step(env.action_space.sample() * 0)
    later = env.render()
    assert (later != first).any(axis=-1).sum() > 50  # the time text at least


def test_render_fps_follows_the_control_period():
    with pytest.warns(UserWarning, match="max_episode_steps=2400"):  # the horizon changes too
        env = gym.make(ENV_ID["pointing"], render_mode="rgb_array",
                       overrides={"task": {"control_period_s": 0.25, "physics_dt_s": 0.05}})
    assert env.metadata["render_fps"] == 4
    assert gym.make(ENV_ID["detumble"]).metadata["render_fps"] == 1


def test_render_without_a_mode_warns_and_returns_none():
    env = gym.make(ENV_ID["detumble"])
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.unwrapped.render() is None


def test_unknown_render_mode_is_refused():
    with pytest.raises(ValueError, match="render_mode"):
        cubesat_env.envs.DetumbleEnv(render_mode="ansi")


def test_human_mode_without_a_display_warns_once_and_runs(monkeypatch):
    import matplotlib

    from cubesat_env.viz.window import FrameWindow

    monkeypatch.setattr(matplotlib, "get_backend", lambda: "agg")
    with pytest.raises(RuntimeError, match="rgb_array"):
        FrameWindow()
    with pytest.warns(UserWarning, match="no interactive backend"):
        env = gym.make(ENV_ID["detumble"], render_mode="human")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env.render() is None


def test_human_mode_draws_into_the_window(monkeypatch):
    """With an (assumed) interactive backend the frames reach the window's image artist."""
    import matplotlib

    matplotlib.use("agg")
    import matplotlib.pyplot as plt

    from cubesat_env.viz import window as W

    monkeypatch.setattr(W, "interactive_backend", lambda: "fake")
    monkeypatch.setattr(plt, "pause", lambda s: None)
    monkeypatch.setattr(plt, "show", lambda block=False: None)
    env = gym.make(ENV_ID["detumble"], render_mode="human")
    env.reset(seed=0)
    win = env.unwrapped._window
    first = np.asarray(win._image.get_array()).copy()
    env.step(env.action_space.sample())
    now = np.asarray(win._image.get_array())
    assert first.shape == SHAPE and (now != first).any()
    np.testing.assert_array_equal(now, env.unwrapped._frame(0))
    env.close()
    assert env.unwrapped._window is None


def test_vector_frames_are_the_single_envs_frames():
    n, seed = 3, 4
    env = gym.make_vec(ENV_ID["pointing"], num_envs=n, vectorization_mode="vector_entry_point",
                       render_mode="rgb_array", render_lanes=2)
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] == 2
    env.reset(seed=seed)
    a = np.random.default_rng(1).uniform(-1, 1, (3, n, 3)).astype(np.float32)
    for x in a:
        env.step(x)
    frames = env.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    for k in range(2):
        single = gym.make(ENV_ID["pointing"], render_mode="rgb_array")
        single.reset(seed=seed + k)
        for x in a:
            single.step(x[k])
        np.testing.assert_array_equal(frames[k], single.render())
    assert (frames[0] != frames[1]).any()


def test_record_video_writes_the_frames(tmp_path):
    pytest.importorskip("moviepy")
    from moviepy import VideoFileClip

    steps = 12
    env = gym.make(ENV_ID["detumble"], render_mode="rgb_array", max_episode_steps=steps)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True,
                                   name_prefix="detumble")
    env.reset(seed=2)
    mine = [env.render()]
    done = False
    while not done:
        *_, te, tr, _ = env.step(env.action_space.sample() * 0)
        done = te or tr
        if not done:
            mine.append(env.render())
    env.close()
    files = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(files) == 1
    clip = VideoFileClip(str(files[0]))
    assert clip.fps == pytest.approx(1.0)  # render_fps of the 1 s control period
    video = [np.asarray(f) for f in clip.iter_frames()]
    clip.close()
    assert len(video) == steps + 1  # the reset frame and one per step
    assert all(f.shape == SHAPE for f in video)
    # lossy h264: each decoded frame is close to its own render() and far from the others
    err = np.array([[np.abs(v.astype(float) - m.astype(float)).mean() for m in mine]
                    for v in video[:len(mine)]])
    assert (np.argmin(err, axis=1) == np.arange(len(mine))).all()
    assert np.diag(err).max() < 4.0  # of 255 levels (the text and edges carry the loss)
    assert min(np.abs(video[k + 1].astype(float) - video[k]).mean()
               for k in range(len(video) - 1)) > 0.05  # they change over time


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_env_checker_passes_with_rendering(env_id):
    import warnings

    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # but the headless human mode's one warning
        warnings.filterwarnings("ignore", message=".*no interactive backend")
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)


def test_vector_record_video_tiles_the_lanes(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers.vector import RecordVideo
    from moviepy import VideoFileClip

    env = gym.make_vec(ENV_ID["detumble"], num_envs=2, vectorization_mode="vector_entry_point",
                       render_mode="rgb_array", max_episode_steps=4)
    env = RecordVideo(env, str(tmp_path / "v"), episode_trigger=lambda e: e == 0)
    env.reset(seed=0)
    for _ in range(6):
        env.step(np.zeros((2, 3), np.float32))
    env.close()
    files = sorted((tmp_path / "v").glob("*.mp4"))
    assert len(files) == 1
    clip = VideoFileClip(str(files[0]))
    h, w = clip.size[1], clip.size[0]
    n = sum(1 for _ in clip.iter_frames())
    clip.close()
    assert (h, w) in ((F.HEIGHT, 2 * F.WIDTH), (2 * F.HEIGHT, F.WIDTH))  # two lanes tiled
    assert n == 5  # the reset frame and 4 steps: lane 0's episode


def test_a_rendering_env_copies_and_pickles():
    import copy
    import pickle

    env = gym.make(ENV_ID["detumble"], render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    frame = env.render()
    for twin in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        np.testing.assert_array_equal(twin.render(), frame)
        twin.step(np.zeros(3, np.float32))
        env_frame = env.render()
        assert (twin.render() != env_frame).any()  # the copy moved on, the original did not
        np.testing.assert_array_equal(env_frame, frame)
