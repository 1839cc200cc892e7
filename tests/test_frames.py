"""The pixels every renderer of mjvar makes, pinned: `mjvar.render.camera.render_episode`
(what `mjvar.render` encodes), the training's clips (`mjvar.render.clips`, a GIF in TensorBoard)
and `mjvar.gym`'s rgb_array frames, for a fixed controller and episode seed.

The digests were taken before the camera, GL and episode-loop code was gathered into one
place (issue 18); a refactoring that moves a pixel fails here. They hold for the software
renderer these tests run on (MUJOCO_GL=egl on Mesa's llvmpipe, or OSMesa): another GL
driver (a GPU's) draws other pixels, so the test is skipped where an NVIDIA driver is.
"""
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

_SCRIPT = r"""
import hashlib, json, sys, tempfile
import numpy as np
from mjvar.render import camera as rendering
from mjvar.store.checkpoint import Controller, save_controller
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig

def digest(a):
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]

c = Controller(task="halfcheetah", reward="rl", hidden=8,
               params=MLPPolicy(26, 6, 8).init_params(np.random.default_rng(0)),
               normalizer=Normalizer(26), noise=NoiseConfig(action=1.0), meta={"steps": 7})
out = {}
frames, info = rendering.render_episode(c, width=96, height=64, seed=3, steps=12, every=3)
out["render"] = [digest(f) for f in frames]
out["render_return"] = repr(info["episode_return"])
frames, _ = rendering.render_episode(c, width=64, height=48, seed=5, steps=2, shadows=True)
out["render_shadows"] = digest(frames)

import gymnasium, mjvar.gym
env = gymnasium.make("mjvar/Hopper-v0", render_mode="rgb_array", width=64, height=48)
env.reset(options={"episode_seed": 2})
out["gym"] = [digest(env.render())]
env.step(np.full(3, 0.5))
out["gym"].append(digest(env.render()))
env.close()

from mjvar.render import clips
tmp = tempfile.mkdtemp()
save_controller(tmp + "/best.npz", c)
cl = clips._Clips(dict(tb_dir=tmp + "/tb", task="halfcheetah", reward="rl",
                       noise=dict(init=0.1, init_dist="uniform", action=0.3, schedule="fixed",
                                  action_max=None),
                       width=48, height=32, every=100, weights={}))
frames_, length, _ = cl.clip(dict(controller=tmp + "/best.npz", step=3, progress=0.0))
cl.close()
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
acc = EventAccumulator(tmp + "/tb", size_guidance={"images": 0})
acc.Reload()
[img] = acc.Images(clips.TAG)
out["clip"] = [frames_, length, hashlib.sha256(img.encoded_image_string).hexdigest()[:16]]
print("RESULT " + json.dumps(out))
"""

# taken from commit f375f64 (before issue 18), MUJOCO_GL=egl on Mesa llvmpipe
PINNED = {
    "render": ["e5fdc855968d5f83", "4c5f72d03d0b61b8", "a683437e8095c09d", "942a4ecf0434c939",
               "253c493d929bbdc6"],
    "render_return": "-4.185027115013088",
    "render_shadows": "cc8ed3dcd459994f",
    "gym": ["bd2248153b552ff7", "573bdbe771c5e88f"],
    "clip": [11, 1000, "28fae4feeb2a7704"],
}


@pytest.mark.skipif(os.path.exists("/dev/nvidiactl") or shutil.which("nvidia-smi") is not None,
                    reason="a GPU's EGL draws other pixels than Mesa's software renderer")

def test_frames_of_every_renderer_are_the_pinned_pixels():
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=str(ROOT))
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    [line] = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    got = json.loads(line[len("RESULT "):])
    assert got == PINNED, json.dumps(got)
