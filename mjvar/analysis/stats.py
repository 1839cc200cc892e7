"""The statistics of the report, all from scipy.stats: the tests between conditions and
the spread across replications. Each returns plain floats; NaN where the data hold no
ranking to test (every value equal), so one flat condition never stops a report.

* Kruskal-Wallis H (`scipy.stats.kruskal`): average ranks for ties and H divided by the
  tie correction C = 1 - sum(t^3 - t) / (N^3 - N); p from the chi-square distribution
  with k - 1 degrees of freedom (asymptotic: scipy has no exact KW; with 3 replications
  per condition the approximation is rough, so read small p values as indicative).
* Mann-Whitney U (`scipy.stats.mannwhitneyu`), two-sided, U of the first sample,
  `method="auto"`: the exact distribution when a sample has at most 8 values and there
  are no ties (the usual case for a sweep's few replications with continuous returns),
  else the normal approximation with the tie-corrected variance and the continuity
  correction.
* Bonferroni: p times the number of comparisons, capped at 1.
"""
from __future__ import annotations

import math
from typing import Sequence, Tuple

import numpy as np


def _all_equal(groups) -> bool:
    return np.ptp(np.concatenate([np.asarray(g, dtype=np.float64) for g in groups])) == 0


def kruskal_wallis(groups: Sequence[Sequence[float]]) -> Tuple[float, int, float]:
    """(H, degrees of freedom, p) between the non-empty groups; H and p NaN when every
    value is equal. ValueError for fewer than two non-empty groups."""
    from scipy.stats import kruskal
    groups = [np.asarray(g, dtype=np.float64) for g in groups if len(g)]
    k = len(groups)
    if k < 2:
        raise ValueError(f"the Kruskal-Wallis test needs at least two non-empty groups, got {k}")
    if _all_equal(groups):
        return math.nan, k - 1, math.nan
    r = kruskal(*groups)
    return float(r.statistic), k - 1, float(r.pvalue)


def mann_whitney(a, b) -> Tuple[float, float]:
    """(U of `a`, two-sided p); NaN, NaN when every value of both is equal."""
    from scipy.stats import mannwhitneyu
    if _all_equal([a, b]):
        return math.nan, math.nan
    r = mannwhitneyu(a, b, alternative="two-sided", use_continuity=True, method="auto")
    return float(r.statistic), float(r.pvalue)


def bonferroni(p: float, comparisons: int) -> float:
    return min(1.0, p * comparisons) if math.isfinite(p) else math.nan


def spread_of(values, kind: str) -> float:
    """Spread of replication values: `std`, the sample standard deviation (ddof 1), or
    `ci95`, the half-width of the t-based 95% confidence interval of their mean; 0 for
    fewer than two finite values."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size < 2:
        return 0.0
    s = float(v.std(ddof=1))
    if kind == "std":
        return s
    from scipy.stats import t
    return float(t.ppf(0.975, v.size - 1) * s / math.sqrt(v.size))


def spread_rows(arr: np.ndarray, kind: str) -> np.ndarray:
    """Column-wise spread of [replications, points]."""
    return np.array([spread_of(arr[:, j], kind) for j in range(arr.shape[1])])
