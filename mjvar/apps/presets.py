"""`python -m mjvar.presets`: the jobs an experiment preset (conf/experiment/*.yaml) runs,
listed without training.

A preset is what `python -m mjvar.train -m +experiment=NAME [overrides]` sweeps: its
sweeper parameters (conditions x seeds) with the command line's overrides on top, every
job composed by Hydra as the training would compose it. This module expands them the way
Hydra's basic sweeper does (its own parser and `split_arguments`), composes each job with
Hydra's compose API and validates it into the TrainConfig the run would train with, so a
preset can be checked (tests/test_presets.py) or previewed before hours of compute::

    python -m mjvar.presets round2_budget                 # one line per job
    python -m mjvar.presets round2_budget es.seed=3       # the jobs of seed 3 only
    python -m mjvar.presets round2_budget --dir           # the sweep directory alone

Each line: the job's run directory (sweep dir / subdir), task, reward set (with
reward.alive / reward.stall when set), hidden units, noise, episodes, step budget, IV on
or off. Bad input (an unknown preset, an override Hydra or mjvar refuses) is one line on
stderr naming it, exit status 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
from typing import List, Optional, Sequence, Tuple

from mjvar.apps import hydra_private
from mjvar.config import TrainConfig
from mjvar.resources import resource


@dataclasses.dataclass(frozen=True)
class Job:
    overrides: Tuple[str, ...]   # the job's Hydra overrides (its run.json "overrides")
    sweep_dir: str
    subdir: str
    config: TrainConfig

    @property
    def run_dir(self) -> str:
        return f"{self.sweep_dir}/{self.subdir}"


def names(conf_dir: Optional[pathlib.Path] = None) -> List[str]:
    conf = pathlib.Path(conf_dir or resource("conf"))
    return sorted(f.stem for f in (conf / "experiment").glob("*.yaml"))


def _check_name(preset: str, conf: pathlib.Path) -> None:
    if preset not in names(conf):
        raise ValueError(f"preset {preset!r}: there is no experiment/{preset}.yaml; allowed: {', '.join(names(conf))}")


def sweep_dir(preset: str, *overrides: str, conf_dir: Optional[pathlib.Path] = None) -> str:
    """The preset's sweep directory (hydra.sweep.dir) with these overrides."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode
    conf = pathlib.Path(conf_dir or resource("conf"))
    _check_name(preset, conf)
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = GlobalHydra.instance().hydra.compose_config("config", [f"+experiment={preset}", *overrides],
                                                          run_mode=RunMode.MULTIRUN)
        return str(cfg.hydra.sweep.dir)


def job_overrides(preset: str, *overrides: str, conf_dir: Optional[pathlib.Path] = None) -> List[List[str]]:
    """Each job's Hydra overrides for `python -m mjvar.train -m +experiment=<preset>
    <overrides>`, in the order Hydra launches them (one composition: cheap)."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode
    conf = pathlib.Path(conf_dir or resource("conf"))
    _check_name(preset, conf)
    args = [f"+experiment={preset}", *overrides]
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        # the sweep's own config, composed as `-m` composes it (sweep values on the command line)
        master = GlobalHydra.instance().hydra.compose_config("config", args, run_mode=RunMode.MULTIRUN)
    # the basic sweeper's order: its params, then the command line (which wins per key)
    params = [f"{k}={v}" for k, v in master.hydra.sweeper.params.items()] + args
    return hydra_private.split_sweeps(params)


def jobs(preset: str, *overrides: str, conf_dir: Optional[pathlib.Path] = None) -> List[Job]:
    """Every job of `python -m mjvar.train -m +experiment=<preset> <overrides>`, in the order
    Hydra launches them, composed and validated (a Hydra composition per job: about a
    tenth of a second each)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from mjvar.config import from_hydra
    conf = pathlib.Path(conf_dir or resource("conf"))
    out = []
    listed = job_overrides(preset, *overrides, conf_dir=conf)
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        for num, job in enumerate(listed):
            cfg = compose("config", overrides=job, return_hydra_config=True)
            with open_dict(cfg):
                cfg.hydra.job.num = num
            HydraConfig.instance().set_config(cfg)   # resolves ${hydra:runtime.choices.noise}
            subdir, dir_ = str(cfg.hydra.sweep.subdir), str(cfg.hydra.sweep.dir)
            out.append(Job(tuple(job), dir_, subdir, from_hydra(cfg)))
    return out


def describe(job: Job) -> str:
    c = job.config
    reward = c.reward.name + "".join(f" {k}={v:g}" for k, v in (("alive", c.reward.alive), ("stall", c.reward.stall))
                                     if v is not None)
    n = c.noise
    noise = f"posture {n.init:g} {n.init_dist}, action {n.action:g} {n.schedule}" + (
        f" to {n.action_max:g}" if n.action_max is not None else "")
    return (f"{job.run_dir}: {c.task.name} {reward} hidden {c.task.hidden} | {noise} | episodes {c.es.episodes} | "
            f"{c.step_budget:,} steps | IV {'on' if c.iv.enabled else 'off'}")


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mjvar.presets",
                                 description="The jobs of an experiment preset (conf/experiment), without training.")
    ap.add_argument("preset", help="a file of conf/experiment without .yaml: " + ", ".join(names()))
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, as given to python -m mjvar.train -m")
    ap.add_argument("--dir", action="store_true", help="print the sweep directory only")
    a = ap.parse_args(argv)
    try:
        if a.dir:
            print(sweep_dir(a.preset, *a.overrides))
            return 0
        found = jobs(a.preset, *a.overrides)
    except Exception as e:   # Hydra's and mjvar's refusals alike: one line, no traceback
        print(f"mjvar.presets: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    for job in found:
        print(describe(job))
    print(f"{len(found)} jobs, {sum(j.config.step_budget for j in found):,} steps in all")
    return 0
