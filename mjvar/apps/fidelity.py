"""How close our robots are to the ones PyBullet simulated for the paper.

    python -m mjvar.fidelity                      # all five robots, the table
    python -m mjvar.fidelity task=hopper,ant out=fidelity.json seeds=10

mjvar.apps.cli's command line: `--help` lists the keys (:class:`FidelityConfig`), `--cfg
job` prints the config.

The reference (`mjvar/data/pybullet_locomotion.json`) holds what PyBullet 3.2 really
simulates, measured through its own API: per robot the total and per-link masses, the
actuated joints in action order with their ranges and torque per unit of action, and
four open-loop action protocols run from PyBullet's reset (joint noise U(-0.1, 0.1)
around 0, seeds 0-9, R-RL reward): mean episode length, R-RL return and displacement of
the robot's floor position. Here the same protocols run on our dm_control tasks
(posture noise 0.1 uniform, no action noise, R-RL, episode seeds 0-9) and every number
is printed beside PyBullet's with a verdict against the targets:

- masses and torques within 1%, joint ranges exact (to the reference's 4 decimals);
- per protocol, mean episode length within max(25%, 5 steps) and R-RL return per step
  (mean return / mean length) within max(25%, 0.3) of PyBullet's.

Displacement and torso height are printed for the eye; they carry no target (contact
models differ too much for centimetres to mean anything).
"""
from __future__ import annotations

import dataclasses
import json
import pathlib
import sys
from typing import Dict, List, Optional, Sequence

import mujoco
import numpy as np

from mjvar.settings import UsageError, key
from mjvar.tasks import ROBOTS
from mjvar.apps.cli import about_of, check_writable_file, hydra_app

REFERENCE = pathlib.Path(__file__).resolve().parents[1] / "data" / "pybullet_locomotion.json"
MASS_TOL = 0.01          # relative
TORQUE_TOL = 0.01        # relative
RANGE_DECIMALS = 4       # the reference's precision, radians
LENGTH_TOL = (0.25, 5.0)     # relative, absolute (steps): the larger applies
RETURN_TOL = (0.25, 0.3)     # relative, absolute (per step)


def reference() -> dict:
    return json.loads(REFERENCE.read_text())


def within(ours: float, theirs: float, tol) -> bool:
    rel, absolute = tol
    return abs(ours - theirs) <= max(rel * abs(theirs), absolute)


# -- static facts ----------------------------------------------------------------------
def static_facts(name: str) -> dict:
    """Our model's total mass, per-body masses, and actuated joints in action order."""
    from mjvar.tasks import get_spec
    m = mujoco.MjModel.from_xml_path(str(get_spec(name).xml_path))
    bodies = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b): float(m.body_mass[b])
              for b in range(1, m.nbody)}
    joints = []
    for a in range(m.nu):
        j = int(m.actuator_trnid[a, 0])
        joints.append(dict(name=mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j),
                           range=[float(x) for x in m.jnt_range[j]],
                           torque_per_unit_action=float(m.actuator_gear[a, 0]) *
                           float(m.actuator_ctrlrange[a, 1])))
    return dict(total_mass=float(m.body_mass.sum()), link_masses=bodies, joints=joints)


def compare_static(name: str, ref: dict) -> List[dict]:
    """One row per checked fact: what, ours, PyBullet's, ok."""
    ours = static_facts(name)
    rows = [dict(fact="total mass (kg)", ours=ours["total_mass"], pybullet=ref["total_mass"],
                 ok=abs(ours["total_mass"] - ref["total_mass"]) <= MASS_TOL * ref["total_mass"])]
    for link, mass in ref["link_masses"].items():
        got = ours["link_masses"].get(link, float("nan"))
        rows.append(dict(fact=f"mass {link} (kg)", ours=got, pybullet=mass,
                         ok=bool(abs(got - mass) <= MASS_TOL * mass)))
    if [j["name"] for j in ours["joints"]] != [j["name"] for j in ref["joints"]]:
        rows.append(dict(fact="actuated joints in action order", ours=[j["name"] for j in ours["joints"]],
                         pybullet=[j["name"] for j in ref["joints"]], ok=False))
        return rows
    for o, r in zip(ours["joints"], ref["joints"]):
        rows.append(dict(fact=f"torque {r['name']} (N·m)", ours=o["torque_per_unit_action"],
                         pybullet=r["torque_per_unit_action"],
                         ok=abs(o["torque_per_unit_action"] - r["torque_per_unit_action"])
                         <= TORQUE_TOL * r["torque_per_unit_action"]))
        rng = [round(x, RANGE_DECIMALS) for x in o["range"]]
        rows.append(dict(fact=f"range {r['name']} (rad)", ours=rng, pybullet=r["range"],
                         ok=rng == [round(x, RANGE_DECIMALS) for x in r["range"]]))
    return rows


# -- the open-loop protocols -----------------------------------------------------------
def protocol_actions(protocol: dict, n_act: int, steps: int) -> np.ndarray:
    """The [steps, n_act] action sequence of a reference protocol (row t at step t)."""
    kind = protocol["kind"]
    if kind == "zero":
        return np.zeros((steps, n_act))
    if kind == "constant":
        return np.full((steps, n_act), float(protocol["value"]))
    if kind == "sinusoid":
        t = np.arange(steps)[:, None]
        j = np.arange(n_act)[None, :]
        return protocol["amp"] * np.sin(2.0 * np.pi * t / protocol["period"] + protocol["phase_step"] * j)
    if kind == "random":
        return np.random.default_rng(protocol["seed"]).uniform(-1.0, 1.0, (1000, n_act))[:steps]
    raise ValueError(f"unknown protocol kind {kind!r}; known: zero, constant, sinusoid, random")


def run_protocol(name: str, protocol: dict, seeds: Sequence[int]) -> dict:
    """Our robot under one protocol from a PyBullet-like reset, R-RL, one episode per seed."""
    from mjvar.tasks import load
    from mjvar.variations import EPISODE_STEPS
    env = load(name, reward="rl", init_noise=0.1, init_dist="uniform", action_noise=0.0, seed=0)
    n_act = env.action_spec().shape[0]
    max_steps = int(protocol.get("max_steps", EPISODE_STEPS))
    actions = protocol_actions(protocol, n_act, max_steps)
    runs = []
    for seed in seeds:
        env.task.next_episode_seed = int(seed)
        ts = env.reset()
        x0 = env.physics.quantities().body_xy[0, 0]
        ret, t, z = 0.0, 0, []
        while t < max_steps:
            ts = env.step(actions[t])
            t += 1
            ret += ts.reward
            if t % 10 == 0:
                z.append(round(env.physics.torso_height(), 3))
            if ts.last():
                break
        runs.append(dict(length=t, return_rl=ret, dx=float(env.physics.quantities().body_xy[0, 0] - x0),
                         torso_z_every_10=z[:30]))
    lengths = np.array([r["length"] for r in runs], dtype=float)
    returns = np.array([r["return_rl"] for r in runs])
    dxs = np.array([r["dx"] for r in runs])
    return dict(length_mean=float(lengths.mean()), length_sd=float(lengths.std()),
                return_rl_mean=float(returns.mean()), return_rl_sd=float(returns.std()),
                dx_mean=float(dxs.mean()), dx_sd=float(dxs.std()), runs=runs)


def compare_protocol(ours: dict, ref: dict) -> dict:
    rps_ours = ours["return_rl_mean"] / ours["length_mean"]
    rps_ref = ref["return_rl_mean"] / ref["length_mean"]
    return dict(length=(ours["length_mean"], ref["length_mean"]),
                length_ok=within(ours["length_mean"], ref["length_mean"], LENGTH_TOL),
                return_per_step=(rps_ours, rps_ref),
                return_per_step_ok=within(rps_ours, rps_ref, RETURN_TOL),
                dx=(ours["dx_mean"], ref["dx_mean"]))


def check_robot(name: str, seeds: Sequence[int] | None = None) -> dict:
    """Everything about one robot: static rows, per-protocol results and verdicts."""
    ref = reference()
    rref = ref["robots"][name]
    seeds = list(ref["meta"]["seeds"] if seeds is None else seeds)
    protocols = {}
    for pname, pref in rref["protocols"].items():
        spec = ref["meta"]["protocols"][pname]
        ours = run_protocol(name, spec, seeds)
        protocols[pname] = dict(ours=ours, verdict=compare_protocol(ours, pref))
    static = compare_static(name, rref["static"])
    ok = all(r["ok"] for r in static) and all(p["verdict"]["length_ok"] and p["verdict"]["return_per_step_ok"]
                                               for p in protocols.values())
    return dict(task=name, seeds=seeds, static=static, protocols=protocols, ok=ok)


# -- report ----------------------------------------------------------------------------
def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def format_report(results: Dict[str, dict]) -> str:
    lines = ["Static facts (ours | PyBullet)"]
    for name, res in results.items():
        bad = [r for r in res["static"] if not r["ok"]]
        total = res["static"][0]
        torques = sorted({r["ours"] for r in res["static"] if r["fact"].startswith("torque")})
        lines.append(f"  {name:12s} mass {total['ours']:8.3f} | {total['pybullet']:8.3f} kg   "
                     f"torques {', '.join(_fmt(t) for t in torques)}   "
                     f"{len(res['static']) - len(bad)}/{len(res['static'])} facts within target")
        for r in bad:
            lines.append(f"      OFF {r['fact']}: ours {_fmt(r['ours'])} vs {_fmt(r['pybullet'])}")
    lines.append("")
    head = (f"  {'robot':12s} {'protocol':26s} {'length ours|pb':>16s} {'':3s} "
            f"{'R-RL/step ours|pb':>19s} {'':3s} {'dx ours|pb (m)':>16s}")
    lines += ["Open-loop protocols from PyBullet's reset (10 seeds, R-RL)", head, "  " + "-" * (len(head) - 2)]
    for name, res in results.items():
        for pname, p in res["protocols"].items():
            v = p["verdict"]
            lines.append(f"  {name:12s} {pname:26s} {v['length'][0]:7.1f}|{v['length'][1]:<7.1f} "
                         f"{'ok' if v['length_ok'] else 'OFF':3s} {v['return_per_step'][0]:8.3f}|"
                         f"{v['return_per_step'][1]:<8.3f} {'ok' if v['return_per_step_ok'] else 'OFF':3s} "
                         f"{v['dx'][0]:7.3f}|{v['dx'][1]:<7.3f}")
    lines.append("")
    good = [n for n, r in results.items() if r["ok"]]
    lines.append(f"within targets: {len(good)}/{len(results)} robots"
                 + (f" (off: {', '.join(n for n in results if n not in good)})" if len(good) < len(results) else ""))
    return "\n".join(lines)


@dataclasses.dataclass
class FidelityConfig:
    """The command line (`python -m mjvar.fidelity --help`)."""
    task: List[str] = key(list(ROBOTS), "robots: task=hopper, task=hopper,ant")
    out: Optional[str] = key(None, "write the results as JSON here")
    seeds: int = key(10, "episode seeds 0..seeds-1 of each protocol", ge=1, le=10,
                      why="the reference has seeds 0-9")


ABOUT = about_of("mjvar.fidelity", __doc__)


def check_config(cfg: FidelityConfig) -> None:
    from mjvar.tasks import get_spec
    try:
        for t in cfg.task:
            get_spec(t)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if cfg.out is not None:
        check_writable_file(cfg.out, "out")


def check(cfg: FidelityConfig) -> int:
    results = {t: check_robot(t, seeds=range(cfg.seeds)) for t in cfg.task}
    print(format_report(results))
    if cfg.out:
        pathlib.Path(cfg.out).write_text(json.dumps(results, indent=1, default=float))
        print(f"wrote {cfg.out}")
    return 0 if all(r["ok"] for r in results.values()) else 1


def main(argv=None) -> int:
    return hydra_app("mjvar.fidelity", FidelityConfig, check, argv, about=ABOUT, check=check_config, prefix="")
