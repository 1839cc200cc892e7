"""Batched population evaluator: many MuJoCo simulations stepped together.

All episodes of a population (individuals x episodes) live in one `mujoco.batch.Batch`
(one MjData per simulation, stepped on a native thread pool with the GIL released). Per
control step there is one batched observation, one batched controller forward, one
batched reward computation — the same functions the dm_control tasks call with a batch
of one — and one `Batch.step` over the live episodes. Finished episodes leave the batch.

Exactness: `Batch.step(nstep=4, stage=VEL)` on a persistent batch performs exactly the
calls of dm_control's legacy `Physics.step` (mj_step2, mj_step x3, mj_step1), and every
per-row computation here is independent of the other rows, so for the same controller,
seed and variations an episode's return and length equal the dm_control environment's.
"""
from __future__ import annotations

import dataclasses
from typing import Optional

import mujoco
import mujoco.batch
import numpy as np

from mjvar import rewards as R
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.tasks import robots
from mjvar.tasks.robots import RobotSpec
from mjvar.variations import EPISODE_STEPS, NoiseConfig, action_noise, draw_episode_noise, init_noise

_VEL = mujoco.mjtStage.mjSTAGE_VEL.value
_ACC = mujoco.mjtStage.mjSTAGE_ACC.value
_NONE = mujoco.mjtStage.mjSTAGE_NONE.value
# re-gather controller weights for the live rows only when this share of them has ended
_REGATHER = 0.75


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
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        seeds = np.asarray(seeds, dtype=np.int64)
        if seeds.ndim == 1:
            seeds = seeds[:, None]
        P, k = seeds.shape
        if params.shape != (P, self.policy.num_params):
            raise ValueError(f"params has shape {params.shape}, expected ({P}, {self.policy.num_params}) "
                             f"for {P} rows of seeds")
        noise = self.noise if noise is None else noise
        n = P * k
        spec, lay, rw = self.spec, self.layout, self.spec.rewards
        batch = self._get_batch(n)
        sims = np.arange(n, dtype=np.int32)
        owner = np.repeat(np.arange(P), k)            # simulation -> individual
        draws = draw_episode_noise(seeds.reshape(-1), spec.act_size, noise.init_dist, self.max_steps)

        batch.reset(sims, stage=_NONE)
        qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
        qpos[:n] = lay.home_qpos
        qpos[:n, lay.joint_qpos] += init_noise(noise, draws.init_unit)
        qvel[:n] = 0.0
        batch.forward(sims, stage=_ACC)
        sensordata, xpos, warning = batch.bind("sensordata"), batch.bind("xpos"), batch.warning

        initial_state = controls = None
        if record_controls:
            spec_full = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
            initial_state = np.empty((n, mujoco.mj_stateSize(self.model, spec_full)))
            for i in range(n):
                initial_state[i] = _sim_state(batch, i, self.model, spec_full)
            controls = np.zeros((n, self.max_steps, self.model.nu))

        weights_all = self.policy.unflatten(params)
        returns = np.zeros(n)
        lengths = np.zeros(n, dtype=np.int64)
        diverged = np.zeros(n, dtype=bool)
        obs_log = [] if record_obs else None

        alive = sims.copy()
        q = robots.measure(lay, qpos[:n], qvel[:n], sensordata[:n], xpos[:n])
        z0 = q.torso_z.copy()
        dist = robots.target_distance(q)
        gathered = alive                 # rows the current `weights` hold, a superset of alive
        weights = weights_all if k == 1 else self.policy.unflatten(params[owner])
        wsel = np.arange(n)              # position of each live sim within `gathered`
        warn0 = warning[:n, :, 0].sum(axis=1).copy()

        for t in range(self.max_steps):
            obs = robots.observe(q, z0, robots.angle_to_target(q))
            if record_obs:
                obs_log.append(obs)
            action = self.policy.act(weights, normalizer(obs), rows=wsel)
            noisy = action + action_noise(noise, draws.action_unit[alive, t], t, progress)
            ctrl[alive] = np.clip(noisy, -1.0, 1.0)
            if record_controls:
                controls[alive, t] = ctrl[alive]
            batch.step(alive, nstep=robots.N_SUBSTEPS, stage=_VEL)

            q = robots.measure(lay, qpos[alive], qvel[alive], sensordata[alive], xpos[alive])
            new_dist = robots.target_distance(q)
            up = robots.upright(spec, lay, q)
            terms = R.reward_terms(self.reward, rw, progress=R.progress(dist, new_dist, robots.CONTROL_DT),
                                   upright=up, action=noisy, joint_speed=q.joint_speed,
                                   joint_pos_norm=q.joint_pos, angle_to_target=robots.angle_to_target(q))
            r = R.total(terms)
            # a divergence (a MuJoCo warning, or a non-finite state) ends the episode there
            bad = (warning[alive, :, 0].sum(axis=1) > warn0[alive]) | ~np.isfinite(r)
            bad |= ~np.isfinite(qvel[alive]).all(axis=1)
            r = np.where(bad, 0.0, r)
            returns[alive] += r
            lengths[alive] += 1
            diverged[alive] |= bad
            done = R.terminated(self.reward, rw, up) | bad
            if done.any():
                keep = ~done
                alive, dist, z0, wsel = alive[keep], new_dist[keep], z0[keep], wsel[keep]
                q = _take(q, keep)
                if alive.size == 0:
                    break
                if alive.size < _REGATHER * gathered.size:
                    gathered = alive
                    weights = self.policy.unflatten(params[owner[alive]])
                    wsel = np.arange(alive.size)
            else:
                dist = new_dist

        return EvalResult(returns.reshape(P, k), lengths.reshape(P, k), diverged.reshape(P, k),
                          np.concatenate(obs_log) if record_obs else None, initial_state, controls)


def _sim_state(batch, i: int, model, spec: int) -> np.ndarray:
    data = batch.get_data(i)
    out = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, out, spec)
    return out


def _take(q: robots.Quantities, keep: np.ndarray) -> robots.Quantities:
    return robots.Quantities(**{f.name: getattr(q, f.name)[keep] for f in dataclasses.fields(q)})
