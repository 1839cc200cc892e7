"""mjvar.render: videos of one episode, off-screen.

The CLI runs in subprocesses: the OpenGL backend is fixed per process when dm_control is
first imported, so each run gets a clean choice (MUJOCO_GL=egl, as on CI with Mesa EGL).
Frames are tiny (96x64) because llvmpipe renders on the CPU.
"""
import ctypes.util
import os
import re
import subprocess
import sys

import imageio.v2 as imageio
import numpy as np
import pytest

from mjvar.apps import render
from mjvar.render import video
from mjvar.store.checkpoint import Controller, save_controller
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig

# HalfCheetah under R-RL never ends early, so a random controller's episode runs the full 40 steps;
# strong action noise makes it flail, so consecutive frames differ for certain.
TASK, OBS, ACT = "halfcheetah", 26, 6
W, H, STEPS, EVERY, SEED = 96, 64, 40, 2, 3
FRAMES = STEPS // EVERY + 1
META_STEPS = 1234
CONTROL_DT = 0.0165


def make_controller():
    policy = MLPPolicy(OBS, ACT, 8)
    return Controller(task=TASK, reward="rl", hidden=8,
                      params=policy.init_params(np.random.default_rng(0)),
                      normalizer=Normalizer(OBS), noise=NoiseConfig(action=1.0),
                      meta={"steps": META_STEPS})


def cli(*args, env=None, timeout=180):
    env = dict(os.environ, MUJOCO_GL="egl", **(env or {}))
    env.pop("PYOPENGL_PLATFORM", None)
    return subprocess.run([sys.executable, "-m", "mjvar.render", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout)


def read_mp4(path):
    reader = imageio.get_reader(path, format="FFMPEG")
    try:
        # iterate: the reader's len() is inf, so list(reader) would try to allocate it
        return np.stack([frame for frame in reader]), reader.get_meta_data()
    finally:
        reader.close()


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    save_controller(run / "best.npz", make_controller())
    proc = cli(f"run={run}", f"width={W}", f"height={H}", f"steps={STEPS}", f"every={EVERY}",
               f"seed={SEED}", "gif=true", "tensorboard=true")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return run, proc


# ---- the CLI -----------------------------------------------------------------------------

def test_cli_writes_an_mp4_with_one_frame_per_kept_step_at_real_time(rendered):
    run, proc = rendered
    path = run / "videos" / f"{TASK}_seed{SEED}.mp4"
    frames, meta = read_mp4(path)
    assert frames.shape == (FRAMES, H, W, 3)
    assert meta["fps"] == pytest.approx(1 / (CONTROL_DT * EVERY), rel=1e-2)
    assert f"wrote {path} ({FRAMES} frames" in proc.stdout
    assert re.search(rf"episode return -?\d+\.\d+, length {STEPS} steps", proc.stdout), proc.stdout


def test_frames_show_a_scene_that_moves(rendered):
    frames, _ = read_mp4(rendered[0] / "videos" / f"{TASK}_seed{SEED}.mp4")
    frames = frames.astype(np.float64)
    assert frames.std(axis=(1, 2, 3)).min() > 10, "a frame is (nearly) blank"
    change = np.abs(np.diff(frames, axis=0)).mean(axis=(1, 2, 3))
    assert change.min() > 0.3, f"consecutive frames barely differ: {change.round(2)}"


def test_gif_option_writes_an_animated_gif_beside_the_mp4(rendered):
    run, proc = rendered
    path = run / "videos" / f"{TASK}_seed{SEED}.gif"
    assert f"wrote {path}" in proc.stdout
    frames = imageio.mimread(path)
    # Pillow merges identical consecutive frames, so at most one per kept step
    assert 2 <= len(frames) <= FRAMES
    assert frames[0].shape[:2] == (H, W)


def test_tensorboard_option_adds_the_clip_at_the_controllers_step(rendered):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(rendered[0] / "tb"))
    acc.Reload()
    tag = render.TB_TAG.format(seed=SEED)
    assert tag in acc.Tags()["images"]
    [image] = acc.Images(tag)
    assert (image.step, image.width, image.height) == (META_STEPS, W, H)
    assert image.encoded_image_string[:6] in (b"GIF87a", b"GIF89a")


def test_egl_failure_is_reported_and_falls_back_to_osmesa(tmp_path):
    path = tmp_path / "ctl.npz"
    save_controller(path, make_controller())
    # an EGL device index that cannot exist makes dm_control's EGL start-up fail
    proc = cli(f"controller={path}", f"width={W}", f"height={H}", "steps=4",
               env={"MUJOCO_EGL_DEVICE_ID": "99"})
    assert "EGL failed (" in proc.stderr and "OSMesa" in proc.stderr, proc.stderr
    if ctypes.util.find_library("OSMesa"):
        assert proc.returncode == 0, proc.stderr
        assert "backend osmesa" in proc.stdout
        assert (tmp_path / f"ctl_{TASK}_seed0.mp4").is_file()
    else:  # no libOSMesa here: the failure must still be one clear line
        assert proc.returncode == 1
        assert "cannot start OpenGL backend 'osmesa'" in proc.stderr


# ---- bad input ---------------------------------------------------------------------------

def _truncated(tmp_path):
    good = tmp_path / "good.npz"
    save_controller(good, make_controller())
    bad = tmp_path / "bad.npz"
    bad.write_bytes(good.read_bytes()[:200])
    return [f"controller={bad}"], [str(bad), "truncated"]


BAD_INPUTS = {
    "run_dir_without_best": lambda d: ([f"run={d}"], [str(d), "no best.npz"]),
    "missing_run_dir": lambda d: ([f"run={d / 'nope'}"], [str(d / "nope"), "does not exist"]),
    "missing_controller": lambda d: ([f"controller={d / 'x.npz'}"], [str(d / "x.npz"), "does not exist"]),
    "truncated_controller": _truncated,
    "unknown_key": lambda d: ([f"run={d}", "colour=red"], ["unknown key 'colour'", "allowed keys"]),
    "not_key_value": lambda d: ([f"run={d}", "fast"], ["'fast' is not key=value"]),
    "odd_width": lambda d: ([f"run={d}", "width=95"], ["width=95", "even"]),
    "bad_number": lambda d: ([f"run={d}", "steps=many"], ["steps='many'"]),
    "run_and_controller": lambda d: ([f"run={d}", f"controller={d}/a.npz"], ["exactly one"]),
}


@pytest.mark.parametrize("case", BAD_INPUTS)
def test_bad_input_exits_2_with_one_clear_line(case, tmp_path):
    args, expected = BAD_INPUTS[case](tmp_path)
    proc = cli(*args)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mjvar.render: error: "), proc.stderr
    for text in expected:
        assert text in lines[0]


# ---- the library -------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_write_video_round_trips_frame_count_and_size(tmp_path, suffix):
    t = np.arange(6)[:, None, None, None]
    frames = np.broadcast_to((t * 40 + np.arange(W)[None, None, :, None]) % 256,
                             (6, H, W, 3)).astype(np.uint8)
    path = video.write_video(frames, tmp_path / f"v{suffix}", fps=10)
    back = read_mp4(path)[0] if suffix == ".mp4" else np.stack(imageio.mimread(path))[..., :3]
    assert back.shape == frames.shape
    assert np.abs(back.astype(float) - frames).mean() < 8  # lossy codecs, same picture


def test_parse_args_gives_typed_values_and_rejects_bad_ones():
    cfg = render.parse_args(["run=r", "gif=yes", "fps=24", "init_noise=0.03", "every=3",
                             "shadows=true"])
    assert (cfg.gif, cfg.fps, cfg.init_noise, cfg.every, cfg.shadows, cfg.width) == \
        (True, 24.0, 0.03, 3, True, 640)
    for bad in (["run=r", "steps=0"], ["run=r", "steps=1001"], ["run=r", "every=0"],
                ["run=r", "fps=-1"], ["run=r", "action_noise=-0.1"], ["run=r", "out=v.avi"],
                ["run=r", "seed=-1"], []):
        with pytest.raises(render.UsageError):
            render.parse_args(bad)


def test_a_video_cut_short_on_disk_is_an_error_not_a_silent_stub(tmp_path):
    frames = np.random.default_rng(0).integers(0, 255, (12, 32, 48, 3), dtype=np.uint8)
    path = video.write_video(frames, tmp_path / "ok.mp4", fps=30)
    video.check_mp4(path, 12)                       # the whole video is there
    data = path.read_bytes()
    (tmp_path / "stub.mp4").write_bytes(data[:len(data) // 3])   # what a full disk leaves
    with pytest.raises(video.VideoWriteError, match="is the disk full"):
        video.check_mp4(tmp_path / "stub.mp4", 12)
    with pytest.raises(video.VideoWriteError, match="holds 12 of the 13 rendered frames"):
        video.check_mp4(path, 13)
