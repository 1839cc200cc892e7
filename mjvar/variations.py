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
SCHEDULES = ("fixed", "inc_episode", "inc_generation")
# the body and surface variations: each a relative amplitude a, its per-episode factor
# 1 + a*u with u ~ U(-1, 1) (`body_dist: uniform`) or N(0, 1) clipped to [-3, 3]
# (`gaussian`), one factor per part (`body_scope: part`) or one for all (`global`)
BODY_KINDS = ("friction", "mass", "strength", "length")
BODY_DISTS = ("uniform", "gaussian")
BODY_SCOPES = ("part", "global")
GAUSSIAN_CLIP = 3.0
# what `noise.scheduled` may name: the variation whose amplitude the incremental schedule
# raises (action noise, the paper's; or one body kind, by `inc_generation` only)
SCHEDULED = ("action",) + BODY_KINDS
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
    scheduled: the variation the incremental schedule raises: `action` (the paper's),
        or a body kind under `inc_generation` (its amplitude max(a, action_max * progress)).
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

    def __post_init__(self):
        validate_noise(self)

    def to_dict(self) -> dict:
        """The noise block of run.json, checkpoints and controller files: the paper's five
        keys, and of the body variations' keys (BODY_KEYS) those not at their defaults, so
        a condition without body variations writes the very block it wrote before they
        existed (from_dict gives the missing ones their defaults)."""
        d = dataclasses.asdict(self)
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        return {k: v for k, v in d.items() if k not in BODY_KEYS or v != defaults[k]}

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
        """This noise with some fields replaced, given as `load`'s keywords (errors name them)."""
        return self if not keywords else NoiseConfig.from_keywords(**{**self.keywords(), **keywords})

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


# the body variations' keys: written in a noise block only when not at their defaults
BODY_KEYS = BODY_KINDS + ("body_dist", "body_scope", "scheduled")

# the keyword arguments of mjvar.tasks.load and the Gymnasium environments -> the fields
KEYWORDS = {"init_noise": "init", "init_dist": "init_dist", "action_noise": "action",
            "schedule": "schedule", "action_max": "action_max", "friction": "friction", "mass": "mass",
            "strength": "strength", "length": "length", "body_dist": "body_dist",
            "body_scope": "body_scope", "scheduled": "scheduled"}

# a posture offset of more than half a turn is no longer a variation of the posture (and
# throws the joints far outside their ranges: runaway physics); the paper uses 0.03 and 0.1
INIT_MAX = float(np.pi)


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
    if cfg.schedule != "fixed":
        if cfg.action_max is None:
            raise ValueError(
                f"{name('schedule')}={cfg.schedule!r} needs {name('action_max')} (the final action-noise level), "
                "which is missing; give a number >= 0 (paper: 0.36 or 0.55)")
    if cfg.action_max is not None:
        v = cfg.action_max
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not np.isfinite(v) or v < 0:
            raise ValueError(f"{name('action_max')}={v!r} is not allowed: it must be a finite number >= 0")
    _validate_body(cfg, name)


def body_limit(dist: str) -> float:
    """The amplitudes a body kind allows are [0, body_limit): every factor 1 + a*u stays > 0
    (a friction, mass, gear or length of zero or less is no body)."""
    return 1.0 if dist == "uniform" else 1.0 / GAUSSIAN_CLIP


def _validate_body(cfg: NoiseConfig, name) -> None:
    if cfg.body_dist not in BODY_DISTS:
        raise ValueError(f"{name('body_dist')}={cfg.body_dist!r} is unknown; allowed: {', '.join(BODY_DISTS)}")
    if cfg.body_scope not in BODY_SCOPES:
        raise ValueError(f"{name('body_scope')}={cfg.body_scope!r} is unknown; allowed: {', '.join(BODY_SCOPES)}")
    if cfg.scheduled not in SCHEDULED:
        raise ValueError(f"{name('scheduled')}={cfg.scheduled!r} is unknown; allowed: {', '.join(SCHEDULED)}")
    limit = body_limit(cfg.body_dist)
    draw = "U(1-a, 1+a)" if cfg.body_dist == "uniform" else f"N(1, a^2) clipped to 1 +- {GAUSSIAN_CLIP:g}a"
    for key in BODY_KINDS:
        value = getattr(cfg, key)
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value) or value < 0:
            raise ValueError(f"{name(key)}={value!r} is not allowed: it must be a finite number >= 0 "
                             "(a relative amplitude; 0 is off)")
        if value >= limit:
            raise ValueError(f"{name(key)}={value!r} is not allowed: with {name('body_dist')}={cfg.body_dist} "
                             f"(factors {draw}) it must be in [0, {limit:.4g}), so that every {key} factor "
                             "stays > 0")
    if cfg.scheduled != "action":
        if cfg.schedule != "inc_generation":
            raise ValueError(f"{name('scheduled')}={cfg.scheduled!r} is not allowed with "
                             f"{name('schedule')}={cfg.schedule!r}: a body kind is raised by inc_generation only "
                             "(a body does not change within an episode); allowed: noise.scheduled=action, or "
                             "noise.schedule=inc_generation")
        if cfg.action_max >= limit:
            raise ValueError(f"{name('action_max')}={cfg.action_max!r} is not allowed as the final {cfg.scheduled} "
                             f"amplitude: with {name('body_dist')}={cfg.body_dist} it must be in [0, {limit:.4g})")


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
    if cfg.schedule == "fixed" or cfg.scheduled != "action":   # a body kind's schedule leaves it fixed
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
