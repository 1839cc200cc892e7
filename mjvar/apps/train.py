"""`python -m mjvar.train`: evolve a controller with OpenAI-ES under morphological variations.

The loop below is the paper's method section: each generation the ES asks for a
population of mirrored pairs, every individual is evaluated (pairs share their episode
seeds, so both members meet the same variations), the ES is told the fitnesses; the
population is evaluated a second time under fresh variations to measure the Impact of
Variations; the generation's best is post-evaluated and the best post-evaluation of the
run is kept, with the normaliser it ran with; the normaliser then absorbs the
post-evaluation observations, so all members of a generation see the same normaliser.
"""
from __future__ import annotations

import math
import os
import pathlib
import sys
import time
from typing import Optional

import numpy as np

from mjvar.store import checkpoint as ckpt
from mjvar.config import TrainConfig, flatten
from mjvar.apps.cli import run_guarded
from mjvar.apps.cluster import CheckpointOnSignal
from mjvar.apps.preflight import preflight, refused_in_one_line
from mjvar.es import OpenAIES
from mjvar.store.fileio import RunDirLock, atomic_write, check_run_dir
from mjvar.iv import impact_of_variations, snr
from mjvar.evaluation.parallel import BackendLost, make_backend
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.resources import resource
from mjvar.store.runlog import RunLog
from mjvar.variations import (BODY_KINDS, EPISODE_STEPS, SEED_HIGH, action_sigma, amplitude, iv_target_update,
                              with_amplitude)
from mjvar.render.clips import VideoRecorder, VideoUnavailable

# the config keys in TensorBoard's hparams
HPARAMS = ("task.name", "reward.name", "noise.init", "noise.init_dist", "noise.action", "noise.schedule",
           "noise.action_max", "es.pop_size", "es.sigma", "es.lr", "es.episodes", "es.max_steps", "es.seed",
           "task.hidden")
# with noise.schedule=iv_target, also these
IV_TARGET_HPARAMS = ("noise.scheduled", "noise.snr_target", "noise.amplitude_min", "noise.amplitude_max",
                     "noise.step_factor")
# the trainer's scalar state, saved in and restored from checkpoints
_COUNTERS = ("generation", "steps", "iv_steps", "diverged", "best_posteval", "wall_s")


def _pair_seeds(rng: np.random.Generator, pop_size: int, episodes: int) -> np.ndarray:
    """[pop, k] episode seeds; rows 2i and 2i+1 (a mirrored pair) share theirs."""
    return np.repeat(rng.integers(0, SEED_HIGH, size=(pop_size // 2, episodes)), 2, axis=0)


class TrainingDiverged(RuntimeError):
    """The optimisation itself broke (a non-finite ES centre): continuing would only log NaN."""


def posteval_seeds(cfg, generation: int, rng: np.random.Generator) -> np.ndarray:
    """The post-evaluation's episode seeds this generation. `fixed` (the authors' trainer,
    which seeds its post-evaluation with seed + 100000 + generation): drawn from a generator
    of that seed alone, so they do not depend on anything else in the run; `fresh`: new
    draws from the run's episode-seed stream."""
    if cfg.es.posteval_seeds == "fixed":
        rng = np.random.default_rng(cfg.es.seed + 100000 + generation)
    return rng.integers(0, SEED_HIGH, size=cfg.es.postevals)


IV_STREAM = 0x4956   # "IV": the key of IV's own episode-seed generator


def iv_seeds(cfg, generation: int) -> np.ndarray:
    """[pop, k] episode seeds of IV's re-evaluation this generation (pairs share theirs).
    Drawn from a generator of (seed, generation) alone, not from the run's episode-seed
    stream, so measuring IV leaves evolution as it is: a run with iv.enabled=false evolves
    exactly as the same run with IV on (tests/test_train.py)."""
    rng = np.random.default_rng([cfg.es.seed, IV_STREAM, generation])
    return _pair_seeds(rng, cfg.es.pop_size, cfg.es.episodes)


def iv_and_posteval_batch(population: np.ndarray, best: int, iv_rows: np.ndarray,
                          post_seeds: np.ndarray, episodes: int):
    """One batch for IV's re-evaluation of the population (rows of `iv_rows`, possibly
    none) and the post-evaluation of individual `best` on `post_seeds` (1-D).

    The post-evaluation's episodes fill ceil(n/k) rows of k episodes, padded with -1
    ("no episode"), in episode-major order so they run in the order they were drawn.
    Returns (params, seeds, record mask of the post-evaluation rows)."""
    k = episodes
    rows = -(-len(post_seeds) // k)
    block = np.full(rows * k, -1, dtype=np.int64)
    block[:len(post_seeds)] = post_seeds
    block = block.reshape(k, rows).T
    params = np.concatenate([population[:len(iv_rows)], np.repeat(population[best:best + 1], rows, 0)])
    record = np.arange(len(params)) >= len(iv_rows)
    return params, np.concatenate([iv_rows, block]), record


class Trainer:
    """One run in one directory. `run_json` (the job's override strings): write run.json,
    once the directory is locked and a checkpoint in it, if any, has been checked."""

    def __init__(self, cfg: TrainConfig, run_dir, backend=None, run_json=None):
        self.cfg = cfg
        self.dir = pathlib.Path(run_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        check_run_dir(self.dir)                # no link out of it, no folder where a file belongs
        self._lock = RunDirLock(self.dir)      # one writer per run directory
        self.backend = None
        try:
            spec = cfg.task.spec
            self.policy = MLPPolicy(spec.obs_size, spec.act_size, cfg.task.hidden)
            init = self.policy.init_params(np.random.default_rng(cfg.es.seed))
            self.es = OpenAIES(self.policy.num_params, cfg.es.strategy, seed=cfg.es.seed, init_params=init)
            self.normalizer = Normalizer(spec.obs_size)
            self.rng = np.random.default_rng([cfg.es.seed, 1])   # episode seeds
            self.generation = 0
            self.steps = 0
            self.iv_steps = 0
            self.diverged = 0
            self.best_posteval = -math.inf
            self.wall_s = 0.0
            # iv_target: the amplitude of noise.scheduled the next generation runs with
            self.amplitude = (amplitude(cfg.noise, cfg.noise.scheduled) if cfg.noise.schedule == "iv_target"
                              else None)
            resumed = self._maybe_resume()
            # a finished run (a sweep re-run after a cut) is left as it is: no backend, no
            # new log files, nothing rewritten
            self.finished = resumed and self.steps >= cfg.step_budget
            self.video = None
            if self.finished:
                self.log = None
                return
            if resumed:
                print(f"resuming {self.dir} at generation {self.generation}, {self.steps} steps", flush=True)
            if cfg.log.video_every:
                # its start overlaps ours; a machine that cannot render stops the run below,
                # before any compute and before run.json
                self.video = VideoRecorder(self.dir / "tb", cfg.task.name, cfg.reward.name, cfg.noise,
                                           weights=cfg.reward.weights).launch()
            if backend is None:
                backend = make_backend(cfg)
            self.backend = backend
            if self.video is not None:
                if cfg.log.tensorboard:   # the run log's slow import, while the worker starts
                    import torch.utils.tensorboard  # noqa: F401
                self.video.wait_ready()
            if run_json is not None:
                _run_json(cfg, self.dir, run_json)
            self.log = RunLog(self.dir, self._hparams(), tensorboard=cfg.log.tensorboard,
                              resume_generation=self.generation if resumed else None)
        except BaseException:
            if getattr(self, "video", None) is not None:
                self.video.close()
            if self.backend is not None:
                self.backend.close()
            self._lock.release()
            raise

    def close(self) -> None:
        """Close the run log, the video worker and the backend, and unlock the directory."""
        try:
            if self.log is not None:
                self.log.close()
            if self.video is not None:
                self.video.close()
                if self.cfg.log.console and self.video.clips:
                    print(f"{self.video.clips} clips in TensorBoard ({self.video.TAG}), "
                          f"{self.video.render_seconds:.1f} s of rendering beside the training")
            if self.backend is not None:
                self.backend.close()
        finally:
            self._lock.release()

    # -- state ----------------------------------------------------------------------------
    def _hparams(self):
        # TensorBoard's hparams: these keys of the config, by their command-line names (the
        # two `.name` keys as `task` and `reward`); noise.action_max (null or a number) as text
        keys = flatten(self.cfg.to_dict())
        names = HPARAMS + (IV_TARGET_HPARAMS if self.amplitude is not None else ())
        return {k.removesuffix(".name"): (str(keys[k]) if k == "noise.action_max" else keys[k]) for k in names}

    def state_dict(self):
        state = {"config": self.cfg.to_dict(), "es": self.es.state_dict(),
                 "normalizer": self.normalizer.state_dict(), "rng": self.rng.bit_generator.state,
                 **{key: getattr(self, key) for key in _COUNTERS}}
        if self.amplitude is not None:
            state["noise_amplitude"] = self.amplitude
        return state

    def _maybe_resume(self) -> bool:
        state = ckpt.load_checkpoint(self.dir / "checkpoint.pt")
        if state is None:
            return False
        path = self.dir / "checkpoint.pt"
        try:
            saved = TrainConfig.from_dict(state["config"])
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise ckpt.CheckpointError(f"{path} holds a configuration mjvar cannot use ({' '.join(str(e).split())}); "
                                       "start a fresh run in another directory, or resume from an intact copy") from None
        changed = saved.differences(self.cfg)
        if changed:
            raise ckpt.CheckpointError(f"{self.dir}/checkpoint.pt was written with another configuration "
                                       f"({', '.join(changed)} differ); resume it with its own (python -m "
                                       "mjvar.train resume=DIR), or give this run another directory")
        # the whole state checked before any of it is used, and before the run log is rewritten
        ckpt.check_state(path, state, self.cfg)
        try:
            self.es.load_state_dict(state["es"])
            self.normalizer.load_state_dict(state["normalizer"])
            self.rng.bit_generator.state = state["rng"]
        except (ValueError, TypeError, RuntimeError) as e:
            raise ckpt.CheckpointError(f"{path}: {' '.join(str(e).split())}; the checkpoint was altered: start a "
                                       "fresh run in another directory, or resume from an intact copy") from None
        for key in _COUNTERS:
            setattr(self, key, state[key])
        if self.amplitude is not None:
            if "noise_amplitude" not in state:
                raise ckpt.CheckpointError(f"{self.dir}/checkpoint.pt has no noise_amplitude, which "
                                           "noise.schedule=iv_target keeps in it; the checkpoint was altered")
            self.amplitude = float(state["noise_amplitude"])
        return True

    def save_checkpoint(self):
        ckpt.save_checkpoint(self.dir / "checkpoint.pt", self.state_dict())

    # -- one generation ---------------------------------------------------------------------
    def generation_step(self) -> dict:
        cfg, t0 = self.cfg, time.perf_counter()
        progress = self.steps / cfg.step_budget
        # iv_target: this generation's variations, noise.scheduled at the current amplitude
        level = self.amplitude
        noise = None if level is None else with_amplitude(cfg.noise, cfg.noise.scheduled, level)
        population = self.es.ask()
        P, k = cfg.es.pop_size, cfg.es.episodes
        seeds = _pair_seeds(self.rng, P, k)
        res = self.backend.evaluate(population, self.normalizer, seeds, progress, noise=noise)
        fitness = res.fitness
        self.steps += res.steps
        self.diverged += int(res.diverged.sum())
        es_info = self.es.tell(fitness)
        if not np.all(np.isfinite(self.es.center)):
            raise TrainingDiverged(
                f"the ES centre became NaN or inf at generation {self.generation + 1} (es.lr={cfg.es.lr:g}, "
                f"es.sigma={cfg.es.sigma:g}): the update is too large; lower es.lr")

        # The IV re-evaluation (fresh variations, same population and normaliser, steps
        # not counted) and the post-evaluation of the generation's best share one batch:
        # the post-evaluation's few episodes then ride along instead of running alone.
        best = int(np.argmax(fitness))
        post_seeds = posteval_seeds(cfg, self.generation, self.rng)
        iv_rows = iv_seeds(cfg, self.generation) if cfg.iv.enabled else np.zeros((0, k), np.int64)
        params, seeds2, record = iv_and_posteval_batch(population, best, iv_rows, post_seeds, k)
        both = self.backend.evaluate(params, self.normalizer, seeds2, progress, noise=noise, record_obs=record)
        self.diverged += int(both.diverged.sum())
        post_steps = int(both.lengths[record].sum())
        self.steps += post_steps
        posteval = float(both.returns[record][seeds2[record] >= 0].mean())
        iv = float("nan")
        if cfg.iv.enabled:
            self.iv_steps += both.steps - post_steps
            iv = impact_of_variations(fitness, both.returns[~record].mean(axis=1))
            if level is not None:
                self.amplitude = iv_target_update(cfg.noise, level, snr(iv))

        if posteval > self.best_posteval:
            self.best_posteval = posteval
            ckpt.save_controller(self.dir / "best.npz", ckpt.Controller(
                task=cfg.task.name, reward=cfg.reward.name, hidden=cfg.task.hidden, params=population[best].copy(),
                normalizer=self.normalizer.copy(), noise=cfg.noise,
                meta={"posteval": posteval, "generation": self.generation, "steps": self.steps,
                      "fitness": float(fitness[best]), "seed": cfg.es.seed,
                      **({} if level is None else {"noise_amplitude": level})},
                reward_alive=cfg.reward.alive, reward_stall=cfg.reward.stall))
        self.normalizer.update(both.observations)

        self.generation += 1
        dt = time.perf_counter() - t0
        self.wall_s += dt
        ran = cfg.noise if noise is None else noise
        sig = action_sigma(ran, np.arange(EPISODE_STEPS), progress)
        row = {"generation": self.generation, "steps": self.steps, "iv_steps": self.iv_steps,
               "wall_s": self.wall_s,
               "fitness_best": float(fitness.max()), "fitness_mean": float(fitness.mean()),
               "fitness_median": float(np.median(fitness)), "fitness_worst": float(fitness.min()),
               "posteval": posteval, "best_posteval": self.best_posteval,
               "iv": iv, "snr": snr(iv) if cfg.iv.enabled else float("nan"),
               "action_sigma": float(sig.mean()), "init_noise": ran.init,
               "mean_length": float(res.lengths.mean()), "diverged": self.diverged,
               "steps_per_s": (res.steps + both.steps) / dt,
               "grad_norm": float(es_info["grad_norm"]), "update_norm": float(es_info["update_norm"])}
        if level is not None:
            row["noise_amplitude"] = level
        if ran.body:   # the body and surface variations' amplitudes of this generation
            row.update({k: ran.body_amplitude(k, progress) for k in BODY_KINDS})
        self.log.log(row)
        return row

    def run(self, stop_after: Optional[int] = None) -> dict:
        """Train until the step budget is spent (or `stop_after` more generations)."""
        cfg, done_here, row = self.cfg, 0, {}
        if self.finished:
            if cfg.log.console:
                print(f"{self.dir}: already finished ({self.generation} generations, {self.steps} steps); skipped",
                      flush=True)
            return self._result()
        bar = _ProgressBar(self.steps, cfg.step_budget) if cfg.log.console else None
        try:
            # in a Slurm job, a time limit's warning or a cancel waits for the generation's
            # end and a checkpoint (mjvar/apps/cluster.py)
            with CheckpointOnSignal() as signals:
                while self.steps < cfg.step_budget and (stop_after is None or done_here < stop_after):
                    row = self.generation_step()
                    done_here += 1
                    due = signals.take()   # noted during the generation; later ones wait for the next
                    if self.generation % cfg.log.checkpoint_every == 0 or due:
                        self.save_checkpoint()
                    if cfg.log.video_every and self.generation % cfg.log.video_every == 0:
                        self._clip()
                    if bar is not None:
                        bar.show(row)
                    signals.deliver(due)
                self.save_checkpoint()
                signals.deliver(signals.take())   # noted after the last generation's take
            if cfg.log.video_every and done_here and self.generation % cfg.log.video_every:
                self._clip()   # the end of the run
        finally:
            if bar is not None:
                bar.close()
            self.log.close()
        return self._result()

    def _result(self) -> dict:
        return {"generation": self.generation, "steps": self.steps, "best_posteval": self.best_posteval,
                "center": self.es.center, "run_dir": str(self.dir)}

    def _clip(self) -> None:
        """A clip of best.npz (the best post-evaluation so far) at the current step, rendered
        beside the training by the video worker (it reads a copy: nothing flows back)."""
        self.video.submit(self.dir / "best.npz", self.steps, self.steps / self.cfg.step_budget)


class _ProgressBar:
    """The console's progress (log.console): a tqdm bar over the step budget with the
    generation, its best fitness, its post-evaluation, the run's best post-evaluation and
    IV/SNR; tqdm adds the steps, the rate and the ETA. Live on a terminal; elsewhere (a
    log file, a Slurm job's output) the same text, one line per generation."""

    def __init__(self, steps: int, budget: int):
        from tqdm import tqdm
        self.live = sys.stdout.isatty()
        self.bar = tqdm(total=budget, initial=steps, unit=" steps", unit_scale=True, mininterval=0,
                        dynamic_ncols=True, file=sys.stdout if self.live else _Discard(),
                        bar_format=None if self.live else "{desc} | {percentage:3.0f}% | {n_fmt}/{total_fmt} "
                                                          "[{elapsed}<{remaining}, {rate_fmt}{postfix}]")

    def show(self, row: dict) -> None:
        iv = "" if math.isnan(row["iv"]) else f" | IV {row['iv']:.3f} SNR {100 * row['snr']:.0f}%"
        if "noise_amplitude" in row:
            iv += f" | amplitude {row['noise_amplitude']:.4g}"
        self.bar.set_description_str(f"gen {row['generation']}", refresh=False)
        self.bar.set_postfix_str(f"best {row['fitness_best']:.1f} | post {row['posteval']:.1f} "
                                 f"(best {row['best_posteval']:.1f}){iv}", refresh=False)
        self.bar.update(row["steps"] - self.bar.n)
        if not self.live:
            print(self.bar, flush=True)

    def close(self) -> None:
        self.bar.close()


class _Discard:
    """Where the bar draws itself when stdout is no terminal (its lines are printed instead)."""

    def write(self, text):
        pass

    def flush(self):
        pass


def train(cfg: TrainConfig, run_dir, stop_after: Optional[int] = None, run_json=None) -> dict:
    trainer = Trainer(cfg, run_dir, run_json=run_json)
    try:
        return trainer.run(stop_after=stop_after)
    finally:
        trainer.close()


def _run_json(cfg: TrainConfig, run_dir: pathlib.Path, overrides):
    import json
    d = {**cfg.to_dict(), "overrides": list(overrides)}
    text = json.dumps(d, indent=2).encode()
    atomic_write(run_dir / "run.json", lambda f: f.write(text))


def main(checked: bool = False):
    """The CLI. `checked`: the command line has been through `preflight` already (mjvar.train
    runs it before importing this module, so that a refused command never waits for torch)."""
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from mjvar.config import from_hydra
    from mjvar.apps.preflight import check_resume

    conf_dir = str(resource("conf"))
    if not checked:
        sys.argv += preflight(sys.argv[1:])

    @hydra.main(config_path=conf_dir, config_name="config", version_base="1.3")
    def _main(cfg):
        with refused_in_one_line():
            if cfg.resume:
                run_dir = pathlib.Path(cfg.resume)
                tcfg = check_resume(run_dir)   # the run's own configuration, its files agreeing
                ignored = [o for o in HydraConfig.get().overrides.task
                           if not o.startswith(("resume=", "hydra.", "hydra/"))]
                if ignored:
                    print(f"mjvar.train: resume continues with the run's own configuration; "
                          f"ignoring {' '.join(ignored)}", file=sys.stderr)
            else:
                tcfg = from_hydra(cfg)
                run_dir = pathlib.Path(HydraConfig.get().runtime.output_dir)
                run_json = list(HydraConfig.get().overrides.task)
        out = {}

        def fit():
            try:
                out.update(train(tcfg, run_dir, run_json=None if cfg.resume else run_json))
            except TrainingDiverged as e:
                print(f"mjvar.train: training stopped: {e}", file=sys.stderr)
                return 3
            except BackendLost as e:
                print(f"mjvar.train: {e} (python -m mjvar.train resume={run_dir})", file=sys.stderr)
                return 1
            except VideoUnavailable as e:
                print(f"mjvar.train: configuration error: log.video_every={tcfg.log.video_every} needs off-screen "
                      f"rendering, and {e}; install Mesa's EGL or OSMesa (scripts/setup.sh), set "
                      "MUJOCO_GL=egl or osmesa, or set log.video_every=0", file=sys.stderr)
                return 2
            return 0
        status = run_guarded("mjvar.train", fit, prefix="",
                             write_hint=f"the last checkpoint is intact: free space and continue with "
                                        f"python -m mjvar.train resume={run_dir}")
        if status:
            sys.exit(status)
        print(f"done: {out['generation']} generations, {out['steps']} steps, best post-evaluation "
              f"{out['best_posteval']:.2f}; run directory {run_dir}")
        return out["best_posteval"]

    from mjvar.tasks.dmc import hydra_options
    with hydra_options():   # task=dmc:<domain>-<task>: the suite's tasks as options of `task`
        _main()
