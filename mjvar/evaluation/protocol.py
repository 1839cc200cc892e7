"""The paper's evaluation protocol, as a library: the standard post-evaluation and the
robustness test of a run's best controller, their episode seeds, and what they write
(`evaluation.json`, `evaluation.csv`, `eval/*` TensorBoard scalars). The command line
over it, with the files' full description, is `python -m mjvar.evaluate`
(`mjvar.apps.evaluate`); the report and the reproduction's collect step call it too.

* Standard post-evaluation: `episodes` (10) episodes with action noise `action_noise`
  (0.01) and the run's own initial-posture noise (`init_noise` overrides it).
* Robustness test: 10 sets of 10 episodes with initial-posture noise 0.1, set i at action
  noise `ROBUSTNESS_ACTION_NOISE[i]` = 0.01, 0.07, ..., 0.55. With `robustness=<kind>`
  (friction, mass, strength or length) the sets vary that body or surface kind instead:
  set i at amplitude `ROBUSTNESS_BODY_LEVELS[i]` = 0, 0.05, ..., 0.45 (the run's
  noise.body_dist and noise.body_scope), action noise 0.01.

Action noise is always on the `fixed` schedule here; episode seeds come from `seed` only
(common random numbers across the runs of a sweep), so an evaluation is reproducible bit
for bit.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import json
import pathlib
import sys
import time
from typing import List, Optional, Sequence, Tuple

import numpy as np

from mjvar.store import checkpoint as ckpt
from mjvar.settings import UsageError, check_values, key
from mjvar.variations import INIT_MAX
from mjvar.store.fileio import atomic_write
from mjvar.variations import BODY_KINDS, SEED_HIGH, NoiseConfig

# the paper's robustness test: 10 sets of 10 episodes, posture noise 0.1, these action noises
ROBUSTNESS_ACTION_NOISE = np.round(0.01 + 0.06 * np.arange(10), 2)
ROBUSTNESS_INIT_NOISE = 0.1
ROBUSTNESS_EPISODES = 10
# robustness=<body kind>: the kind's amplitude per set (action noise POSTEVAL_ACTION_NOISE)
ROBUSTNESS_BODY_LEVELS = np.round(0.05 * np.arange(10), 2)
ROBUSTNESS_KINDS = ("action",) + BODY_KINDS
POSTEVAL_EPISODES = 10
POSTEVAL_ACTION_NOISE = 0.01
CSV_COLUMNS = ("test", "init_noise", "action_noise", "episode", "seed", "return", "length", "diverged")


class EvaluationError(UsageError):
    """Bad input a user can fix: the message names the path and what is wrong."""



MAX_EPISODES = 1_000_000   # post-evaluation episodes (their seeds are drawn up front: 10^12 would be 7 TiB)
@dataclasses.dataclass
class EvalSettings:
    """How the two tests run (the keys of the command line but `run` and `sweep`; also
    the library's argument to :func:`evaluate_run`): each key's rule stated once, here,
    and checked on construction."""
    episodes: int = key(POSTEVAL_EPISODES, "post-evaluation episodes", ge=1, le=MAX_EPISODES)
    init_noise: Optional[float] = key(None, "post-evaluation posture noise, rad (null: the run's noise.init)",
                                      ge=0, le=INIT_MAX)
    action_noise: float = key(POSTEVAL_ACTION_NOISE, "post-evaluation action-noise sigma", ge=0)
    seed: int = key(0, "episode seeds (the same for every run: common random numbers)", ge=0)
    workers: int = key(0, "physics threads (0 = all cores)", ge=0)
    tensorboard: bool = key(True, "write eval/* scalars into <run>/tb")
    robustness: str = key("action", "the robustness test's variation: action (the paper's: sigma 0.01..0.55) "
                          "or a body kind (amplitude 0..0.45, sigma 0.01)", choices=ROBUSTNESS_KINDS)

    def __post_init__(self):
        check_values(self, EvaluationError)


# -- finding runs -----------------------------------------------------------------------------
def find_runs(sweep) -> List[pathlib.Path]:
    """Every run directory (one holding run.json) at or below `sweep`, in path order."""
    sweep = pathlib.Path(sweep)
    if not sweep.is_dir():
        raise EvaluationError(f"sweep directory {sweep} does not exist")
    runs = sorted({p.parent for p in sweep.rglob("run.json")}, key=_natural_key)
    if not runs:
        raise EvaluationError(f"sweep directory {sweep} contains no runs (no run.json below it)")
    return runs


def _natural_key(path: pathlib.Path):
    """Hydra job dirs `2_x` before `10_x`."""
    import re
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(path))]


def check_run(run_dir) -> ckpt.Controller:
    """Load the run's controller, or raise EvaluationError naming what is missing."""
    run_dir = pathlib.Path(run_dir)
    if not run_dir.is_dir():
        raise EvaluationError(f"run directory {run_dir} does not exist")
    path = run_dir / "best.npz"
    if not path.is_file():
        raise EvaluationError(f"run directory {run_dir} has no best.npz (the controller mjvar.train "
                              "saves after its first generation)")
    try:
        controller = ckpt.load_controller(path)
    except Exception as e:  # a damaged file can fail anywhere inside numpy's reader
        msg = " ".join(str(e).split())
        if str(path) not in msg:  # numpy's own words about a non-archive would mislead
            msg = (f"controller file {path} is unreadable or truncated; "
                   "expected an mjvar controller written by mjvar.train")
        raise EvaluationError(msg) from None
    try:   # the controller is intact: what is wrong now is run.json, or their match
        return ckpt.check_belongs_to_run(controller, path, run_dir)
    except ValueError as e:
        raise EvaluationError(" ".join(str(e).split())) from None


# -- the two tests ------------------------------------------------------------------------------
def episode_seeds(seed: int, episodes: int = POSTEVAL_EPISODES) -> Tuple[np.ndarray, np.ndarray]:
    """(post-evaluation seeds [episodes], robustness seeds [levels, ROBUSTNESS_EPISODES])."""
    post = np.random.default_rng([seed, 0]).integers(0, SEED_HIGH, size=episodes)
    robust = np.random.default_rng([seed, 1]).integers(
        0, SEED_HIGH, size=(len(ROBUSTNESS_ACTION_NOISE), ROBUSTNESS_EPISODES))
    return post, robust


def _backend(controller: ckpt.Controller, workers: int, cache: Optional[dict]):
    from mjvar.evaluation.parallel import LocalBackend
    key = (controller.task, controller.reward, controller.reward_weights, controller.hidden, workers)
    if cache is not None and key in cache:
        return cache[key]
    backend = LocalBackend(controller.task, controller.reward, controller.noise, controller.hidden,
                           workers=workers, weights=controller.reward_weights)
    if cache is not None:
        cache[key] = backend
    return backend


def post_evaluate(backend, controller: ckpt.Controller, noise: NoiseConfig, seeds: np.ndarray):
    """Returns, lengths and divergences [episodes] of the controller under `noise`."""
    res = backend.evaluate(controller.params[None], controller.normalizer, np.asarray(seeds)[None],
                           noise=noise)
    return res.returns[0], res.lengths[0], res.diverged[0]


def robustness_noises(controller: ckpt.Controller, kind: str = "action") -> list:
    """The variations of the robustness test's sets: ROBUSTNESS_ACTION_NOISE, or with a
    body `kind` ROBUSTNESS_BODY_LEVELS of it at action noise POSTEVAL_ACTION_NOISE."""
    if kind == "action":
        return [_test_noise(controller, ROBUSTNESS_INIT_NOISE, sigma) for sigma in ROBUSTNESS_ACTION_NOISE]
    return [_test_noise(controller, ROBUSTNESS_INIT_NOISE, POSTEVAL_ACTION_NOISE, **{kind: float(level)})
            for level in ROBUSTNESS_BODY_LEVELS]


def robustness_test(backend, controller: ckpt.Controller, seeds: np.ndarray, kind: str = "action"):
    """Returns, lengths and divergences [levels, episodes]: set i at ROBUSTNESS_ACTION_NOISE[i]
    (or, with a body `kind`, at its amplitude ROBUSTNESS_BODY_LEVELS[i])."""
    out = [post_evaluate(backend, controller, noise, s)
           for noise, s in zip(robustness_noises(controller, kind), seeds)]
    return tuple(np.stack(a) for a in zip(*out))


def _test_noise(controller: ckpt.Controller, init: float, action: float, **body) -> NoiseConfig:
    if not body:
        return NoiseConfig(init=float(init), init_dist=controller.noise.init_dist, action=float(action),
                           schedule="fixed", action_max=None)
    return NoiseConfig(init=float(init), init_dist=controller.noise.init_dist, action=float(action),
                       schedule="fixed", action_max=None, body_dist=controller.noise.body_dist,
                       body_scope=controller.noise.body_scope, **body)


def gait(controller: ckpt.Controller, seed: int = 0, **overrides) -> dict:
    """One episode of the controller in its dm_control environment (the controller's own
    variations, or those in `overrides`, e.g. `init_noise=0.0, action_noise=0.0`), episode
    seed `seed`: its return, length, how far PyBullet's floor position moved forward (m)
    and the mean speed (m/s). A controller that lasts 1000 steps while moving under 2 m
    stands still (the R-RL plateau)."""
    from mjvar.evaluation.rollout import rollout
    from mjvar.tasks.robots import CONTROL_DT
    env = controller.environment(**overrides)
    x = []

    def floor_x(step, ts):
        if step == 0:
            x.append(float(env.physics.quantities().body_xy[0, 0]))
    ep = rollout(env, controller, floor_x, seed=seed)
    dx = float(env.physics.quantities().body_xy[0, 0]) - x[0]
    return {"return": ep.reward, "length": ep.length, "distance_m": dx,
            "speed_m_s": dx / (ep.length * CONTROL_DT)}


# -- one run ------------------------------------------------------------------------------------
def evaluate_run(run_dir, settings: EvalSettings = EvalSettings(), controller=None,
                 backends: Optional[dict] = None) -> dict:
    """Run both tests on `<run_dir>/best.npz`, write evaluation.json/.csv and TensorBoard
    scalars, and return the evaluation.json dictionary."""
    run_dir = pathlib.Path(run_dir)
    t0 = time.perf_counter()
    controller = controller if controller is not None else check_run(run_dir)
    backend = _backend(controller, settings.workers, backends)
    post_seeds, robust_seeds = episode_seeds(settings.seed, settings.episodes)
    init = controller.noise.init if settings.init_noise is None else settings.init_noise
    post_noise = _test_noise(controller, init, settings.action_noise)
    p_ret, p_len, p_div = post_evaluate(backend, controller, post_noise, post_seeds)
    r_ret, r_len, r_div = robustness_test(backend, controller, robust_seeds, settings.robustness)
    r_noises = robustness_noises(controller, settings.robustness)
    result = {
        "run": str(run_dir),
        "task": controller.task,
        "reward": controller.reward,
        **{k: getattr(controller, k) for k in ckpt.WEIGHT_KEYS if getattr(controller, k) is not None},
        "controller": dict(controller.meta),
        "seed": settings.seed,
        "post_evaluation": {
            "init_noise": post_noise.init, "init_dist": post_noise.init_dist,
            "action_noise": post_noise.action, "episodes": settings.episodes,
            "returns": p_ret.tolist(), "lengths": p_len.tolist(), "seeds": post_seeds.tolist(),
            "diverged": int(p_div.sum()), "mean": float(p_ret.mean()), "std": float(p_ret.std()),
        },
        "robustness": {
            "init_noise": ROBUSTNESS_INIT_NOISE, "init_dist": post_noise.init_dist,
            "episodes_per_level": ROBUSTNESS_EPISODES,
            "action_noise_levels": [n.action for n in r_noises],
            **({} if settings.robustness == "action" else
               {"variation": settings.robustness, "levels": ROBUSTNESS_BODY_LEVELS.tolist()}),
            "returns": r_ret.tolist(), "lengths": r_len.tolist(), "seeds": robust_seeds.tolist(),
            "diverged": int(r_div.sum()),
            "mean": r_ret.mean(axis=1).tolist(), "std": r_ret.std(axis=1).tolist(),
            "overall_mean": float(r_ret.mean()),
        },
    }
    result["wall_s"] = time.perf_counter() - t0
    stem = evaluation_stem(settings.robustness)
    _write_json(run_dir / f"{stem}.json", result)
    _write_csv(run_dir / f"{stem}.csv", result, p_div, r_div)
    if settings.tensorboard:
        _write_tensorboard(run_dir, result)
    return result


def evaluation_stem(robustness: str = "action") -> str:
    """The name of a run's evaluation files: `evaluation` for the paper's test (what
    mjvar.report and the sweeps read), `evaluation_<kind>` for robustness=<kind>, so a
    test under another kind never replaces the paper's."""
    return "evaluation" if robustness == "action" else f"evaluation_{robustness}"


def _write_json(path: pathlib.Path, result: dict):
    text = json.dumps(result, indent=2).encode()
    atomic_write(path, lambda f: f.write(text))


def _write_csv(path: pathlib.Path, result: dict, post_div: np.ndarray, robust_div: np.ndarray):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    rb = result["robustness"]
    kind = rb.get("variation")   # robustness=<body kind>: its amplitude in a last column
    w.writerow(CSV_COLUMNS + ((kind,) if kind else ()))
    p = result["post_evaluation"]
    for i, (s, r, n, d) in enumerate(zip(p["seeds"], p["returns"], p["lengths"], post_div)):
        w.writerow(["post_evaluation", p["init_noise"], p["action_noise"], i, s, repr(r), n, int(d)]
                   + ([0.0] if kind else []))
    body_levels = rb.get("levels", [None] * len(rb["seeds"]))
    for level, amp, seeds, rets, lens, divs in zip(rb["action_noise_levels"], body_levels, rb["seeds"],
                                                   rb["returns"], rb["lengths"], robust_div):
        for i, (s, r, n, d) in enumerate(zip(seeds, rets, lens, divs)):
            w.writerow(["robustness", rb["init_noise"], level, i, s, repr(r), n, int(d)] + ([amp] if kind else []))
    data = buf.getvalue().encode()
    atomic_write(path, lambda f: f.write(data))


def _run_steps(run_dir: pathlib.Path, result: dict) -> int:
    """The run's environment steps at its last logged generation (the x axis of its TB)."""
    progress = run_dir / "progress.jsonl"
    if progress.is_file():
        lines = [ln for ln in progress.read_text().splitlines() if ln.strip()]
        for line in reversed(lines):
            try:
                return int(json.loads(line)["steps"])
            except (ValueError, KeyError):
                continue
    return int(result["controller"].get("steps", 0))


def _write_tensorboard(run_dir: pathlib.Path, result: dict):
    from torch.utils.tensorboard import SummaryWriter
    step = _run_steps(run_dir, result)
    rb = result["robustness"]
    writer = SummaryWriter(log_dir=str(run_dir / "tb"), filename_suffix=".eval")
    try:
        kind = rb.get("variation")
        # robustness=<kind>: its own tags (the post-evaluation is the paper test's, not repeated)
        suffix = f"_{kind}" if kind else ""
        if not kind:
            writer.add_scalar("eval/posteval_mean", result["post_evaluation"]["mean"], step)
            writer.add_scalar("eval/posteval_std", result["post_evaluation"]["std"], step)
        writer.add_scalar(f"eval/robustness{suffix}_mean", rb["overall_mean"], step)
        levels = rb["levels"] if kind else rb["action_noise_levels"]
        for i, (level, mean) in enumerate(zip(levels, rb["mean"])):
            writer.add_scalar(f"eval/robustness/{kind or 'sigma'}_{level:.2f}", mean, step)
            writer.add_scalar(f"eval/robustness{suffix}_curve", mean, i)
    finally:
        writer.close()


def summary_line(result: dict) -> str:
    p, rb = result["post_evaluation"], result["robustness"]
    name = rb.get("variation", "σ")
    levels = rb["levels"] if "variation" in rb else rb["action_noise_levels"]
    return (f"{result['run']}: {result['task']}/{result['reward']} | post-evaluation "
            f"{p['mean']:.1f} ± {p['std']:.1f} ({p['episodes']} episodes, posture {p['init_noise']:g} rad, "
            f"action σ {p['action_noise']:g}) | robustness {rb['overall_mean']:.1f} "
            f"({name} {levels[0]:g}: {rb['mean'][0]:.1f} … {name} {levels[-1]:g}: "
            f"{rb['mean'][-1]:.1f}) | {result['wall_s']:.1f} s")
