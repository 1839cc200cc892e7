"""Batched population evaluator: many MuJoCo simulations stepped together.

All episodes of a population (individuals x episodes) live in `mujoco.batch.Batch`es
(one MjData per simulation, stepped on a native thread pool with the GIL released). Per
control step there is one batched observation, one batched controller forward, one
batched reward computation — the same functions the dm_control tasks call with a batch
of one — and one `Batch.step` over the live episodes. Finished episodes leave the batch.

One batch on MuJoCo's thread pool beats splitting the episodes into groups whose numpy
work overlaps the other group's physics: measured on 2 cores, the overlap lost 20-35%
to oversubscription (see README, Performance).

Exactness: `Batch.step(nstep=4, stage=VEL)` on a persistent batch performs exactly the
calls of dm_control's legacy `Physics.step` (mj_step2, mj_step x3, mj_step1), and every
per-row computation here is independent of the other rows, so for the same controller,
seed and variations an episode's return and length equal the dm_control environment's,
whatever the batch composition or the number of threads.
"""
from __future__ import annotations

import dataclasses
from typing import Optional

import mujoco
import mujoco.batch
import numpy as np

from mjvar import rewards as R
from mjvar.policy import MLPPolicy, Normalizer, runs_of
from mjvar.tasks import robots
from mjvar.tasks.robots import RobotSpec
from mjvar.variations import EPISODE_STEPS, EpisodeNoiseStream, NoiseConfig, action_sigma, init_noise

_VEL = mujoco.mjtStage.mjSTAGE_VEL.value
_ACC = mujoco.mjtStage.mjSTAGE_ACC.value
_NONE = mujoco.mjtStage.mjSTAGE_NONE.value
# control steps of action noise drawn at a time
_NOISE_BLOCK = 50
# re-gather the live rows' weights when finished episodes have cut them into more runs
# than this; for large controllers a gather costs more than many short runs (a Humanoid
# population's weights are 62 MB), so the threshold grows with their size
_MAX_RUNS = 2
_RUN_COST_ELEMENTS = 200_000   # weight elements a gather may copy per extra run it saves


@dataclasses.dataclass
class EvalResult:
    returns: np.ndarray      # [P, k] episode returns
    lengths: np.ndarray      # [P, k] episode lengths (control steps)
    diverged: np.ndarray     # [P, k] bool: episode ended by a physics divergence
    observations: Optional[np.ndarray] = None  # [sum(lengths), obs] raw obs when recorded
    # with record_controls (for the benchmark's open-loop replay): the state after reset
    # [P*k, nstate] (mjSTATE_FULLPHYSICS) and the applied controls [P*k, T, nu]
    initial_state: Optional[np.ndarray] = None
    controls: Optional[np.ndarray] = None

    @property
    def fitness(self) -> np.ndarray:
        """Mean return over each individual's episodes; a diverged episode keeps the
        return it had earned when it was stopped, so NaN never reaches the ranking."""
        return self.returns.mean(axis=1)

    @property
    def steps(self) -> int:
        return int(self.lengths.sum())


class PopulationEvaluator:
    """Evaluate [P, D] controller parameters on [P, k] episode seeds."""

    def __init__(self, spec: RobotSpec, reward: str, noise: NoiseConfig, policy: MLPPolicy,
                 workers: int = 0, max_steps: int = EPISODE_STEPS):
        self.spec = spec
        self.reward = R.check_reward_set(reward)
        self.noise = noise
        self.policy = policy
        self.workers = int(workers)
        self.max_steps = int(max_steps)
        self.model = mujoco.MjModel.from_xml_path(str(spec.xml_path))
        self.layout = robots.RobotLayout(spec, self.model)
        self._batch: Optional[mujoco.batch.Batch] = None

    def _get_batch(self, n: int) -> mujoco.batch.Batch:
        if self._batch is None or self._batch.nsim < n:
            self._batch = mujoco.batch.Batch(self.model, n, self.workers, persistent=True)
        return self._batch

    def close(self):
        self._batch = None

    def evaluate(self, params: np.ndarray, normalizer: Normalizer, seeds: np.ndarray,
                 progress: float = 0.0, noise: Optional[NoiseConfig] = None,
                 record_obs: bool = False, record_controls: bool = False) -> EvalResult:
        """Run episode e of individual i from seed seeds[i, e]; returns [P, k] results.

        A negative seed means "no episode" (length 0, return 0): rows of different
        episode counts can share one call. `record_obs` is a bool (all episodes) or a
        boolean mask over the P rows whose observations to return, ordered by (step,
        simulation).
        """
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        seeds = np.asarray(seeds, dtype=np.int64)
        if seeds.ndim == 1:
            seeds = seeds[:, None]
        P, k = seeds.shape
        if params.shape != (P, self.policy.num_params):
            raise ValueError(f"params has shape {params.shape}, expected ({P}, {self.policy.num_params}) "
                             f"for {P} rows of seeds")
        noise = self.noise if noise is None else noise
        n, T = P * k, self.max_steps
        # episode-major layout: simulation e*P + i is episode e of individual i, so the
        # controller sees k runs of consecutive individuals and needs no weight gather
        owner = np.tile(np.arange(P), k)
        if isinstance(record_obs, (bool, np.bool_)):
            record_rows = np.full(P, bool(record_obs))
        else:
            record_rows = np.asarray(record_obs, dtype=bool)
            if record_rows.shape != (P,):
                raise ValueError(f"record_obs must be a bool or a mask of {P} rows, got shape {record_rows.shape}")
        record_sims = record_rows[owner]
        episode_seeds = seeds.T.reshape(-1)
        sigma = action_sigma(noise, np.arange(T), progress)
        g = _Episodes(self, self._get_batch(n), owner, params,
                   EpisodeNoiseStream(episode_seeds, self.spec.act_size, noise.init_dist), noise,
                   sigma, normalizer, record_sims, record_controls)
        while g.pre_step():
            g.step()
            g.post_step()

        returns, lengths, diverged = g.returns, g.lengths, g.diverged
        obs = None
        if record_sims.any():  # ordered by (step, simulation)
            obs = np.concatenate(g.obs_log + [np.zeros((0, self.spec.obs_size))])
        init = ctrls = None
        if record_controls:
            init, ctrls = _to_individual(g.initial_state, P, k), _to_individual(g.controls, P, k)
        return EvalResult(returns.reshape(k, P).T.copy(), lengths.reshape(k, P).T.copy(),
                          diverged.reshape(k, P).T.copy(), obs, init, ctrls)


class _Episodes:
    """The simulations of one evaluation and their per-step work."""

    def __init__(self, ev: PopulationEvaluator, batch, owner, params, draws, noise, sigma,
                 normalizer, record_obs, record_controls):
        n = len(owner)
        self.ev, self.batch, self.n, self.t = ev, batch, n, 0
        self.T = ev.max_steps
        self.normalizer, self.sigma = normalizer, sigma
        self.draws = draws
        self.unit = None            # [block steps, live episodes, nu], refilled every block
        lay = ev.layout
        self.full = None if n == batch.nsim else np.arange(n, dtype=np.int32)
        batch.reset(self.full, stage=_NONE)
        self.qpos, self.qvel, self.ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
        self.qpos[:n] = lay.home_qpos
        self.qpos[:n, lay.joint_qpos] += init_noise(noise, draws.init_unit)
        self.qvel[:n] = 0.0
        batch.forward(self.full, stage=_ACC)
        self.sensordata, self.xpos, self.warning = batch.bind("sensordata"), batch.bind("xpos"), batch.warning
        self.xmat = batch.bind("xmat")

        self.record, self.record_controls = record_obs, record_controls   # record: [n] mask
        self.obs_log = []
        if record_controls:
            spec_full = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
            self.initial_state = np.stack([_sim_state(batch, i, ev.model, spec_full) for i in range(n)])
            self.controls = np.zeros((n, self.T, ev.model.nu))

        self.returns = np.zeros(n)
        self.lengths = np.zeros(n, dtype=np.int64)
        self.diverged = np.zeros(n, dtype=bool)
        self.alive = np.flatnonzero(draws.seeds >= 0).astype(np.int32)   # negative seed: no episode
        self.record_any = bool(self.record[self.alive].any())
        self.ret = np.zeros(self.alive.size)

        # the live episodes' controller rows, as views of `params` while they stay few runs
        self.params = params
        self.weights = ev.policy.unflatten(params)
        self.wparam = np.arange(params.shape[0])   # params row of each weights row
        self.wrow = owner                          # weights row of each simulation
        self.max_runs = max(_MAX_RUNS, n * ev.policy.num_params // _RUN_COST_ELEMENTS)
        self._keep_rows(self.alive)

        self.q = self._measure()
        self.z0 = self.q.torso_z.copy()
        self.dist = robots.target_distance(self.q)
        self.angle = robots.angle_to_target(self.q)
        self.warn_total = int(self.warning[:n, :, 1].sum())

    def _measure(self) -> robots.Quantities:
        """The live episodes' quantities (views while every episode is live)."""
        n, a, lay = self.n, self.alive, self.ev.layout
        if a.size == n:
            return robots.measure(lay, self.qpos[:n], self.qvel[:n], self.sensordata[:n], self.xpos[:n],
                                  self.xmat[:n])
        return robots.measure(lay, self.qpos[a], self.qvel[a], self.sensordata[a], self.xpos[a], self.xmat[a])

    def _keep_rows(self, keep):
        """Keep the controller rows of the episodes selected by `keep` (a mask or indices
        over the current rows); re-gather the weights when the rows fall into too many runs."""
        self.wrow = self.wrow[keep]
        self.runs = runs_of(self.wrow, self.weights.pop_size)
        if len(self.runs[0]) > self.max_runs:
            self._regather()

    def _regather(self):
        self.wparam = self.wparam[self.wrow]
        self.weights = self.ev.policy.unflatten(self.params[self.wparam])
        self.wrow = np.arange(self.wparam.size)
        self.runs = runs_of(self.wrow, self.weights.pop_size)

    def pre_step(self) -> bool:
        """Observe, act and write the controls; False when every episode has finished."""
        if self.alive.size == 0 or self.t >= self.T:
            if self.alive.size:   # reached the episode length
                self.returns[self.alive] = self.ret
                self.lengths[self.alive] = self.t
                self.alive = self.alive[:0]
            return False
        t, n, alive = self.t, self.n, self.alive
        obs = robots.observe(self.q, self.z0, self.angle)
        if self.record_any:
            rec = self.record[alive]
            self.obs_log.append(obs if rec.all() else obs[rec])
        act = self.ev.policy.act(self.weights, self.normalizer(obs), runs=self.runs)
        b = t % _NOISE_BLOCK
        if b == 0:
            self.unit = self.draws.block(alive, min(_NOISE_BLOCK, self.T - t))
            self.unit_rows = alive
        live = self.unit[b]
        if self.unit_rows.size != alive.size:   # episodes ended within this block
            live = live[np.searchsorted(self.unit_rows, alive)]
        act += self.sigma[t] * live
        u = _clip(act, 1.0)
        if alive.size == n:
            self.ctrl[:n] = u
        else:
            self.ctrl[alive] = u
        if self.record_controls:
            self.controls[alive, t] = u
        self.act = act
        return True

    def step(self):
        self.batch.step(self.full if self.alive.size == self.n else self.alive,
                        nstep=robots.N_SUBSTEPS, stage=_VEL)

    def post_step(self):
        ev, lay, spec, rw = self.ev, self.ev.layout, self.ev.spec, self.ev.spec.rewards
        n, alive = self.n, self.alive
        q = self._measure()
        new_dist = robots.target_distance(q)
        angle = robots.angle_to_target(q)
        up = robots.upright(spec, lay, q)
        terms = R.reward_terms(ev.reward, rw, progress=R.progress(self.dist, new_dist, robots.CONTROL_DT),
                               upright=up, action=self.act, joint_speed=q.joint_speed,
                               joint_pos_norm=q.joint_pos, angle_to_target=angle)
        r = R.total(terms)
        done = R.terminated(ev.reward, rw, up)
        # a divergence (a MuJoCo warning: NaN, inf or a runaway state) ends the episode
        # there, scoring only what was earned before it
        bad = ~np.isfinite(r)
        now = int(self.warning[:n, :, 1].sum())   # [..., 1] is mjWarningStat.number
        if now != self.warn_total:
            self.warn_total = now
            bad |= self.warning[alive, :, 1].sum(axis=1) > 0   # a reset cleared the counters
        if bad.any():
            r[bad] = 0.0
            self.diverged[alive[bad]] = True
            done |= bad
        self.ret += r
        self.t += 1
        if done.any():
            ended = alive[done]
            self.returns[ended] = self.ret[done]
            self.lengths[ended] = self.t
            keep = ~done
            self.alive, self.ret, self.z0 = alive[keep], self.ret[keep], self.z0[keep]
            self.dist, self.angle, self.q = new_dist[keep], angle[keep], _take(q, keep)
            if self.alive.size:
                self._keep_rows(keep)
        else:
            self.dist, self.angle, self.q = new_dist, angle, q


def _clip(x: np.ndarray, bound: float) -> np.ndarray:
    """np.clip(x, -bound, bound) as two ufunc calls (np.clip's wrapper costs more here)."""
    return np.minimum(np.maximum(x, -bound), bound)


def _to_individual(x: np.ndarray, P: int, k: int) -> np.ndarray:
    """Reorder per-simulation rows (episode-major) to individual-major, like seeds.reshape(-1)."""
    return x.reshape(k, P, *x.shape[1:]).swapaxes(0, 1).reshape(P * k, *x.shape[1:])


def _take(q: robots.Quantities, keep: np.ndarray) -> robots.Quantities:
    return robots.Quantities(**{f.name: getattr(q, f.name)[keep] for f in dataclasses.fields(q)})


def _sim_state(batch, i: int, model, spec: int) -> np.ndarray:
    data = batch.get_data(i)
    out = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, out, spec)
    return out
