"""`python -m mjvar.view`: one line without a display or with bad input; the keys do what
the panel says (pause, a new episode seed, action noise up and down); and under Xvfb the
viewer's own window, grabbed as a PNG, shows the robot where the physics puts it."""
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mjvar import zoo
from mjvar.apps import view

REPO = pathlib.Path(__file__).resolve().parents[1]
ENV = dict(os.environ, MUJOCO_GL="disable", PYTHONPATH=str(REPO))


def _view(tmp_path, *args, env=None, timeout=180):
    return subprocess.run([sys.executable, "-m", "mjvar.view", *args], cwd=tmp_path, env=env or ENV,
                          capture_output=True, text=True, timeout=timeout)


def _one_line(r):
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert len(lines) == 1, r.stderr
    return lines[0]


def test_without_a_display_it_says_so_in_one_line(tmp_path):
    env = {k: v for k, v in ENV.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = _view(tmp_path, "controller=zoo:hopper", env=env)
    assert r.returncode == 1
    line = _one_line(r)
    assert "no display to open MuJoCo's viewer on (DISPLAY and WAYLAND_DISPLAY are unset)" in line
    assert "python -m mjvar.render controller=zoo:hopper" in line


def test_a_display_that_cannot_be_opened_is_one_line(tmp_path):
    env = dict({k: v for k, v in ENV.items() if k != "WAYLAND_DISPLAY"}, DISPLAY=":987")
    r = _view(tmp_path, "controller=zoo:hopper", env=env)
    assert r.returncode == 1
    assert "GLFW cannot open DISPLAY=:987" in _one_line(r)


@pytest.mark.parametrize("args,message", [
    ([], "give exactly one of run=DIR"),
    (["controller=zoo:hopper", "run=x"], "give exactly one of run=DIR"),
    (["controller=zoo:hopper", "screenshot=a.jpg"], "screenshot=a.jpg is not allowed: it must end in .png"),
    (["controller=missing.npz"], "controller file missing.npz does not exist"),
    (["controller=zoo:hopper", "steps=0"], "steps"),
    (["run=" + str(REPO / "tests/data/run_f375f64")], "is an mjvar-controller-1 .npz"),   # said before the display
    (["controller=zoo:hopper", "mass=-1"], "mass"),
])
def test_bad_input_is_one_line_before_anything_loads(tmp_path, args, message):
    r = _view(tmp_path, *args)
    assert r.returncode == 2 and message in _one_line(r), r.stderr


def _player(**kw):
    cfg = view.ViewConfig(controller="zoo:hopper", **kw)
    return view.Player(zoo.load("hopper"), cfg)


def test_the_keys_pause_restart_with_the_next_seed_and_change_the_action_noise():
    import glfw
    p = _player(seed=5, action_noise=0.1)
    assert (p.seed, p.sigma) == (5, 0.1)
    assert p.step() and p.step_count == 1
    p.on_key(glfw.KEY_SPACE)
    state = p.env.physics.get_state().copy()
    assert not p.step() and p.step_count == 1                       # paused: nothing moves
    assert np.array_equal(p.env.physics.get_state(), state)
    p.on_key(glfw.KEY_SPACE)
    assert p.step() and p.step_count == 2
    p.on_key(glfw.KEY_UP), p.on_key(glfw.KEY_UP)
    p.step()
    assert p.sigma == pytest.approx(0.2) and p.env.task.noise.action == pytest.approx(0.2)
    for _ in range(6):
        p.on_key(glfw.KEY_DOWN)
    p.step()
    assert p.sigma == 0.0                                           # never below 0
    p.on_key(glfw.KEY_ENTER)
    p.step()
    assert (p.seed, p.env.task.episode_seed, p.step_count) == (6, 6, 1)
    assert p.summary() == "episode 5 (Enter at step 4), episode 6 (step 1 at the end)"
    labels, values = p.panel("controller=zoo:hopper")
    assert labels.splitlines() == ["controller", "episode seed", "step", "return", "action noise", "keys"]
    assert "6" in values.splitlines()[1] and "Up / Down" in values and "Space pause" in values


def test_an_episode_in_the_viewer_is_the_controllers_episode():
    """The viewer plays the controller's own dm_control episode: same return as rollout."""
    from mjvar.evaluation.rollout import rollout
    p = _player(seed=3)
    while p.step():
        pass
    c = zoo.load("hopper")
    ep = rollout(c.environment(), c, seed=3)
    assert (p.episode_return, p.step_count) == (ep.reward, ep.length)


@pytest.fixture(scope="module")
def xvfb():
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb; scripts/setup.sh installs it)")
    r, w = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        number = f.readline().strip()
    try:
        yield f":{number}"
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _robot_pixels(image: np.ndarray) -> np.ndarray:
    """The pixels of the robots' colour (rgba 0.8 0.6 0.4, shaded): red well above blue."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return (r - b > 60) & (r > g) & (g > b)


def _project(physics, point, width, height):
    """Pixel (column, row) of a world point seen by the track camera."""
    cam = physics.model.name2id("track", "camera")
    pos, mat = physics.data.cam_xpos[cam], physics.data.cam_xmat[cam].reshape(3, 3)
    d = mat.T @ (np.asarray(point) - pos)                  # camera frame: x right, y up, looking along -z
    f = (height / 2) / np.tan(np.deg2rad(physics.model.cam_fovy[cam]) / 2)
    return width / 2 + f * d[0] / -d[2], height / 2 - f * d[1] / -d[2]


def test_the_screenshot_shows_the_robot_where_the_physics_puts_it(xvfb, tmp_path):
    from PIL import Image
    steps = 80
    r = _view(tmp_path, "controller=zoo:hopper", "screenshot=shot.png", f"steps={steps}", "seed=2",
              env=dict(ENV, DISPLAY=xvfb))
    # a clean exit: the viewer's thread ended before GLFW was terminated (no X error, no crash)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "mjvar.view: wrote shot.png" in r.stdout and f"{steps} control steps" in r.stdout
    image = np.asarray(Image.open(tmp_path / "shot.png").convert("RGB"))
    h, w, _ = image.shape
    assert (w, h) == (853, 533)    # the viewer's window on a 1280x800 screen: 2/3 of it, panels hidden
    # the same episode here, to the same step: where the torso and the foot are on screen
    p = _player(seed=2)
    for _ in range(steps):
        assert p.step()
    robot = _robot_pixels(image)
    for body in ("torso", "foot"):
        u, v = _project(p.env.physics, p.env.physics.named.data.xpos[body], w, h)
        assert 0 <= u < w and 0 <= v < h, (body, u, v)
        near = robot[max(0, int(v) - 25):int(v) + 25, max(0, int(u) - 25):int(u) + 25]
        assert near.sum() > 50, (body, u, v, near.sum())
    # and nothing of the robot's colour far from it: the floor and the sky alone
    u, v = _project(p.env.physics, p.env.physics.named.data.xpos["torso"], w, h)
    cols = np.abs(np.arange(w) - u) > 200
    assert robot[:, cols].sum() == 0
    # the panel is on the screen with the keys
    assert image[:140, :380].std() > 20


def test_a_run_directory_plays_its_best_controller(xvfb, tmp_path):
    train = subprocess.run([sys.executable, "-m", "mjvar.train", "es.max_steps=20000", "es.pop_size=8", "task.hidden=8",
                            "log.console=false", f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=ENV,
                           capture_output=True, text=True, timeout=300)
    assert train.returncode == 0, train.stderr
    r = _view(tmp_path, f"run={tmp_path / 'run'}", "screenshot=run.png", "steps=5", env=dict(ENV, DISPLAY=xvfb))
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert f"run={tmp_path / 'run'}, episode seed 0, 5 control steps" in r.stdout
    from PIL import Image
    assert _robot_pixels(np.asarray(Image.open(tmp_path / "run.png").convert("RGB"))).sum() > 500   # a robot in view


def _press(display: str, keysyms, at=(400, 260)):
    """Key presses through the X server (XTest), as a person's on the viewer's window."""
    import ctypes
    import time
    x, xt = ctypes.CDLL("libX11.so.6"), ctypes.CDLL("libXtst.so.6")
    x.XOpenDisplay.restype, x.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
    x.XKeysymToKeycode.restype, x.XKeysymToKeycode.argtypes = ctypes.c_ubyte, [ctypes.c_void_p, ctypes.c_ulong]
    x.XFlush.argtypes = x.XCloseDisplay.argtypes = [ctypes.c_void_p]
    xt.XTestFakeMotionEvent.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_ulong]
    xt.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
    dpy = x.XOpenDisplay(display.encode())
    assert dpy, display
    try:
        xt.XTestFakeMotionEvent(dpy, -1, *at, 0)   # the pointer over the window: it gets the keys
        for keysym in keysyms:
            code = x.XKeysymToKeycode(dpy, keysym)
            xt.XTestFakeKeyEvent(dpy, code, True, 0)
            xt.XTestFakeKeyEvent(dpy, code, False, 0)
            x.XFlush(dpy)
            time.sleep(0.3)
    finally:
        x.XCloseDisplay(dpy)


XK_UP, XK_DOWN, XK_RETURN, XK_SPACE = 0xFF52, 0xFF54, 0xFF0D, 0x20


def test_the_keys_reach_the_player_through_the_viewer_window(xvfb, tmp_path):
    if shutil.which("Xvfb") is None or not __import__("ctypes.util").util.find_library("Xtst"):
        pytest.skip("needs libXtst (Debian: libxtst6) to press keys")
    proc = subprocess.Popen([sys.executable, "-m", "mjvar.view", "controller=zoo:hopper", "steps=400"], cwd=tmp_path,
                            env=dict(ENV, DISPLAY=xvfb), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith("mjvar.view: playing controller=zoo:hopper")   # the window is up
        _press(xvfb, [XK_UP, XK_UP, XK_UP, XK_DOWN, XK_RETURN, XK_SPACE])
        import time
        time.sleep(1.0)   # paused: the 400 steps wait
        assert proc.poll() is None
        _press(xvfb, [XK_SPACE])
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0 and err == "", err
    # three up and one down from the controller's 0.01; Enter: the next episode seed
    assert out.startswith("mjvar.view: played 400 control steps: episode 0 (Enter at step "), out
    assert "episode 1 (" in out and out.rstrip().endswith("action noise sigma 0.11"), out
