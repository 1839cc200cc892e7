"""Controller files and training checkpoints: safetensors files, sealed and written atomically.

A *controller file* (`best.npz`) is self-contained: parameters, the observation
normaliser's statistics (a controller without them is not a controller), the network
shape and the task/reward/noise configuration it was evolved under (with the run's
reward.alive / reward.stall when it set them), plus metadata (fitness, generation, steps).
A *checkpoint* (`checkpoint.pt`) is the full training state needed to resume
bit-identically. The file names are mjvar 0.1's, kept so that every command and script
that names them still works; the content of both is a safetensors file:

* the arrays are its tensors (a checkpoint's named by their place in the state, e.g.
  ``es.center``), read by the safetensors library, which holds nothing executable;
* its metadata holds one entry, ``mjvar``: a JSON object with ``format``
  (:data:`CONTROLLER_FORMAT` / :data:`CHECKPOINT_FORMAT`), ``sha256`` and the rest of the
  header (a controller's task, reward, ...; a checkpoint's state tree, arrays by name);
* ``sha256`` is the SHA-256 of the whole file with those 64 hex digits written as zeros,
  so any changed byte is found (one entry: safetensors writes several metadata entries in
  no fixed order, and the same run must give the same bytes).

mjvar 0.1's files (an ``MJVAR-CHECKPOINT-1`` header / an .npz with the digest in its zip
comment) are refused naming their version; ``python -m mjvar.checkpoint convert PATH...``
rewrites them in this format (:func:`main`).
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import pathlib
import sys
import zipfile
import zlib
from typing import Any, Dict, Optional, Tuple

import numpy as np
import safetensors
import safetensors.numpy

from mjvar.store.fileio import atomic_write, loads_json, read_json
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig

CONTROLLER_FORMAT = "mjvar-controller-2"   # a safetensors file (mjvar 0.1 wrote mjvar-controller-1, an .npz)
CHECKPOINT_FORMAT = "mjvar-checkpoint-2"   # a safetensors file (mjvar 0.1 wrote MJVAR-CHECKPOINT-1)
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
        raw = np.asarray(observation)
        if raw.dtype.kind not in "biuf" or raw.size != policy.obs_size:
            raise ValueError(f"observation of dtype {raw.dtype} and shape {raw.shape} is not allowed: it must be "
                             f"{policy.obs_size} real numbers ({self.task}'s observation)")
        obs = raw.astype(np.float64).reshape(1, -1)
        if not np.all(np.isfinite(obs)):
            bad = np.flatnonzero(~np.isfinite(obs[0])).tolist()
            raise ValueError(f"observation holds NaN or inf (at {bad[:5]}): the controller's action would be NaN; "
                             "it must be finite (a diverged simulation: reset the environment)")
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


# -- the sealed safetensors container of both kinds of file ---------------------------------------
META_KEY = "mjvar"   # the one metadata entry: the header, as JSON
_ZEROS = "0" * 64
# stands for the digest while the file is laid out (64 hex digits no header holds by chance)
_STAND_IN = hashlib.sha256(b"mjvar: the SHA-256 of this file goes here").hexdigest()


def _sealed(tensors: Dict[str, np.ndarray], header: Dict[str, Any]) -> bytes:
    """The safetensors bytes of `tensors` with `header` (a JSON object) as the metadata entry
    ``mjvar``, its ``sha256`` the SHA-256 of these bytes with that value as 64 zeros."""
    data = safetensors.numpy.save(tensors, metadata={META_KEY: json.dumps({**header, "sha256": _STAND_IN})})
    at = data.index(_STAND_IN.encode())
    head, tail = data[:at], data[at + 64:]
    return head + hashlib.sha256(head + _ZEROS.encode() + tail).hexdigest().encode() + tail


def _unsealed(data: bytes, what: str) -> Tuple[Dict[str, Any], Dict[str, np.ndarray]]:
    """(header, tensors) of a file `_sealed` wrote; a ValueError (`what` is ...) otherwise."""
    try:
        tensors = safetensors.numpy.load(data)
        size = int.from_bytes(data[:8], "little")   # the format: 8 bytes of header length, the header
        raw = data[8:8 + size]
        text = loads_json(raw, "its safetensors header").get("__metadata__", {}).get(META_KEY)
    except (safetensors.SafetensorError, ValueError, TypeError, AttributeError, OverflowError) as e:
        raise ValueError(f"{what} is damaged or truncated (not a readable safetensors file: "
                         f"{' '.join(str(e).split())})") from None
    if not isinstance(text, str):
        raise ValueError(f"{what} carries no {META_KEY!r} header: it is not an mjvar file")
    try:
        header = loads_json(text, "its header")
    except ValueError as e:
        raise ValueError(f"{what}: {e}; it must be a JSON object with its SHA-256") from None
    if not isinstance(header, dict):
        raise ValueError(f"{what} has a header that is not a JSON object (a {type(header).__name__}); it must "
                         "be a JSON object with its SHA-256")
    digest = header.pop("sha256", None)
    if not (isinstance(digest, str) and len(digest) == 64 and raw.count(digest.encode()) == 1):
        raise ValueError(f"{what} carries no SHA-256: it is damaged, or not a file mjvar wrote")
    at = 8 + raw.index(digest.encode())
    if hashlib.sha256(data[:at] + _ZEROS.encode() + data[at + 64:]).hexdigest() != digest:
        raise ValueError(f"{what} is damaged or truncated (its SHA-256 does not match its content)")
    return header, tensors


def _convert_hint(path) -> str:
    return f"convert it once with python -m mjvar.checkpoint convert {path}"


def save_controller(path, controller: Controller) -> None:
    header = dict(format=CONTROLLER_FORMAT, task=controller.task, reward=controller.reward,
                  hidden=controller.hidden, noise=controller.noise.to_dict(),
                  meta=controller.meta)
    # only when set: a run without them writes the header it always wrote
    header.update({k: getattr(controller, k) for k in WEIGHT_KEYS if getattr(controller, k) is not None})
    from mjvar.tasks import registry
    robot = registry.definition(controller.task)
    if robot is not None:   # a robot of your own (mjvar.tasks.user): the file says which
        header["robot"] = robot
    norm = controller.normalizer.state_dict()
    tensors = {"params": np.ascontiguousarray(controller.params),
               **{f"normalizer.{k}": np.asarray(v) for k, v in norm.items()}}
    data = _sealed(tensors, header)
    atomic_write(path, lambda f: f.write(data))


def load_controller(path) -> Controller:
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"controller file {path} does not exist")
    data = path.read_bytes()
    if _is_v1_controller(data):
        raise ValueError(f"controller file {path} is an mjvar-controller-1 .npz (mjvar 0.1's format, now "
                         f"{CONTROLLER_FORMAT}); {_convert_hint(path)}")
    try:
        header, tensors = _unsealed(data, f"controller file {path}")
    except ValueError as e:
        raise ValueError(f"{e}; expected an mjvar controller written by mjvar.train") from None
    if "params" not in tensors:
        raise ValueError(f"controller file {path} is missing ['params']")
    norm = {k.split(".", 1)[1]: v for k, v in tensors.items() if k.startswith("normalizer.")}
    return _held_to_the_rules(path, header, tensors["params"], norm)


def _held_to_the_rules(path, header, params, norm) -> Controller:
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
        if header.get("robot") is not None:   # a robot of your own, its definition along
            from mjvar.tasks import user
            user.register(task, header["robot"])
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


class CheckpointError(ValueError):
    """A checkpoint that cannot be trusted: not mjvar's, damaged, or holding non-finite state."""


def _array_of(x):
    """(kind, numpy array) of a numpy array or torch tensor, else None."""
    if isinstance(x, np.ndarray):
        return "numpy", x
    if type(x).__module__.startswith("torch") and hasattr(x, "numpy"):
        return "torch", x.detach().cpu().numpy()
    return None


def _encode(tree, arrays: dict, name: str = ""):
    """The JSON-able tree of `tree`, arrays (numpy or torch) moved into `arrays` under the
    name of their place in it (``es.center``, ``a.0``)."""
    if isinstance(tree, dict):
        return {str(k): _encode(v, arrays, f"{name}{k}.") for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_encode(v, arrays, f"{name}{i}.") for i, v in enumerate(tree)]
    found = _array_of(tree)
    if found is None:
        if isinstance(tree, np.generic):
            return tree.item()
        if tree is None or isinstance(tree, (bool, int, float, str)):
            return tree
        raise TypeError(f"checkpoint state holds a {type(tree).__name__}, which the format does not store")
    kind, arr = found
    name = name.rstrip(".")
    if name in arrays:
        raise TypeError(f"checkpoint state names two arrays {name!r}")
    arrays[name] = np.ascontiguousarray(arr)
    return {"__array__": name, "kind": kind}


def _decode(tree, tensors: dict):
    if isinstance(tree, dict):
        if "__array__" in tree:
            arr = tensors[tree["__array__"]]
            if tree["kind"] == "torch":
                import torch
                return torch.from_numpy(arr)
            return arr
        return {k: _decode(v, tensors) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_decode(v, tensors) for v in tree]
    return tree


def check_belongs_to_run(controller: Controller, path, run_dir) -> Controller:
    """A run directory's controller must be the run's: its task, reward, network size and
    noise as the run's run.json says (a foreign best.npz would be evaluated, rendered and
    reported under the wrong run). Without a run.json there is nothing to hold it to."""
    run_json = pathlib.Path(run_dir) / "run.json"
    if not run_json.is_file():
        return controller
    try:
        run = read_json(run_json)
    except ValueError as e:
        raise ValueError(f"{e}; it must be the run's configuration as mjvar.train wrote it") from None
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
    try:   # a block written before a key existed holds its default: compare the noise it means
        theirs["noise"] = NoiseConfig.from_dict(theirs["noise"]).to_dict()
    except (ValueError, TypeError):
        pass   # not a noise block: differs as it is
    if mine != theirs:
        diff = {k: (mine[k], theirs[k]) for k in mine if mine[k] != theirs[k]}
        raise ValueError(f"controller file {path} does not belong to its run directory (controller, run.json): "
                         f"{diff}")
    return controller


def save_checkpoint(path, state: Dict[str, Any]) -> None:
    """The training state as a sealed safetensors file: its arrays (numpy or torch) the
    tensors, the rest of its tree (ints, floats, strings, None, lists, dicts) JSON in the
    header. Nothing in it is executable (no pickle), and any changed byte is found."""
    arrays: Dict[str, np.ndarray] = {}
    tree = _encode(state, arrays)
    data = _sealed(arrays, {"format": CHECKPOINT_FORMAT, "state": tree})
    atomic_write(path, lambda f: f.write(data))


def load_checkpoint(path) -> Optional[Dict[str, Any]]:
    """The state saved by `save_checkpoint`, or None when there is no file. Anything else
    (another format, a truncated or altered file, non-finite numbers) is a CheckpointError
    naming the file."""
    path = pathlib.Path(path)
    fix = "start a fresh run in another directory, or resume from an intact copy"
    if not path.is_file():
        if os.path.lexists(path):   # a folder, a dangling link: not "no checkpoint", or a fresh run would
            # train its whole budget and then fail to write it, over the directory's other files
            raise CheckpointError(f"{path} is {'a folder' if path.is_dir() else 'not a regular file'}, not a "
                                  f"checkpoint; {fix}")
        return None
    data = path.read_bytes()
    if data.startswith(_V1_MAGIC):
        raise CheckpointError(f"{path} is an MJVAR-CHECKPOINT-1 checkpoint (mjvar 0.1's format, now "
                              f"{CHECKPOINT_FORMAT}); {_convert_hint(path)}, then resume")
    if len(data) < 9 or data[8:9] != b"{":   # a safetensors file: 8 bytes of header length, then "{"
        raise CheckpointError(f"{path} is not an mjvar checkpoint (older mjvar versions wrote a pickle, "
                              f"which is never loaded); {fix}")
    try:
        header, tensors = _unsealed(data, str(path))
        if header.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"{path} has format {header.get('format')!r}, expected {CHECKPOINT_FORMAT!r}")
        state = _decode(header["state"], tensors)
    except (KeyError, TypeError) as e:   # a checksum-valid file we did not write
        raise CheckpointError(f"{path} has an unreadable layout ({e!r}); {fix}") from None
    except ValueError as e:
        raise CheckpointError(f"{e}; {fix}") from None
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


# -- mjvar 0.1's formats: recognised, refused by the loaders, rewritten by `convert` ---------------
_V1_MAGIC = b"MJVAR-CHECKPOINT-1\n"        # then 8 bytes of header length, a JSON header, the raw
                                           # arrays, and a SHA-256 of all of it
_V1_CONTROLLER_DIGEST = b"mjvar-sha256:"   # an .npz whose zip comment is this and the SHA-256 (hex)
                                           # of the whole file before those 64 digits


def _is_v1_controller(data: bytes) -> bool:
    return data.startswith(b"PK") and data[-64 - len(_V1_CONTROLLER_DIGEST):].startswith(_V1_CONTROLLER_DIGEST)


def _read_v1_checkpoint(path, data: bytes) -> Dict[str, Any]:
    body, digest = data[:-32], data[-32:]
    if len(data) < len(_V1_MAGIC) + 8 + 32 or hashlib.sha256(body).digest() != digest:
        raise ValueError(f"{path} is damaged or truncated (its SHA-256 does not match)")
    n = len(_V1_MAGIC)
    size = int.from_bytes(body[n:n + 8], "little")
    header = loads_json(body[n + 8:n + 8 + size], f"{path}: its header")
    blobs, at = [], n + 8 + size
    for length in header["lengths"]:
        blobs.append(body[at:at + length])
        at += length
    if at != len(body):
        raise ValueError(f"{path}: array lengths do not add up")

    def decode(tree):
        if isinstance(tree, dict):
            if "__array__" in tree:
                arr = np.frombuffer(blobs[tree["__array__"]], dtype=np.dtype(tree["dtype"]))
                arr = arr.reshape(tree["shape"]).copy()
                if tree["kind"] == "torch":
                    import torch
                    return torch.from_numpy(arr)
                return arr
            return {k: decode(v) for k, v in tree.items()}
        return [decode(v) for v in tree] if isinstance(tree, list) else tree
    return decode(header["state"])


def _read_v1_controller(path, data: bytes) -> Controller:
    if hashlib.sha256(data[:-64]).hexdigest().encode() != data[-64:]:
        raise ValueError(f"controller file {path} is damaged: its SHA-256 does not match its content")
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        header = loads_json(str(z["header"]), f"controller file {path}: its header")
        params = z["params"].copy()
        norm = {k.split(".", 1)[1]: z[k].copy() for k in z.files if k.startswith("normalizer.")}
    if not isinstance(header, dict) or header.get("format") != "mjvar-controller-1":
        raise ValueError(f"controller file {path} has a header that is not mjvar-controller-1's")
    return _held_to_the_rules(path, {**header, "format": CONTROLLER_FORMAT}, params, norm)


CONVERTED = ("checkpoint.pt", "best.npz")   # the names `convert` looks for in a directory


def _read_v1(path):
    """("checkpoint", state) or ("controller", Controller) of an mjvar 0.1 file, checked as
    0.1 checked it; None for a file already in this version's format; a ValueError else."""
    path = pathlib.Path(path)
    data = path.read_bytes()
    try:
        if data.startswith(_V1_MAGIC):
            return "checkpoint", _read_v1_checkpoint(path, data)
        if _is_v1_controller(data):
            return "controller", _read_v1_controller(path, data)
    except (KeyError, TypeError, EOFError, OSError, zipfile.BadZipFile, zlib.error, UnicodeDecodeError) as e:
        raise ValueError(f"{path} is an mjvar 0.1 file with an unreadable layout ({e!r})") from None
    try:
        header, _ = _unsealed(data, str(path))
    except ValueError as e:
        if "nests deeper" in str(e):   # an mjvar container whose header is not one mjvar writes
            raise
        header = {}
    if header.get("format") in (CHECKPOINT_FORMAT, CONTROLLER_FORMAT):
        return None
    raise ValueError(f"{path} is neither an mjvar checkpoint nor an mjvar controller file")


def convert(path) -> Optional[str]:
    """Rewrite one mjvar 0.1 file (a checkpoint or a controller file) in place in this
    version's format, its content as it was. Returns what it did ("mjvar-checkpoint-1 ->
    mjvar-checkpoint-2"), or None for a file already in this format; a ValueError else."""
    return _write_converted(path, _read_v1(path))


def _write_converted(path, read) -> Optional[str]:
    if read is None:
        return None
    kind, content = read
    if kind == "checkpoint":
        save_checkpoint(path, content)
        load_checkpoint(path)   # what was written reads back, non-finite numbers refused
        return f"mjvar-checkpoint-1 -> {CHECKPOINT_FORMAT}"
    save_controller(path, content)
    return f"mjvar-controller-1 -> {CONTROLLER_FORMAT}"


USAGE = ("usage: python -m mjvar.checkpoint convert PATH... (files, or directories searched for "
         f"{' and '.join(CONVERTED)}): rewrites mjvar 0.1's checkpoints and controller files in place")


def main(argv=None) -> int:
    """`python -m mjvar.checkpoint convert PATH...`: mjvar 0.1's files rewritten in place.
    Bad input (no PATH, a missing path, a file that is not mjvar's) is one line, exit 2,
    before any file is rewritten."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] in (["-h"], ["--help"]):
        print(USAGE)
        return 0
    if argv[:1] != ["convert"] or len(argv) < 2:
        print(f"mjvar.checkpoint: error: {USAGE}", file=sys.stderr)
        return 2
    files = []
    for arg in argv[1:]:
        p = pathlib.Path(arg)
        if p.is_dir():
            files += sorted(f for name in CONVERTED for f in p.rglob(name) if f.is_file())
        elif p.is_file():
            files.append(p)
        else:
            print(f"mjvar.checkpoint: error: {p} does not exist; give checkpoint or controller files, or "
                  "directories holding them", file=sys.stderr)
            return 2
    try:
        read = [_read_v1(f) for f in files]   # all read first: nothing is rewritten when one is bad
        for f, r in zip(files, read):
            done = _write_converted(f, r)
            print(f"{f}: {done}" if done else f"{f}: already in this version's format, left as it is")
    except (ValueError, OSError) as e:
        print(f"mjvar.checkpoint: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    return 0


# -- a checkpoint's whole state, held to the run it continues ---------------------------------------
TORCH_RNG_BYTES = 5056   # torch's CPU generator state (mt19937): tests/test_hostile_round4.py holds it to torch
_STATE_KEYS = ("config", "es", "normalizer", "rng", "generation", "steps", "iv_steps", "diverged", "best_posteval",
               "wall_s")
_ES_KEYS = ("num_params", "config", "center", "adam_m", "adam_v", "adam_t", "generation", "rng_state",
            "pending_eps", "last_grad")
_NORMALIZER_KEYS = ("count", "sum", "sumsq", "std_floor", "clip")
INT64_MAX = 2 ** 63 - 1


def check_state(path, state, cfg) -> None:
    """CheckpointError (one line, naming the file and the part) unless the checkpoint's
    `state` is one the trainer of `cfg` (the run's TrainConfig) writes: every key there,
    none else; the counters integers in [0, 2^63) (best_posteval a number, wall_s a
    finite one); the ES state of this network and population (centre, Adam moments,
    gradient: float vectors of the network's size; pending noise none or [pop/2, size];
    its config the run's; its generation the run's; its generator state torch's); the
    normaliser of the robot's observation; the episode-seed generator a PCG64 state.
    Checked before any of it is used or any file is rewritten: torch-free (the preflight
    runs it), the trainer runs it again."""
    fix = "the checkpoint was altered: start a fresh run in another directory, or resume from an intact copy"

    def bad(part, why):
        return CheckpointError(f"{path} has {part} {why}; {fix}")

    def integer(part, v, lo=0, hi=INT64_MAX):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise bad(f"{part}={v!r}", f"where it must be an integer in [{lo}, {hi}]")
        return v

    def number(part, v, finite=True):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (finite and not np.isfinite(v)) \
                or (not finite and np.isnan(v)):
            raise bad(f"{part}={v!r}", "where it must be a " + ("finite " if finite else "") + "number")
        return float(v)

    def vector(part, v, shape, kinds="f"):
        found = _array_of(v)
        if found is None:
            raise bad(f"{part}={str(v)[:40]!r}", f"where it must be an array of shape {shape}")
        arr = found[1]
        if arr.shape != shape or arr.dtype.kind not in kinds:
            raise bad(part, f"of shape {arr.shape} and dtype {arr.dtype}, where it must be of shape {shape} "
                            f"({'float' if kinds == 'f' else 'bytes'})")

    def keys(part, d, names, optional=()):
        if not isinstance(d, dict):
            raise bad(part or "a state", f"that is a {type(d).__name__}, not the trainer's mapping")
        missing = [k for k in names if k not in d]
        extra = sorted(set(d) - set(names) - set(optional))
        if missing:
            raise bad(f"no {part + '.' if part else ''}{missing[0]}", "(the trainer always writes it)")
        if extra:
            raise bad(f"{part + '.' if part else ''}{extra[0]}", "(a key the trainer never writes)")

    iv_target = cfg.noise.schedule == "iv_target"
    keys("", state, _STATE_KEYS + (("noise_amplitude",) if iv_target else ()))
    generation = integer("generation", state["generation"])
    for k in ("steps", "iv_steps", "diverged"):
        integer(k, state[k])
    best = number("best_posteval", state["best_posteval"], finite=False)
    if best == np.inf or (best == -np.inf and generation > 0):
        raise bad(f"best_posteval={best!r}", "where a run with generations must have a finite one")
    if number("wall_s", state["wall_s"]) < 0:
        raise bad(f"wall_s={state['wall_s']!r}", "where it must be >= 0")
    if iv_target:
        a = number("noise_amplitude", state["noise_amplitude"])
        if not cfg.noise.amplitude_min <= a <= cfg.noise.amplitude_max:
            raise bad(f"noise_amplitude={a!r}", f"outside [{cfg.noise.amplitude_min}, {cfg.noise.amplitude_max}]")
    n, pop = cfg.num_params, cfg.es.pop_size
    es = state["es"]
    keys("es", es, _ES_KEYS)
    if es["num_params"] != n or isinstance(es["num_params"], bool):
        raise bad(f"es.num_params={es['num_params']!r}", f"where the run's network has {n} parameters")
    import dataclasses as dc
    strategy = dc.asdict(cfg.es.strategy)
    if es["config"] != strategy:
        raise bad(f"es.config={es['config']!r}", f"where the run's strategy is {strategy}")
    for k in ("center", "adam_m", "adam_v"):
        vector(f"es.{k}", es[k], (n,))
    if es["last_grad"] is not None:
        vector("es.last_grad", es["last_grad"], (n,))
    if es["pending_eps"] is not None:
        vector("es.pending_eps", es["pending_eps"], (pop // 2, n))
    integer("es.adam_t", es["adam_t"])
    if integer("es.generation", es["generation"]) != generation:
        raise bad(f"es.generation={es['generation']}", f"where the run is at generation {generation}")
    vector("es.rng_state", es["rng_state"], (TORCH_RNG_BYTES,), kinds="u")
    norm = state["normalizer"]
    keys("normalizer", norm, _NORMALIZER_KEYS)
    obs = cfg.task.spec.obs_size
    for k in ("sum", "sumsq"):
        vector(f"normalizer.{k}", norm[k], (obs,))
    if number("normalizer.count", norm["count"]) < 0:
        raise bad(f"normalizer.count={norm['count']!r}", "where it must be >= 0")
    for k in ("std_floor", "clip"):
        if number(f"normalizer.{k}", norm[k]) <= 0:
            raise bad(f"normalizer.{k}={norm[k]!r}", "where it must be > 0")
    rng = state["rng"]
    keys("rng", rng, ("bit_generator", "state", "has_uint32", "uinteger"))
    if rng["bit_generator"] != "PCG64":
        raise bad(f"rng.bit_generator={rng['bit_generator']!r}", "where the run's episode seeds come from PCG64")
    keys("rng.state", rng["state"], ("state", "inc"))
    for k in ("state", "inc"):
        integer(f"rng.state.{k}", rng["state"][k], hi=2 ** 128 - 1)
    integer("rng.has_uint32", rng["has_uint32"], hi=1)
    integer("rng.uinteger", rng["uinteger"], hi=2 ** 32 - 1)
    try:
        np.random.PCG64().state = rng
    except (ValueError, TypeError) as e:
        raise bad("an rng state", f"numpy does not take ({' '.join(str(e).split())})") from None
