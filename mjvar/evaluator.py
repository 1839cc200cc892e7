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
from mjvar.policy import MLPPolicy, Normalizer, runs_of
from mjvar.tasks import robots
from mjvar.tasks.robots import RobotSpec
from mjvar.variations import EPISODE_STEPS, NoiseConfig, action_sigma, draw_episode_noise, init_noise

_VEL = mujoco.mjtStage.mjSTAGE_VEL.value
_ACC = mujoco.mjtStage.mjSTAGE_ACC.value
_NONE = mujoco.mjtStage.mjSTAGE_NONE.value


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
        """Run episode e of individual i from seed seeds[i, e]; returns [P, k] results."""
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
        spec, lay, rw, T = self.spec, self.layout, self.spec.rewards, self.max_steps
        batch = self._get_batch(n)
        sims = np.arange(n, dtype=np.int32)
        # episode-major layout: simulation e*P + i is episode e of individual i, so the
        # controller sees k runs of consecutive individuals and never gathers weights
        owner = np.tile(np.arange(P), k)
        draws = draw_episode_noise(seeds.T.reshape(-1), spec.act_size, noise.init_dist, T)
        unit = np.ascontiguousarray(draws.action_unit.transpose(1, 0, 2))   # [T, n, nu]
        sigma = action_sigma(noise, np.arange(T), progress)

        full = None if n == batch.nsim else sims
        batch.reset(full, stage=_NONE)
        qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
        qpos[:n] = lay.home_qpos
        qpos[:n, lay.joint_qpos] += init_noise(noise, draws.init_unit)
        qvel[:n] = 0.0
        batch.forward(full, stage=_ACC)
        sensordata, xpos, warning = batch.bind("sensordata"), batch.bind("xpos"), batch.warning

        initial_state = controls = None
        if record_controls:
            spec_full = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
            initial_state = np.stack([_sim_state(batch, i, self.model, spec_full) for i in range(n)])
            controls = np.zeros((n, T, self.model.nu))

        weights = self.policy.unflatten(params)
        returns = np.zeros(n)
        lengths = np.zeros(n, dtype=np.int64)
        diverged = np.zeros(n, dtype=bool)
        obs_log = [] if record_obs else None

        # state of the live episodes, indexed like `alive`
        alive = sims
        ret = np.zeros(n)
        q = robots.measure(lay, qpos[:n], qvel[:n], sensordata[:n], xpos[:n])
        z0 = q.torso_z.copy()
        dist = robots.target_distance(q)
        angle = robots.angle_to_target(q)
        runs = runs_of(owner, P)
        warn_total = int(warning[:n, :, 1].sum())
        t_final = T
        for t in range(T):
            obs = robots.observe(q, z0, angle)
            if record_obs:
                obs_log.append(obs)
            act = self.policy.act(weights, normalizer(obs), runs=runs)
            act += sigma[t] * (unit[t] if alive.size == n else unit[t, alive])
            u = np.clip(act, -1.0, 1.0)
            if alive.size == n:
                ctrl[:n] = u
                batch.step(full, nstep=robots.N_SUBSTEPS, stage=_VEL)
                q = robots.measure(lay, qpos[:n], qvel[:n], sensordata[:n], xpos[:n])
            else:
                ctrl[alive] = u
                batch.step(alive, nstep=robots.N_SUBSTEPS, stage=_VEL)
                q = robots.measure(lay, qpos[alive], qvel[alive], sensordata[alive], xpos[alive])
            if record_controls:
                controls[alive, t] = u

            new_dist = robots.target_distance(q)
            angle = robots.angle_to_target(q)
            up = robots.upright(spec, lay, q)
            terms = R.reward_terms(self.reward, rw, progress=R.progress(dist, new_dist, robots.CONTROL_DT),
                                   upright=up, action=act, joint_speed=q.joint_speed,
                                   joint_pos_norm=q.joint_pos, angle_to_target=angle)
            r = R.total(terms)
            done = R.terminated(self.reward, rw, up)
            # a divergence (a MuJoCo warning: NaN, inf or runaway state) ends the episode
            # there, scoring only what was earned before it
            bad = ~np.isfinite(r)
            now = int(warning[:n, :, 1].sum())
            if now != warn_total:
                warn_total = now
                bad |= warning[alive, :, 1].sum(axis=1) > 0   # [..., 1] is mjWarningStat.number; a reset clears it
            if bad.any():
                r[bad] = 0.0
                diverged[alive[bad]] = True
                done |= bad
            ret += r
            if done.any():
                ended = alive[done]
                returns[ended] = ret[done]
                lengths[ended] = t + 1
                keep = ~done
                alive, ret, dist, z0, angle = alive[keep], ret[keep], new_dist[keep], z0[keep], angle[keep]
                q = _take(q, keep)
                if alive.size == 0:
                    t_final = t + 1
                    break
                runs = runs_of(owner[alive], P)
            else:
                dist = new_dist
        if alive.size:
            returns[alive] = ret
            lengths[alive] = t_final

        return EvalResult(returns.reshape(k, P).T.copy(), lengths.reshape(k, P).T.copy(),
                          diverged.reshape(k, P).T.copy(),
                          np.concatenate(obs_log) if record_obs else None,
                          None if initial_state is None else _episode_to_individual(initial_state, P, k),
                          None if controls is None else _episode_to_individual(controls, P, k))


def _episode_to_individual(x: np.ndarray, P: int, k: int) -> np.ndarray:
    """Reorder per-simulation rows (episode-major) to individual-major, like seeds.reshape(-1)."""
    return x.reshape(k, P, *x.shape[1:]).swapaxes(0, 1).reshape(P * k, *x.shape[1:])


def _take(q: robots.Quantities, keep: np.ndarray) -> robots.Quantities:
    return robots.Quantities(**{f.name: getattr(q, f.name)[keep] for f in dataclasses.fields(q)})


def _sim_state(batch, i: int, model, spec: int) -> np.ndarray:
    data = batch.get_data(i)
    out = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, out, spec)
    return out
