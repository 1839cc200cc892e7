"""Typed training configuration: built from Hydra's DictConfig and validated before any
compute starts, so the numerics only ever see plain typed values."""
from __future__ import annotations

import dataclasses
import os
from typing import Any, Mapping, Optional

from mjvar.es import ESConfig
from mjvar.rewards import RewardWeights, check_reward_set, check_weight, weighted_params
from mjvar.variations import NoiseConfig

BACKENDS = ("local", "ray")
POSTEVAL_SEEDS = ("fixed", "fresh")
# keys that do not change a run's results (tests/test_parallel.py: the results do not depend
# on the worker count or the backend; tests/test_train_video.py: nor on the clips)
RUN_SETTINGS = ("workers", "backend", "address", "ray_tasks", "checkpoint_every", "console", "tensorboard",
                "video_every")


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    task: str
    reward: str
    hidden: int
    noise: NoiseConfig
    es: ESConfig
    max_steps: int
    episodes: int
    postevals: int
    seed: int
    posteval_seeds: str = "fixed"
    iv_enabled: bool = True
    workers: int = 0
    backend: str = "local"
    address: Optional[str] = None
    ray_tasks: int = 0
    checkpoint_every: int = 10
    console: bool = True
    tensorboard: bool = True
    video_every: int = 0
    reward_alive: Optional[float] = None   # reward.alive: None = the robot's own alive bonus
    reward_stall: Optional[float] = None   # reward.stall: None = the robot's own stall weight

    @property
    def reward_weights(self) -> RewardWeights:
        return RewardWeights(alive=self.reward_alive, stall=self.reward_stall)

    @property
    def step_budget(self) -> int:
        """es.max_steps x es.episodes: k episodes per evaluation multiply the budget."""
        return self.max_steps * self.episodes

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def differences(self, other: "TrainConfig") -> list:
        """The keys that decide the results and differ between the two configs. The keys of
        RUN_SETTINGS (how many cores, which backend, what is logged, how often a checkpoint
        is written) are not among them, so a run can be resumed on another machine or re-run
        as part of a sweep."""
        a, b = self.to_dict(), other.to_dict()
        return sorted(k for k in a if k not in RUN_SETTINGS and a[k] != b[k])

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TrainConfig":
        d = dict(d)
        d["noise"] = NoiseConfig(**d["noise"])
        d["es"] = ESConfig(**d["es"])
        d.setdefault("posteval_seeds", "fresh")   # runs written before the option drew fresh ones
        return cls(**d)


def _int(key: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ValueError(f"{key}={value!r} is not allowed: it must be an integer >= {lo}")
    return value


def _bool(key: str, value) -> bool:
    # Hydra passes `no`, `off` or `maybe` through as strings, and bool("no") is True
    if not isinstance(value, bool):
        raise ValueError(f"{key}={value!r} is not allowed: it must be true or false")
    return value


# float64 copies of the population's parameters alive at once: the population, the ES's
# noise (half of it, mirrored) and its gradient work, the second evaluation's batch
POPULATION_COPIES = 3


def _check_population_fits(pop_size: int, hidden: int, spec) -> None:
    n = spec.obs_size * hidden + hidden + hidden * spec.act_size + spec.act_size
    need = POPULATION_COPIES * pop_size * n * 8
    try:
        have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return
    if need > have:
        raise ValueError(f"es.pop_size={pop_size} with task.hidden={hidden} ({n} parameters each) needs about "
                         f"{need / 2**30:.1f} GiB for the population alone, and this machine has "
                         f"{have / 2**30:.1f} GiB: allowed is a population that fits in memory")


def from_hydra(cfg) -> TrainConfig:
    """Validate a composed Hydra config (conf/config.yaml) into a TrainConfig."""
    from omegaconf import OmegaConf
    return from_container(OmegaConf.to_container(cfg, resolve=True))


def layout(tcfg: TrainConfig) -> dict:
    """`tcfg` in the layout of the composed config (conf/config.yaml's sections): what
    :func:`from_container` reads, so a configuration read back from a checkpoint is held
    to the very rules of a fresh one (`from_container(layout(c)) == c`)."""
    return {"task": {"name": tcfg.task, "hidden": tcfg.hidden}, "reward": {"name": tcfg.reward, "alive": tcfg.reward_alive,
                                                                    "stall": tcfg.reward_stall},
            "noise": dataclasses.asdict(tcfg.noise),
            "es": {**dataclasses.asdict(tcfg.es), "max_steps": tcfg.max_steps, "episodes": tcfg.episodes,
                   "postevals": tcfg.postevals, "posteval_seeds": tcfg.posteval_seeds, "seed": tcfg.seed},
            "iv": {"enabled": tcfg.iv_enabled},
            "parallel": {"workers": tcfg.workers, "backend": tcfg.backend, "address": tcfg.address,
                         "ray_tasks": tcfg.ray_tasks},
            "log": {"checkpoint_every": tcfg.checkpoint_every, "console": tcfg.console,
                    "tensorboard": tcfg.tensorboard, "video_every": tcfg.video_every}}


def _name(key: str, value) -> str:
    if not isinstance(value, str):
        raise ValueError(f"{key}={value!r} is not allowed: it must be a name (a string)")
    return value


def _section(c: Mapping, key: str) -> dict:
    value = c.get(key) if isinstance(c, Mapping) else None
    if not isinstance(value, Mapping):
        raise ValueError(f"{key}={value!r} is not allowed: {key} is a group of keys ({key}.<name>=value)")
    return dict(value)


def from_container(c: Mapping) -> TrainConfig:
    """Validate a configuration in the composed config's layout (plain dicts) into a
    TrainConfig: ValueError naming the first bad key, its value and what is allowed."""
    try:
        return _from_container(c)
    except KeyError as e:
        raise ValueError(f"the configuration has no {e.args[0]!r}; every key of conf/config.yaml is needed") from None


def _from_container(c: Mapping) -> TrainConfig:
    from mjvar.tasks import get_spec
    task = _name("task.name", _section(c, "task")["name"])
    try:
        get_spec(task)
    except ValueError as e:
        raise ValueError(f"task={task!r}: {e}") from None
    rw = _section(c, "reward")
    reward = _name("reward.name", rw["name"])
    check_reward_set(reward)
    weights = RewardWeights(alive=check_weight("reward.alive", rw.get("alive")),
                            stall=check_weight("reward.stall", rw.get("stall")))
    weighted_params(task, get_spec(task).rewards, reward, weights)   # refused where it has no term
    noise = _section(c, "noise")
    unknown = sorted(set(noise) - {f.name for f in dataclasses.fields(NoiseConfig)})
    if unknown:
        raise ValueError(f"unknown key noise.{unknown[0]}; allowed: "
                         + ", ".join(f"noise.{f.name}" for f in dataclasses.fields(NoiseConfig)))
    noise = NoiseConfig(**noise)
    e = _section(c, "es")
    for key in ("sigma", "lr", "weight_decay"):
        if isinstance(e[key], bool) or not isinstance(e[key], (int, float)):
            raise ValueError(f"es.{key}={e[key]!r} is not allowed: it must be a number")
    es = ESConfig(pop_size=_int("es.pop_size", e["pop_size"], 2), sigma=float(e["sigma"]),
                  lr=float(e["lr"]), weight_decay=float(e["weight_decay"]))
    es.validate()
    hidden = _int("task.hidden", _section(c, "task")["hidden"], 1)
    _check_population_fits(es.pop_size, hidden, get_spec(task))
    if not isinstance(e["posteval_seeds"], str) or e["posteval_seeds"] not in POSTEVAL_SEEDS:
        raise ValueError(f"es.posteval_seeds={e['posteval_seeds']!r} is unknown; allowed: {', '.join(POSTEVAL_SEEDS)}")
    max_steps = _int("es.max_steps", e["max_steps"], 1)
    if es.pop_size > max_steps:
        # every member takes at least one step per episode: the first generation alone
        # would overrun the budget (es.pop_size=10000000 would compute for hours first)
        raise ValueError(f"es.pop_size={es.pop_size} is larger than es.max_steps={max_steps}: a generation takes "
                         "at least one step per member, so not one generation fits in the budget; allowed: "
                         "es.pop_size <= es.max_steps")
    p, lg = _section(c, "parallel"), _section(c, "log")
    video_every = _int("log.video_every", lg.get("video_every", 0), 0)
    tensorboard = _bool("log.tensorboard", lg["tensorboard"])
    if video_every and not tensorboard:
        raise ValueError(f"log.video_every={video_every} is not allowed with log.tensorboard=false: "
                         "the clips go into TensorBoard; set log.video_every=0 or log.tensorboard=true")
    if not isinstance(p["backend"], str) or p["backend"] not in BACKENDS:
        raise ValueError(f"parallel.backend={p['backend']!r} is unknown; allowed: {', '.join(BACKENDS)}")
    if p["address"] is not None and not isinstance(p["address"], str):
        raise ValueError(f"parallel.address={p['address']!r} is not allowed: it must be null, auto or host:port")
    return TrainConfig(
        task=task, reward=reward, hidden=hidden, noise=noise, es=es,
        max_steps=max_steps, episodes=_int("es.episodes", e["episodes"], 1),
        postevals=_int("es.postevals", e["postevals"], 1), seed=_int("es.seed", e["seed"], 0),
        posteval_seeds=e["posteval_seeds"],
        iv_enabled=_bool("iv.enabled", _section(c, "iv")["enabled"]),
        workers=_int("parallel.workers", p["workers"], 0),
        backend=p["backend"], address=p["address"], ray_tasks=_int("parallel.ray_tasks", p.get("ray_tasks", 0), 0),
        checkpoint_every=_int("log.checkpoint_every", lg["checkpoint_every"], 1),
        console=_bool("log.console", lg["console"]), tensorboard=tensorboard, video_every=video_every,
        reward_alive=weights.alive, reward_stall=weights.stall,
    )
