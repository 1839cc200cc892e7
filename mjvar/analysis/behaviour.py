"""The behaviour classes of docs/reproduction/RULES.md, section 4, defined once.

From one episode of a run's best controller (the episode without variations), of L control
steps (at most 1000) in which its floor position moves D metres forward:
- `dives`: L < 100 (the episode ends within 1.65 s, whatever the distance);
- `walks`: L >= 100 and D >= 2 m;
- `stands still`: L = 1000 and D < 2 m;
- `falls in place`: 100 <= L < 1000 and D < 2 m.
"""
from __future__ import annotations

from typing import Iterable

from mjvar.tasks.robots import CONTROL_DT as DT      # seconds per control step
from mjvar.variations import EPISODE_STEPS as EPISODE   # control steps of a full episode

DIVE_STEPS = 100
WALK_METRES = 2.0

WALKS, STANDS, FALLS, DIVES = "walks", "stands still", "falls in place", "dives"
CLASSES = (WALKS, STANDS, FALLS, DIVES)


def classify(length: float, distance_m: float) -> str:
    """The class of one episode of `length` control steps moving `distance_m` forward."""
    length, distance_m = float(length), float(distance_m)
    if not 0 < length <= EPISODE:
        raise ValueError(f"an episode lasts 1 to {EPISODE} control steps, got {length:g}")
    if length < DIVE_STEPS:
        return DIVES
    if distance_m >= WALK_METRES:
        return WALKS
    return STANDS if length == EPISODE else FALLS


def speed(length: float, distance_m: float) -> float:
    """Mean forward speed over the episode, m/s."""
    return float(distance_m) / (float(length) * DT)


def counts(episodes: Iterable[tuple]) -> dict:
    """{class: number of (length, distance) episodes in it}, every class present."""
    out = dict.fromkeys(CLASSES, 0)
    for length, distance in episodes:
        out[classify(length, distance)] += 1
    return out


def short(c: dict) -> str:
    """"W/S/F/D" counts, e.g. "1/3/1/0" (walks / stands still / falls in place / dives)."""
    return "/".join(str(c[k]) for k in CLASSES)
