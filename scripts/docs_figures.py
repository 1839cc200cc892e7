"""The site's pictures of the robots: each robot at its reset posture, seen by its `track`
camera, off-screen (MUJOCO_GL=egl, or osmesa).

    python scripts/docs_figures.py [out=docs/images]

Writes `<out>/robot_<name>.png` (320 x 240) for each of the five robots and
`<out>/robots.png`, the five side by side. Rendering only: no training."""
import os
import pathlib
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v3 as iio  # noqa: E402
import numpy as np  # noqa: E402

from mjvar.tasks import ROBOTS, load  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
STEPS = 10   # control steps of zero action after the reset: the robot has touched down


def frame(name: str, width: int = 320, height: int = 240) -> np.ndarray:
    env = load(name, init_noise=0.0, action_noise=0.0, seed=0)
    env.reset()
    zero = np.zeros(env.action_spec().shape)
    for _ in range(STEPS):
        env.step(zero)
    return env.physics.render(height=height, width=width, camera_id="track")


def main(argv):
    kv = dict(a.split("=", 1) for a in argv)
    out = pathlib.Path(kv.get("out", ROOT / "docs" / "images"))
    out.mkdir(parents=True, exist_ok=True)
    frames = []
    for name in ROBOTS:
        f = frame(name)
        iio.imwrite(out / f"robot_{name}.png", f)
        frames.append(f)
    iio.imwrite(out / "robots.png", np.concatenate(frames, axis=1))
    print(f"wrote {len(frames)} robots and robots.png to {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
