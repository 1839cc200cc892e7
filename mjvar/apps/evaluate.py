"""`python -m mjvar.evaluate`: post-evaluate and robustness-test evolved controllers.

Two tests of a run's best controller (`<run>/best.npz`), as in the paper:

* **Standard post-evaluation**: `episodes` (10) episodes with action noise
  `action_noise` (0.01) and the run's own initial-posture noise (`init_noise` overrides it).
* **Robustness test**: 10 sets of 10 episodes with initial-posture noise 0.1, set i at
  action noise `ROBUSTNESS_ACTION_NOISE[i]` = 0.01, 0.07, ..., 0.55. With
  `robustness=<kind>` (friction, mass, strength or length) the sets vary that body or
  surface kind instead: set i at amplitude `ROBUSTNESS_BODY_LEVELS[i]` = 0, 0.05, ...,
  0.45 (the run's noise.body_dist and noise.body_scope), action noise 0.01.

Action noise is always on the `fixed` schedule here, whatever schedule the controller was
evolved under; the posture-noise distribution (uniform or Gaussian) is the run's. Episode
seeds come from `seed` only, not from the run, so every controller of a sweep meets the
same variations (common random numbers) and an evaluation is reproducible bit for bit.

Usage (mjvar.apps.cli's convention; `--help` lists the keys, `--cfg job` prints the
config, `-m` runs one job per value of a swept key)::

    python -m mjvar.evaluate run=<run dir>                 # or run=[dir1,dir2], run=dir1,dir2
    python -m mjvar.evaluate sweep=<multirun dir>          # every run (dir with run.json) in it
    python -m mjvar.evaluate run=DIR init_noise=0.03 action_noise=0.3 episodes=20 seed=1
    python -m mjvar.evaluate -m run=DIR1,DIR2              # one job per run
    python -m mjvar.evaluate controller=zoo:hopper         # a pretrained controller (mjvar.zoo): ./zoo_hopper_evaluation/

Keys: :class:`EvaluateConfig` (`run`, `sweep`: at least one of the two, then
:class:`EvalSettings`); `--help` lists them with their rules and defaults.

Writes, per run:

* `<run>/evaluation.json`: `{"run", "task", "reward", "controller": {meta of best.npz},
  "seed", "post_evaluation": {"init_noise", "action_noise", "episodes", "returns",
  "lengths", "seeds", "mean", "std"}, "robustness": {"init_noise", "episodes_per_level",
  "action_noise_levels", with robustness=<kind> also "variation" (the kind) and "levels"
  (its amplitude per set), "returns" [10 levels][10 episodes], "lengths", "seeds", "mean"
  [per level], "std" [per level], "overall_mean"}, "wall_s"}`. `std` is over episodes
  (ddof 0); returns are episode fitness under the run's reward set (with the run's
  `reward.alive` / `reward.stall`, which then appear as `reward_alive` / `reward_stall`).
* `<run>/evaluation.csv`: one row per episode: `test` (`post_evaluation` | `robustness`),
  `init_noise`, `action_noise`, `episode` (index within its set), `seed`, `return`,
  `length`, `diverged`; with robustness=<kind> a last column `<kind>` (the set's amplitude).
* TensorBoard scalars in `<run>/tb` (an events file with suffix `.eval`):
  `eval/posteval_mean`, `eval/posteval_std`, `eval/robustness_mean` (mean of all 100
  robustness episodes) and `eval/robustness/sigma_<level>` (mean of one set, e.g.
  `eval/robustness/sigma_0.07`), all at step = the run's environment steps (its last
  generation); and `eval/robustness_curve`, the per-set means at step = level index 0..9
  (the x axis of that one tag is the index into ROBUSTNESS_ACTION_NOISE).
* With robustness=<kind>, the same in `<run>/evaluation_<kind>.json` and `.csv` (the
  paper test's files are left as they are), and the tags `eval/robustness_<kind>_mean`,
  `eval/robustness_<kind>_curve` and `eval/robustness/<kind>_<level>` (e.g.
  `eval/robustness/mass_0.20`).

Bad input (a run without best.npz, an unreadable controller, a sweep without runs, an
unknown key) is reported in one line naming the path, before any episode runs, with exit
status 2.
"""
from __future__ import annotations

import dataclasses
import pathlib
import time
from typing import Iterable, List, Optional, Sequence

from mjvar.apps.cli import about_of, hydra_app
from mjvar.evaluation.protocol import (EvalSettings, EvaluationError, check_run, evaluate_run, evaluation_stem,
                                       find_runs, summary_line)
from mjvar.settings import key, part_of


def resolve_runs(runs: Iterable = (), sweeps: Iterable = ()) -> List[pathlib.Path]:
    """The run directories named directly and found in sweeps, without duplicates."""
    out: List[pathlib.Path] = []
    for r in runs:
        out.append(pathlib.Path(r))
    for s in sweeps:
        out.extend(find_runs(s))
    seen, unique = set(), []
    for r in out:
        key = r.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(r)
    return unique


@dataclasses.dataclass
class RunSelection:
    """Which runs: the keys `run` and `sweep` (at least one of the two)."""
    run: List[str] = key([], "run directories holding best.npz: run=DIR, run=[a,b], run=a,b (-m: one job each)")
    sweep: List[str] = key([], "multirun directories: every run (a directory with run.json) below them")
    controller: List[str] = key([], "controller files or zoo:NAME (mjvar.zoo), evaluated without a run: results "
                                    "in <stem>_evaluation/ beside the file (zoo:NAME: ./zoo_NAME_evaluation/)")


@dataclasses.dataclass
class EvaluateConfig(EvalSettings, RunSelection):
    """The command line (`python -m mjvar.evaluate --help`): run, sweep, then EvalSettings."""

    def settings(self) -> EvalSettings:
        return part_of(self, EvalSettings)


ABOUT = about_of("mjvar.evaluate", __doc__)


def plan(cfg: EvaluateConfig):
    """(settings, runs, controllers) of the command line; EvaluationError naming the
    first bad input (every run is checked before any episode runs)."""
    if not cfg.run and not cfg.sweep and not cfg.controller:
        raise EvaluationError("nothing to evaluate: give run=<run dir>, sweep=<multirun dir> and/or "
                              "controller=<file or zoo:NAME>")
    from mjvar.store.fileio import RunDirError, check_run_dir
    runs = resolve_runs(cfg.run, cfg.sweep)
    controllers = [check_run(r) for r in runs]
    for r in runs:   # evaluation.json/.csv and tb/ are written there: never through a link out of it
        try:
            check_run_dir(r)
        except RunDirError as e:
            raise EvaluationError(str(e)) from None
    for value in cfg.controller:
        out, controller = check_controller(value)
        runs.append(out)
        controllers.append(controller)
    settings = cfg.settings()
    from mjvar.variations import NoiseConfig
    for run, controller in zip(runs, controllers):
        # the post-evaluation's noise, held to the rules of the controller's own (its posture
        # distribution) before any episode runs
        init = controller.noise.init if settings.init_noise is None else settings.init_noise
        try:
            NoiseConfig(init=float(init), init_dist=controller.noise.init_dist, action=float(settings.action_noise),
                        schedule="fixed", action_max=None)
        except ValueError as e:
            raise EvaluationError(f"{run}: {' '.join(str(e).split())}".replace("noise.init=", "init_noise=")) from None
    return settings, runs, controllers


def check_controller(value: str):
    """(results folder, controller) of `controller=value`; EvaluationError naming what is wrong."""
    from mjvar.apps.cli import check_writable_dir
    from mjvar.store.checkpoint import load_controller
    from mjvar.zoo import controller_file, output_place
    path = controller_file(value)
    if not path.is_file():
        raise EvaluationError(f"controller file {path} does not exist")
    try:
        controller = load_controller(path)
    except Exception as e:   # a damaged file can fail anywhere inside the reader
        raise EvaluationError(" ".join(str(e).split()) or f"controller file {path} is unreadable") from None
    folder, stem = output_place(value)
    out = folder / f"{stem}_evaluation"
    check_writable_dir(out, f"controller={value} (its results folder)")
    return out, controller


def evaluate_all(cfg: EvaluateConfig) -> int:
    settings, runs, controllers = plan(cfg)
    t0, backends = time.perf_counter(), {}
    try:
        for run, controller in zip(runs, controllers):
            run.mkdir(parents=True, exist_ok=True)   # a controller's results folder
            result = evaluate_run(run, settings, controller=controller, backends=backends)
            print(summary_line(result), flush=True)
    finally:
        for b in backends.values():
            b.close()
    print(f"evaluated {len(runs)} run{'s' if len(runs) != 1 else ''} in {time.perf_counter() - t0:.1f} s "
          f"(seed {settings.seed}); results in <run>/{evaluation_stem(settings.robustness)}.json and .csv")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    return hydra_app("mjvar.evaluate", EvaluateConfig, evaluate_all, argv, about=ABOUT, check=plan)
