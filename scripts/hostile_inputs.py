"""Hostile inputs against every entry point, the Python API and the Gymnasium adapter:
types, ranges, unknown keys, unicode, paths, forged and damaged files, and issue 21's 14
cases, and issue 31's (round 4: a config that would call a function, writes out of a run
directory, forged checkpoints with valid digests, the tracebacks and late refusals). Run by
scripts/fault_counts.py (`python scripts/fault_counts.py hostile`), which
trains the real run `ref` they start from.

A command-line case holds when the tool exits with status 2, its stderr is one line and
no traceback, it ran no compute (CPU time of the child under CPU_LIMIT s: interpreter
start, imports and validation), and nothing changed: the existing run directory the case
points at is byte-identical afterwards, and nothing appeared in the folder it ran in. A
Python case holds when it raises ValueError or TypeError with a one-line message (or,
for the deep copy, when the copy steps exactly as the original)."""
from __future__ import annotations

import copy
import io
import json
import os
import pathlib
import shutil
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
CPU_LIMIT = 12.0
WALL_LIMIT = 300.0   # s: a case still running then is killed (it computes instead of refusing)
TINY = ["es.pop_size=4", "task.hidden=4", "es.max_steps=2000", "log.console=false", "parallel.workers=1"]


def snapshot(folder: pathlib.Path) -> dict:
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


def _forge(path, header, params, norm):
    """A controller file of these parts in this mjvar's container, sealed with a valid SHA-256
    when the header is a JSON object (one that is not has no place for it: written as it is)."""
    import safetensors.numpy
    from mjvar.store.checkpoint import META_KEY, _sealed
    tensors = {"params": np.ascontiguousarray(params), **{f"normalizer.{k}": np.asarray(v) for k, v in norm.items()}}
    if isinstance(header, dict):
        path.write_bytes(_sealed(tensors, header))
    else:
        path.write_bytes(safetensors.numpy.save(tensors, metadata={META_KEY: header}))


def forgeries(ref: pathlib.Path, where: pathlib.Path) -> dict:
    """name -> a controller file with a valid digest and a content mjvar.train never writes."""
    from mjvar.store.checkpoint import _unsealed
    header, tensors = _unsealed((ref / "best.npz").read_bytes(), str(ref / "best.npz"))
    params = tensors["params"].copy()
    norm = {k.split(".", 1)[1]: v.copy() for k, v in tensors.items() if k.startswith("normalizer.")}

    def h(**kw):
        d = dict(header)
        d.update(kw)
        return d
    noise_extra = dict(header["noise"], evil=1)
    cases = {
        "nan_params": (header, np.full_like(params, np.nan), norm),
        "inf_params": (header, np.where(np.arange(params.size) == 0, np.inf, params), norm),
        "nan_normaliser": (header, params, dict(norm, sum=np.full_like(norm["sum"], np.nan))),
        "header_list": ("[1, 2]", params, norm),
        "header_string": ('"x"', params, norm),
        "header_not_json": ("{nope", params, norm),
        "noise_extra_key": (h(noise=noise_extra), params, norm),
        "noise_list": (h(noise=[1]), params, norm),
        "noise_negative": (h(noise=dict(header["noise"], init=-1.0)), params, norm),
        "task_unknown": (h(task="nope"), params, norm),
        "task_unicode": (h(task="höpper☃"), params, norm),
        "task_number": (h(task=3), params, norm),
        "reward_unknown": (h(reward="best"), params, norm),
        "hidden_string": (h(hidden="8"), params, norm),
        "hidden_negative": (h(hidden=-4), params, norm),
        "hidden_bool": (h(hidden=True), params, norm),
        "meta_list": (h(meta=[1]), params, norm),
        "format_other": (h(format="other-9"), params, norm),
        "params_2d": (header, params.reshape(1, -1), norm),
        "params_short": (header, params[:-1], norm),
        "params_int": (header, params.astype(np.int64), norm),
        "normaliser_short": (header, params, {k: (v[:2] if np.ndim(v) else v) for k, v in norm.items()}),
        "normaliser_missing": (header, params, {k: v for k, v in norm.items() if k != "sumsq"}),
    }
    out = {}
    where.mkdir(parents=True, exist_ok=True)
    for name, (hd, p, n) in cases.items():
        out[name] = where / f"{name}.npz"
        _forge(out[name], hd, p, n)
    (where / "text.txt").write_text("not a controller\n")
    out["text_file"] = where / "text.txt"
    data = (ref / "best.npz").read_bytes()
    (where / "truncated.npz").write_bytes(data[:len(data) // 2])
    out["truncated"] = where / "truncated.npz"
    return out


class Cases:
    """The command-line cases: (name, module, args, run directory to watch or None),
    built over copies of `ref` in `work`."""

    def __init__(self, ref: pathlib.Path, work: pathlib.Path):
        self.ref, self.work, self.n = ref, work, 0
        self.forged = forgeries(ref, work / "forged")
        self.items = []

    def copy(self, change=None) -> pathlib.Path:
        self.n += 1
        run = self.work / f"run{self.n}"
        shutil.copytree(self.ref, run)
        if change:
            change(run)
        return run

    def add(self, name, module, args, watch=None, env=None):
        """`{never}` in an argument: a directory (or file) of this case's own that must not
        appear; `env`: environment variables the case sets."""
        never = self.work / f"never{len(self.items)}"
        self.items.append((name, module, [str(a).replace("{never}", str(never)) for a in args], watch, never,
                           env or {}))


def _run_json(run, text=None, **changes):
    """run.json with `changes` (dotted keys: {"es.seed": 9}), or replaced by `text`."""
    if text is None:
        d = json.loads((run / "run.json").read_text())
        for key, value in changes.items():
            *path, last = key.split(".")
            node = d
            for part in path:
                node = node[part]
            node[last] = value
        text = json.dumps(d)
    (run / "run.json").write_text(text)


def _flip(run, name="checkpoint.pt", at=100):
    data = bytearray((run / name).read_bytes())
    data[at] ^= 1
    (run / name).write_bytes(bytes(data))


def _tiny_but(override: str) -> list:
    """TINY without the key `override` sets (a later override of a key wins in Hydra)."""
    key = override.lstrip("+~").split("=", 1)[0]
    return [a for a in TINY if a.split("=", 1)[0] != key]


def cli_cases(ref: pathlib.Path, work: pathlib.Path) -> Cases:
    c = Cases(ref, work)
    F = c.forged
    T = "mjvar.train"
    # -- train: types, ranges, keys, unicode ------------------------------------------------------
    for o in ["es.sigma=-1", "es.sigma=0", "es.sigma=abc", "es.sigma=nan", "es.sigma=inf", "es.sigma=[1,2]",
              "es.sigma={a:1}", "es.lr=0", "es.lr=1e400", "es.weight_decay=-1", "es.pop_size=5", "es.pop_size=0",
              "es.pop_size=2.5", "es.pop_size=true", "es.pop_size=10000000", "es.episodes=0", "es.postevals=0",
              "es.max_steps=-5", "es.seed=-1", "es.seed=x", "es.posteval_seeds=sometimes", "task.name=foo",
              "task.name=☃", "task.hidden=0", "task.hidden=1.5", "reward.name=foo", "noise.init=-0.1",
              "noise.init=100", "noise.init=nan", "noise.action=-1", "noise.action=inf", "noise.schedule=foo",
              "noise.schedule=inc_episode", "noise.init_dist=cauchy", "noise.action_max=-1", "iv.enabled=no",
              "log.console=maybe", "log.tensorboard=2", "log.checkpoint_every=0", "log.video_every=-1",
              "log.video_every=2.5", "parallel.workers=-1", "parallel.backend=slurm", "parallel.ray_tasks=-1",
              "parallel.address=3", "task=foo", "reward=foo", "noise=foo", "+experiment=foo", "scale=small",
              "foo=1", "+foo=1", "++foo=1", "+es.bogus=1", "+es.sigmaa=0.1", "es.bogus=1", "+es.sigma=0.1",
              "~es.sigma", "es=3", "noise.schedule=fïxéd☃", "noise.schedule='fïxéd☃'", "es.sigma=[1,2",
              "task=hopper,foo", "es.sigma=0.02,-1", "résumé=1", "noise.init=0,1", "es.seed=range(3)"]:
        c.add(f"train {o}", T, [o, "hydra.run.dir={never}", *_tiny_but(o)])
    for sweep in ["es.sigma=0.02,-1", "es.sigma=0.02,abc", "es.pop_size=4,5", "task=hopper,foo",
                  "noise.init=0.1,100", "es.seed=0,1 hydra.sweep.subdir=same", "iv.enabled=true,no",
                  "es.sigma=interval(0,1)"]:
        c.add(f"train -m {sweep}", T, ["-m", *sweep.split(), "hydra.sweep.dir={never}", *_tiny_but(sweep)])
    # -- train: paths ---------------------------------------------------------------------------
    (work / "a_file").write_text("x")
    for d in ["/proc/x/y", "/proc", f"{work / 'a_file'}/run", "/sys/mjvar"]:
        c.add(f"train hydra.run.dir={d}", T, [f"hydra.run.dir={d}", *TINY])
    c.add("train -m hydra.sweep.dir=/proc/x", T, ["-m", "hydra.sweep.dir=/proc/x", "es.seed=0,1", *TINY])
    # -- train: an existing run is never damaged by a refused start ---------------------------------
    for o in ["es.sigma=0.5", "es.seed=7", "task=ant", "noise.init=0.05"]:
        run = c.copy()
        c.add(f"train into an existing run with {o}", T, [o, f"hydra.run.dir={run}", *ARGS_OF_REF], watch=run)
    run = c.copy(lambda r: _flip(r))
    c.add("train into a run with a damaged checkpoint", T, [f"hydra.run.dir={run}", *ARGS_OF_REF], watch=run)
    run = c.copy(lambda r: (r / "checkpoint.pt").write_bytes(b"\x80\x04K\x01."))
    c.add("train into a run with a pickle as checkpoint", T, [f"hydra.run.dir={run}", *ARGS_OF_REF], watch=run)
    # -- resume -----------------------------------------------------------------------------------
    for name, change in [("task nope in run.json", lambda r: _run_json(r, **{"task.name": "nope"})),
                         ("seed 9 in run.json", lambda r: _run_json(r, **{"es.seed": 9})),
                         ("run.json not JSON", lambda r: _run_json(r, "{nope")),
                         ("run.json a list", lambda r: _run_json(r, "[1]")),
                         ("run.json in latin-1", lambda r: (r / "run.json").write_bytes(b"\xff\xfe{")),
                         ("a damaged checkpoint", _flip),
                         ("no checkpoint", lambda r: (r / "checkpoint.pt").unlink())]:
        run = c.copy(change)
        c.add(f"train resume= {name}", T, [f"resume={run}"], watch=run)
    c.add("train resume= a missing directory", T, [f"resume={work / 'nope'}"])
    c.add("train resume= a file", T, [f"resume={work / 'a_file'}"])
    # -- evaluate ---------------------------------------------------------------------------------
    E = "mjvar.evaluate"
    c.add("evaluate nothing", E, [])
    c.add("evaluate a missing run", E, [f"run={work / 'nope'}"])
    c.add("evaluate a sweep without runs", E, [f"sweep={work / 'forged'}"])
    for o in ["episodes=0", "episodes=x", "seed=-1", "workers=-2", "init_noise=-1", "action_noise=nan",
              "tensorboard=maybe", "colour=red", "+colour=red", "épisodes=3", "run=[a,b"]:
        c.add(f"evaluate {o}", E, [f"run={ref}", o])
    for name in ["nan_params", "header_list", "noise_extra_key", "task_unknown", "params_short", "truncated",
                 "text_file"]:
        run = c.copy(lambda r, n=name: shutil.copy(F[n], r / "best.npz"))
        c.add(f"evaluate a run whose best.npz is {name}", E, [f"run={run}", "workers=1"], watch=run)
    for name, change in [("run.json not JSON", lambda r: _run_json(r, "{broken")),
                         ("run.json a list", lambda r: _run_json(r, "[]")),
                         ("run.json of another task", lambda r: _run_json(r, **{"task.name": "ant"})),
                         ("no best.npz", lambda r: (r / "best.npz").unlink())]:
        run = c.copy(change)
        c.add(f"evaluate a run with {name}", E, [f"run={run}", "workers=1"], watch=run)
    # -- render -----------------------------------------------------------------------------------
    R = "mjvar.render"
    for o in ["width=95", "width=0", "height=x", "every=0", "steps=0", "steps=5000", "seed=-1", "fps=0",
              "fps=nan", "init_noise=-1", "gif=maybe", "colour=red", "out=/proc/x.mp4", "out=/proc/x/y/v.mp4",
              "out=video.avi", f"out={work}", f"out={work / 'a_file'}/v.mp4", "wïdth=3"]:
        c.add(f"render {o}", R, [f"controller={ref / 'best.npz'}", o])
    c.add("render run= and controller=", R, [f"run={ref}", f"controller={ref / 'best.npz'}"])
    c.add("render neither", R, [])
    c.add("render a missing run", R, [f"run={work / 'nope'}"])
    for name in ["nan_params", "header_list", "noise_extra_key", "task_unicode", "hidden_string", "text_file",
                 "truncated", "normaliser_short"]:
        c.add(f"render controller={name}", R, [f"controller={F[name]}", "width=32", "height=32", "steps=2"])
    # -- bench ------------------------------------------------------------------------------------
    B = "mjvar.bench"
    for o in ["task=foo", "task=☃", "reward=foo", "workers=-1", "min_steps=-1", "seed=x", "curves=maybe",
              "colour=red", "out=/proc/x.json", f"out={work}", f"out={work / 'a_file'}/b.json",
              f"controller={work / 'nope.npz'}", f"controller={F['text_file']}", f"controller={F['header_list']}",
              f"controller={F['noise_extra_key']}", f"controller={F['nan_params']}", f"controller={F['truncated']}"]:
        c.add(f"bench {o}", B, ["task=hopper", o] if not o.startswith("task=") else [o])
    c.add("bench task=ant controller=<a hopper controller>", B, ["task=ant", f"controller={ref / 'best.npz'}"])
    # -- report, fidelity -----------------------------------------------------------------------------
    P = "mjvar.report"
    c.add("report nothing", P, [])
    for o in [f"sweep={work / 'nope'}", f"sweep={work / 'forged'}", "spread=wide", "smooth=0", "smooth=x",
              "colour=red", "seed=-1"]:
        c.add(f"report {o}", P, [o] if o.startswith("sweep=") else [f"sweep={ref}", o], watch=ref)
    c.add("report out=/proc/x", P, [f"sweep={ref}", "out=/proc/x"], watch=ref)
    round4_cases(c, ref, work)
    D = "mjvar.fidelity"
    for o in ["task=foo", "seeds=0", "seeds=11", "seeds=x", "colour=red", "out=/proc/x.json"]:
        c.add(f"fidelity {o}", D, [o])
    return c


def _forged_checkpoint(run, change):
    """checkpoint.pt of `run` rewritten with `change(state)` and a valid SHA-256."""
    from mjvar.store.checkpoint import load_checkpoint, save_checkpoint
    state = load_checkpoint(run / "checkpoint.pt")
    change(state)
    save_checkpoint(run / "checkpoint.pt", state)


def _at(path, value):
    def change(state):
        *head, last = path.split(".")
        node = state
        for part in head:
            node = node[part]
        node[last] = value(node[last]) if callable(value) else value
    return change


# issue 31: forged checkpoints with valid digests, each refused before anything is rewritten
FORGED_CHECKPOINTS = {
    "es.center short": _at("es.center", lambda v: v[:-1]), "es.center 2-D": _at("es.center", lambda v: v.reshape(1, -1)),
    "rng_state short": _at("es.rng_state", lambda v: v[:-1]),
    "normalizer.sum short": _at("normalizer.sum", lambda v: v[:-1]), "generation=-5": _at("generation", -5),
    "steps=many": _at("steps", "many"), "steps=1e300": _at("steps", 1e300), "best_posteval=x": _at("best_posteval", "x"),
    "bit_generator=MT19937": _at("rng.bit_generator", "MT19937"), "rng state a string": _at("rng.state", "abc"),
    "no es": lambda s: s.pop("es"), "num_params=5": _at("es.num_params", 5),
    "an ES population of 7": _at("es.config.pop_size", 7), "pending_eps=[1,2,3]": _at("es.pending_eps", [1, 2, 3]),
}


def _unfinished(run):
    """The run made unfinished (a budget of 10^7 steps in its checkpoint and run.json), so a
    resume would rewrite its run log: what must not happen when the log is bad."""
    _forged_checkpoint(run, _at("config.es.max_steps", 10 ** 7))
    _run_json(run, **{"es.max_steps": 10 ** 7})


def _replace_line(run, name, i, text):
    lines = (run / name).read_text().splitlines()
    lines[i] = text
    (run / name).write_text("\n".join(lines) + "\n")


def round4_cases(c: "Cases", ref: pathlib.Path, work: pathlib.Path) -> None:
    """Issue 31's cases: a config that would call a function, a write out of the run
    directory, an existing run's data, and the tracebacks and late refusals."""
    import safetensors.numpy
    from mjvar.store.checkpoint import META_KEY
    T = "mjvar.train"
    # -- no config calls a function ({never}: the file builtins.open would create)
    c.add("train +hydra.callbacks.x._target_=builtins.open", T, [
        "+hydra.callbacks.x._target_=builtins.open", "+hydra.callbacks.x._args_=[{never},w]",
        f"hydra.run.dir={work / 'r4-never-run'}", *TINY])
    for o in ["hydra/job_logging=disabled", "hydra/hydra_logging=none", "hydra.job_logging.root.level=DEBUG",
              "+hydra.job_logging.handlers.x.class=builtins.open", "hydra.callbacks.mjvar_sweep._target_=builtins.print",
              "hydra.searchpath=[file:///tmp]", "hydra.output_subdir={never}", "hydra.output_subdir=../../x",
              "task@hydra.callbacks.x=hopper", "es.sigma=${now:%S}", "task.hidden=${oc.env:HOME}"]:
        c.add(f"train {o}", T, [o, "hydra.run.dir={never}", *TINY])
    for o in ["hydra.sweeper._target_=os.getcwd", "hydra.launcher._target_=os.getcwd", "hydra/sweeper=basic",
              "hydra.launcher.n_jobs=2", "hydra/launcher=joblib hydra.launcher.x={_target_:os.getcwd}"]:
        c.add(f"train -m {o}", T, ["-m", *o.split(), "es.seed=0,1", "hydra.sweep.dir={never}", *TINY])
    c.add("train --config-name nope", T, ["--config-name", "nope", *TINY])
    c.add("train --config-path /tmp", T, ["--config-path", "/tmp", *TINY])
    dirs = {"callback in a task file": {"task/evil.yaml": (
                "# @package _global_\ntask:\n  name: hopper\n  hidden: 4\n  pop_size: 4\n  max_steps: 2000\n"
                "  small_steps: 2000\nhydra:\n  callbacks:\n    x:\n      _target_: builtins.open\n"
                f"      _args_: [{work / 'r4-pwned'}, w]\n")},
            "hydra/job_logging folder": {"hydra/job_logging/evil.yaml": "version: 1\n"},
            "a primary config": {"config.yaml": "a: 1\n"},
            "_target_ in a task file": {"task/evil.yaml": "name: hopper\n_target_: builtins.open\n"},
            "a Hydra group in defaults": {"task/evil.yaml": "defaults:\n  - override /hydra/job_logging: disabled\n"}}
    for name, files in dirs.items():
        d = work / "r4-config-dirs" / name.replace(" ", "_").replace("/", "_")
        for rel, text in files.items():
            (d / rel).parent.mkdir(parents=True, exist_ok=True)
            (d / rel).write_text(text)
        c.add(f"train --config-dir with {name}", T, ["--config-dir", d, "task=evil", "hydra.run.dir={never}",
                                                      "log.console=false"], watch=d)
    # -- nothing written outside the run directory
    def lock_link(r):
        (r / ".mjvar.lock").unlink(missing_ok=True)
        (r.parent / "precious.txt").write_text("keep me\n")
        (r / ".mjvar.lock").symlink_to(r.parent / "precious.txt")
    for name in ["progress.jsonl", "tb"]:
        run = c.copy()
        shutil.move(str(run / name), str(run.parent / f"{run.name}-{name}"))
        (run / name).symlink_to(run.parent / f"{run.name}-{name}")
        c.add(f"train resume= a run whose {name} is a link", T, [f"resume={run}"], watch=run)
    run = c.copy()
    shutil.move(str(run / "tb"), str(run.parent / f"{run.name}-tb"))
    (run / "tb").symlink_to(run.parent / f"{run.name}-tb")
    c.add("evaluate a run whose tb is a link", "mjvar.evaluate", [f"run={run}", "workers=1"], watch=run)
    holder = work / f"r4-holder{c.n}"
    holder.mkdir()
    shutil.copytree(ref, holder / "run")
    lock_link(holder / "run")
    c.add("train resume= a run whose .mjvar.lock links to a file elsewhere", T, [f"resume={holder / 'run'}"],
          watch=holder)
    # -- no data lost
    for name, change in FORGED_CHECKPOINTS.items():
        run = c.copy(lambda r, ch=change: _forged_checkpoint(r, ch))
        c.add(f"train resume= a forged checkpoint: {name}", T, [f"resume={run}"], watch=run)
    run = c.copy(lambda r: ((r / "checkpoint.pt").unlink(), (r / "checkpoint.pt").mkdir()))
    c.add("train into a run whose checkpoint.pt is a folder", T, [f"hydra.run.dir={run}", *ARGS_OF_REF], watch=run)
    for name, change in [("tb a file", lambda r: (shutil.rmtree(r / "tb"), (r / "tb").write_text("x"))),
                         (".mjvar.lock a folder", lambda r: ((r / ".mjvar.lock").unlink(missing_ok=True),
                                                            (r / ".mjvar.lock").mkdir())),
                         ("a 200,000-deep run.json", lambda r: (r / "run.json").write_text("[" * 200_000 + "]" * 200_000)),
                         ("a progress row generation '3'", lambda r: (_unfinished(r), _replace_line(
                             r, "progress.jsonl", 2, (r / "progress.jsonl").read_text().splitlines()[2].replace(
                                 '"generation": 3,', '"generation": "3",')))),
                         ("a progress row that is a list", lambda r: (_unfinished(r), _replace_line(
                             r, "progress.jsonl", 1, "[1, 2]")))]:
        run = c.copy(change)
        c.add(f"train resume= {name}", T, [f"resume={run}"], watch=run)
    # -- the tracebacks and late refusals
    c.add("train hydra.run.dir with a 300-character folder", T, [f"hydra.run.dir={work / ('x' * 300)}", *TINY])
    c.add("train hydra.run.dir over 4096 bytes", T, [f"hydra.run.dir={work / '/'.join(['y' * 200] * 21)}", *TINY])
    c.add("train resume=", T, ["resume="])
    c.add("train resume=''", T, ["resume=''"])
    c.add("train es.sigma=[1,...x20000]", T, ["es.sigma=[" + ",".join(["1"] * 20000) + "]", "hydra.run.dir={never}"])
    c.add("train es.max_steps=2^63", T, ["es.max_steps=9223372036854775808", "hydra.run.dir={never}",
                                         *_tiny_but("es.max_steps=1")])
    c.add("train -m task=glob(*) es.sigma=-1", T, ["-m", "task=glob(*)", "es.sigma=-1", "hydra.sweep.dir={never}"])
    for o in ["es.sigma=-1", "task=ant"]:
        run = c.copy()
        c.add(f"train resume= with {o}", T, [f"resume={run}", o], watch=run)
    c.add("train MUJOCO_GL=bogus", T, ["hydra.run.dir={never}", *TINY], env={"MUJOCO_GL": "bogus"})
    c.add("train MUJOCO_GL=bogus log.video_every=1", T, ["hydra.run.dir={never}", "log.video_every=1", *TINY],
          env={"MUJOCO_GL": "bogus"})
    deep = work / "r4-deep"
    deep.mkdir()
    (deep / "best.npz").write_bytes(safetensors.numpy.save({"params": np.zeros(3)},
                                                           metadata={META_KEY: "[" * 100_000 + "]" * 100_000}))
    c.add("checkpoint convert a 100,000-deep metadata JSON", "mjvar.checkpoint", ["convert", deep / "best.npz"],
          watch=deep)
    run = c.copy(lambda r: shutil.copy(deep / "best.npz", r / "best.npz"))
    c.add("render run= a 100,000-deep metadata JSON", "mjvar.render", [f"run={run}"], watch=run)
    run = c.copy(lambda r: shutil.copy(deep / "best.npz", r / "checkpoint.pt"))
    c.add("train resume= a 100,000-deep metadata JSON", T, [f"resume={run}"], watch=run)
    for o in ["init_noise=4", "episodes=1000000000000", "+episodes=3"]:
        c.add(f"evaluate {o}", "mjvar.evaluate", [f"run={ref}", "workers=1", o], watch=ref)
    c.add("bench task=[]", "mjvar.bench", ["task=[]"])


ARGS_OF_REF = ["es.pop_size=4", "task.hidden=4", "es.max_steps=40000", "log.checkpoint_every=1",
               "log.console=false", "parallel.workers=1"]    # fault_counts.py's ref run


def run_cli_case(item, cwd: pathlib.Path):
    name, module, args, watch, never, extra_env = item
    cwd.mkdir(parents=True, exist_ok=True)
    before = snapshot(watch) if watch else None
    env = {**os.environ, "MUJOCO_GL": "disable", **extra_env}
    env.pop("HYDRA_FULL_ERROR", None)
    err_path = cwd.parent / (cwd.name + ".stderr")
    with open(err_path, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", module, *args], cwd=cwd, env=env,
                                stdout=subprocess.DEVNULL, stderr=err)
        # a case that trains instead of refusing (`resume=` once started a fresh 50 M-step run)
        # is stopped: held cases end in seconds
        timer = threading.Timer(WALL_LIMIT, proc.kill)
        timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        timer.cancel()
    rc = os.waitstatus_to_exitcode(status)
    cpu = usage.ru_utime + usage.ru_stime
    lines = [ln for ln in err_path.read_text(errors="replace").splitlines() if ln.strip()]
    why = None
    if rc == -9:
        why = f"still running after {WALL_LIMIT:.0f} s (killed): it computed instead of refusing"
    elif rc != 2:
        why = f"exit status {rc}"
    elif len(lines) != 1 or "Traceback" in lines[0]:
        why = f"{len(lines)} lines on stderr"
    elif cpu > CPU_LIMIT:
        why = f"{cpu:.1f} CPU s (compute before it was refused?)"
    elif watch and snapshot(watch) != before:
        why = f"{watch} changed"
    elif any(cwd.iterdir()):
        why = f"wrote {sorted(p.name for p in cwd.iterdir())} where it ran"
    elif never.exists():
        why = f"created {never}"
    return name, why, (lines[:3] if why else None)


# -- the Python API and the Gymnasium adapter --------------------------------------------------------
def api_cases(ref: pathlib.Path, work: pathlib.Path):
    """name -> a function that must raise ValueError/TypeError in one line (or return True)."""
    from mjvar.store.checkpoint import load_checkpoint, load_controller
    from mjvar.config import TrainConfig
    from mjvar.variations import NoiseConfig
    from mjvar import tasks
    forged = forgeries(ref, work / "forged-api")
    cases = {f"load_controller({n})": (lambda p=p: load_controller(p)) for n, p in forged.items()}
    ck = work / "ck"
    ck.mkdir(parents=True, exist_ok=True)
    data = (ref / "checkpoint.pt").read_bytes()
    for name, blob in [("truncated", data[:len(data) // 2]), ("empty", b""), ("pickle", b"\x80\x04K\x01."),
                       ("flipped", data[:50] + bytes([data[50] ^ 1]) + data[51:])]:
        (ck / f"{name}.pt").write_bytes(blob)
        cases[f"load_checkpoint({name})"] = lambda p=ck / f"{name}.pt": load_checkpoint(p)
    good = TrainConfig.from_dict(load_checkpoint(ref / "checkpoint.pt")["config"]).to_dict()
    for path, value in [("es.sigma", -1), ("es.sigma", "x"), ("es.pop_size", 3), ("task.name", ["hopper"]),
                        ("task.name", "☃"), ("reward.name", None), ("noise.init", float("nan")),
                        ("noise.schedule", 3), ("parallel.backend", {"a": 1}), ("log.console", "yes"),
                        ("es.posteval_seeds", ["fixed"]), ("iv.enabled", 1), ("task.hidden", 2.0)]:
        def bad(path=path, value=value):
            d = copy.deepcopy(good)
            sec, key = path.split(".")
            d[sec][key] = value
            return TrainConfig.from_dict(d)
        cases[f"TrainConfig.from_dict {path}={value!r}"] = bad
    cases["TrainConfig.from_dict noise.evil=1"] = lambda: TrainConfig.from_dict(
        {**good, "noise": {**good["noise"], "evil": 1}})
    cases["TrainConfig.from_dict es a list"] = lambda: TrainConfig.from_dict({**good, "es": [1]})
    cases["TrainConfig.from_dict no es"] = lambda: TrainConfig.from_dict({k: v for k, v in good.items() if k != "es"})
    cases["TrainConfig.from_dict format 9"] = lambda: TrainConfig.from_dict({**good, "format": "mjvar-run-9"})
    for kw in [dict(init=-1), dict(init="x"), dict(action=float("inf")), dict(schedule="inc_episode"),
               dict(init_dist="cauchy"), dict(action_max=-1, schedule="inc_generation")]:
        cases[f"NoiseConfig({kw})"] = lambda kw=kw: NoiseConfig(**kw)
    for kw in [dict(name="nope"), dict(name="hopper", reward="x"), dict(name="hopper", init_noise=-1),
               dict(name="hopper", schedule="☃")]:
        cases[f"tasks.load({kw})"] = lambda kw=kw: tasks.load(**kw)
    cases.update(round4_api_cases(ref, work))
    try:
        import gymnasium
        import mjvar.gym  # noqa: F401
    except ImportError:
        return cases
    for kw in [dict(render_mode="human"), dict(render_mode="rgb_array_list"), dict(render_mode="depth_array"),
               dict(render_mode=1), dict(reward="x"), dict(init_noise=-1), dict(action_noise=float("nan")),
               dict(schedule="inc_episode"), dict(init_dist="☃"), dict(noise=0.1),
               dict(render_mode="rgb_array", width=0), dict(render_mode="rgb_array", height=10**6)]:
        cases[f"gymnasium.make(Hopper, {kw})"] = lambda kw=kw: gymnasium.make("mjvar/Hopper-v0", **kw)

    def reset(**kw):
        env = gymnasium.make("mjvar/Hopper-v0")
        try:
            env.reset(**kw)
        finally:
            env.close()
    for kw in [dict(seed=-1), dict(seed=2**40), dict(seed=1.5), dict(options={"episode_seed": -3}),
               dict(options={"bogus": 1})]:
        cases[f"env.reset({kw})"] = lambda kw=kw: reset(**kw)

    def step_before_reset():
        env = gymnasium.make("mjvar/Hopper-v0", disable_env_checker=True)
        env.unwrapped.step(np.zeros(3))

    def deepcopy_steps_alike():
        env = gymnasium.make("mjvar/Hopper-v0")
        env.reset(seed=1)
        twin = copy.deepcopy(env)
        for x in np.random.default_rng(0).uniform(-0.2, 0.2, (10, 3)):
            a, b = env.step(x), twin.step(x)
            if not (np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]):
                return False
            if a[2] or a[3]:
                break
        return True
    def complex_action():
        import warnings
        env = gymnasium.make("mjvar/Hopper-v0")
        env.reset(seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("error")   # a ComplexWarning is a case not held
            env.unwrapped.step(np.zeros(3) + 1j)
    cases["env.step(a complex action)"] = complex_action
    cases["env.step before reset"] = (step_before_reset, RuntimeError)
    cases["copy.deepcopy(env) steps as the original"] = deepcopy_steps_alike
    return cases


def round4_api_cases(ref: pathlib.Path, work: pathlib.Path) -> dict:
    """Issue 31's cases of the Python API, reproduction.py collect and mjvar.report."""
    import errno
    from mjvar.store.checkpoint import load_controller
    from mjvar.store.fileio import atomic_write
    from mjvar.tasks import load

    def deep_json():
        from mjvar.store.fileio import loads_json   # (imported here: the count runs on mjvar before it too)
        loads_json("[" * 100_000 + "]" * 100_000, "x")
    cases = {"tasks.load(hopper, flat_observation='no')": lambda: load("hopper", flat_observation="no"),
             "loads_json(100,000 deep)": deep_json}

    def act_nan():
        c = load_controller(ref / "best.npz")
        c.act(np.full(c.policy.obs_size, np.nan))
    cases["Controller.act(a NaN observation)"] = act_nan

    def full_disk_names_the_file():
        def full(f):
            raise OSError(errno.ENOSPC, "No space left on device")
        try:
            atomic_write(work / "r4-full.bin", full)
        except OSError as e:
            return e.filename == str(work / "r4-full.bin")
    cases["a full disk names the file"] = full_disk_names_the_file

    def collect_case(change):
        def case():
            from mjvar.analysis.results import collect
            d = work / f"r4-collect-{len(list(work.glob('r4-collect-*')))}"
            shutil.copytree(ref, d / "sweep" / "run0")
            (d / "out").mkdir()
            change(d)
            collect(d / "sweep", d / "out")
        return case
    for name, change in [
            ("a garbage progress row", lambda d: open(d / "sweep/run0/progress.jsonl", "a").write('{"generation": "x"}\n')),
            ("a runs.csv with no run column", lambda d: (d / "out/runs.csv").write_text("name\nx\n")),
            ("an over-long field", lambda d: (d / "out/runs.csv").write_text("run\n" + "x" * 200_000 + "\n"))]:
        cases[f"reproduction.py collect: {name}"] = collect_case(change)

    def report_case(change, fragment):
        def case():
            from mjvar.analysis.sweep import load_runs
            from mjvar.evaluation.protocol import EvalSettings
            d = work / f"r4-report-{len(list(work.glob('r4-report-*')))}"
            shutil.copytree(ref, d)
            change(d)
            warnings = []
            load_runs([d], evaluate=False, settings=EvalSettings(), warnings=warnings)
            return any(fragment in w for w in warnings)   # left out with a warning naming it
        return case
    for name, change, fragment in [
            ("a progress row iv:'high'", lambda d: _replace_line(d, "progress.jsonl", 1, '{"steps": 5, "iv": "high"}'),
             "not a row"),
            ("a progress row that is a list", lambda d: _replace_line(d, "progress.jsonl", 1, "[1]"), "not a row"),
            ("a deep run.json", lambda d: (d / "run.json").write_text("[" * 100_000 + "]" * 100_000), "nests deeper")]:
        cases[f"report: {name}"] = report_case(change, fragment)
    return cases


def run_api_case(name, case):
    fn, allowed = case if isinstance(case, tuple) else (case, (ValueError, TypeError))
    try:
        out = fn()
    except allowed as e:
        return name, (None if "\n" not in str(e) and str(e) else f"message {str(e)[:200]!r}")
    except Exception as e:   # noqa: anything else is a case not held
        return name, f"{type(e).__name__}: {' '.join(str(e).split())[:200]}"
    return name, (None if out is True else "accepted")


def run_all(ref: pathlib.Path, work: pathlib.Path, jobs: int = 2):
    """(tried, held, [(name, why)]) over every case."""
    work.mkdir(parents=True, exist_ok=True)
    failed, tried = [], 0
    for name, case in api_cases(ref, work).items():
        tried += 1
        name, why = run_api_case(name, case)
        print(f"{'held' if not why else 'NOT HELD'}: {name}" + (f": {why}" if why else ""), flush=True)
        if why:
            failed.append((name, why))
    cases = cli_cases(ref, work)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for name, why, lines in pool.map(lambda ic: run_cli_case(ic[1], work / "cwd" / str(ic[0])),
                                         enumerate(cases.items)):
            tried += 1
            print(f"{'held' if not why else 'NOT HELD'}: {name}" + (f": {why}: {' | '.join(lines)[:300]}" if why else ""),
                  flush=True)
            if why:
                failed.append((name, f"{why}: {' | '.join(lines or [])[:300]}"))
    return tried, tried - len(failed), failed
