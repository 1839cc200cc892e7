"""The training configuration: one structured Hydra schema.

The dataclasses below ARE conf/config.yaml: their field names are its keys (`task.hidden`,
`es.sigma`, `noise.action`, ...), they are registered in Hydra's ConfigStore as the
schema the YAML files are composed onto (so Hydra checks every key's type as it
composes), and the training code reads the composed, validated object directly
(`cfg.es.sigma`, `cfg.task.name`). What a type cannot say (ranges, names, rules between
keys) is checked in each section's `__post_init__`, the one place of each rule: a
configuration is valid once it exists, however it was made (composed by Hydra, read back
from a checkpoint or run.json, built in Python).

The values (the paper's settings, each task's budget) live in the YAML files; the
schema has no defaults of its own but for `noise` (the :class:`NoiseConfig` value object,
whose defaults are conf/noise/default.yaml's) and the two optional top-level keys."""
from __future__ import annotations

import dataclasses
import re
import os
from typing import Any, Dict, Mapping, Optional

from omegaconf import MISSING

from mjvar.esconfig import ESConfig
from mjvar.variations import VARIATIONS, NoiseConfig

BACKENDS = ("local", "ray")
POSTEVAL_SEEDS = ("fixed", "fresh")
# sections whose keys do not change a run's results (tests/test_parallel.py: the results do
# not depend on the worker count or the backend; tests/test_train_video.py: nor on the clips)
RUN_SETTINGS = ("parallel", "log")
# keys that only lead to others (the task's paper settings are es.pop_size's and es.max_steps'
# defaults; `scale` names a preset's budget; `resume` the run to continue): not compared
NOT_COMPARED = ("resume", "scale", "task.pop_size", "task.max_steps", "task.small_steps")
RUN_FORMAT = "mjvar-run-2"   # run.json and a checkpoint's "config": TrainConfig.to_dict()
RUN_EXTRAS = ("format", "overrides")   # run.json's keys beside the configuration's
SCHEMA_NAME = "mjvar_train_schema"


def _min(lo: int, default=MISSING):
    """An integer key's field: its least allowed value is part of the schema."""
    return dataclasses.field(default=default, metadata={"min": lo})


INT_MAX = 2 ** 63 - 1   # an integer key's largest value (numpy's int64: steps, seeds and budgets are counted in it)


def allowed(kind, lo=None) -> str:
    """What a key of this type (and least value) allows, in the words of the errors."""
    if kind is int:
        return "an integer" + ("" if lo is None else f" >= {lo}") + f" and <= {INT_MAX}"
    return {float: "a number", bool: "true or false", str: "a name (a string)"}.get(kind, str(kind))


def _check_types(section, prefix: str) -> None:
    """The keys of a section the schema's types alone do not hold when it is built in
    Python (an int that is a bool, `no` for a bool), and each integer's least value."""
    import typing
    hints = typing.get_type_hints(type(section))
    for f in dataclasses.fields(section):
        kind, value, key = hints[f.name], getattr(section, f.name), f"{prefix}.{f.name}"
        if kind is int and (isinstance(value, bool) or not isinstance(value, int)
                            or value < f.metadata.get("min", value) or value > INT_MAX):
            raise ValueError(f"{key}={value!r} is not allowed: it must be {allowed(int, f.metadata.get('min'))}")
        if kind is bool and not isinstance(value, bool):
            raise ValueError(f"{key}={value!r} is not allowed: it must be {allowed(bool)}")
        if kind is float and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise ValueError(f"{key}={value!r} is not allowed: it must be {allowed(float)}")
        if kind is float:
            object.__setattr__(section, f.name, float(value))
        if kind is str and not isinstance(value, str):
            raise ValueError(f"{key}={value!r} is not allowed: it must be {allowed(str)}")


def _one_of(key: str, value, choices) -> None:
    if value not in choices:
        raise ValueError(f"{key}={value!r} is unknown; allowed: {', '.join(choices)}")


@dataclasses.dataclass(frozen=True)
class TaskConf:
    """`task`: the robot (conf/task/<name>.yaml) and its controller's hidden units; the
    paper's population size and step budgets, which es.pop_size / es.max_steps default to."""
    name: str = MISSING
    hidden: int = _min(1)
    pop_size: int = _min(2)
    max_steps: int = _min(1)
    small_steps: int = _min(1)     # scale=small's budget
    # a robot of your own (mjvar.tasks.user): its task file's `robot` block, the MJCF's path
    # made absolute when the file was composed (null: a built-in robot or a dm_control task)
    robot: Optional[Dict[str, Any]] = None

    def __post_init__(self):
        from mjvar.tasks import get_spec
        _check_types(self, "task")
        try:
            if self.robot is not None:
                from mjvar.tasks import user
                user.register(self.name, self.robot)
            get_spec(self.name)
        except ValueError as e:
            raise ValueError(f"task={self.name!r}: {e}") from None

    @property
    def spec(self):
        from mjvar.tasks import get_spec
        return get_spec(self.name)


@dataclasses.dataclass(frozen=True)
class RewardConf:
    """`reward`: the reward set (conf/reward/<name>.yaml) and its weights (null: the robot's own)."""
    name: str = MISSING
    alive: Optional[float] = None
    stall: Optional[float] = None

    def __post_init__(self):
        from mjvar.rewards import check_reward_set, check_weight
        _check_types(self, "reward")
        check_reward_set(self.name)
        object.__setattr__(self, "alive", check_weight("reward.alive", self.alive))
        object.__setattr__(self, "stall", check_weight("reward.stall", self.stall))

    @property
    def weights(self):
        from mjvar.rewards import RewardWeights
        return RewardWeights(alive=self.alive, stall=self.stall)


@dataclasses.dataclass(frozen=True)
class ESConf:
    """`es`: the strategy's settings (:attr:`strategy`), the budget and the seeds."""
    pop_size: int = _min(2)        # even: the strategy's rule (mirrored pairs)
    sigma: float = MISSING
    lr: float = MISSING
    weight_decay: float = MISSING
    max_steps: int = _min(1)
    episodes: int = _min(1)
    postevals: int = _min(1)
    posteval_seeds: str = MISSING
    seed: int = _min(0)

    def __post_init__(self):
        _check_types(self, "es")
        self.strategy   # noqa: B018 (the strategy's own rules: even population, sigma and lr > 0, ...)
        _one_of("es.posteval_seeds", self.posteval_seeds, POSTEVAL_SEEDS)
        if self.max_steps * self.episodes > INT_MAX:
            raise ValueError(f"es.max_steps={self.max_steps} with es.episodes={self.episodes} is a budget of "
                             f"{self.max_steps * self.episodes} steps; allowed: es.max_steps x es.episodes <= {INT_MAX}")
        if self.pop_size > self.max_steps:
            # every member takes at least one step per episode: the first generation alone
            # would overrun the budget (es.pop_size=10000000 would compute for hours first)
            raise ValueError(f"es.pop_size={self.pop_size} is larger than es.max_steps={self.max_steps}: a "
                             "generation takes at least one step per member, so not one generation fits in the "
                             "budget; allowed: es.pop_size <= es.max_steps")

    @property
    def strategy(self) -> ESConfig:
        """The OpenAI-ES's own configuration (its Adam constants are its defaults)."""
        return ESConfig(pop_size=self.pop_size, sigma=self.sigma, lr=self.lr,
                        weight_decay=self.weight_decay).validate()

    @property
    def step_budget(self) -> int:
        """es.max_steps x es.episodes: k episodes per evaluation multiply the budget."""
        return self.max_steps * self.episodes


@dataclasses.dataclass(frozen=True)
class IVConf:
    """`iv`: whether the population is re-evaluated under fresh variations (the IV)."""
    enabled: bool = MISSING

    def __post_init__(self):
        _check_types(self, "iv")


@dataclasses.dataclass(frozen=True)
class ParallelConf:
    """`parallel`: where the population is evaluated (no effect on the results)."""
    workers: int = _min(0)
    backend: str = MISSING
    address: Optional[str] = None
    ray_tasks: int = _min(0, default=0)

    def __post_init__(self):
        _check_types(self, "parallel")
        _one_of("parallel.backend", self.backend, BACKENDS)
        # the schema types it as text, so `parallel.address=3` arrives as "3": held to its forms
        if self.address is not None and not (isinstance(self.address, str) and (
                self.address == "auto" or re.fullmatch(r"(ray://)?[^\s:/]+:[0-9]{1,5}", self.address))):
            raise ValueError(f"parallel.address={self.address!r} is not allowed: it must be null, auto or host:port")


@dataclasses.dataclass(frozen=True)
class LogConf:
    """`log`: what is written while training (no effect on the results)."""
    checkpoint_every: int = _min(1)
    console: bool = MISSING
    tensorboard: bool = MISSING
    video_every: int = _min(0, default=0)

    def __post_init__(self):
        _check_types(self, "log")
        if self.video_every and not self.tensorboard:
            raise ValueError(f"log.video_every={self.video_every} is not allowed with log.tensorboard=false: "
                             "the clips go into TensorBoard; set log.video_every=0 or log.tensorboard=true")


@dataclasses.dataclass(frozen=True)
class ScaleConf:
    """`scale`: the budget an experiment preset runs at (conf/scale/<name>.yaml)."""
    name: str = MISSING

    def __post_init__(self):
        _check_types(self, "scale")


# float64 copies of the population's parameters alive at once: the population, the ES's
# noise (half of it, mirrored) and its gradient work, the second evaluation's batch
POPULATION_COPIES = 3


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """conf/config.yaml, composed and validated (the sections' own checks, then the rules
    between sections)."""
    task: TaskConf = MISSING
    reward: RewardConf = MISSING
    noise: NoiseConfig = dataclasses.field(default_factory=NoiseConfig)
    es: ESConf = MISSING
    iv: IVConf = MISSING
    parallel: ParallelConf = MISSING
    log: LogConf = MISSING
    resume: Optional[str] = None
    scale: Optional[ScaleConf] = None

    def __post_init__(self):
        from mjvar.rewards import weighted_params
        weighted_params(self.task.name, self.task.spec.rewards, self.reward.name, self.reward.weights)
        from mjvar.tasks import check_noise
        check_noise(self.task.spec, self.noise)   # the variations the task has (a dm_control task: no body kinds)
        if self.noise.schedule == "iv_target" and not self.iv.enabled:
            raise ValueError("noise.schedule=iv_target is not allowed with iv.enabled=false: it adapts the "
                             f"amplitude of noise.scheduled={self.noise.scheduled} from the SNR measured every "
                             "generation; set "
                             "iv.enabled=true or choose another schedule (fixed, inc_episode, inc_generation)")
        if self.noise.schedule == "iv_target":
            n, field = self.noise, VARIATIONS[self.noise.scheduled].field
            start = getattr(n, field)
            if not n.amplitude_min <= start <= n.amplitude_max:
                raise ValueError(f"noise.schedule=iv_target starts from noise.{field}={start!r}, which is outside "
                                 f"[noise.amplitude_min, noise.amplitude_max] = [{n.amplitude_min!r}, "
                                 f"{n.amplitude_max!r}]; allowed: a start amplitude within the bounds")
        self._check_population_fits()

    @property
    def num_params(self) -> int:
        """The controller's parameter count (mjvar.policy's layout), without importing it."""
        spec, hidden = self.task.spec, self.task.hidden
        return spec.obs_size * hidden + hidden + hidden * spec.act_size + spec.act_size

    def _check_population_fits(self) -> None:
        hidden, pop_size, n = self.task.hidden, self.es.pop_size, self.num_params
        need = POPULATION_COPIES * pop_size * n * 8
        try:
            have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            return
        if need > have:
            raise ValueError(f"es.pop_size={pop_size} with task.hidden={hidden} ({n} parameters each) needs about "
                             f"{need / 2**30:.1f} GiB for the population alone, and this machine has "
                             f"{have / 2**30:.1f} GiB: allowed is a population that fits in memory")

    @property
    def step_budget(self) -> int:
        return self.es.step_budget

    def to_dict(self) -> dict:
        """The configuration in conf/config.yaml's layout, marked with its format (run.json,
        checkpoints); the noise block is :meth:`NoiseConfig.to_dict`."""
        d = {"format": RUN_FORMAT, **dataclasses.asdict(self), "noise": self.noise.to_dict()}
        if d["task"]["robot"] is None:   # a built-in robot's files keep the bytes they always had
            del d["task"]["robot"]
        return d

    def differences(self, other: "TrainConfig") -> list:
        """The keys (dotted) that decide the results and differ between the two configs.
        The sections of RUN_SETTINGS (how many cores, which backend, what is logged, how
        often a checkpoint is written) and the keys of NOT_COMPARED are not among them, so
        a run can be resumed on another machine or re-run as part of another preset."""
        a, b = compared(self.to_dict()), compared(other.to_dict())
        return sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TrainConfig":
        """A configuration read from a file (run.json, a checkpoint's "config"), held to the
        schema and the rules of a fresh one; the layout of mjvar before the schema
        (RUN_FORMAT 1, see :func:`upgrade`) is read too. ValueError naming what is wrong."""
        d = upgrade(d)
        return _build(cls, {k: v for k, v in d.items() if k not in RUN_EXTRAS}, "")


def _build(cls, d, prefix: str):
    """The dataclass `cls` of the mapping `d`, its sections built alike: every key the
    schema's, every required one there; each value as the file holds it, for the
    sections' own checks to judge (no conversion: `"yes"` is not true)."""
    import typing
    if not isinstance(d, Mapping):
        raise ValueError(f"{prefix.rstrip('.') or 'the configuration'}={d!r} is not allowed: it is a group of keys")
    if cls is NoiseConfig:
        try:
            return NoiseConfig.from_dict(dict(d))
        except ValueError as e:
            raise ValueError(f"the configuration {e}" if str(e).startswith("has ") else str(e)) from None
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(d) - set(names))
    if unknown:
        raise ValueError(f"unknown key {prefix}{unknown[0]}; allowed: {', '.join(prefix + n for n in names)}")
    hints, kwargs = typing.get_type_hints(cls), {}
    for f in dataclasses.fields(cls):
        if f.name not in d:
            if f.default is dataclasses.MISSING or f.default == MISSING:   # no default, or the schema's "???"
                raise ValueError(f"the configuration has no {prefix}{f.name}; every key of conf/config.yaml is needed")
            continue
        value, kind = d[f.name], hints[f.name]
        optional = typing.get_origin(kind) is typing.Union
        inner = [a for a in typing.get_args(kind) if a is not type(None)]
        kind = inner[0] if optional and len(inner) == 1 else kind
        if dataclasses.is_dataclass(kind) and (value is not None or not optional):
            value = _build(kind, value, f"{prefix}{f.name}.")
        kwargs[f.name] = value
    return cls(**kwargs)


def compared(tree: Mapping) -> dict:
    """The dotted keys of a configuration (to_dict()) that decide a run's results, and their values."""
    return {k: v for k, v in flatten(tree).items() if k.split(".", 1)[0] not in RUN_SETTINGS + RUN_EXTRAS
            and not any(k == s or k.startswith(s + ".") for s in NOT_COMPARED)}


def flatten(tree: Mapping, prefix: str = "") -> dict:
    """{"es": {"sigma": 0.02}} -> {"es.sigma": 0.02}: the dotted keys of the command line."""
    out = {}
    for k, v in tree.items():
        if isinstance(v, Mapping):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def upgrade(d: Mapping) -> dict:
    """A saved configuration in the current layout (TrainConfig.to_dict(), RUN_FORMAT).

    mjvar before the schema (checkpoints and run.json files written until issue 18) saved
    its configuration flat: `task`/`reward` as names, `hidden`, `max_steps`, `episodes`,
    `postevals`, `posteval_seeds`, `seed` at the top, `iv_enabled`, the parallel and log
    keys by their own names, `reward_alive`/`reward_stall`, and `es` with the strategy's
    Adam constants. That layout is moved key by key into this one (the task's paper
    settings, which it did not keep, taken from the values they led to); anything else
    is returned as it is, for the schema to judge."""
    if not isinstance(d, Mapping):
        raise ValueError(f"the configuration is a {type(d).__name__}, not a mapping of conf/config.yaml's keys")
    d = dict(d)
    if "format" in d:
        if d["format"] != RUN_FORMAT:
            raise ValueError(f"the configuration has format {d['format']!r}; this mjvar reads {RUN_FORMAT!r} and "
                             "the flat layout before it (format 1)")
        return d
    if not isinstance(d.get("task"), str):
        return d
    es = d.get("es") if isinstance(d.get("es"), Mapping) else {}
    return {
        "task": {**{k: v for k, v in _paper_settings(d["task"]).items() if k in ("pop_size", "max_steps", "small_steps")},
                 "name": d["task"], "hidden": d.get("hidden")},
        "reward": {"name": d.get("reward"), "alive": d.get("reward_alive"), "stall": d.get("reward_stall")},
        "noise": d.get("noise"),
        "es": {**{k: es.get(k) for k in ("pop_size", "sigma", "lr", "weight_decay")},
               "max_steps": d.get("max_steps"), "episodes": d.get("episodes"), "postevals": d.get("postevals"),
               # runs written before the option drew fresh ones
               "posteval_seeds": d.get("posteval_seeds", "fresh"), "seed": d.get("seed")},
        "iv": {"enabled": d.get("iv_enabled", True)},
        "parallel": {k: d[k] for k in ("workers", "backend", "address", "ray_tasks") if k in d},
        "log": {k: d[k] for k in ("checkpoint_every", "console", "tensorboard", "video_every") if k in d},
        **{k: d[k] for k in RUN_EXTRAS if k in d},
    }


def paper_task(name: str) -> TaskConf:
    """The `task` section of conf/task/<name>.yaml: the paper's hidden units, population size
    and step budgets of the robot (their one place)."""
    settings = _paper_settings(name)
    if not settings:
        from mjvar.tasks import get_spec
        get_spec(name)   # the robot's own error: unknown, and which are allowed
        raise ValueError(f"task={name!r} has no conf/task/{name}.yaml")
    return TaskConf(**settings)


def _paper_settings(task: str) -> dict:
    """conf/task/<task>.yaml's keys; {} for a name without a file (the schema refuses it)."""
    from omegaconf import OmegaConf
    from mjvar.resources import resource
    if task.startswith("dmc:"):   # a dm_control suite task: mjvar.tasks.dmc's settings
        from mjvar.tasks import dmc
        dmc.parse(task)
        return {"name": task, **dmc.SETTINGS}
    path = resource("conf") / "task" / f"{task}.yaml"
    if not path.is_file():
        return {}
    node = OmegaConf.to_container(OmegaConf.load(path))
    return node


def omegaconf_message(e) -> str:
    """One line of an OmegaConf error: its message and the key it concerns."""
    msg = " ".join(str(getattr(e, "msg", None) or e).split())
    key = getattr(e, "full_key", None)
    return f"{key}: {msg}" if key and key not in msg else msg


_SCHEMA = None


def schema():
    """The schema as an OmegaConf node: TrainConfig's types, no values but noise's (writable:
    the frozen dataclasses are read-only only once they are objects)."""
    from omegaconf import OmegaConf
    global _SCHEMA
    if _SCHEMA is None:
        node = OmegaConf.structured(TrainConfig)
        _writable(node)
        _SCHEMA = node
    return _SCHEMA.copy()


def _writable(node) -> None:
    from omegaconf import DictConfig, OmegaConf
    OmegaConf.set_readonly(node, None)
    for k in node.keys():
        child = node._get_node(k)
        if isinstance(child, DictConfig):
            _writable(child)


def register() -> None:
    """The schema in Hydra's ConfigStore, as conf/config.yaml's first default."""
    from hydra.core.config_store import ConfigStore
    ConfigStore.instance().store(name=SCHEMA_NAME, node=schema())


@dataclasses.dataclass(frozen=True)
class Key:
    """A key of the schema: its type (the dataclass of a section) and, for an integer, its
    least value."""
    kind: Any
    min: Optional[int] = None

    @property
    def is_section(self) -> bool:
        return dataclasses.is_dataclass(self.kind)

    @property
    def allowed(self) -> str:
        return allowed(self.kind, self.min)


def keys() -> dict:
    """Every key of the schema (dotted, sections included) -> its :class:`Key`."""
    import typing
    out = {}

    def walk(cls, prefix):
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            t = hints[f.name]
            inner = [a for a in typing.get_args(t) if a is not type(None)]
            t = inner[0] if typing.get_origin(t) is typing.Union and len(inner) == 1 else t
            out[prefix + f.name] = Key(t, f.metadata.get("min"))
            if dataclasses.is_dataclass(t):
                walk(t, prefix + f.name + ".")
    walk(TrainConfig, "")
    return out


def from_hydra(cfg) -> TrainConfig:
    """The TrainConfig of a config Hydra composed from conf/config.yaml (its `hydra` node,
    if any, left aside); ValueError naming the first bad key, its value and what is allowed."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException
    try:
        node = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]) if "hydra" in cfg else cfg
        from mjvar.tasks.user import composed_task
        node = composed_task(node)   # a robot of your own: its MJCF relative to its task file
        if OmegaConf.get_type(node) is not TrainConfig:
            node = OmegaConf.merge(schema(), node)
        return OmegaConf.to_object(node)
    except OmegaConfBaseException as e:
        raise ValueError(omegaconf_message(e)) from None


register()
