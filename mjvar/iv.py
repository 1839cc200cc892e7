"""Impact of Variations (IV) and its signal-to-noise ratio (Carvalho & Nolfi; docs/tutorials/iv-snr.md).

Every generation the population is evaluated twice under independent variations; IV is
the mean normalised displacement of each individual's rank position between the two:

    IV = (1/s) * sum_i |r1_i - r2_i| / (s - 1)

0 means the variations never changed the ranking; for two independent random rankings
its expectation is exactly (s + 1) / (3 s), which tends to 1/3 for large s (0.342 for
s = 40, 0.334 for s = 500). The paper rounds this chance level to 0.333 and defines
SNR = (0.333 - IV) / 0.333; :func:`snr` keeps the paper's constant so our numbers are
comparable with its figures.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHANCE_IV", "rank_positions", "impact_of_variations", "snr"]

CHANCE_IV = 0.333  # the paper's rounded chance level of IV


def _fitness_vector(name: str, fitness) -> np.ndarray:
    x = np.asarray(fitness, dtype=np.float64)
    if x.ndim != 1 or x.shape[0] < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 fitnesses (s >= 2), "
                         f"got shape {x.shape}")
    if np.isnan(x).any():
        raise ValueError(f"{name} contains NaN at rows {np.flatnonzero(np.isnan(x)).tolist()}; "
                         f"rank positions need comparable values")
    return x


def rank_positions(fitness) -> np.ndarray:
    """Rank position of each individual: 0 for the best (highest fitness), s-1 for the worst.

    Ties are broken by index order (a stable sort): among equal fitnesses the earlier
    index gets the better (smaller) position. IV itself does not depend on whether
    positions count from the best or the worst end.
    """
    x = _fitness_vector("fitness", fitness)
    positions = np.empty(x.shape[0], dtype=np.int64)
    positions[np.argsort(-x, kind="stable")] = np.arange(x.shape[0])
    return positions


def impact_of_variations(fitness_a, fitness_b) -> float:
    """IV of two evaluations of the same population (row i is individual i in both)."""
    a = _fitness_vector("fitness_a", fitness_a)
    b = _fitness_vector("fitness_b", fitness_b)
    if a.shape != b.shape:
        raise ValueError(f"fitness_a and fitness_b must score the same population, got "
                         f"{a.shape[0]} and {b.shape[0]} individuals")
    s = a.shape[0]
    displacement = np.abs(rank_positions(a) - rank_positions(b))
    return float(displacement.sum() / (s - 1) / s)


def snr(iv: float) -> float:
    """The paper's signal-to-noise ratio (0.333 - IV) / 0.333: 1 for a noise-free ranking,
    about 0 for a ranking decided by the variations alone."""
    iv = float(iv)
    if not math.isfinite(iv) or iv < 0:
        raise ValueError(f"iv must be a finite number >= 0, got {iv!r}")
    return (CHANCE_IV - iv) / CHANCE_IV
