"""Controller files and training checkpoints, written atomically.

A *controller file* (`best.npz`) is self-contained: parameters, the observation
normaliser's statistics (a controller without them is not a controller), the network
shape and the task/reward/noise configuration it was evolved under, plus metadata
(fitness, generation, steps). A *checkpoint* (`checkpoint.pt`) is the full training
state needed to resume bit-identically.
"""
from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import tempfile
import zipfile
from typing import Any, Dict, Optional

import numpy as np

from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig

CONTROLLER_FORMAT = "mjvar-controller-1"


def atomic_write(path, write_fn) -> None:
    """Write through a temporary file in the same directory, then rename over `path`,
    so a crash mid-write never leaves a truncated file behind."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write_fn(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@dataclasses.dataclass
class Controller:
    """An evolved controller with everything needed to run it."""

    task: str
    reward: str
    hidden: int
    params: np.ndarray
    normalizer: Normalizer
    noise: NoiseConfig
    meta: Dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def policy(self) -> MLPPolicy:
        from mjvar.tasks import get_spec
        spec = get_spec(self.task)
        return MLPPolicy(spec.obs_size, spec.act_size, self.hidden)

    def act(self, observation: np.ndarray) -> np.ndarray:
        """Action for one raw observation (as `mjvar.tasks` environments return it)."""
        policy = self.policy
        obs = np.asarray(observation, dtype=np.float64).reshape(1, -1)
        return policy.act(policy.unflatten(self.params), self.normalizer(obs))[0]

    def environment(self, **overrides):
        """A dm_control environment of this controller's task and variations."""
        from mjvar.tasks import load
        kw = dict(reward=self.reward, init_noise=self.noise.init, init_dist=self.noise.init_dist,
                  action_noise=self.noise.action, schedule=self.noise.schedule,
                  action_max=self.noise.action_max)
        kw.update(overrides)
        return load(self.task, **kw)


def save_controller(path, controller: Controller) -> None:
    header = dict(format=CONTROLLER_FORMAT, task=controller.task, reward=controller.reward,
                  hidden=controller.hidden, noise=dataclasses.asdict(controller.noise),
                  meta=controller.meta)
    norm = controller.normalizer.state_dict()
    arrays = {f"normalizer.{k}": np.asarray(v) for k, v in norm.items()}

    def write(f):
        np.savez(f, header=np.array(json.dumps(header)), params=controller.params, **arrays)
    atomic_write(path, write)


def load_controller(path) -> Controller:
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"controller file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            missing = {"header", "params"} - files
            if not missing:
                header = json.loads(str(z["header"]))
                params = z["params"].copy()
                norm = {k.split(".", 1)[1]: z[k].copy() for k in files if k.startswith("normalizer.")}
    # numpy raises ValueError for a file that is not an .npz; json for a damaged header
    except (zipfile.BadZipFile, EOFError, OSError, KeyError, ValueError) as e:
        raise ValueError(f"controller file {path} is unreadable or truncated ({e}); "
                         "expected an mjvar .npz controller written by mjvar.train") from e
    if missing:
        raise ValueError(f"controller file {path} is missing {sorted(missing)}")
    if header.get("format") != CONTROLLER_FORMAT:
        raise ValueError(f"controller file {path} has format {header.get('format')!r}, "
                         f"expected {CONTROLLER_FORMAT!r}")
    if not norm:
        raise ValueError(f"controller file {path} has no normaliser statistics")
    from mjvar.tasks import get_spec
    spec = get_spec(header["task"])
    normalizer = Normalizer(spec.obs_size)
    normalizer.load_state_dict({k: (v.item() if v.ndim == 0 else v) for k, v in norm.items()})
    controller = Controller(task=header["task"], reward=header["reward"], hidden=int(header["hidden"]),
                            params=params, normalizer=normalizer, noise=NoiseConfig(**header["noise"]),
                            meta=header.get("meta", {}))
    if params.shape != (controller.policy.num_params,):
        raise ValueError(f"controller file {path}: params have shape {params.shape}, "
                         f"expected ({controller.policy.num_params},)")
    return controller


def save_checkpoint(path, state: Dict[str, Any]) -> None:
    import torch
    atomic_write(path, lambda f: torch.save(state, f))


def load_checkpoint(path) -> Optional[Dict[str, Any]]:
    import torch
    path = pathlib.Path(path)
    if not path.is_file():
        return None
    return torch.load(path, weights_only=False)
