"""`python -m mjvar.view`: a controller played live in MuJoCo's interactive viewer
(`mujoco.viewer`), under its variations, episode after episode.

    python -m mjvar.view controller=zoo:hopper          # a pretrained controller (mjvar.zoo)
    python -m mjvar.view run=runs/hop seed=3 action_noise=0.3
    python -m mjvar.view controller=zoo:hopper screenshot=hopper.png steps=200

Exactly one of ``run`` (a run directory holding ``best.npz``) or ``controller`` (a
controller file or ``zoo:NAME``). The viewer opens on the robot's "track" camera (the one
`mjvar.render` films with; Esc frees the camera, ``[`` and ``]`` cycle the cameras, the
mouse orbits and pans as in MuJoCo's own viewer) and plays the controller in real time:
episode seed ``seed`` first, then seed + 1, seed + 2, ... A panel on the screen shows the
episode seed, its step and return, the action noise and these keys:

* **Space**: pause / resume;
* **Enter**: restart with a new episode seed (the next one);
* **Up** / **Down**: raise / lower the action noise σ by 0.05 (never below 0), from the
  next control step on.

``screenshot=PATH`` (a .png) plays ``steps`` control steps (default 100) as fast as it can,
writes what the viewer's window shows as a PNG and exits: that is how a test under Xvfb
sees that the robot is in the picture. Without a display (no DISPLAY or WAYLAND_DISPLAY,
or one that cannot be opened) it says so in one line and exits with status 1; bad input
is one line and status 2, before anything is loaded.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
import sys
import time
from typing import Optional, Sequence

from mjvar.apps.cli import about_of, check_writable_file, hydra_app
from mjvar.settings import UsageError, check_values, key
from mjvar.variations import SEED_HIGH

SIGMA_STEP = 0.05
SCREENSHOT_STEPS = 100
NO_DISPLAY = ("mjvar.view: no display to open MuJoCo's viewer on ({why}); run it on a desktop or under "
              "xvfb-run, or render a video instead: python -m mjvar.render {given}")


@dataclasses.dataclass
class ViewConfig:
    """The command line (`python -m mjvar.view --help`)."""
    run: Optional[str] = key(None, "run directory; plays its best.npz")
    controller: Optional[str] = key(None, "controller file (.npz), or zoo:NAME (a pretrained controller, mjvar.zoo)")
    seed: int = key(0, "the first episode's seed (the next episodes: seed+1, seed+2, ...)", ge=0, le=SEED_HIGH)
    init_noise: Optional[float] = key(None, "initial-posture noise (null: the controller's)", ge=0)
    action_noise: Optional[float] = key(None, "action noise sigma at the start (null: the controller's)", ge=0)
    friction: Optional[float] = key(None, "floor-friction amplitude (null: the controller's)", ge=0)
    mass: Optional[float] = key(None, "link-mass amplitude (null: the controller's)", ge=0)
    strength: Optional[float] = key(None, "motor-strength amplitude (null: the controller's)", ge=0)
    length: Optional[float] = key(None, "limb-length amplitude (null: the controller's)", ge=0)
    screenshot: Optional[str] = key(None, "PNG path: play `steps` control steps, write what the viewer shows, exit")
    steps: Optional[int] = key(None, f"control steps to play (null: until the window closes; with screenshot: "
                                     f"{SCREENSHOT_STEPS})", ge=1)
    ui: bool = key(False, "show the viewer's side panels (Tab / Shift+Tab toggle them too)")

    def __post_init__(self):
        check_values(self)


ABOUT = about_of("mjvar.view", __doc__)

VARIATION_KEYS = ("init_noise", "action_noise", "friction", "mass", "strength", "length")


def check_config(cfg: ViewConfig) -> pathlib.Path:
    """The controller file to play (checked to exist), or UsageError."""
    from mjvar.apps.render import controller_path
    if (cfg.run is None) == (cfg.controller is None):
        raise UsageError("give exactly one of run=DIR (a run directory with best.npz) or controller=FILE "
                         "(or controller=zoo:NAME)")
    if cfg.screenshot is not None:
        if pathlib.Path(cfg.screenshot).suffix.lower() != ".png":
            raise UsageError(f"screenshot={cfg.screenshot} is not allowed: it must end in .png")
        check_writable_file(cfg.screenshot, "screenshot")
    return controller_path(cfg)


def display_problem() -> Optional[str]:
    """Why no viewer window can open here (one phrase), or None."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        return "DISPLAY and WAYLAND_DISPLAY are unset"
    import glfw
    glfw.ERROR_REPORTING = "ignore"
    if not glfw.init():
        return f"GLFW cannot open DISPLAY={os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY')}"
    return None


class Player:
    """The controller in its dm_control environment, one control step at a time; the
    viewer's keys change what it does next (they arrive on the viewer's thread)."""

    def __init__(self, controller, cfg: ViewConfig):
        from mjvar.render.camera import noise_overrides
        self.controller, self.cfg = controller, cfg
        self.env = controller.environment(**noise_overrides(cfg))
        self.seed, self.paused, self.restart, self.sigma_change = cfg.seed, False, False, 0
        self.episode_return, self.step_count, self.ended = 0.0, 0, ""
        self.history = []   # (seed, control steps, how it ended: "fell", "time limit" or "Enter") per past episode
        self.reset(cfg.seed)

    def reset(self, seed: int):
        self.seed = int(seed) % (SEED_HIGH + 1)
        self.env.task.next_episode_seed = self.seed
        self.ts = self.env.reset()
        self.episode_return, self.step_count, self.ended = 0.0, 0, ""

    @property
    def sigma(self) -> float:
        return float(self.env.task.noise.action)

    def set_sigma(self, sigma: float):
        self.env.task.noise = self.env.task.noise.with_keywords(action_noise=round(max(0.0, sigma), 4))

    def on_key(self, keycode: int):
        import glfw
        if keycode == glfw.KEY_SPACE:
            self.paused = not self.paused
        elif keycode in (glfw.KEY_ENTER, glfw.KEY_KP_ENTER):
            self.restart = True
        elif keycode == glfw.KEY_UP:
            self.sigma_change += 1
        elif keycode == glfw.KEY_DOWN:
            self.sigma_change -= 1

    def step(self) -> bool:
        """One control step (after the keys' requests); False when paused or the episode ended."""
        if self.sigma_change:
            change, self.sigma_change = self.sigma_change, 0
            self.set_sigma(self.sigma + change * SIGMA_STEP)
        if self.restart:
            self.restart = False
            self.history.append((self.seed, self.step_count, self.ended or "Enter"))
            self.reset(self.seed + 1)
        if self.paused or self.ts.last():
            return False
        self.ts = self.env.step(self.controller.act(self.ts.observation["observations"]))
        self.step_count += 1
        self.episode_return += float(self.ts.reward)
        if self.ts.last():
            self.ended = "fell" if self.ts.discount == 0 else "time limit"
        return True

    def panel(self, given: str):
        """The on-screen text: (labels, values)."""
        state = "paused" if self.paused else (f"ended ({self.ended}): Enter for the next" if self.ended
                                              else "playing")
        rows = [("controller", given), ("episode seed", str(self.seed)),
                ("step", f"{self.step_count} ({state})"), ("return", f"{self.episode_return:.1f}"),
                ("action noise", f"sigma {self.sigma:.2f}  (Up / Down: +/- {SIGMA_STEP:g})"),
                ("keys", "Space pause, Enter new episode seed")]
        return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)

    def summary(self) -> str:
        """The episodes played, one phrase each, the current one last."""
        past = [f"episode {seed} ({'Enter' if how == 'Enter' else how} at step {n})" for seed, n, how in self.history]
        return ", ".join(past + [f"episode {self.seed} (step {self.step_count} at the end)"])


def _track_camera(handle, model):
    import mujoco
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track")
    if cam >= 0:
        handle.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        handle.cam.fixedcamid = cam


def _show(handle, player: Player, given: str):
    import mujoco
    labels, values = player.panel(given)
    handle.set_texts((mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT, labels, values))
    handle.sync()


def run(cfg: ViewConfig) -> int:
    path = check_config(cfg)
    given = f"run={cfg.run}" if cfg.run is not None else f"controller={cfg.controller}"
    from mjvar.store.checkpoint import check_belongs_to_run, load_controller
    from mjvar.render.camera import fit_view, noise_overrides
    try:   # a file that cannot be played is said first, display or not (it loads no MuJoCo)
        controller = load_controller(path)
        if cfg.run is not None:
            check_belongs_to_run(controller, path, pathlib.Path(cfg.run).expanduser())
        controller.noise.with_keywords(**noise_overrides(cfg))
    except (ValueError, FileNotFoundError) as e:
        raise UsageError(" ".join(str(e).split())) from None
    why = display_problem()
    if why is not None:
        print(NO_DISPLAY.format(why=why, given=given), file=sys.stderr)
        return 1
    # dm_control renders nothing here (the viewer draws with its own GLFW context)
    os.environ["MUJOCO_GL"] = "disable"
    os.environ.pop("PYOPENGL_PLATFORM", None)
    import mujoco.viewer
    from mjvar.tasks.robots import CONTROL_DT
    player = Player(controller, cfg)
    physics = player.env.physics
    fit_view(physics.model.ptr, 640, 480)   # the near clipping plane (render.camera's reason)
    handle = mujoco.viewer.launch_passive(physics.model.ptr, physics.data.ptr, key_callback=player.on_key,
                                          show_left_ui=cfg.ui, show_right_ui=cfg.ui)
    _track_camera(handle, physics.model.ptr)
    steps = cfg.steps if cfg.steps is not None else (SCREENSHOT_STEPS if cfg.screenshot else None)
    try:
        if cfg.screenshot is not None:
            return _screenshot(handle, player, given, steps, pathlib.Path(cfg.screenshot).expanduser())
        print(f"mjvar.view: playing {given} in MuJoCo's viewer (Space pause, Enter new episode seed, "
              f"Up / Down action noise); close the window to stop", flush=True)
        played = _play(handle, player, given, steps, CONTROL_DT)
    finally:
        close(handle)
    print(f"mjvar.view: played {played} control steps: {player.summary()}; action noise sigma {player.sigma:.2f}")
    return 0


MAX_CATCH_UP = 8        # control steps between two frames when drawing falls behind real time
PANEL_EVERY_S = 0.25    # the panel's step and return are redrawn this often (set_texts waits for a frame)


def _play(handle, player: Player, given: str, steps: Optional[int], dt: float) -> int:
    """Play in real time until the window closes (or `steps` control steps): each frame
    takes the control steps due since the clock's anchor (at most MAX_CATCH_UP: a slow
    machine plays slower, never in bursts); pause, a new episode and an ended episode
    move the anchor, so nothing is fast-forwarded afterwards."""
    played, done, anchor = 0, 0, time.perf_counter()
    shown, shown_at = None, 0.0
    while handle.is_running() and (steps is None or played < steps):
        now = time.perf_counter()
        due = int((now - anchor) / dt) - done
        if due > MAX_CATCH_UP:
            anchor, due = now - (done + MAX_CATCH_UP) * dt, MAX_CATCH_UP
        seed = player.seed
        for _ in range(max(0, due)):
            if (steps is not None and played >= steps) or not player.step():
                break
            played, done = played + 1, done + 1
        if player.seed != seed or player.paused or player.ended:
            if player.ended and not player.paused:
                time.sleep(1.0)   # the ended episode stays in view a moment, then the next one
                player.restart = True
            done, anchor = player.step_count, time.perf_counter() - player.step_count * dt
        state = (player.seed, player.sigma, player.paused, player.ended)
        if state != shown or time.perf_counter() - shown_at > PANEL_EVERY_S:
            labels, values = player.panel(given)
            handle.set_texts((None, None, labels, values))
            shown, shown_at = state, time.perf_counter()
        handle.sync()
        time.sleep(max(0.0, anchor + (done + 1) * dt - time.perf_counter()))
    return played


def close(handle, timeout: float = 10.0):
    """Close the viewer and wait for its thread to end: at exit mujoco.viewer's atexit hook
    terminates GLFW, which under a still-drawing viewer thread is an X error and a crash."""
    import threading
    handle.close()
    for t in threading.enumerate():
        if t is not threading.current_thread() and "_launch_internal" in t.name:
            t.join(timeout)


def _screenshot(handle, player: Player, given: str, steps: int, out: pathlib.Path) -> int:
    played = 0
    while played < steps and player.step():
        played += 1
    _show(handle, player, given)
    time.sleep(0.5)   # the viewer's thread draws the synced state
    handle.sync()
    time.sleep(0.5)
    image = grab_window(handle)
    out.parent.mkdir(parents=True, exist_ok=True)
    image.save(out)
    print(f"mjvar.view: wrote {out} ({image.width}x{image.height}: {given}, episode seed {player.seed}, "
          f"{played} control steps, return {player.episode_return:.1f})")
    return 0


def grab_window(handle):
    """What the viewer's window shows, from the X server's screen: the window found by its
    title (MuJoCo's viewer names it "MuJoCo ..."), else the viewport's rectangle at the
    screen's origin (where an X server without a window manager puts it)."""
    from PIL import ImageGrab
    display = os.environ.get("DISPLAY")
    box = _x11_window_box(b"MuJoCo")
    if box is None:
        vp = handle.viewport
        box = (0, 0, vp.width, vp.height)
    return ImageGrab.grab(bbox=box, xdisplay=display).convert("RGB")


def _x11_window_box(title: bytes):
    """(left, top, right, bottom) of the first mapped X window whose name starts with
    `title`, in root coordinates; None when there is none (or no Xlib)."""
    import ctypes
    import ctypes.util
    name = ctypes.util.find_library("X11")
    if name is None:
        return None
    x = ctypes.CDLL(name)
    ulong, uint, i, vp = ctypes.c_ulong, ctypes.c_uint, ctypes.c_int, ctypes.c_void_p
    x.XOpenDisplay.restype, x.XOpenDisplay.argtypes = vp, [ctypes.c_char_p]
    x.XDefaultRootWindow.restype, x.XDefaultRootWindow.argtypes = ulong, [vp]
    x.XQueryTree.argtypes = [vp, ulong, ctypes.POINTER(ulong), ctypes.POINTER(ulong),
                             ctypes.POINTER(ctypes.POINTER(ulong)), ctypes.POINTER(uint)]
    x.XFetchName.argtypes = [vp, ulong, ctypes.POINTER(ctypes.c_char_p)]
    x.XGetGeometry.argtypes = [vp, ulong, ctypes.POINTER(ulong), ctypes.POINTER(i), ctypes.POINTER(i),
                               ctypes.POINTER(uint), ctypes.POINTER(uint), ctypes.POINTER(uint), ctypes.POINTER(uint)]
    x.XTranslateCoordinates.argtypes = [vp, ulong, ulong, i, i, ctypes.POINTER(i), ctypes.POINTER(i),
                                        ctypes.POINTER(ulong)]
    x.XFree.argtypes, x.XCloseDisplay.argtypes = [vp], [vp]
    dpy = x.XOpenDisplay(None)
    if not dpy:
        return None
    try:
        root = x.XDefaultRootWindow(dpy)
        todo = [root]
        while todo:
            w = todo.pop(0)
            text = ctypes.c_char_p()
            if w != root and x.XFetchName(dpy, w, ctypes.byref(text)) and text.value is not None:
                found = text.value.startswith(title)
                x.XFree(ctypes.cast(text, vp))
                if found:
                    r, px, py, width, height, border, depth = ulong(), i(), i(), uint(), uint(), uint(), uint()
                    x.XGetGeometry(dpy, w, *map(ctypes.byref, (r, px, py, width, height, border, depth)))
                    ax, ay, child = i(), i(), ulong()
                    x.XTranslateCoordinates(dpy, w, root, 0, 0, ctypes.byref(ax), ctypes.byref(ay),
                                            ctypes.byref(child))
                    return ax.value, ay.value, ax.value + width.value, ay.value + height.value
            r, parent, kids, n = ulong(), ulong(), ctypes.POINTER(ulong)(), uint()
            if x.XQueryTree(dpy, w, ctypes.byref(r), ctypes.byref(parent), ctypes.byref(kids), ctypes.byref(n)):
                todo.extend(kids[k] for k in range(n.value))
                if kids:
                    x.XFree(ctypes.cast(kids, vp))
        return None
    finally:
        x.XCloseDisplay(dpy)


def view_job(cfg: ViewConfig) -> int:
    return run(cfg)


def main(argv: Optional[Sequence[str]] = None) -> int:
    return hydra_app("mjvar.view", ViewConfig, view_job, argv, about=ABOUT, check=check_config)
