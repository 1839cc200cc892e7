"""`python -m mjvar.render`: a video of a controller, one episode rendered off-screen from
the robot's "track" camera (the rendering itself: mjvar.render.camera; the files: mjvar.render.video).

    python -m mjvar.render run=runs/hop     # -> runs/hop/videos/hopper_seed0.mp4
    python -m mjvar.render controller=best.npz gif=true width=320 height=240 every=2 seed=7
    python -m mjvar.render -m run=runs/a,runs/b seed=0,1    # one video per run and seed

mjvar.apps.cli's command line: ``--help`` lists the keys (:class:`RenderConfig`), ``--cfg
job`` prints the config, ``-m`` runs one job per value of a swept key. Exactly one of
``run`` (a run directory holding ``best.npz``) or ``controller`` (a controller file).
Frames are taken at the reset state and after every ``every``-th control step, so an
episode of length L gives ``L // every + 1`` frames; the default ``fps`` plays them in real
time (one control step is 0.0165 s of simulated time, 60.6 frames/s with every=1).
``tensorboard=true`` adds the clip to ``<run>/tb`` as an animated GIF image summary under
the tag ``videos/best_seed<seed>``, at global step ``meta["steps"]`` of the controller.

The OpenGL backend is chosen before anything imports mujoco or dm_control (see
mjvar.render.camera): this module and what it imports at module level import neither, the
command line is checked without them, and :func:`run` picks the backend first.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
import sys
from typing import Dict, Optional, Sequence

import numpy as np

from mjvar.settings import UsageError, key, part_of
from mjvar.apps.cli import about_of, check_overrides, check_writable_dir, check_writable_file, hydra_app
from mjvar.render.camera import RenderBackendError, RenderSettings, import_gl, noise_overrides, record_episode
from mjvar.render.video import GifEncoder, Mp4Writer, VideoWriteError, add_video_to_tensorboard, check_fps
from mjvar.zoo import controller_file, output_place

TB_TAG = "videos/best_seed{seed}"


@dataclasses.dataclass
class RenderTarget:
    """What to render and the files made: the keys of the command line before RenderSettings'."""
    run: Optional[str] = key(None, "run directory; renders its best.npz")
    controller: Optional[str] = key(None, "controller file (.npz) to render instead of run=, or zoo:NAME "
                                          "(a pretrained controller, mjvar.zoo)")
    out: Optional[str] = key(None, "MP4 path (null: <run>/videos/<task>_seed<seed>.mp4, "
                                   "or <controller dir>/<stem>_<task>_seed<seed>.mp4; zoo:NAME: ./zoo_NAME_...)")
    gif: bool = key(False, "also write an animated GIF beside the MP4")
    tensorboard: bool = key(False, "also add the clip to <run>/tb, or tb/ beside controller=")
    fps: Optional[float] = key(None, "playback frames/s (null: real time, 1/(0.0165*every))")


@dataclasses.dataclass
class RenderConfig(RenderSettings, RenderTarget):
    """The command line (`python -m mjvar.render --help`): RenderTarget's keys, then the
    episode's (mjvar.render.camera.RenderSettings)."""


ABOUT = about_of("mjvar.render", __doc__)


def check_config(cfg: RenderConfig) -> RenderConfig:
    """`cfg`, or UsageError for what no episode could render."""
    if (cfg.run is None) == (cfg.controller is None):
        raise UsageError("give exactly one of run=DIR (a run directory with best.npz) "
                         "or controller=FILE")
    if cfg.out is not None and pathlib.Path(cfg.out).suffix.lower() != ".mp4":
        raise UsageError(f"out={cfg.out} is not allowed: it must end in .mp4 "
                         "(gif=true writes the .gif beside it)")
    if cfg.fps is not None:
        check_fps(cfg.fps)
    return cfg   # the episode's keys were checked when cfg was made (RenderSettings)


def parse_args(argv: Sequence[str]) -> RenderConfig:
    """`key=value` arguments (the command line's, without -m) into a checked RenderConfig;
    UsageError on anything not allowed."""
    return check_config(check_overrides(argv, RenderConfig, multirun=False).jobs[0])


def _path(value: Optional[str]) -> Optional[pathlib.Path]:
    return None if value is None else pathlib.Path(value).expanduser()


def controller_path(cfg: RenderConfig) -> pathlib.Path:
    """The controller file to render, checked to exist (before any GL or model work)."""
    run_dir = _path(cfg.run)
    controller = None if cfg.controller is None else controller_file(cfg.controller)
    if run_dir is not None:
        if not run_dir.is_dir():
            raise UsageError(f"run directory {run_dir} does not exist")
        path = run_dir / "best.npz"
        if not path.is_file():
            raise UsageError(f"run directory {run_dir} has no best.npz (no controller saved yet?)")
        return path
    if not controller.is_file():
        raise UsageError(f"controller file {controller} does not exist")
    return controller


def default_out(cfg: RenderConfig, task: str) -> pathlib.Path:
    if cfg.out is not None:
        return _path(cfg.out)
    if cfg.run is not None:
        return _path(cfg.run) / "videos" / f"{task}_seed{cfg.seed}.mp4"
    folder, stem = output_place(cfg.controller)   # zoo:NAME: ./zoo_NAME_...
    return folder / f"{stem}_{task}_seed{cfg.seed}.mp4"


def _global_step(meta: dict) -> int:
    for name in ("steps", "generation"):
        v = meta.get(name)
        if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
            return int(v)
    return 0


def run(cfg: RenderConfig) -> Dict:
    path = controller_path(cfg)
    import_gl()  # chooses the backend before mjvar.tasks pulls in dm_control
    from mjvar.store.checkpoint import check_belongs_to_run, load_controller
    try:
        controller = load_controller(path)
        if cfg.run is not None:
            check_belongs_to_run(controller, path, _path(cfg.run))
        # the variation levels against the controller's noise (a body amplitude's bound
        # depends on its body_dist): refused here, before any frame
        controller.noise.with_keywords(**noise_overrides(cfg))
    except (ValueError, FileNotFoundError) as e:
        raise UsageError(str(e)) from None
    out = default_out(cfg, controller.task)
    out.parent.mkdir(parents=True, exist_ok=True)
    gif = GifEncoder() if cfg.gif or cfg.tensorboard else None
    from mjvar.tasks import get_spec
    fps = cfg.fps if cfg.fps is not None else 1.0 / (get_spec(controller.task).control_dt * cfg.every)
    # written beside `out` and renamed at the end, so a failed render leaves no half video
    partial = out.with_name(out.stem + ".partial.mp4")
    mp4 = Mp4Writer(partial, fps)
    try:
        def on_frame(frame):
            mp4.append(frame)
            if gif is not None:
                gif.append(frame)
        info = record_episode(controller, on_frame, **dataclasses.asdict(part_of(cfg, RenderSettings)))
        mp4.close()
        os.replace(partial, out)
    except BaseException:
        mp4.close(check=False)
        partial.unlink(missing_ok=True)
        raise
    info.update(path=str(out), fps=fps)
    rate = (info["frames"] - 1) / max(info["render_seconds"] - info["first_frame_seconds"], 1e-9)
    print(f"mjvar.render: wrote {out} ({info['frames']} frames, {cfg.width}x{cfg.height}, "
          f"{fps:.2f} fps; backend {info['backend']} rendered {rate:.1f} frames/s after the first)")
    gif_data = gif.to_bytes(fps) if gif is not None else None
    if cfg.gif:
        gif_path = out.with_suffix(".gif")
        gif_path.write_bytes(gif_data)
        info["gif"] = str(gif_path)
        print(f"mjvar.render: wrote {gif_path}")
    if cfg.tensorboard:
        tb_dir = (_path(cfg.run) if cfg.run is not None else output_place(cfg.controller)[0]) / "tb"
        tag, step = TB_TAG.format(seed=cfg.seed), _global_step(controller.meta)
        add_video_to_tensorboard(tb_dir, tag, gif_data, cfg.width, cfg.height, step)
        info["tensorboard"] = str(tb_dir)
        print(f"mjvar.render: added {tag} to {tb_dir} (step {step})")
    print(f"mjvar.render: episode return {info['episode_return']:.3f}, length {info['length']} "
          f"steps ({info['ended']}), {controller.task}, seed {info['episode_seed']}")
    return info


def render_job(cfg: RenderConfig) -> int:
    try:
        run(check_config(cfg))
    except (RenderBackendError, VideoWriteError) as e:
        print(f"mjvar.render: error: {e}", file=sys.stderr)
        return 1
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    # nothing above has imported mujoco: run() chooses the OpenGL backend first
    return hydra_app("mjvar.render", RenderConfig, render_job, argv, about=ABOUT, check=check_job)


def check_job(cfg: RenderConfig) -> pathlib.Path:
    """Every job's check before any job starts: its settings, its controller file, and
    that its video can be written where it goes (before any frame is rendered)."""
    path = controller_path(check_config(cfg))
    if cfg.run is not None and cfg.tensorboard:   # the clip goes into <run>/tb: never through a link out of it
        from mjvar.store.fileio import RunDirError, check_run_dir
        try:
            check_run_dir(_path(cfg.run))
        except RunDirError as e:
            raise UsageError(str(e)) from None
    if cfg.out is not None:
        check_writable_file(cfg.out, "out")
    else:   # the default name needs the controller's task; its folder does not
        given = f"run={cfg.run}" if cfg.run is not None else f"controller={cfg.controller}"
        check_writable_dir(default_out(cfg, "task").parent, f"{given} (the video's default folder)")
    return path
