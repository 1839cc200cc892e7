"""`python -m mjvar.bench`: throughput of the evaluator against its physics ceiling and
against dm_control, per robot, measured side by side in one run.

For each robot, in a fresh process (so peak memory is the robot's own), at its paper
population size and in the training configuration (controller, normaliser, action noise,
rewards, early termination; each generation = the trainer's two evaluator calls: the
population, then IV's re-evaluation together with the post-evaluation of the best):
  a. `steps_per_s`: the evaluator on `workers` threads (default: all cores);
  b. `ceiling_steps_per_s`: the very same trajectories (initial states and applied
     controls recorded from a), replayed open-loop with `mujoco.rollout` on the same
     number of threads; episodes that end leave the replay where they left the batch;
  c. `dm_control_steps_per_s`: dm_control's `Environment.step` loop with the same
     controller, on one core;
plus `scaling_2_workers` (evaluator on 2 threads vs 1), `physics_share` (the share of
the evaluator's thread time in a) spent inside MuJoCo's mj_step calls), the bound that puts on
a per core (`physics_bound_speedup_vs_dm_control`: steps per thread-second of mj_step
calls alone, over c) and `peak_rss_mb` (the process's
peak resident memory through the evaluator measurement: the memory training needs;
`peak_rss_bench_mb` adds the replay's recording buffers). Ratios:
`ratio_to_ceiling` = a/b, `speedup_vs_dm_control` = (a per core)/c.

mjvar.apps.cli's command line: `--help` lists the keys (:class:`BenchConfig`), `--cfg job`
prints the config.

    python -m mjvar.bench                       # all five robots
    python -m mjvar.bench task=hopper,ant out=bench.json      # also task=[hopper,ant]
    python -m mjvar.bench task=hopper curves=true   # cost vs population size and episodes
    python -m mjvar.bench task=hopper controller=outputs/runs/.../best.npz   # around an evolved controller
    python -m mjvar.bench task=humanoid ray=127.0.0.1:6390   # Ray cluster vs local backend, one generation
    python -m mjvar.bench task=hopper variations=true   # each body/surface variation's cost, as a ratio to off

With `variations=true`, per robot: one training generation (as in a) timed `repeats`
times with every body and surface variation off and with each one on alone at
`amplitude` (noise.friction, .mass, .strength, .length), the kinds alternating within
each repeat; `<kind>_to_off` is the median steps/s with the kind on over the median with
all off, `<kind>_cpu_to_off` the same per CPU second of the process (steadier on a
shared machine). Also `length_compile_ms` (one recompile of the robot with new limb lengths via
`mujoco.MjSpec`, median of 3), `length_apply_ms` (setting a slot's model to a compiled
variant of the pool, median), `episode_ms` (the mean wall time of one episode per thread,
variations off) and `length_pool_s` (the first generation's extra wall time with the
length pool compiling).
"""
from __future__ import annotations

import dataclasses
import json
import os
import resource
import subprocess
import sys
import time
from typing import List, Optional

import numpy as np

from mjvar.config import paper_task

from mjvar.settings import UsageError, key
from mjvar.apps.cli import about_of, check_writable_file, hydra_app

from mjvar.tasks import ROBOTS   # the registry's paper robots (mjvar.tasks.registry)
KEYS = ("steps_per_s", "ceiling_steps_per_s", "dm_control_steps_per_s", "ratio_to_ceiling",
        "speedup_vs_dm_control", "scaling_2_workers", "peak_rss_mb", "generic_to_kernel")


@dataclasses.dataclass
class BenchConfig:
    """The command line (`python -m mjvar.bench --help`)."""
    task: List[str] = key(list(ROBOTS), "robots, each in its own process: task=hopper, task=hopper,ant")
    out: Optional[str] = key(None, "write the results as JSON here")
    workers: int = key(0, "evaluator threads (0 = all cores)", ge=0)
    min_steps: int = key(40000, "environment steps the evaluator measurement runs at least", ge=0)
    dm_steps: int = key(4000, "environment steps of the dm_control loop", ge=0)
    curves: bool = key(False, "instead: cost vs population size and episodes per evaluation")
    seed: int = key(0, "population and episode seeds", ge=0)
    reward: str = key("ea", "reward set: ea | rl")
    iv: bool = key(True, "each generation also re-evaluates the population for IV, as training does")
    controller: Optional[str] = key(None, "a controller file, or zoo:NAME (mjvar.zoo): measure the population the "
                                          "ES draws around it")
    ray: Optional[str] = key(None, "instead: the cost of going wide: one generation on the Ray cluster at this "
                                   "address (one actor per CPU) against the local backend on as many workers")
    repeats: int = key(5, "ray= / variations=: generations timed per backend or kind, alternating (medians "
                          "reported)", ge=1)
    variations: bool = key(False, "instead: throughput with each body/surface variation on, as a ratio to off")
    amplitude: float = key(0.1, "variations=: the amplitude of the kind that is on", ge=0, le=0.99)


ABOUT = about_of("mjvar.bench", __doc__)


def _paper(task: str):
    """A robot's paper settings (hidden units, population): conf/task/<name>.yaml's, or a
    robot of your own's from its task file (task=DIR/task/NAME.yaml)."""
    if str(task).endswith((".yaml", ".yml")):
        from mjvar.config import TaskConf
        from mjvar.tasks.user import read_task_file
        return TaskConf(**read_task_file(task))
    return paper_task(task)


def _population(task: str, seed: int, controller=None):
    """A generation-0 population (or, with a controller file, the population the ES
    would draw around that evolved controller, with its normaliser)."""
    from mjvar.es import ESConfig, OpenAIES
    from mjvar.policy import MLPPolicy, Normalizer
    from mjvar.tasks import get_spec
    spec = get_spec(task)
    if controller:
        from mjvar.store.checkpoint import load_controller
        from mjvar.zoo import controller_file
        c = load_controller(controller_file(controller))
        if c.task != spec.name:
            raise ValueError(f"controller={controller} is a {c.task} controller, not {spec.name}")
        policy, center, norm = c.policy, c.params, c.normalizer
    else:
        policy = MLPPolicy(spec.obs_size, spec.act_size, _paper(task).hidden)
        center, norm = policy.init_params(np.random.default_rng(seed)), Normalizer(spec.obs_size)
    es = OpenAIES(policy.num_params, ESConfig(pop_size=_paper(task).pop_size), seed=seed, init_params=center)
    return spec, policy, es.ask(), norm


def _generation_calls(rng, params, iv: bool, postevals: int = 3):
    """The evaluator calls of one training generation, as `mjvar.train` makes them: the
    population, then IV's re-evaluation together with the post-evaluation of the best
    (the best is taken as individual 0: which one does not change the cost)."""
    from mjvar.apps.train import _pair_seeds, iv_and_posteval_batch
    from mjvar.variations import SEED_HIGH
    P = len(params)
    main = (params, _pair_seeds(rng, P, 1))
    iv_seeds = _pair_seeds(rng, P, 1) if iv else np.zeros((0, 1), np.int64)
    p2, s2, _ = iv_and_posteval_batch(params, 0, iv_seeds, rng.integers(0, SEED_HIGH, size=postevals), 1)
    return [main, (p2, s2)]


class StepRecorder:
    """The benchmark's instruments, as the evaluator's recorder hook (mjvar.evaluation.evaluator.
    Recorder) for the `n` simulations of one call: with `controls`, each episode's state
    after its reset (mjSTATE_FULLPHYSICS, [n, nstate]) and applied controls ([n, T, nu]),
    for the open-loop replay; with `timing`, the thread-seconds spent inside MuJoCo's step
    calls (`physics_seconds`). Rows are simulations: episode e of individual i is e*P + i."""

    def __init__(self, ev, n: int, controls: bool = False, timing: bool = False):
        import mujoco
        from mjvar.kernel import native as _native
        self._kind = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
        self.records = [_native.Recorder(timing=int(timing)) for _ in range(n)]
        self.controls = np.zeros((n, ev.max_steps, ev.policy.act_size)) if controls else None
        self.initial_state = np.zeros((n, mujoco.mj_stateSize(ev.model, self._kind))) if controls else None

    def begin(self, sim, model, data):
        import mujoco
        rec = self.records[sim]
        if self.controls is not None:
            rec.ctrl_log = self.controls[sim].ctypes.data
            mujoco.mj_getState(model, data, self.initial_state[sim], self._kind)
        return rec

    @property
    def physics_seconds(self) -> float:
        return float(sum(r.physics_s for r in self.records))


def _time_evaluator(ev, norm, calls, physics=None):
    """(steps, wall seconds) of the calls; with a list `physics`, appends the
    thread-seconds the same calls spent inside mj_step."""
    steps, t0, phys = 0, time.perf_counter(), 0.0
    for params, seeds in calls:
        rec = StepRecorder(ev, seeds.size, timing=True) if physics is not None else None
        res = ev.evaluate(params, norm, seeds, recorder=rec)
        steps += res.steps
        phys += rec.physics_seconds if rec is not None else 0.0
    if physics is not None:
        physics.append(phys)
    return steps, time.perf_counter() - t0


def _replay_ceiling(model, res, rec: StepRecorder, nthread: int, substeps: int) -> float:
    """Open-loop replay of recorded episodes with mujoco.rollout; seconds of rollout."""
    import mujoco
    import mujoco.rollout as rollout
    lengths = res.lengths.T.reshape(-1)   # [P, k] -> per simulation, e*P + i
    state = rec.initial_state.copy()
    datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
    bounds = np.unique(lengths)
    t_prev, elapsed = 0, 0.0
    for t_end in bounds:
        ids = np.flatnonzero(lengths >= t_end)
        ctrl = np.repeat(rec.controls[ids, t_prev:t_end], substeps, axis=1)
        ctrl = np.ascontiguousarray(ctrl)
        nstep = ctrl.shape[1]
        out_state = np.empty((len(ids), nstep, state.shape[1]))
        out_sens = np.empty((len(ids), nstep, model.nsensordata))
        init = np.ascontiguousarray(state[ids])
        t0 = time.perf_counter()
        rollout.rollout(model, datas, init, ctrl, state=out_state, sensordata=out_sens,
                        persistent_pool=True)
        elapsed += time.perf_counter() - t0
        state[ids] = out_state[:, -1]
        t_prev = t_end
    rollout.shutdown_persistent_pool()
    return elapsed


def _dm_control_rate(task, reward, policy, params, norm, steps: int, seed: int) -> float:
    from mjvar.evaluation.rollout import rollout
    from mjvar.tasks import load
    env = load(task, reward=reward, init_noise=0.1, action_noise=0.01, seed=seed)
    weights = policy.unflatten(params[:1])

    def act(obs):
        return policy.act(weights, norm(obs[None]))[0]
    n, t0 = 0, time.perf_counter()
    while n < steps:   # whole episodes, the last cut at `steps` in all
        n += rollout(env, act, max_steps=steps - n).length
    return n / (time.perf_counter() - t0)


def _generic_rates(spec, reward, noise, policy, norm, calls, nthread: int, kernel) -> dict:
    """The generic evaluation path (mjvar.evaluation.generic: the task's dm_control
    environment stepped in Python, a thread pool) on `calls` (a generation of this run),
    against the kernel evaluator `kernel` on the very same calls, both on `nthread`
    threads; and the generic path on 2 threads against 1."""
    from mjvar.evaluation.generic import GenericEvaluator
    rates = {}
    for n in sorted({1, 2, nthread}):
        gen = GenericEvaluator(spec, reward, noise, policy, workers=n)
        _time_evaluator(gen, norm, calls[:1])   # warm-up: each thread's environment is made on first use
        s, t = _time_evaluator(gen, norm, calls)
        rates[n] = s / t
        gen.close()
    s, t = _time_evaluator(kernel, norm, calls)
    return {"generic_steps_per_s": rates[nthread], "generic_kernel_steps_per_s": s / t,
            "generic_to_kernel": rates[nthread] / (s / t), "generic_scaling_2_workers": rates[2] / rates[1]}


def bench_one(task: str, workers: int = 0, min_steps: int = 40000, dm_steps: int = 4000,
              seed: int = 0, reward: str = "ea", iv: bool = True, controller=None) -> dict:
    from mjvar.evaluation.evaluator import PopulationEvaluator
    from mjvar.tasks import robots
    from mjvar.variations import NoiseConfig
    spec, policy, params, norm = _population(task, seed, controller)
    nthread = workers or os.cpu_count() or 1
    noise = NoiseConfig(init=0.1, action=0.01)
    rng = np.random.default_rng([seed, 7])
    ev = PopulationEvaluator(spec, reward, noise, policy, workers=nthread)

    _time_evaluator(ev, norm, _generation_calls(rng, params, iv))         # warm-up
    probe, _ = _time_evaluator(ev, norm, _generation_calls(rng, params, iv))
    gens = max(3, int(np.ceil(min_steps / max(probe, 1))))
    calls = [c for _ in range(gens) for c in _generation_calls(rng, params, iv)]
    phys = []
    steps, t_eval = _time_evaluator(ev, norm, calls, physics=phys)
    physics_s = phys[0]
    rate = steps / t_eval
    # the evaluation's own peak, before the replay's recording buffers exist
    peak_eval = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    # the ceiling replays exactly these trajectories (the evaluator is deterministic)
    t_roll = 0.0
    for p, seeds in calls:
        rec = StepRecorder(ev, seeds.size, controls=True)
        res = ev.evaluate(p, norm, seeds, recorder=rec)
        t_roll += _replay_ceiling(ev.model, res, rec, nthread, robots.N_SUBSTEPS)
    ceiling = steps / t_roll

    one = PopulationEvaluator(spec, reward, noise, policy, workers=1)
    _time_evaluator(one, norm, calls[:2])
    s1, t1 = _time_evaluator(one, norm, calls)
    two = PopulationEvaluator(spec, reward, noise, policy, workers=2)
    _time_evaluator(two, norm, calls[:2])
    s2, t2 = _time_evaluator(two, norm, calls)

    dm_rate = _dm_control_rate(task, reward, policy, params, norm, dm_steps, seed)
    generic = _generic_rates(spec, reward, noise, policy, norm, calls[:2], nthread, ev)
    return {**generic,
        "task": task, "controller": controller, "pop_size": len(params), "generations": gens, "iv": iv,
        "threads": nthread, "steps": steps,
        "steps_per_s": rate, "ceiling_steps_per_s": ceiling, "dm_control_steps_per_s": dm_rate,
        "ratio_to_ceiling": rate / ceiling, "speedup_vs_dm_control": rate / nthread / dm_rate,
        "scaling_2_workers": (s2 / t2) / (s1 / t1),
        # per core, the steps/s of MuJoCo's step calls alone inside the evaluator
        # (thread-seconds in mj_step): the most a per core could be with no other work
        "physics_steps_per_s_per_core": steps / physics_s,
        "physics_bound_speedup_vs_dm_control": steps / physics_s / dm_rate,
        "physics_share": physics_s / (nthread * t_eval),
        "mean_episode_length": steps / sum(int((sd >= 0).sum()) for _, sd in calls),
        "peak_rss_mb": peak_eval,
        "peak_rss_bench_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def variation_costs(task: str, workers: int = 0, seed: int = 0, reward: str = "ea", iv: bool = True,
                    repeats: int = 5, amplitude: float = 0.1, controller=None) -> dict:
    """Steps/s of one training generation with each body/surface variation on, against all
    off, alternating within each repeat (medians); and the limb-length costs that chose
    the compiled pool over recompiling per episode."""
    import copy
    import mujoco
    from mjvar.evaluation.evaluator import PopulationEvaluator
    from mjvar.tasks import bodies
    from mjvar.variations import BODY_KINDS, NoiseConfig
    spec, policy, params, norm = _population(task, seed, controller)
    nthread = workers or os.cpu_count() or 1
    off = NoiseConfig(init=0.1, action=0.01)
    noises = {"off": off, **{k: dataclasses.replace(off, **{k: float(amplitude)}) for k in BODY_KINDS}}
    rng = np.random.default_rng([seed, 7])
    calls = _generation_calls(rng, params, iv)
    ev = PopulationEvaluator(spec, reward, off, policy, workers=nthread)

    def timed(noise, cpu=None):
        steps, t0, c0 = 0, time.perf_counter(), time.process_time()
        for p, sd in calls:
            steps += ev.evaluate(p, norm, sd, noise=noise).steps
        if cpu is not None:
            cpu.append(steps / (time.process_time() - c0))
        return steps, time.perf_counter() - t0

    for n in noises.values():   # warm-up; the length pool compiles here
        timed(n)
    rates = {k: [] for k in noises}
    cpu_rates = {k: [] for k in noises}
    episodes = sum(int((sd >= 0).sum()) for _, sd in calls)
    per_episode = []
    for _ in range(repeats):
        for k, n in noises.items():
            steps, t = timed(n, cpu_rates[k])
            rates[k].append(steps / t)
            if k == "off":
                per_episode.append(t * nthread / episodes)
    med = {k: float(np.median(v)) for k, v in rates.items()}
    cpu = {k: float(np.median(v)) for k, v in cpu_rates.items()}
    # limb length: a recompile per episode against a pool variant's apply
    bv = ev.bodies
    units = np.ones(len(bv.limbs)) * (1 + amplitude)
    compile_s = []
    for _ in range(3):
        t0 = time.perf_counter()
        bodies.compile_lengths(bv, units)
        compile_s.append(time.perf_counter() - t0)
    # the whole pool of one condition, compiled afresh (what its first generation pays once)
    from mjvar.variations import LENGTH_VARIANTS
    length = noises["length"]
    t0 = time.perf_counter()
    for j in range(LENGTH_VARIANTS):
        bodies.compile_length_variant(bv, amplitude, length.body_dist, length.body_scope, j)
    pool_s = time.perf_counter() - t0
    model = copy.copy(ev.model)
    data = mujoco.MjData(model)
    from mjvar.variations import EpisodeDraws
    factors = bv.factors(noises["length"], EpisodeDraws(1, spec.act_size, "uniform", bv.plan(noises["length"])).body_units)
    apply_s = []
    for _ in range(20):
        t0 = time.perf_counter()
        bv.apply(model, data, factors)
        apply_s.append(time.perf_counter() - t0)
    return {"task": task, "pop_size": len(params), "threads": nthread, "iv": iv, "repeats": repeats,
            "amplitude": amplitude, "steps_per_s": med,
            **{f"{k}_to_off": med[k] / med["off"] for k in BODY_KINDS},
            "steps_per_cpu_s": cpu, **{f"{k}_cpu_to_off": cpu[k] / cpu["off"] for k in BODY_KINDS},
            "steps_per_s_all": rates, "steps_per_cpu_s_all": cpu_rates, "episode_ms": 1e3 * float(np.median(per_episode)),
            "length_compile_ms": 1e3 * float(np.median(compile_s)),
            "length_apply_ms": 1e3 * float(np.median(apply_s)),
            "length_pool_s": pool_s}


def cost_curves(task: str, workers: int = 0, seed: int = 0, reward: str = "ea") -> dict:
    """Wall time of one generation's evaluation vs population size and vs episodes."""
    from mjvar.evaluation.evaluator import PopulationEvaluator
    from mjvar.apps.train import _pair_seeds
    from mjvar.variations import NoiseConfig
    spec, policy, _, norm = _population(task, seed)
    rng = np.random.default_rng([seed, 11])
    noise = NoiseConfig(init=0.1, action=0.01)
    ev = PopulationEvaluator(spec, reward, noise, policy, workers=workers)
    out = {"population": [], "episodes": []}
    init = policy.init_params(np.random.default_rng(seed))
    for pop in (10, 20, 40, 80, 160, 320):
        params = init + 0.02 * rng.standard_normal((pop, policy.num_params))
        ev.evaluate(params, norm, _pair_seeds(rng, pop, 1))
        steps, t = _time_evaluator(ev, norm, [(params, _pair_seeds(rng, pop, 1)) for _ in range(3)])
        out["population"].append({"pop_size": pop, "s_per_generation": t / 3, "steps_per_s": steps / t})
    pop = _paper(task).pop_size
    params = init + 0.02 * rng.standard_normal((pop, policy.num_params))
    for k in (1, 2, 3, 5, 10):
        steps, t = _time_evaluator(ev, norm, [(params, _pair_seeds(rng, pop, k)) for _ in range(3)])
        out["episodes"].append({"episodes": k, "s_per_generation": t / 3, "steps_per_s": steps / t})
    return out


def ray_wide(task: str, address: str, repeats: int = 5, seed: int = 0, reward: str = "ea") -> dict:
    """One training generation (the trainer's two evaluator calls) on the Ray cluster at
    `address`, one actor per CPU, against the local backend with as many workers: the
    generations alternate between the two, and the ratio is of the medians."""
    from mjvar.evaluation.parallel import LocalBackend, RayBackend
    from mjvar.variations import NoiseConfig
    spec, _, params, norm = _population(task, seed)
    noise = NoiseConfig(init=0.1, action=0.01)
    rng = np.random.default_rng([seed, 13])
    wide = RayBackend(task, reward, noise, _paper(task).hidden, address=address)
    n = len(wide.actors)
    local = LocalBackend(task, reward, noise, _paper(task).hidden, workers=n)
    times = {"ray": [], "local": []}
    steps = {"ray": 0, "local": 0}
    try:
        for i in range(repeats + 1):          # the first round warms both up
            calls = _generation_calls(rng, params, iv=True)
            for name, backend in (("local", local), ("ray", wide)):
                t0, done = time.perf_counter(), 0
                for p, sd in calls:
                    done += backend.evaluate(p, norm, sd).steps
                if i:
                    times[name].append(time.perf_counter() - t0)
                    steps[name] += done
    finally:
        wide.close()
        local.close()
    med = {k: float(np.median(v)) for k, v in times.items()}
    per_gen = steps["local"] / repeats
    return {"task": task, "pop_size": len(params), "ray_address": address, "actors": n,
            "local_workers": n, "repeats": repeats, "steps_per_generation": per_gen,
            "local_s_per_generation": med["local"], "ray_s_per_generation": med["ray"],
            "local_steps_per_s": per_gen / med["local"], "ray_steps_per_s": per_gen / med["ray"],
            "ray_to_local": med["local"] / med["ray"],
            "local_s_all": times["local"], "ray_s_all": times["ray"]}


def check_config(cfg: BenchConfig) -> None:
    from mjvar.rewards import check_reward_set
    from mjvar.tasks import get_spec
    if not cfg.task:
        raise UsageError(f"task=[] names no robot; give one or more: task=hopper, task=hopper,ant (default: "
                         f"{','.join(ROBOTS)})")
    try:
        for t in cfg.task:
            if not hasattr(get_spec(t), "xml"):   # no RobotSpec: a dm_control suite task
                raise ValueError(f"task={t}: the bench measures the compiled kernel, which a dm_control suite task "
                                 "has none of; allowed: the kernel's robots (their generic path is measured beside "
                                 "the kernel: generic_to_kernel)")
        check_reward_set(cfg.reward)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if cfg.controller is not None:
        from mjvar.store.checkpoint import load_controller
        from mjvar.zoo import controller_file
        try:   # read here, before any robot's process starts: a bad file is one line
            controller = load_controller(controller_file(cfg.controller))
        except (ValueError, FileNotFoundError) as e:
            raise UsageError(" ".join(str(e).split())) from None
        other = [t for t in cfg.task if t != controller.task]
        if other:
            raise UsageError(f"controller={cfg.controller} is a {controller.task} controller, not task={other[0]}: "
                             f"give task={controller.task}")
    if cfg.out is not None:
        check_writable_file(cfg.out, "out")


def _table(results) -> str:
    head = (f"{'robot':12s} {'pop':>4s} {'a/b ceiling':>11s} {'a/c per core':>12s} {'2w/1w':>6s} "
            f"{'a steps/s':>10s} {'b ceiling':>10s} {'c dm_control':>12s} {'peak MB':>8s} "
            f"{'physics share':>13s} {'bound a/c':>9s} {'generic/a':>9s}")
    lines = [head, "-" * len(head)]
    for r in results:
        lines.append(f"{r['task']:12s} {r['pop_size']:4d} {r['ratio_to_ceiling']:11.2f} "
                     f"{r['speedup_vs_dm_control']:12.1f} {r['scaling_2_workers']:6.2f} "
                     f"{r['steps_per_s']:10.0f} {r['ceiling_steps_per_s']:10.0f} "
                     f"{r['dm_control_steps_per_s']:12.0f} {r['peak_rss_mb']:8.0f} "
                     f"{r['physics_share']:13.2f} {r['physics_bound_speedup_vs_dm_control']:9.1f} "
                     f"{r.get('generic_to_kernel', float('nan')):9.3f}")
    return "\n".join(lines)


def bench(opts: BenchConfig) -> int:
    results, curves = [], {}
    for task in opts.task:
        kw = dict(task=task, workers=opts.workers, seed=opts.seed, reward=opts.reward,
                  curves=False, min_steps=opts.min_steps, dm_steps=opts.dm_steps, iv=opts.iv,
                  controller=opts.controller)
        if opts.ray:
            kw = dict(task=task, seed=opts.seed, reward=opts.reward, curves="ray", address=opts.ray,
                      repeats=opts.repeats)
        elif opts.curves:
            kw = dict(task=task, workers=opts.workers, seed=opts.seed, reward=opts.reward, curves=True)
        elif opts.variations:
            kw = dict(task=task, workers=opts.workers, seed=opts.seed, reward=opts.reward, iv=opts.iv,
                      repeats=opts.repeats, amplitude=opts.amplitude, controller=opts.controller,
                      curves="variations")
        out = subprocess.run([sys.executable, "-m", "mjvar.bench", "--one", json.dumps(kw)],
                             capture_output=True, text=True)
        if out.returncode != 0:
            print(out.stderr[-3000:], file=sys.stderr)
            return out.returncode
        res = json.loads(out.stdout.strip().splitlines()[-1])
        if opts.variations:
            curves[task] = res
            print(f"{task:12s} pop {res['pop_size']:4d}, amplitude {res['amplitude']:g}, medians of "
                  f"{res['repeats']}: steps/s off {res['steps_per_s']['off']:.0f}; on/off " + ", ".join(
                      f"{k} {res[k + '_to_off']:.3f}" for k in ("friction", "mass", "strength", "length"))
                  + " (per CPU second: " + ", ".join(f"{k} {res[k + '_cpu_to_off']:.3f}" for k in
                                                    ("friction", "mass", "strength", "length"))
                  + f"); length: recompile {res['length_compile_ms']:.1f} ms, pool apply "
                  f"{res['length_apply_ms']:.3f} ms, episode {res['episode_ms']:.2f} ms, pool build "
                  f"{res['length_pool_s']:.2f} s", flush=True)
        elif opts.ray:
            curves[task] = res
            print(f"{task:12s} pop {res['pop_size']:4d}: Ray {res['actors']} actors "
                  f"{res['ray_s_per_generation']:.3f} s/generation, local {res['local_workers']} workers "
                  f"{res['local_s_per_generation']:.3f} s/generation: Ray/local {res['ray_to_local']:.2f} "
                  f"(medians of {res['repeats']})", flush=True)
        elif opts.curves:
            curves[task] = res
            for row in res["population"]:
                print(f"{task:12s} pop {row['pop_size']:4d}: {row['s_per_generation']:7.3f} s/generation, "
                      f"{row['steps_per_s']:8.0f} steps/s", flush=True)
            for row in res["episodes"]:
                print(f"{task:12s} episodes {row['episodes']:2d}: {row['s_per_generation']:7.3f} s/generation, "
                      f"{row['steps_per_s']:8.0f} steps/s", flush=True)
        else:
            results.append(res)
            print(_table([res]).splitlines()[-1] if len(results) > 1 else _table([res]), flush=True)
    if results:
        print()
        print(_table(results))
    if opts.out:
        with open(opts.out, "w") as f:
            json.dump(curves if opts.curves or opts.ray or opts.variations else {r["task"]: r for r in results},
                      f, indent=2)
        print(f"wrote {opts.out}")
    return 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--one"]:   # child process: one robot, JSON on the last stdout line
        from mjvar.apps.cli import run_guarded
        kw = json.loads(argv[1])
        mode = kw.pop("curves")
        fn = (ray_wide if mode == "ray" else variation_costs if mode == "variations" else cost_curves if mode
              else bench_one)

        def one():
            print(json.dumps(fn(**kw)))
            return 0
        return run_guarded("mjvar.bench", one, prefix="")
    return hydra_app("mjvar.bench", BenchConfig, bench, argv, about=ABOUT, check=check_config, prefix="")
