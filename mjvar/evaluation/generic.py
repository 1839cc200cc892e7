"""The generic evaluation path: each episode in its task's own dm_control environment,
stepped in Python, the episodes spread over a thread pool.

Any task `mjvar.tasks.load` makes runs here: a dm_control suite task (`dmc:walker-walk`,
which has no compiled kernel) as well as the kernel's robots. Each thread keeps its own
environment; an episode is set up by forcing its episode seed
(`task.next_episode_seed`), so its result depends only on its parameters, normaliser
and seed, never on the thread or the batch. MuJoCo releases the GIL inside `mj_step`;
the controller, the normaliser and dm_control's step bookkeeping hold it
(tests/test_dmc.py and `python -m mjvar.bench task=hopper generic=true` measure what the
threads gain).

On a kernel robot this path gives the kernel evaluator's returns, lengths and recorded
observations bit for bit: the dm_control task computes its observations and rewards with
the kernel's own compiled functions, performs the same MuJoCo calls, and the controller
and normaliser in numpy compute what the kernel's C computes (tests/test_dmc.py).
Divergence is the one place they may part: the kernel stops an episode at a non-finite
state inside a step, the task raises dm_control's PhysicsError after the step; both keep
the return earned before it (flagged `diverged`).
"""
from __future__ import annotations

import concurrent.futures
import os
import threading
from typing import Optional

import numpy as np

from mjvar.evaluation.evaluator import EvalResult, batch
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.rewards import RewardWeights
from mjvar.variations import EPISODE_STEPS, NoiseConfig


class GenericEvaluator:
    """Evaluate [P, D] controller parameters on [P, k] episode seeds in the task's
    dm_control environment (the same interface as `PopulationEvaluator`)."""

    def __init__(self, spec, reward: str, noise: NoiseConfig, policy: MLPPolicy, workers: int = 0,
                 max_steps: int = EPISODE_STEPS, weights: Optional[RewardWeights] = None):
        from mjvar import tasks
        self.spec, self.reward, self.noise, self.policy = spec, reward, noise, policy
        self.weights = weights or RewardWeights()
        self.workers = int(workers) or (os.cpu_count() or 1)
        self.max_steps = int(max_steps)
        self._make = lambda: tasks.load(spec, reward=reward, noise=noise, reward_alive=self.weights.alive,
                                        reward_stall=self.weights.stall)
        self._make().close()   # refuses a bad task, reward or noise now, before any episode
        self._local = threading.local()
        self._pool: Optional[concurrent.futures.ThreadPoolExecutor] = None

    def _env(self):
        env = getattr(self._local, "env", None)
        if env is None:
            env = self._local.env = self._make()
        return env

    def close(self):
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def episode(self, params: np.ndarray, normalizer: Normalizer, seed: int, noise: NoiseConfig,
                progress: float, record: bool):
        """One episode: (return, length, diverged, observations [length, obs] or None)."""
        from dm_control.rl import control
        env = self._env()
        env.task.noise, env.task.progress, env.task.next_episode_seed = noise, progress, int(seed)
        policy, weights = self.policy, self.policy.unflatten(params)
        ts = env.reset()
        ret, n, diverged, log = 0.0, 0, False, [] if record else None
        while n < self.max_steps and not ts.last():
            obs = ts.observation["observations"]
            if record:
                log.append(obs.copy())
            action = policy.act(weights, normalizer(obs[None]))[0]
            try:
                ts = env.step(action)
            except control.PhysicsError:
                diverged = True
                n += 1
                break
            ret += ts.reward
            n += 1
        return ret, n, diverged, (np.array(log).reshape(len(log), -1) if record else None)

    def evaluate(self, params: np.ndarray, normalizer: Normalizer, seeds: np.ndarray, progress: float = 0.0,
                 noise: Optional[NoiseConfig] = None, record_obs=False, recorder=None) -> EvalResult:
        """As `PopulationEvaluator.evaluate`: episode e of individual i from seeds[i, e] (a
        negative seed: no episode); `record_obs` a bool or a mask of rows, observations
        ordered by (step, simulation), simulation e*P + i. `recorder` (the kernel's
        instruments) must be None: there is no kernel here."""
        if recorder is not None:
            raise ValueError("the generic evaluation path has no kernel recorder; measure it without one")
        params, seeds, rows = batch(params, seeds, record_obs, self.policy.num_params)
        P, k = seeds.shape
        noise = self.noise if noise is None else noise
        owner = np.tile(np.arange(P), k)
        sims = seeds.T.reshape(-1)
        out = [(0.0, 0, False, None)] * len(sims)
        live = [int(s) for s in np.flatnonzero(sims >= 0)]

        def run(s):
            out[s] = self.episode(params[owner[s]], normalizer, sims[s], noise, progress, bool(rows[owner[s]]))

        threads = min(self.workers, max(1, len(live)))
        if threads == 1:
            for s in live:
                run(s)
        else:
            if self._pool is None:
                self._pool = concurrent.futures.ThreadPoolExecutor(self.workers, thread_name_prefix="mjvar-generic")
            for f in [self._pool.submit(run, s) for s in live]:
                f.result()
        returns = np.array([o[0] for o in out], dtype=np.float64)
        lengths = np.array([o[1] for o in out], dtype=np.int64)
        diverged = np.array([o[2] for o in out], dtype=bool)
        obs = None
        recorded = [s for s in range(len(sims)) if rows[owner[s]]]
        if recorded:   # (step, simulation) order, as the kernel evaluator's log
            T = max(1, int(lengths[recorded].max()))
            log = np.zeros((T, len(recorded), self.policy.obs_size))
            for j, s in enumerate(recorded):
                if out[s][3] is not None and len(out[s][3]):
                    log[:len(out[s][3]), j] = out[s][3]
            obs = log[np.arange(T)[:, None] < lengths[recorded][None, :]]
        return EvalResult(returns.reshape(k, P).T.copy(), lengths.reshape(k, P).T.copy(),
                          diverged.reshape(k, P).T.copy(), obs)
