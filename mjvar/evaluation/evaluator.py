"""Population evaluator: every episode of a population run by the compiled kernel.

Each running episode holds a simulation slot (an MjData). A pool of `workers` threads
takes episodes from a queue and runs a block of `_BLOCK` control steps of one of them in
`mjvar/kernel/kernel.c` (observation, normaliser, controller, action noise, MuJoCo's steps,
reward, termination: no Python per control step, the GIL released), then puts it back
if it is still running; the queue serves the episodes that have run longest first, so
about one episode per thread runs at a time and a finished episode's slot, still in
cache, goes to the next one to start. Work is spread over the threads a block at a time,
so no thread waits long at the end of an evaluation, and a block's action noise is drawn
from the episode's generator only when the episode reaches it.

Exactness: the kernel performs the calls of dm_control's reset and of its legacy
`Physics.step` (mj_step2, mj_step x3, mj_step1), and the dm_control task computes its
observations and rewards with the same compiled functions; every episode depends only
on its own parameters, normaliser, seed and variations. So for the same controller,
seed and variations an episode's return and length equal the dm_control environment's,
whatever the batch composition or the number of threads.

Instruments are not part of this core: `evaluate(..., recorder=...)` takes a recorder
hook (mjvar.bench has the benchmark's), which sees each episode right after its reset and
hands the kernel a `_native.Recorder` that records what the instrument asks for (the
applied controls, the time inside MuJoCo's step calls). Training passes none.
"""
from __future__ import annotations

import concurrent.futures
import copy
import ctypes
import dataclasses
import heapq
import os
import threading
from typing import Optional, Protocol

import mujoco
import numpy as np

from mjvar.kernel import native as _native
from mjvar import rewards as R
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.tasks import bodies, robots
from mjvar.tasks.robots import RobotSpec
from mjvar.variations import EPISODE_STEPS, EpisodeDraws, NoiseConfig, action_sigma

# control steps a thread runs of one episode before it takes the next from the queue
_BLOCK = 50
_ref = ctypes.byref


class Recorder(Protocol):
    """An instrument's hook into `PopulationEvaluator.evaluate`."""

    def begin(self, sim: int, model: mujoco.MjModel, data: mujoco.MjData) -> Optional[_native.Recorder]:
        """Called by a worker thread right after simulation `sim` (episode e of individual
        i is e*P + i) was reset into `data`; returns the kernel's record of this episode
        (kept alive by the recorder until the call returns), or None."""


@dataclasses.dataclass
class EvalResult:
    returns: np.ndarray      # [P, k] episode returns
    lengths: np.ndarray      # [P, k] episode lengths (control steps)
    diverged: np.ndarray     # [P, k] bool: episode ended by a physics divergence
    observations: Optional[np.ndarray] = None  # [sum(lengths), obs] raw obs when recorded

    @property
    def fitness(self) -> np.ndarray:
        """Mean return over each individual's episodes; a diverged episode keeps the
        return it had earned when it was stopped, so NaN never reaches the ranking."""
        return self.returns.mean(axis=1)

    @property
    def steps(self) -> int:
        return int(self.lengths.sum())


def batch(params, seeds, record_obs, num_params: int):
    """An evaluation call's arguments checked and shaped: (params [P, D] float64, seeds
    [P, k] int64, the rows whose observations are recorded [P] bool); ValueError naming
    the shape that does not fit. Both evaluators' (this one and mjvar.evaluation.generic)."""
    params = np.ascontiguousarray(np.atleast_2d(np.asarray(params, dtype=np.float64)))
    seeds = np.asarray(seeds, dtype=np.int64)
    if seeds.ndim == 1:
        seeds = seeds[:, None]
    P = seeds.shape[0]
    if params.shape != (P, num_params):
        raise ValueError(f"params has shape {params.shape}, expected ({P}, {num_params}) for {P} rows of seeds")
    if isinstance(record_obs, (bool, np.bool_)):
        return params, seeds, np.full(P, bool(record_obs))
    rows = np.asarray(record_obs, dtype=bool)
    if rows.shape != (P,):
        raise ValueError(f"record_obs must be a bool or a mask of {P} rows, got shape {rows.shape}")
    return params, seeds, rows


class PopulationEvaluator:
    """Evaluate [P, D] controller parameters on [P, k] episode seeds; `weights`
    (mjvar.rewards.RewardWeights, None: the robot's own) set the reward set's alive bonus
    and stall weight."""

    def __init__(self, spec: RobotSpec, reward: str, noise: NoiseConfig, policy: MLPPolicy,
                 workers: int = 0, max_steps: int = EPISODE_STEPS,
                 weights: Optional[R.RewardWeights] = None):
        self.spec = spec
        self.reward = R.check_reward_set(reward)
        self.weights = weights or R.RewardWeights()
        self.noise = noise
        self.policy = policy
        self.workers = int(workers) or (os.cpu_count() or 1)
        self.max_steps = int(max_steps)
        self.model = mujoco.MjModel.from_xml_path(str(spec.xml_path))
        self.layout = robots.RobotLayout(spec, self.model)
        self._lib = _native.lib()
        self._robot = robots.make_robot(spec, self.layout, self.model, self.reward, self.weights)
        self.bodies = bodies.BodyVariation(self.model, spec.xml_path)
        # simulation slots (an MjData and the kernel's view of it), reused by one episode
        # after another and across calls; `_free` lists the idle ones. An episode with body
        # variations runs on its slot's own copy of the model (`_models`, made on first
        # need), which it sets up from the nominal values; the others on the nominal model
        self._datas: list = []
        self._sims: list = []
        self._models: list = []
        self._changed: list = []   # per slot model: the arrays its last episode changed
        self._free: list = []
        self._slot_lock = threading.Lock()
        self._pool: Optional[concurrent.futures.ThreadPoolExecutor] = None

    def _take_slot(self) -> int:
        """An idle simulation slot (the most recently freed: its memory is still in cache)."""
        with self._slot_lock:
            if self._free:
                return self._free.pop()
            d = mujoco.MjData(self.model)
            self._datas.append(d)
            self._sims.append(_native.make_sim(d))
            self._models.append(None)
            self._changed.append(())
            return len(self._datas) - 1

    def _varied_model(self, slot: int, factors: dict) -> mujoco.MjModel:
        """Slot `slot`'s own model, set up for an episode with body `factors`."""
        if self._models[slot] is None:
            self._models[slot] = copy.copy(self.model)
        model = self._models[slot]
        self._changed[slot] = self.bodies.apply(model, self._datas[slot], factors, self._changed[slot])
        return model

    def _release_slot(self, slot: int):
        with self._slot_lock:
            self._free.append(slot)

    def close(self):
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        self._datas, self._sims, self._free, self._models, self._changed = [], [], [], [], []

    def evaluate(self, params: np.ndarray, normalizer: Normalizer, seeds: np.ndarray,
                 progress: float = 0.0, noise: Optional[NoiseConfig] = None,
                 record_obs: bool = False, recorder: Optional[Recorder] = None) -> EvalResult:
        """Run episode e of individual i from seed seeds[i, e]; returns [P, k] results.

        A negative seed means "no episode" (length 0, return 0): rows of different
        episode counts can share one call. `record_obs` is a bool (all episodes) or a
        boolean mask over the P rows whose observations to return, ordered by (step,
        simulation), simulation e*P + i being episode e of individual i. `recorder`: an
        instrument's hook (`Recorder`), None in training.
        """
        params, seeds, record_rows = batch(params, seeds, record_obs, self.policy.num_params)
        P, k = seeds.shape
        noise = self.noise if noise is None else noise
        T = self.max_steps
        owner = np.tile(np.arange(P), k)          # simulation e*P + i: episode e of individual i
        episode_seeds = seeds.T.reshape(-1)
        run = _Run(self, params, owner, episode_seeds, noise, progress, normalizer, record_rows[owner],
                   recorder)
        live = [int(i) for i in np.flatnonzero(episode_seeds >= 0)]
        todo = _Queue(live)
        threads = min(self.workers, max(1, len(live)))
        if threads == 1:
            run.work(todo)
        else:
            if self._pool is None:
                self._pool = concurrent.futures.ThreadPoolExecutor(self.workers, thread_name_prefix="mjvar-eval")
            for f in [self._pool.submit(run.work, todo) for _ in range(threads)]:
                f.result()

        ep = run.episodes
        returns = np.array([e.ret for e in ep])
        lengths = np.array([e.t for e in ep], dtype=np.int64)
        diverged = np.array([bool(e.diverged) for e in ep])
        obs = None
        if run.obs_log is not None:   # ordered by (step, simulation)
            steps = lengths[run.rec_sims]
            mask = np.arange(T)[:, None] < steps[None, :]
            obs = run.obs_log.transpose(1, 0, 2)[mask]
        return EvalResult(returns.reshape(k, P).T.copy(), lengths.reshape(k, P).T.copy(),
                          diverged.reshape(k, P).T.copy(), obs)


class _Run:
    """The episodes of one evaluation call, and a worker thread's loop over them.

    Everything per episode (its generator, posture, controller addresses, reset) is set
    up by the worker thread that first takes it, so the calling thread does no per-episode
    work while the others wait."""

    def __init__(self, ev: PopulationEvaluator, params, owner, episode_seeds, noise, progress, normalizer,
                 record_sims, recorder):
        n, T, model = len(owner), ev.max_steps, ev.model
        self.ev, self.T, self.noise, self.progress = ev, T, noise, progress
        self.owner, self.seeds = owner, episode_seeds
        o, h, a = ev.policy.obs_size, ev.policy.hidden, ev.policy.act_size
        self.nu = a
        self.scratch_size = o + h + 2 * a + _native.max_terms()
        self.slot = [-1] * n        # each running episode's simulation slot
        # arrays the kernel reads through raw addresses: kept alive by this object
        self.sigma = np.ascontiguousarray(action_sigma(noise, np.arange(T), progress), dtype=np.float64)
        self.mean = np.ascontiguousarray(normalizer.mean, dtype=np.float64)
        self.std = np.ascontiguousarray(normalizer.std, dtype=np.float64)
        self.params = params
        self.ctx = _native.Ctx(model=model._address, **_native.mujoco_functions(),
                               nsub=robots.N_SUBSTEPS, hidden=h, norm_mean=self.mean.ctypes.data,
                               norm_std=self.std.ctypes.data, norm_clip=normalizer.clip,
                               sigma=self.sigma.ctypes.data)
        self.row_bytes = params.strides[0]
        self.offsets = [int(x) for x in np.cumsum([0, o * h, h, h * a]) * params.itemsize]
        self.rec_sims = np.flatnonzero(record_sims)
        self.obs_log = np.zeros((self.rec_sims.size, T, o)) if self.rec_sims.size else None
        self.rec_slot = {int(s): j for j, s in enumerate(self.rec_sims)}
        self.recorder = recorder
        self.episodes = [_native.Episode() for _ in range(n)]   # a negative seed's stays empty
        self.draws = [None] * n
        self.ctxs = [self.ctx] * n   # an episode with body variations: its slot model's own
        self.body_plan = ev.bodies.plan(noise)

    def _begin(self, i: int):
        ev, e, lay = self.ev, self.episodes[i], self.ev.layout
        d = self.draws[i] = EpisodeDraws(int(self.seeds[i]), self.nu, self.noise.init_dist, self.body_plan)
        p = self.params.ctypes.data + int(self.owner[i]) * self.row_bytes
        e.W1, e.b1, e.W2, e.b2 = (p + off for off in self.offsets)
        if i in self.rec_slot:
            e.obs_log = self.obs_log[self.rec_slot[i]].ctypes.data
        qpos = lay.initial_qpos(self.noise, d.init_unit)
        s = self.slot[i] = ev._take_slot()
        model = ev.model
        factors = ev.bodies.factors(self.noise, d.body_units, self.progress)
        if factors:
            model = ev._varied_model(s, factors)
            ctx = self.ctxs[i] = _native.Ctx.from_buffer_copy(self.ctx)
            ctx.model = model._address
        ev._lib.mjv_episode_begin(_ref(ev._robot), _ref(self.ctxs[i]), _ref(ev._sims[s]), _ref(e), qpos.ctypes.data)
        if self.recorder is not None:
            rec = self.recorder.begin(i, model, ev._datas[s])
            e.rec = None if rec is None else ctypes.addressof(rec)

    def _block(self, i: int, scratch) -> bool:
        """Run the next block of episode i; True while it has steps left."""
        if self.draws[i] is None:
            self._begin(i)
        ev, e = self.ev, self.episodes[i]
        t_end = min(e.t + _BLOCK, self.T)
        unit = self.draws[i].action(t_end - e.t)
        done = ev._lib.mjv_episode_steps(_ref(ev._robot), _ref(self.ctxs[i]), _ref(ev._sims[self.slot[i]]), _ref(e),
                                         t_end, unit.ctypes.data, scratch.ctypes.data)
        if done or e.t >= self.T:
            ev._release_slot(self.slot[i])
            return False
        return True

    def work(self, todo: "_Queue"):
        """A worker's loop: blocks of queued episodes until the queue is empty."""
        scratch = np.empty(self.scratch_size)
        while True:
            i = todo.get()
            if i is None:
                return
            if self._block(i, scratch):
                todo.put(self.episodes[i].t, i)


class _Queue:
    """The episodes waiting for their next block, those that have run longest first.

    An episode that has survived many steps is likely to run many more; serving those
    first lets the long episodes finish early, so the end of a call is made of short
    fresh episodes that both threads share, not of one long episode running alone."""

    def __init__(self, ids):
        self._heap = [(0, i) for i in ids]   # (-steps done, episode): a min-heap
        self._lock = threading.Lock()

    def get(self):
        with self._lock:
            return heapq.heappop(self._heap)[1] if self._heap else None

    def put(self, steps: int, i: int):
        with self._lock:
            heapq.heappush(self._heap, (-steps, i))

