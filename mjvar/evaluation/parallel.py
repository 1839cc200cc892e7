"""Where evaluations run: this machine's cores (local) or a Ray cluster (ray).

Both backends return the same `EvalResult` for the same inputs, bit for bit: every
episode's result depends only on its parameters, normaliser and episode seed, never on
which process, thread or batch evaluated it.
"""
from __future__ import annotations

import sys
import time
from typing import Optional

import numpy as np

from mjvar.evaluation.evaluator import EvalResult, PopulationEvaluator
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.rewards import RewardWeights
from mjvar.tasks import get_spec
from mjvar.variations import NoiseConfig


class LocalBackend:
    """One process; the evaluator's thread pool over `workers` cores (0: all). `task`: a
    task name or spec (mjvar.tasks.get_spec). `weights`: the run's reward.alive /
    reward.stall (mjvar.rewards.RewardWeights; None: the robot's)."""

    def __init__(self, task: str, reward: str, noise: NoiseConfig, hidden: int, workers: int = 0,
                 weights: Optional[RewardWeights] = None, generic: bool = False):
        spec = get_spec(task)
        self.policy = MLPPolicy(spec.obs_size, spec.act_size, hidden)
        self.evaluator = evaluator_for(spec, generic)(spec, reward, noise, self.policy, workers=workers,
                                                      weights=weights)

    def evaluate(self, params, normalizer: Normalizer, seeds, progress: float = 0.0,
                 noise: Optional[NoiseConfig] = None, record_obs: bool = False) -> EvalResult:
        return self.evaluator.evaluate(params, normalizer, seeds, progress=progress, noise=noise,
                                       record_obs=record_obs)

    def close(self):
        self.evaluator.close()


def evaluator_for(spec, generic: bool = False):
    """The evaluator of a task: the compiled kernel's (PopulationEvaluator) for the robots
    of its family, the generic path (GenericEvaluator: the task's dm_control environment
    stepped in Python) for a dm_control suite task, or for any task with `generic`."""
    from mjvar.tasks.robots import RobotSpec
    if generic or not isinstance(spec, RobotSpec):
        from mjvar.evaluation.generic import GenericEvaluator
        return GenericEvaluator
    return PopulationEvaluator


class BackendLost(RuntimeError):
    """The distributed backend lost more workers than it replaces."""


class RayBackend:
    """Population chunks evaluated by Ray actors, one `PopulationEvaluator` each.

    address=None starts a private local Ray instance (Ray's "local": never a cluster that
    is already running, whatever RAY_ADDRESS or `ray start` say); "auto" joins the cluster
    that `ray start --head` started on this machine; host:port joins that cluster. Each
    actor uses `workers_per_actor` evaluation threads.

    An actor that dies (its node lost, its process killed) is dropped: the chunks it held
    re-run on the surviving actors at once, and a replacement is asked for, which joins the
    pool when the cluster has a free CPU for it (a cluster without one never stalls the
    run). With no actor left, the run waits up to REPLACE_TIMEOUT_S for a replacement, then
    stops with BackendLost; so it does after MAX_LOST_ACTORS lost actors in a run. Either
    way its checkpoint is intact, and the results do not depend on which actor ran what.
    """

    MAX_LOST_ACTORS = 3
    REPLACE_TIMEOUT_S = 60.0

    def __init__(self, task: str, reward: str, noise: NoiseConfig, hidden: int, address=None,
                 actors: int = 0, workers_per_actor: int = 1, weights: Optional[RewardWeights] = None):
        try:
            import ray
        except ImportError as e:
            raise ValueError("parallel.backend=ray needs Ray: pip install 'mjvar[ray]'") from e
        self.ray = ray
        if not ray.is_initialized():
            ray.init(address=address or "local", include_dashboard=False, log_to_driver=False,
                     ignore_reinit_error=True)
        n = actors or max(1, int(ray.cluster_resources().get("CPU", 1)) // max(1, workers_per_actor))
        spec = get_spec(task)
        self.policy = MLPPolicy(spec.obs_size, spec.act_size, hidden)
        remote = ray.remote(num_cpus=workers_per_actor)(_EvalActor)
        # the spec itself, not its name: an actor's process knows the built-in robots only
        self._new_actor = lambda: remote.remote(spec, reward, noise, hidden, workers_per_actor, weights)
        self.actors = []
        self.pending = []          # (actor, its ready() reference): actors not yet running
        self.lost_actors = 0
        for _ in range(n):
            self._ask_replacement()
        # the actors the cluster can run now; one it has no CPU for joins when it has
        self._promote(timeout=self.REPLACE_TIMEOUT_S, every=True)

    # -- the pool ---------------------------------------------------------------------------
    def _lose(self, actor) -> None:
        """`actor` died: drop it, count it, ask for a replacement."""
        if not any(a is actor for a in self.actors):
            return                  # already dropped (it held more than one chunk)
        self.actors = [a for a in self.actors if a is not actor]
        self._count_loss()
        print(f"mjvar: Ray lost an evaluation actor ({self.lost_actors} in this run); its chunks re-run on "
              f"the {len(self.actors)} surviving actors, and a replacement joins when the cluster has a "
              "free CPU", file=sys.stderr, flush=True)
        self._ask_replacement()

    def _count_loss(self) -> None:
        self.lost_actors += 1
        if self.lost_actors > self.MAX_LOST_ACTORS:
            raise BackendLost(f"Ray lost {self.lost_actors} evaluation actors in this run (at most "
                              f"{self.MAX_LOST_ACTORS} are replaced): check the cluster's nodes "
                              "and memory, then resume the run from its checkpoint")

    def _ask_replacement(self) -> None:
        actor = self._new_actor()
        self.pending.append((actor, actor.ready.remote()))

    def _promote(self, timeout: float = 0.0, every: bool = False) -> None:
        """Pending actors that are running join the pool (waiting up to `timeout` s for one,
        or with `every`, for all of them)."""
        if not self.pending:
            return
        refs = [ref for _, ref in self.pending]
        ready, _ = self.ray.wait(refs, num_returns=len(refs) if every else 1, timeout=timeout)
        ready_ids = {r.hex() for r in ready}
        still = []
        for actor, ref in self.pending:
            if ref.hex() not in ready_ids:
                still.append((actor, ref))
                continue
            try:
                self.ray.get(ref)
                self.actors.append(actor)
                if self.lost_actors:
                    print(f"mjvar: a replacement Ray actor joined ({len(self.actors)} actors)", file=sys.stderr,
                          flush=True)
            except self.ray.exceptions.RayActorError:
                self._count_loss()
                self._ask_replacement()
        self.pending = still

    def _some_actor(self, j: int):
        """The actor for job j; with none left, wait for a replacement (BackendLost after
        REPLACE_TIMEOUT_S)."""
        deadline = time.monotonic() + self.REPLACE_TIMEOUT_S
        while not self.actors:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BackendLost(f"Ray lost every evaluation actor and no replacement started within "
                                  f"{self.REPLACE_TIMEOUT_S:g} s (the cluster has no free CPU for one): "
                                  "check the cluster's nodes, then resume the run from its checkpoint")
            self._promote(timeout=min(left, 5.0))
        return self.actors[j % len(self.actors)]

    # -- evaluation -------------------------------------------------------------------------
    def evaluate(self, params, normalizer: Normalizer, seeds, progress: float = 0.0,
                 noise: Optional[NoiseConfig] = None, record_obs=False) -> EvalResult:
        params = np.atleast_2d(params)
        seeds = np.asarray(seeds)
        if seeds.ndim == 1:
            seeds = seeds[:, None]
        P = len(params)
        record = np.full(P, bool(record_obs)) if np.ndim(record_obs) == 0 else np.asarray(record_obs, bool)
        self._promote()
        self._some_actor(0)
        # rows whose observations are wanted go to one actor together, so the
        # observations come back in the order the local backend gives them
        rec_rows, other = np.flatnonzero(record), np.flatnonzero(~record)
        chunks = [c for c in np.array_split(other, min(len(self.actors), max(len(other), 1))) if len(c)]
        jobs = [(c, False) for c in chunks] + ([(rec_rows, True)] if len(rec_rows) else [])
        norm_state = normalizer.state_dict()
        owners = [self._some_actor(j) for j in range(len(jobs))]
        submit = lambda j: owners[j].evaluate.remote(   # noqa: E731
            params[jobs[j][0]], norm_state, seeds[jobs[j][0]], progress, noise, jobs[j][1])
        futures = [submit(j) for j in range(len(jobs))]
        parts = [None] * len(jobs)
        for j in range(len(jobs)):
            while parts[j] is None:
                try:
                    parts[j] = self.ray.get(futures[j])
                except self.ray.exceptions.RayActorError:
                    # a lost actor: a surviving one re-runs the chunk; the chunk's episodes
                    # depend only on their seeds, so the results are the same
                    self._lose(owners[j])
                    owners[j] = self._some_actor(j)
                    futures[j] = submit(j)
        k = seeds.shape[1]
        returns, lengths = np.zeros((P, k)), np.zeros((P, k), dtype=np.int64)
        diverged = np.zeros((P, k), dtype=bool)
        obs = None
        for (c, rec), part in zip(jobs, parts):
            returns[c], lengths[c], diverged[c] = part.returns, part.lengths, part.diverged
            if rec:
                obs = part.observations
        return EvalResult(returns, lengths, diverged, obs)

    def close(self):
        for a in self.actors + [a for a, _ in self.pending]:
            self.ray.kill(a)
        self.actors, self.pending = [], []


class _EvalActor:
    def __init__(self, task, reward, noise, hidden, workers, weights=None):
        self.backend = LocalBackend(task, reward, noise, hidden, workers, weights=weights)
        self.size = self.backend.policy.obs_size

    def ready(self):
        return True

    def evaluate(self, params, norm_state, seeds, progress, noise, record_obs):
        norm = Normalizer(self.size)
        norm.load_state_dict(norm_state)
        return self.backend.evaluate(params, norm, seeds, progress, noise, record_obs)


def make_backend(cfg) -> "LocalBackend | RayBackend":
    """The backend a TrainConfig asks for (its `parallel` section)."""
    p = cfg.parallel
    if p.backend == "ray":
        return RayBackend(cfg.task.name, cfg.reward.name, cfg.noise, cfg.task.hidden, address=p.address,
                          actors=p.ray_tasks, workers_per_actor=1, weights=cfg.reward.weights)
    return LocalBackend(cfg.task.name, cfg.reward.name, cfg.noise, cfg.task.hidden, workers=p.workers,
                        weights=cfg.reward.weights)
