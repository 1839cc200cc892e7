"""Morphological variations: initial-posture noise, per-step action noise, and the body
and surface variations of an episode (floor friction, link masses, motor strength, limb
length).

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
# the body and surface variations: each a relative amplitude a, its per-episode factor
# 1 + a*u with u ~ U(-1, 1) (`body_dist: uniform`) or N(0, 1) clipped to [-3, 3]
# (`gaussian`), one factor per part (`body_scope: part`) or one for all (`global`)
BODY_KINDS = ("friction", "mass", "strength", "length")
BODY_DISTS = ("uniform", "gaussian")
BODY_SCOPES = ("part", "global")
GAUSSIAN_CLIP = 3.0
# what `noise.scheduled` may name under each schedule that moves an amplitude: inc_episode
# raises action noise within the episode (a body does not change within one);
# inc_generation raises action noise or a body kind across generations; iv_target adapts
# any registered variation (VARIATIONS, below)
INC_GENERATION_KINDS = ("action",) + BODY_KINDS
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
    friction, mass, strength, length: relative amplitudes of the body and surface
        variations (0: off): each episode scales the floor's and the parts' friction,
        the links' masses with their inertias, each actuator's gear, and the limbs'
        lengths (mjvar.tasks.bodies) by factors 1 + a*u.
    body_dist: `uniform` u ~ U(-1, 1), `gaussian` u ~ N(0, 1) clipped to [-3, 3].
    body_scope: `part` draws one factor per geom / link / actuator / limb, `global` one
        factor per kind.
    scheduled: the variation (a name of VARIATIONS) a schedule moves: `action` (the
        paper's; the only one under `inc_episode`), a body kind under `inc_generation`
        (its amplitude max(a, action_max * progress)), any of them under `iv_target`,
        which starts from that variation's field (e.g. `action`). Under `fixed` it must
        stay `action`.
    snr_target, amplitude_min, amplitude_max, step_factor: `iv_target`'s rule (see
        :func:`iv_target_update`): the SNR it steers to, the bounds of the amplitude and
        the factor of one generation's change.
    Outside the trainer (evaluation, rendering, the dm_control task, Gymnasium) the
    `iv_target` schedule is `fixed` at the start amplitude.

    The defaults below are conf/noise/default.yaml's, key for key (tests/test_defaults.py).
    """

    init: float = 0.1
    init_dist: str = "uniform"
    action: float = 0.01
    schedule: str = "fixed"
    action_max: Optional[float] = None
    friction: float = 0.0
    mass: float = 0.0
    strength: float = 0.0
    length: float = 0.0
    body_dist: str = "uniform"
    body_scope: str = "part"
    scheduled: str = "action"
    snr_target: float = 0.3
    amplitude_min: float = 0.001
    amplitude_max: float = 1.0
    step_factor: float = 1.05

    def __post_init__(self):
        validate_noise(self)

    def to_dict(self) -> dict:
        """The noise block of run.json, checkpoints and controller files: the paper's five
        keys always; the body variations' keys (BODY_KEYS) and the `iv_target` keys
        (IV_TARGET_KEYS) where not at their defaults, and the latter always under that
        schedule. A condition without them writes the very block it wrote before they
        existed (tests/test_reward_weights.py pins the bytes); :meth:`from_dict` reads a
        missing key as its default."""
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        return {k: v for k, v in dataclasses.asdict(self).items()
                if k not in OPTIONAL_KEYS or v != defaults[k]
                or (k in IV_TARGET_KEYS and self.schedule == "iv_target")}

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

    @property
    def body(self) -> bool:
        """Whether any body or surface variation is on (its amplitude, or its schedule's)."""
        return any(self.body_amplitude(k, 1.0) > 0 for k in BODY_KINDS)

    def body_amplitude(self, kind: str, progress: float = 0.0) -> float:
        """The amplitude of body kind `kind` at training progress `progress` (steps done /
        budget): its own value, or under `inc_generation` of it, max(value, action_max *
        progress)."""
        value = float(getattr(self, kind))
        if self.schedule == "inc_generation" and self.scheduled == kind:
            return max(value, float(self.action_max) * float(progress))
        return value


# the body variations' keys and the iv_target schedule's: in a noise block only where not at
# their defaults (the latter always under that schedule), so the block of a condition
# without them is the one written before they existed
BODY_KEYS = BODY_KINDS + ("body_dist", "body_scope")
IV_TARGET_KEYS = ("scheduled", "snr_target", "amplitude_min", "amplitude_max", "step_factor")
OPTIONAL_KEYS = BODY_KEYS + IV_TARGET_KEYS

# the keyword arguments of mjvar.tasks.load and the Gymnasium environments -> the fields
KEYWORDS = {"init_noise": "init", "init_dist": "init_dist", "action_noise": "action",
            "schedule": "schedule", "action_max": "action_max", "friction": "friction", "mass": "mass",
            "strength": "strength", "length": "length", "body_dist": "body_dist",
            "body_scope": "body_scope", "scheduled": "scheduled"}

# a posture offset of more than half a turn is no longer a variation of the posture (and
# throws the joints far outside their ranges: runaway physics); the paper uses 0.03 and 0.1
INIT_MAX = float(np.pi)


@dataclasses.dataclass(frozen=True)
class Variation:
    """A kind of variation as the IV tools see it (`mjvar.ivscan`, the `iv_target`
    schedule, `noise.scheduled`): the NoiseConfig field that carries its amplitude, the
    largest amplitude allowed and why, and `mjvar.ivscan`'s default grid of amplitudes.
    A body kind's bound depends on `body_dist` and is open (every factor 1 + a*u > 0)."""
    name: str
    field: str
    upper: float
    upper_why: str
    grid: tuple
    body: bool = False

    def bound(self, body_dist: str = "uniform") -> float:
        return body_limit(body_dist) if self.body else self.upper

    def allows(self, value: float, body_dist: str = "uniform", low: float = 0.0) -> bool:
        """Whether `value` is an amplitude of this kind (and at least `low`)."""
        hi = self.bound(body_dist)
        return low <= value and (value < hi if self.body else value <= hi)

    def interval(self, body_dist: str = "uniform", low="0") -> str:
        """The allowed amplitudes, as text: [low, bound] or [low, bound)."""
        return f"[{low}, {self.bound(body_dist):g}{')' if self.body else ']'}"

    def why(self, body_dist: str = "uniform") -> str:
        return f"{self.upper_why} with body_dist={body_dist}" if self.body else self.upper_why

    def default_grid(self, body_dist: str = "uniform") -> tuple:
        """mjvar.ivscan's grid: this kind's, less the amplitudes `body_dist` refuses."""
        return tuple(a for a in self.grid if self.allows(a, body_dist))


_BODY_GRID = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9)
_BODY_WHY = "every factor 1 + a*u stays > 0"

# a variation's name -> its Variation: a new kind plugs into ivscan, iv_target and
# noise.scheduled by an entry here
VARIATIONS = {
    "init": Variation("init", "init", INIT_MAX, "a posture offset of at most half a turn",
                      (0.0, 0.01, 0.03, 0.05, 0.1, 0.2, 0.3, 0.5)),
    "action": Variation("action", "action", float("inf"), "no upper bound",
                        (0.0, 0.01, 0.03, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0)),
    **{k: Variation(k, k, 1.0, _BODY_WHY, _BODY_GRID, body=True) for k in BODY_KINDS},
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
    """`noise` with variation `name` at amplitude `value`, on the `fixed` schedule (which
    schedules nothing: `scheduled` back to `action`; the other variations as they are):
    what the trainer's `iv_target` generation and each point of `mjvar.ivscan` run with."""
    return dataclasses.replace(noise, **{variation(name).field: float(value)}, schedule="fixed",
                               scheduled="action")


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
        if not _finite(value) or value < 0:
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
        if not _finite(v) or v < 0:
            raise ValueError(f"{name('action_max')}={v!r} is not allowed: it must be a finite number >= 0")
    _validate_body(cfg, name)
    _validate_scheduled(cfg, name)


def _finite(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, numbers.Real) and bool(np.isfinite(v))


def body_limit(dist: str) -> float:
    """The amplitudes a body kind allows are [0, body_limit): every factor 1 + a*u stays > 0
    (a friction, mass, gear or length of zero or less is no body)."""
    return 1.0 if dist == "uniform" else 1.0 / GAUSSIAN_CLIP


def _validate_body(cfg: NoiseConfig, name) -> None:
    if cfg.body_dist not in BODY_DISTS:
        raise ValueError(f"{name('body_dist')}={cfg.body_dist!r} is unknown; allowed: {', '.join(BODY_DISTS)}")
    if cfg.body_scope not in BODY_SCOPES:
        raise ValueError(f"{name('body_scope')}={cfg.body_scope!r} is unknown; allowed: {', '.join(BODY_SCOPES)}")
    limit = body_limit(cfg.body_dist)
    draw = "U(1-a, 1+a)" if cfg.body_dist == "uniform" else f"N(1, a^2) clipped to 1 +- {GAUSSIAN_CLIP:g}a"
    for key in BODY_KINDS:
        value = getattr(cfg, key)
        if not _finite(value) or value < 0:
            raise ValueError(f"{name(key)}={value!r} is not allowed: it must be a finite number >= 0 "
                             "(a relative amplitude; 0 is off)")
        if value >= limit:
            raise ValueError(f"{name(key)}={value!r} is not allowed: with {name('body_dist')}={cfg.body_dist} "
                             f"(factors {draw}) it must be in [0, {limit:.4g}), so that every {key} factor "
                             "stays > 0")


def _validate_scheduled(cfg: NoiseConfig, name) -> None:
    """`scheduled` and the `iv_target` keys (checked whatever the schedule, so a run.json
    never holds a value a schedule would refuse). That an `iv_target` run starts within
    the bounds is training's rule (mjvar.config.TrainConfig): an evolved controller's
    noise may be run at any level (`Controller.environment(action_noise=0.0)`)."""
    if cfg.scheduled not in VARIATIONS:
        raise ValueError(f"{name('scheduled')}={cfg.scheduled!r} is unknown; allowed: {', '.join(VARIATIONS)}")
    allowed = {"fixed": ("action",), "inc_episode": ("action",), "inc_generation": INC_GENERATION_KINDS,
               "iv_target": tuple(VARIATIONS)}[cfg.schedule]
    if cfg.scheduled not in allowed:
        why = {"fixed": "the fixed schedule moves nothing",
               "inc_episode": "a body or the posture does not change within an episode",
               "inc_generation": "inc_generation raises action noise or a body kind"}[cfg.schedule]
        raise ValueError(f"{name('scheduled')}={cfg.scheduled!r} is not allowed with {name('schedule')}="
                         f"{cfg.schedule!r} ({why}); allowed there: {', '.join(allowed)}"
                         + ("" if cfg.schedule == "inc_generation" else
                            "; a body kind or the posture is moved by inc_generation or iv_target"))
    if cfg.schedule == "inc_generation" and cfg.scheduled in BODY_KINDS:
        limit = body_limit(cfg.body_dist)
        if cfg.action_max >= limit:
            raise ValueError(f"{name('action_max')}={cfg.action_max!r} is not allowed as the final {cfg.scheduled} "
                             f"amplitude: with {name('body_dist')}={cfg.body_dist} it must be in [0, {limit:.4g})")
    kind = VARIATIONS[cfg.scheduled]
    if not _finite(cfg.snr_target) or not 0 < cfg.snr_target < 1:
        raise ValueError(f"{name('snr_target')}={cfg.snr_target!r} is not allowed: it must be a number in (0, 1) "
                         "(SNR is 1 for a ranking variations never change, about 0 at chance)")
    if not _finite(cfg.amplitude_min) or cfg.amplitude_min <= 0:
        raise ValueError(f"{name('amplitude_min')}={cfg.amplitude_min!r} is not allowed: it must be a finite "
                         "number > 0 (a multiplicative update never leaves 0)")
    low = f"{name('amplitude_min')}={cfg.amplitude_min!r}"
    # the scheduled variation's own bound holds under iv_target (the only schedule that reads
    # the bounds); whatever the schedule they are numbers with min <= max
    bounded = kind if cfg.schedule == "iv_target" else VARIATIONS["action"]
    if not _finite(cfg.amplitude_max) or not bounded.allows(cfg.amplitude_max, cfg.body_dist, low=cfg.amplitude_min):
        raise ValueError(f"{name('amplitude_max')}={cfg.amplitude_max!r} is not allowed: it must be a number in "
                         f"{bounded.interval(cfg.body_dist, low=low)} "
                         f"({bounded.why(cfg.body_dist)})")
    if not _finite(cfg.step_factor) or cfg.step_factor <= 1:
        raise ValueError(f"{name('step_factor')}={cfg.step_factor!r} is not allowed: it must be a finite number > 1")


@dataclasses.dataclass
class EpisodeNoise:
    """Unit-scale draws of a batch of episodes: scale them with the config."""

    init_unit: np.ndarray    # [B, n_act], U(-1, 1) or N(0, 1)
    action_unit: np.ndarray  # [B, T, n_act], N(0, 1)
    body_units: Optional[list] = None   # per episode, draw_body_units' dict (None: no body draws)


def draw_episode_noise(seeds, n_act: int, init_dist: str, steps: int = EPISODE_STEPS,
                       body=None) -> EpisodeNoise:
    """One generator per episode seed: the draws of an episode do not depend on the batch.
    `body`: (counts, dist, scope) of the body kinds' draws (EpisodeDraws), or None."""
    seeds = np.atleast_1d(np.asarray(seeds, dtype=np.int64))
    init = np.zeros((len(seeds), n_act))
    action = np.zeros((len(seeds), steps, n_act))
    units = [None] * len(seeds)
    for i, s in enumerate(seeds):
        if s >= 0:   # a negative seed marks a slot without an episode: it draws nothing
            d = EpisodeDraws(int(s), n_act, init_dist, body)
            init[i], action[i], units[i] = d.init_unit, d.action(steps), d.body_units
    return EpisodeNoise(init, action, units)


class EpisodeDraws:
    """The random draws of one episode, from its seed: first the posture noise, then (with
    body variations on: `body` = (counts, dist, scope)) the body kinds' unit draws, then
    the action noise step after step.

    A numpy Generator fills a (steps, n) array with the same numbers however the steps
    are split across calls, so the evaluator draws an episode's action noise a block of
    steps at a time, only for the blocks the episode reaches, and gets exactly its
    `draw_episode_noise` values without holding [episodes, 1000, n_act] in memory
    (136 MB for a Humanoid population with IV).
    """

    __slots__ = ("generator", "n_act", "init_unit", "body_units")

    def __init__(self, seed: int, n_act: int, init_dist: str, body=None):
        self.generator = np.random.default_rng(int(seed))
        self.n_act = n_act
        self.init_unit = (self.generator.uniform(-1.0, 1.0, n_act) if init_dist == "uniform"
                          else self.generator.standard_normal(n_act))
        self.body_units = None if body is None else draw_body_units(self.generator, *body)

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
    # fixed, iv_target (the trainer passes its current level as `fixed`), and a body kind's
    # inc_generation: the action noise stays at its level
    if cfg.schedule in ("fixed", "iv_target") or cfg.scheduled != "action":
        return np.full_like(step, cfg.action)
    if cfg.schedule == "inc_episode":
        return cfg.action + (cfg.action_max - cfg.action) * step / steps
    level = max(cfg.action, cfg.action_max * float(progress))
    return np.full_like(step, level)


def action_noise(cfg: NoiseConfig, unit_t: np.ndarray, step, progress: float = 0.0) -> np.ndarray:
    """Noise added to the actions at control step `step`; unit_t is [B, n_act]."""
    sigma = action_sigma(cfg, step, progress)
    return np.asarray(sigma)[..., None] * unit_t if np.ndim(sigma) else sigma * unit_t


# limb lengths come from a pool of this many compiled bodies per condition (mjvar.tasks.bodies):
# an episode draws the index of its one
LENGTH_VARIANTS = 32


def draw_body_units(generator: np.random.Generator, counts: dict, dist: str, scope: str) -> dict:
    """Unit draws of every body kind, in BODY_KINDS' order, from `generator`: {kind:
    [counts[kind]]} (`global`: one draw per kind, repeated over its parts), then "variant":
    the index of the limb lengths in the pool. An episode draws them from its own
    generator right after its posture noise (EpisodeDraws), in one call."""
    sizes = [counts[k] if scope == "part" else 1 for k in BODY_KINDS]
    n = sum(sizes)
    r = generator.random(n + 1)
    u = 2.0 * r[:n] - 1.0 if dist == "uniform" else np.clip(generator.standard_normal(n), -GAUSSIAN_CLIP,
                                                              GAUSSIAN_CLIP)
    out, at = {}, 0
    for kind, size in zip(BODY_KINDS, sizes):
        part = u[at:at + size]
        out[kind] = np.repeat(part, counts[kind]) if scope == "global" else part
        at += size
    out["variant"] = min(int(r[n] * LENGTH_VARIANTS), LENGTH_VARIANTS - 1)
    return out


def body_units(seed, counts: dict, dist: str, scope: str) -> dict:
    """:func:`draw_body_units` from a generator of its own, default_rng(seed) (the limb
    pool's variants: seed = (variant, stream))."""
    return draw_body_units(np.random.default_rng(seed), counts, dist, scope)


def body_factors(cfg: NoiseConfig, units: dict, progress: float = 0.0) -> dict:
    """The factors 1 + a*u of the kinds that are on: {kind: [n]} (a kind at 0 is left out)."""
    out = {}
    for kind in BODY_KINDS:
        a = cfg.body_amplitude(kind, progress)
        if a > 0:
            out[kind] = 1.0 + a * units[kind]
    return out
