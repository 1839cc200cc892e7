"""Controller files and training checkpoints, written atomically.

A *controller file* (`best.npz`) is self-contained: parameters, the observation
normaliser's statistics (a controller without them is not a controller), the network
shape and the task/reward/noise configuration it was evolved under (with the run's
reward.alive / reward.stall when it set them), plus metadata (fitness, generation, steps). A *checkpoint* (`checkpoint.pt`) is the full training
state needed to resume bit-identically, in a format of mjvar's own that holds nothing
executable and carries a SHA-256 of its content.
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import pathlib
import zipfile
import zlib
from typing import Any, Dict, Optional

import numpy as np

from mjvar.fileio import atomic_write
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig

CONTROLLER_FORMAT = "mjvar-controller-1"
WEIGHT_KEYS = ("reward_alive", "reward_stall")   # in the header (and run.json) when the run set them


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
    reward_alive: Optional[float] = None   # the run's reward.alive (None: the robot's own)
    reward_stall: Optional[float] = None   # the run's reward.stall (None: the robot's own)

    @property
    def reward_weights(self):
        from mjvar.rewards import RewardWeights
        return RewardWeights(alive=self.reward_alive, stall=self.reward_stall)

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

    def environment(self, noise: Optional[NoiseConfig] = None, **overrides):
        """A dm_control environment of this controller's task and variations: `noise=`
        another NoiseConfig, or noise keywords of `mjvar.tasks.load` (`init_noise=0.0`) that
        replace those of the controller's; `seed=`, `flat_observation=` as `load` takes them."""
        from mjvar.tasks import load
        from mjvar.variations import KEYWORDS
        changed = {k: overrides.pop(k) for k in list(overrides) if k in KEYWORDS}
        if noise is None:
            noise = self.noise.with_keywords(**changed)
        elif changed:
            raise TypeError(f"noise= and {', '.join(sorted(changed))} given together; give one of the two")
        kw = dict(reward=self.reward, noise=noise, reward_alive=self.reward_alive, reward_stall=self.reward_stall)
        kw.update(overrides)
        return load(self.task, **kw)


CONTROLLER_DIGEST = b"mjvar-sha256:"   # the zip comment: this, then the SHA-256 (hex) of all before it
_DIGEST_LEN = len(CONTROLLER_DIGEST) + 64


def _with_file_digest(data: bytes) -> bytes:
    """The .npz with a SHA-256 of the whole file but its last bytes in the zip comment
    (the zip's end record, which carries the comment's length, is hashed too)."""
    buf = io.BytesIO(data)
    with zipfile.ZipFile(buf, "a") as z:
        z.comment = CONTROLLER_DIGEST + b"0" * 64
    out = buf.getvalue()[:-64]
    return out + hashlib.sha256(out).hexdigest().encode()


def save_controller(path, controller: Controller) -> None:
    header = dict(format=CONTROLLER_FORMAT, task=controller.task, reward=controller.reward,
                  hidden=controller.hidden, noise=controller.noise.to_dict(),
                  meta=controller.meta)
    # only when set: a run without them writes the header it always wrote
    header.update({k: getattr(controller, k) for k in WEIGHT_KEYS if getattr(controller, k) is not None})
    norm = controller.normalizer.state_dict()
    arrays = {f"normalizer.{k}": np.asarray(v) for k, v in norm.items()}
    buf = io.BytesIO()
    np.savez(buf, header=np.array(json.dumps(header)), params=controller.params, **arrays)
    data = _with_file_digest(buf.getvalue())
    atomic_write(path, lambda f: f.write(data))


def load_controller(path) -> Controller:
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"controller file {path} does not exist")
    data = path.read_bytes()
    tail = data[-_DIGEST_LEN:]
    if len(data) <= _DIGEST_LEN or not tail.startswith(CONTROLLER_DIGEST):
        raise ValueError(f"controller file {path} carries no SHA-256: it is truncated, damaged at its end, or not "
                         "an mjvar .npz controller written by mjvar.train")
    if hashlib.sha256(data[:-64]).hexdigest().encode() != tail[len(CONTROLLER_DIGEST):]:
        raise ValueError(f"controller file {path} is damaged: its SHA-256 does not match its content")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            files = set(z.files)
            missing = {"header", "params"} - files
            if not missing:
                header_text = str(z["header"])
                params = z["params"].copy()
                norm = {k.split(".", 1)[1]: z[k].copy() for k in files if k.startswith("normalizer.")}
    # numpy raises ValueError for a file that is not an .npz; json for a damaged header
    except (zipfile.BadZipFile, EOFError, OSError, KeyError, ValueError, UnicodeDecodeError, RuntimeError,
            NotImplementedError, zlib.error) as e:
        raise ValueError(f"controller file {path} is unreadable, damaged or truncated ({e}); "
                         "expected an mjvar .npz controller written by mjvar.train") from None
    if missing:
        raise ValueError(f"controller file {path} is missing {sorted(missing)}")
    try:
        header = json.loads(header_text)
    except ValueError as e:
        raise ValueError(f"controller file {path} has a header that is not JSON ({e}); expected an mjvar .npz "
                         "controller written by mjvar.train") from None
    try:
        return _controller_of(header, params, norm)
    except (ValueError, TypeError, KeyError, AttributeError) as e:
        # a header with a valid digest is intact, not necessarily mjvar's: held to the rules
        # of what mjvar.train writes, as a checkpoint is
        msg = " ".join(str(e).split())
        raise ValueError(f"controller file {path} {msg}" if msg.startswith(("is ", "has ", "holds "))
                         else f"controller file {path}: {msg}") from None


def _controller_of(header, params: np.ndarray, norm: dict) -> Controller:
    """The Controller of a read controller file's parts, every field checked."""
    if not isinstance(header, dict):
        raise ValueError(f"has a header that is not a JSON object (a {type(header).__name__})")
    if header.get("format") != CONTROLLER_FORMAT:
        raise ValueError(f"has format {header.get('format')!r}, expected {CONTROLLER_FORMAT!r}")
    if not norm:
        raise ValueError("has no normaliser statistics")
    missing = sorted({"task", "reward", "hidden", "noise"} - set(header))
    if missing:
        raise ValueError(f"has a header without {', '.join(missing)}")
    from mjvar.rewards import check_reward_set
    from mjvar.tasks import get_spec
    task, reward, hidden, noise, meta = (header["task"], header["reward"], header["hidden"], header["noise"],
                                         header.get("meta", {}))
    if not isinstance(task, str):
        raise ValueError(f"has task={task!r}, which is not a task name")
    try:
        spec = get_spec(task)
    except ValueError as e:
        raise ValueError(f"has task={task!r}: {e}") from None
    if not isinstance(reward, str):
        raise ValueError(f"has reward={reward!r}, which is not a reward set's name")
    check_reward_set(reward)
    if isinstance(hidden, bool) or not isinstance(hidden, int) or hidden < 1:
        raise ValueError(f"has hidden={hidden!r}; it must be an integer >= 1")
    noise = NoiseConfig.from_dict(noise)
    if not isinstance(meta, dict):
        raise ValueError(f"has meta={meta!r}, which is not a JSON object")
    if params.dtype.kind != "f" or params.ndim != 1:
        raise ValueError(f"has params of shape {params.shape} and dtype {params.dtype}; "
                         "expected a 1-D float array")
    normalizer = Normalizer(spec.obs_size)
    try:
        normalizer.load_state_dict({k: (v.item() if v.ndim == 0 else v) for k, v in norm.items()})
    except (ValueError, TypeError) as e:
        raise ValueError(f"has normaliser statistics that do not fit {task}: {e}") from None
    for name, arr in [("params", params)] + [(f"normaliser.{k}", np.asarray(v)) for k, v in sorted(norm.items())]:
        if arr.dtype.kind in "fc" and not np.all(np.isfinite(arr)):
            raise ValueError(f"holds NaN or inf in {name}: such a controller cannot be run")
    from mjvar.rewards import check_weight
    controller = Controller(task=task, reward=reward, hidden=hidden, params=params, normalizer=normalizer,
                            noise=noise, meta=meta, **{k: check_weight(k, header.get(k)) for k in WEIGHT_KEYS})
    if params.shape != (controller.policy.num_params,):
        raise ValueError(f"params have shape {params.shape}, expected ({controller.policy.num_params},)")
    return controller


CHECKPOINT_MAGIC = b"MJVAR-CHECKPOINT-1\n"
_DIGEST = 32   # SHA-256


class CheckpointError(ValueError):
    """A checkpoint that cannot be trusted: not mjvar's, damaged, or holding non-finite state."""


def _array_of(x):
    """(kind, numpy array) of a numpy array or torch tensor, else None."""
    if isinstance(x, np.ndarray):
        return "numpy", x
    if type(x).__module__.startswith("torch") and hasattr(x, "numpy"):
        return "torch", x.detach().cpu().numpy()
    return None


def _encode(tree, arrays: list):
    """The JSON-able tree of `tree`, arrays (numpy or torch) moved into `arrays`."""
    if isinstance(tree, dict):
        return {str(k): _encode(v, arrays) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_encode(v, arrays) for v in tree]
    found = _array_of(tree)
    if found is None:
        if isinstance(tree, np.generic):
            return tree.item()
        if tree is None or isinstance(tree, (bool, int, float, str)):
            return tree
        raise TypeError(f"checkpoint state holds a {type(tree).__name__}, which the format does not store")
    kind, arr = found
    arr = np.ascontiguousarray(arr)
    arrays.append(arr)
    return {"__array__": len(arrays) - 1, "kind": kind, "dtype": arr.dtype.str, "shape": list(arr.shape)}


def _decode(tree, blobs: list):
    if isinstance(tree, dict):
        if "__array__" in tree:
            arr = np.frombuffer(blobs[tree["__array__"]], dtype=np.dtype(tree["dtype"])).reshape(tree["shape"]).copy()
            if tree["kind"] == "torch":
                import torch
                return torch.from_numpy(arr)
            return arr
        return {k: _decode(v, blobs) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_decode(v, blobs) for v in tree]
    return tree


def check_belongs_to_run(controller: Controller, path, run_dir) -> Controller:
    """A run directory's controller must be the run's: its task, reward, network size and
    noise as the run's run.json says (a foreign best.npz would be evaluated, rendered and
    reported under the wrong run). Without a run.json there is nothing to hold it to."""
    run_json = pathlib.Path(run_dir) / "run.json"
    if not run_json.is_file():
        return controller
    try:
        run = json.loads(run_json.read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{run_json} is not JSON ({' '.join(str(e).split())}); it must be the run's "
                         "configuration as mjvar.train wrote it") from None
    if not isinstance(run, dict):
        raise ValueError(f"{run_json} is not a JSON object (it holds a {type(run).__name__}); it must be the "
                         "run's configuration as mjvar.train wrote it")
    from mjvar.config import upgrade
    try:
        run = upgrade(run)
    except ValueError as e:
        raise ValueError(f"{run_json}: {e}") from None
    # the controller's settings and the run.json keys that hold them (conf/config.yaml's)
    mine = {"task.name": controller.task, "reward.name": controller.reward, "task.hidden": controller.hidden,
            "noise": controller.noise.to_dict(), "reward.alive": controller.reward_alive,
            "reward.stall": controller.reward_stall}

    def said(key):
        node = run
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        return node
    theirs = {k: said(k) for k in mine}
    if mine != theirs:
        diff = {k: (mine[k], theirs[k]) for k in mine if mine[k] != theirs[k]}
        raise ValueError(f"controller file {path} does not belong to its run directory (controller, run.json): "
                         f"{diff}")
    return controller


def save_checkpoint(path, state: Dict[str, Any]) -> None:
    """The training state in mjvar's own format: a magic line, a JSON header (the state's
    tree, with every array's dtype, shape and length), the arrays' raw bytes, and a SHA-256
    of all of it. Nothing in it is executable (no pickle), and any changed byte is found."""
    arrays: list = []
    tree = _encode(state, arrays)
    header = json.dumps({"state": tree, "lengths": [a.nbytes for a in arrays]}).encode()
    body = CHECKPOINT_MAGIC + len(header).to_bytes(8, "little") + header + b"".join(a.tobytes() for a in arrays)
    atomic_write(path, lambda f: f.write(body + hashlib.sha256(body).digest()))


def load_checkpoint(path) -> Optional[Dict[str, Any]]:
    """The state saved by `save_checkpoint`, or None when there is no file. Anything else
    (another format, a truncated or altered file, non-finite numbers) is a CheckpointError
    naming the file."""
    path = pathlib.Path(path)
    if not path.is_file():
        return None
    data = path.read_bytes()
    fix = "start a fresh run in another directory, or resume from an intact copy"
    if not data.startswith(CHECKPOINT_MAGIC):
        raise CheckpointError(f"{path} is not an mjvar checkpoint (older mjvar versions wrote a pickle, "
                              f"which is never loaded); {fix}")
    body, digest = data[:-_DIGEST], data[-_DIGEST:]
    if len(data) < len(CHECKPOINT_MAGIC) + 8 + _DIGEST or hashlib.sha256(body).digest() != digest:
        raise CheckpointError(f"{path} is damaged or truncated (its SHA-256 does not match); {fix}")
    n = len(CHECKPOINT_MAGIC)
    size = int.from_bytes(body[n:n + 8], "little")
    try:
        header = json.loads(body[n + 8:n + 8 + size])
        blobs, at = [], n + 8 + size
        for length in header["lengths"]:
            blobs.append(body[at:at + length])
            at += length
        if at != len(body):
            raise ValueError("array lengths do not add up")
        state = _decode(header["state"], blobs)
    except (ValueError, KeyError, TypeError) as e:   # a checksum-valid file we did not write
        raise CheckpointError(f"{path} has an unreadable layout ({e}); {fix}") from None
    for name, arr in _arrays(state):
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            raise CheckpointError(f"{path} holds NaN or inf in {name}; the run it comes from had broken "
                                  f"down: {fix}")
    return state


def _arrays(tree, prefix=""):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _arrays(v, f"{prefix}{k}.")
    elif _array_of(tree) is not None:
        yield prefix.rstrip("."), _array_of(tree)[1]
