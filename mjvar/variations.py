"""Morphological variations: initial-posture noise and per-step action noise.

Everything random about an episode is drawn up front from one integer *episode seed*,
so the dm_control task and the batched evaluator see identical variations for the same
seed (and the two members of a mirrored ES pair can share them exactly).
"""
from __future__ import annotations

import dataclasses
import numbers
from typing import Optional

import numpy as np

INIT_DISTS = ("uniform", "gaussian")
SCHEDULES = ("fixed", "inc_episode", "inc_generation", "iv_target")
EPISODE_STEPS = 1000  # the paper's episode length, in control steps
# the bound of episode seeds, the largest int32: every draw of one (training, evaluation,
# the dm_control task's own generator) is in [0, SEED_HIGH), every given one must be in
# [0, SEED_HIGH]
SEED_HIGH = 2**31 - 1


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """The variations of one condition: the value object that carries noise everywhere
    (training's `noise` config group and its Hydra schema, the evaluator, the dm_control
    task, the Gymnasium adapter, controller files, checkpoints and run.json). Validated
    once, when it is made; written and read as :meth:`to_dict` / :meth:`from_dict`.

    init: initial-posture noise on every actuated joint, radians (paper: 0.1, 0.03).
    init_dist: `uniform` draws U(-init, init) (the authors' code); `gaussian` draws
        N(0, init^2) (the paper's wording).
    action: standard deviation of the Gaussian noise added to every action component
        every control step; with the incremental schedules, the level they start from.
    schedule: `fixed`, `inc_episode` (rises linearly within the episode from `action` at
        step 0 to `action_max` at step 1000) or `inc_generation` (max(action,
        action_max * training progress), constant within a generation).
    action_max: the final level of the incremental schedules.
    scheduled: the variation (a name of VARIATIONS) whose amplitude `iv_target` adapts;
        its field's value (e.g. `action`) is the amplitude the run starts from.
    snr_target, amplitude_min, amplitude_max, step_factor: `iv_target`'s rule (see
        :func:`iv_target_update`): the SNR it steers to, the bounds of the amplitude and
        the factor of one generation's change.
    Outside the trainer (evaluation, rendering, the dm_control task, Gymnasium) the
    `iv_target` schedule is `fixed` at the start amplitude.
    """

    init: float = 0.1
    init_dist: str = "uniform"
    action: float = 0.01
    schedule: str = "fixed"
    action_max: Optional[float] = None
    scheduled: str = "action"
    snr_target: float = 0.3
    amplitude_min: float = 0.001
    amplitude_max: float = 1.0
    step_factor: float = 1.05

    def __post_init__(self):
        validate_noise(self)

    def to_dict(self) -> dict:
        """The noise block of run.json, checkpoints and controller files. The `iv_target`
        keys (IV_TARGET_KEYS) are written under that schedule or where not at their defaults, so the
        files of a run without that schedule are the bytes they were before the keys
        existed (tests/test_reward_weights.py pins them); :meth:`from_dict` reads a missing
        key as its default."""
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        return {k: v for k, v in dataclasses.asdict(self).items()
                if k not in IV_TARGET_KEYS or self.schedule == "iv_target" or v != defaults[k]}

    @classmethod
    def from_dict(cls, block) -> "NoiseConfig":
        """The noise of a file's noise block (:meth:`to_dict`); ValueError for a block that
        is not a mapping or has a key the object does not have."""
        names = [f.name for f in dataclasses.fields(cls)]
        if not isinstance(block, dict) or set(block) - set(names):
            extra = sorted(set(block) - set(names)) if isinstance(block, dict) else block
            raise ValueError(f"has a noise block with {extra!r}; allowed keys: {', '.join(names)}")
        return cls(**block)

    @classmethod
    def from_keywords(cls, **keywords) -> "NoiseConfig":
        """The noise of `mjvar.tasks.load`'s (and the Gymnasium environments') keyword
        arguments (KEYWORDS), validated once, its errors naming those keywords."""
        unknown = sorted(set(keywords) - set(KEYWORDS))
        if unknown:
            raise TypeError(f"unknown noise keyword {unknown[0]!r}; allowed: {', '.join(KEYWORDS)}")
        noise = object.__new__(cls)
        for f in dataclasses.fields(cls):
            object.__setattr__(noise, f.name, f.default)
        for keyword, value in keywords.items():
            object.__setattr__(noise, KEYWORDS[keyword], value)
        validate_noise(noise, name={f: k for k, f in KEYWORDS.items()}.get)
        return noise

    def keywords(self) -> dict:
        """This noise as `mjvar.tasks.load`'s keyword arguments."""
        return {k: getattr(self, f) for k, f in KEYWORDS.items()}

    def with_keywords(self, **keywords) -> "NoiseConfig":
        """This noise with some fields replaced, given as `load`'s keywords (errors name them);
        the fields that are no keyword (the `iv_target` keys) kept as they are."""
        if not keywords:
            return self
        changed = NoiseConfig.from_keywords(**{**self.keywords(), **keywords})
        return dataclasses.replace(changed, **{f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                                                if f.name not in KEYWORDS.values()})


# the keys of the iv_target schedule: in a noise block only where not at their defaults
IV_TARGET_KEYS = ("scheduled", "snr_target", "amplitude_min", "amplitude_max", "step_factor")

# the keyword arguments of mjvar.tasks.load and the Gymnasium environments -> the fields
KEYWORDS = {"init_noise": "init", "init_dist": "init_dist", "action_noise": "action",
            "schedule": "schedule", "action_max": "action_max"}

# a posture offset of more than half a turn is no longer a variation of the posture (and
# throws the joints far outside their ranges: runaway physics); the paper uses 0.03 and 0.1
INIT_MAX = float(np.pi)


@dataclasses.dataclass(frozen=True)
class Variation:
    """A kind of variation as the IV tools see it (`mjvar.ivscan`, the `iv_target`
    schedule): the NoiseConfig field that carries its amplitude, the largest amplitude
    allowed and why, and `mjvar.ivscan`'s default grid of amplitudes."""
    name: str
    field: str
    upper: float
    upper_why: str
    grid: tuple


# a variation's name -> its Variation: a new kind plugs into ivscan and iv_target by an entry here
VARIATIONS = {
    "init": Variation("init", "init", INIT_MAX, "a posture offset of at most half a turn",
                      (0.0, 0.01, 0.03, 0.05, 0.1, 0.2, 0.3, 0.5)),
    "action": Variation("action", "action", float("inf"), "no upper bound",
                        (0.0, 0.01, 0.03, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0)),
}


def variation(name: str) -> Variation:
    """The registered variation `name`; ValueError naming the allowed ones."""
    if name not in VARIATIONS:
        raise ValueError(f"variation {name!r} is unknown; allowed: {', '.join(VARIATIONS)}")
    return VARIATIONS[name]


def amplitude(noise: "NoiseConfig", name: str) -> float:
    """The amplitude of variation `name` in `noise`."""
    return float(getattr(noise, variation(name).field))


def with_amplitude(noise: "NoiseConfig", name: str, value: float) -> "NoiseConfig":
    """`noise` with variation `name` at amplitude `value`, on the `fixed` schedule (the
    other variations as they are): what the trainer's `iv_target` generation and each
    point of `mjvar.ivscan` run with."""
    return dataclasses.replace(noise, **{variation(name).field: float(value)}, schedule="fixed")


def iv_target_update(noise: "NoiseConfig", current: float, measured_snr: float) -> float:
    """The next generation's amplitude under `noise.schedule=iv_target`:

        a' = clip(a * f**d, amplitude_min, amplitude_max),
        d = +1 if SNR > snr_target, -1 if SNR < snr_target, 0 if equal,

    f = step_factor: a ranking cleaner than the target takes more variation, a noisier
    one less; the sign alone moves the amplitude, so one noisy IV measurement moves it by
    one factor at most."""
    measured_snr = float(measured_snr)
    if not np.isfinite(measured_snr):
        raise ValueError(f"iv_target needs a measured SNR, got {measured_snr!r}")
    d = np.sign(measured_snr - noise.snr_target)
    return float(np.clip(current * noise.step_factor ** d, noise.amplitude_min, noise.amplitude_max))


def _config_key(field: str) -> str:
    return f"noise.{field}"


def validate_noise(cfg: NoiseConfig, name=_config_key) -> None:
    """ValueError naming the first bad field as `name(field)` (training's noise.<field>)."""
    for key in ("init", "action"):
        value = getattr(cfg, key)
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value) or value < 0:
            raise ValueError(f"{name(key)}={value!r} is not allowed: it must be a finite number >= 0")
    if cfg.init > INIT_MAX:
        raise ValueError(f"{name('init')}={cfg.init!r} is not allowed: it must be in [0, {INIT_MAX:.4f}] rad "
                         "(a posture offset of at most half a turn; paper: 0.03 and 0.1)")
    if cfg.init_dist not in INIT_DISTS:
        raise ValueError(f"{name('init_dist')}={cfg.init_dist!r} is unknown; allowed: {', '.join(INIT_DISTS)}")
    if cfg.schedule not in SCHEDULES:
        raise ValueError(f"{name('schedule')}={cfg.schedule!r} is unknown; allowed: {', '.join(SCHEDULES)}")
    if cfg.schedule in ("inc_episode", "inc_generation"):
        if cfg.action_max is None:
            raise ValueError(
                f"{name('schedule')}={cfg.schedule!r} needs {name('action_max')} (the final action-noise level), "
                "which is missing; give a number >= 0 (paper: 0.36 or 0.55)")
    if cfg.action_max is not None:
        v = cfg.action_max
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not np.isfinite(v) or v < 0:
            raise ValueError(f"{name('action_max')}={v!r} is not allowed: it must be a finite number >= 0")
    _validate_iv_target(cfg, name)


def _finite(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, numbers.Real) and bool(np.isfinite(v))


def _validate_iv_target(cfg: NoiseConfig, name) -> None:
    """The keys of the `iv_target` schedule (checked whatever the schedule, so a run.json
    never holds a value the schedule would refuse). That a run starts within the bounds
    is training's rule (mjvar.config.TrainConfig): an evolved controller's noise may be
    run at any level (`Controller.environment(action_noise=0.0)`)."""
    if cfg.scheduled not in VARIATIONS:
        raise ValueError(f"{name('scheduled')}={cfg.scheduled!r} is unknown; allowed: {', '.join(VARIATIONS)}")
    kind = VARIATIONS[cfg.scheduled]
    if not _finite(cfg.snr_target) or not 0 < cfg.snr_target < 1:
        raise ValueError(f"{name('snr_target')}={cfg.snr_target!r} is not allowed: it must be a number in (0, 1) "
                         "(SNR is 1 for a ranking variations never change, about 0 at chance)")
    if not _finite(cfg.amplitude_min) or cfg.amplitude_min <= 0:
        raise ValueError(f"{name('amplitude_min')}={cfg.amplitude_min!r} is not allowed: it must be a finite "
                         "number > 0 (a multiplicative update never leaves 0)")
    if not _finite(cfg.amplitude_max) or not cfg.amplitude_min <= cfg.amplitude_max <= kind.upper:
        raise ValueError(f"{name('amplitude_max')}={cfg.amplitude_max!r} is not allowed: it must be a number in "
                         f"[{name('amplitude_min')}={cfg.amplitude_min!r}, {kind.upper:g}] "
                         f"({kind.upper_why})")
    if not _finite(cfg.step_factor) or cfg.step_factor <= 1:
        raise ValueError(f"{name('step_factor')}={cfg.step_factor!r} is not allowed: it must be a finite number > 1")


@dataclasses.dataclass
class EpisodeNoise:
    """Unit-scale draws of a batch of episodes: scale them with the config."""

    init_unit: np.ndarray    # [B, n_act], U(-1, 1) or N(0, 1)
    action_unit: np.ndarray  # [B, T, n_act], N(0, 1)


def draw_episode_noise(seeds, n_act: int, init_dist: str, steps: int = EPISODE_STEPS) -> EpisodeNoise:
    """One generator per episode seed: the draws of an episode do not depend on the batch."""
    seeds = np.atleast_1d(np.asarray(seeds, dtype=np.int64))
    init = np.zeros((len(seeds), n_act))
    action = np.zeros((len(seeds), steps, n_act))
    for i, s in enumerate(seeds):
        if s >= 0:   # a negative seed marks a slot without an episode: it draws nothing
            d = EpisodeDraws(int(s), n_act, init_dist)
            init[i], action[i] = d.init_unit, d.action(steps)
    return EpisodeNoise(init, action)


class EpisodeDraws:
    """The random draws of one episode, from its seed: first the posture noise, then the
    action noise step after step.

    A numpy Generator fills a (steps, n) array with the same numbers however the steps
    are split across calls, so the evaluator draws an episode's action noise a block of
    steps at a time, only for the blocks the episode reaches, and gets exactly its
    `draw_episode_noise` values without holding [episodes, 1000, n_act] in memory
    (136 MB for a Humanoid population with IV).
    """

    __slots__ = ("generator", "n_act", "init_unit")

    def __init__(self, seed: int, n_act: int, init_dist: str):
        self.generator = np.random.default_rng(int(seed))
        self.n_act = n_act
        self.init_unit = (self.generator.uniform(-1.0, 1.0, n_act) if init_dist == "uniform"
                          else self.generator.standard_normal(n_act))

    def action(self, steps: int) -> np.ndarray:
        """The next `steps` steps of N(0, 1) action noise: [steps, n_act]."""
        return self.generator.standard_normal((steps, self.n_act))


def init_noise(cfg: NoiseConfig, unit: np.ndarray) -> np.ndarray:
    """Joint-position offsets for the actuated joints (velocities start at zero)."""
    return cfg.init * unit


def action_sigma(cfg: NoiseConfig, step, progress: float = 0.0, steps: int = EPISODE_STEPS):
    """Action-noise standard deviation at control step `step` (int or array).

    `progress` = environment steps done / step budget, set by the trainer (used only by
    `inc_generation`).
    """
    step = np.asarray(step, dtype=np.float64)
    if cfg.schedule in ("fixed", "iv_target"):   # iv_target: the trainer passes its current level as `fixed`
        return np.full_like(step, cfg.action)
    if cfg.schedule == "inc_episode":
        return cfg.action + (cfg.action_max - cfg.action) * step / steps
    level = max(cfg.action, cfg.action_max * float(progress))
    return np.full_like(step, level)


def action_noise(cfg: NoiseConfig, unit_t: np.ndarray, step, progress: float = 0.0) -> np.ndarray:
    """Noise added to the actions at control step `step`; unit_t is [B, n_act]."""
    sigma = action_sigma(cfg, step, progress)
    return np.asarray(sigma)[..., None] * unit_t if np.ndim(sigma) else sigma * unit_t
