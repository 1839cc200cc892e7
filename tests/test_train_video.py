"""log.video_every: clips of best.npz in the training's TensorBoard, rendered beside it."""
import io
import os
import pathlib
import subprocess
import sys

import pytest
from hydra import compose, initialize_config_dir

from mjvar.render import clips as video
from mjvar.config import from_hydra
from mjvar.apps.train import Trainer, train

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
BASE = ("es.pop_size=6", "task.hidden=8", "es.max_steps=3000", "log.console=false",
        "parallel.workers=1")
NOT_REPRODUCIBLE = {"wall_s", "steps_per_s"}


def make_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return from_hydra(compose("config", overrides=list(BASE) + list(overrides)))


def rows(run):
    import json
    return [{k: v for k, v in json.loads(line).items() if k not in NOT_REPRODUCIBLE}
            for line in (run / "progress.jsonl").read_text().splitlines()]


def clips(run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(run / "tb"), size_guidance={"images": 0})
    acc.Reload()
    return acc.Images(video.TAG) if video.TAG in acc.Tags()["images"] else []


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("video")
    off, on = tmp / "off", tmp / "on"
    train(make_cfg(), off)
    train(make_cfg("log.video_every=3"), on)
    return off, on


def test_clips_do_not_change_the_training(runs):
    off, on = runs
    assert rows(off) == rows(on)
    assert (off / "best.npz").read_bytes() == (on / "best.npz").read_bytes()
    assert clips(off) == []


def test_a_clip_every_n_generations_and_at_the_end_against_the_step_axis(runs):
    _, on = runs
    log = rows(on)
    n = len(log)
    assert n > 3 and n % 3, "the fixture should end between two clips"
    want = [r["steps"] for r in log if r["generation"] % 3 == 0] + [log[-1]["steps"]]
    got = clips(on)
    assert [c.step for c in got] == want


def test_a_clip_is_an_animated_gif_of_the_best_controllers_episode(runs):
    from PIL import Image
    from mjvar.store.checkpoint import load_controller
    _, on = runs
    last = clips(on)[-1]
    assert (last.width, last.height) == (video.WIDTH, video.HEIGHT)
    gif = Image.open(io.BytesIO(last.encoded_image_string))
    assert gif.format == "GIF" and gif.size == (video.WIDTH, video.HEIGHT)
    # the episode of seed 0 that the clip shows, replayed in the dm_control task
    controller = load_controller(on / "best.npz")
    env = controller.environment()
    env.task.next_episode_seed = video.EPISODE_SEED
    ts, length = env.reset(), 0
    while not ts.last():
        ts = env.step(controller.act(ts.observation["observations"]))
        length += 1
    frames = length // video.EVERY + 1
    # Pillow merges identical consecutive frames; a falling robot has none
    assert gif.n_frames == frames


def test_video_every_needs_tensorboard():
    with pytest.raises(ValueError, match="log.video_every=5 is not allowed with log.tensorboard=false"):
        make_cfg("log.video_every=5", "log.tensorboard=false")


def test_a_worker_that_dies_mid_run_is_reported_once_and_the_training_goes_on(tmp_path, capsys):
    cfg = make_cfg("log.video_every=1")
    trainer = Trainer(cfg, tmp_path / "run")
    try:
        trainer.run(stop_after=1)
        trainer.video._proc.kill()
        out = trainer.run(stop_after=2)
    finally:
        trainer.close()
    assert out["generation"] == 3
    err = capsys.readouterr().err
    assert err.count("no more clips in this run") == 1, err


def test_cli_without_a_working_renderer_fails_before_any_compute(tmp_path):
    env = dict(os.environ, MUJOCO_GL="glfw", PYTHONPATH=str(REPO))   # glfw, and no display
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    run = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "mjvar.train", *BASE, "log.video_every=10",
                           f"hydra.run.dir={run}"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "configuration error: log.video_every=10 needs off-screen rendering" in proc.stderr
    assert "MUJOCO_GL=glfw" in proc.stderr and "log.video_every=0" in proc.stderr
    assert "Traceback" not in proc.stderr
    left = sorted(p.name for p in run.rglob("*")) if run.exists() else []
    assert not set(left) & {"progress.jsonl", "checkpoint.pt", "best.npz", "run.json", "tb"}, left


def test_without_egl_the_clips_fall_back_to_osmesa_and_say_so(tmp_path, monkeypatch):
    from mjvar.variations import NoiseConfig
    monkeypatch.setenv("MUJOCO_GL", "egl")
    # libglvnd finds no EGL driver: EGL cannot start
    monkeypatch.setenv("__EGL_VENDOR_LIBRARY_FILENAMES", str(tmp_path / "none.json"))
    said = []
    rec = video.VideoRecorder(tmp_path / "tb", "hopper", "ea", NoiseConfig(), warn=said.append).start()
    rec.close()
    if rec.backend == "egl":
        pytest.skip("this EGL does not go through libglvnd: it cannot be switched off here")
    assert rec.backend == "osmesa"
    assert len(said) == 1 and "MUJOCO_GL=egl:" in said[0] and "using MUJOCO_GL=osmesa" in said[0], said
