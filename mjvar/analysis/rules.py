"""The verdict rules of docs/reproduction/RULES.md, sections 2 and 3, as functions.

* `hodges_lehmann(a, b)`: the shift B - A (median of all pairwise differences) with its 95 %
  interval: the exact distribution-free (Moses) interval from the Mann-Whitney null
  distribution when both arms have at least 4 runs, otherwise a percentile bootstrap
  (10 000 resamples, seed 0, `scipy.stats.bootstrap`).
* `mann_whitney_p(a, b)`: two-sided Mann-Whitney U (`scipy.stats.mannwhitneyu`), exact when
  there are no ties, the normal approximation (tie-corrected, continuity correction)
  otherwise.
* `holm(ps)`: Holm's step-down adjustment (scipy.stats has none; its
  `false_discovery_control` is Benjamini-Hochberg).
* `directional` / `null`: the symmetric categories of section 3.
* `proportion`: a share with its Clopper-Pearson interval (`scipy.stats.binomtest`) and the
  count category of section 3.
* `chance_iv(s)` / `chance_snr(s)`: IV and SNR of a ranking by chance at population s.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Sequence

import numpy as np

ALPHA = 0.05
BOOTSTRAP_RESAMPLES = 10_000
EXACT_MIN_N = 4          # runs per arm from which the exact interval is used (RULES.md 2)
MIN_RUNS = 3             # fewer runs in an arm: "too weak" (RULES.md 3)
MARGIN_SHARE = 0.10      # m = 10 % of the reference arm's median
IV_MARGIN = 0.02         # m for IV, absolute

AGREES = "agrees"
AGREES_DIR = "agrees (direction only)"
DISAGREES = "disagrees"
DISAGREES_DIR = "disagrees (direction only)"
NO_DIFFERENCE = "disagrees (no difference)"
TOO_WEAK = "too weak"
MIXED = "mixed"
NOT_RUN = "not run"
CATEGORIES = (AGREES, AGREES_DIR, DISAGREES, DISAGREES_DIR, NO_DIFFERENCE, TOO_WEAK)


def _arr(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).ravel()


@lru_cache(maxsize=None)
def mwu_null_counts(m: int, n: int) -> tuple:
    """Number of arrangements of m + n distinct values giving each U = 0 .. m*n (U counts
    the pairs (a, b) with a > b): f(m, n, u) = f(m-1, n, u-n) + f(m, n-1, u)."""
    if m == 0 or n == 0:
        return (1,) + (0,) * (m * n)
    left, right = mwu_null_counts(m - 1, n), mwu_null_counts(m, n - 1)
    out = [0] * (m * n + 1)
    for u, c in enumerate(left):
        out[u + n] += c
    for u, c in enumerate(right):
        out[u] += c
    return tuple(out)


def moses_rank(m: int, n: int, alpha: float = ALPHA) -> int:
    """The largest k >= 1 with P(U <= k-1) <= alpha/2 under the null (0 when none): the
    interval [D_(k), D_(mn+1-k)] of the sorted pairwise differences covers the shift with
    probability 1 - 2 P(U <= k-1) >= 1 - alpha for continuous data."""
    return _lower_rank(mwu_null_counts(m, n), math.comb(m + n, m), alpha)


def _lower_rank(counts, total: int, alpha: float) -> int:
    """The largest k >= 1 with P(S <= k-1) <= alpha/2 for a null distribution given as
    counts of S = 0, 1, ... out of `total` (0 when none)."""
    cum, k = 0, 0
    for s, c in enumerate(counts):
        cum += c
        if cum / total <= alpha / 2:
            k = s + 1
        else:
            break
    return k


def _hl_stat(a, b, axis=-1):
    """Vectorised Hodges-Lehmann shift B - A along `axis` (for scipy.stats.bootstrap)."""
    a, b = np.moveaxis(np.asarray(a), axis, -1), np.moveaxis(np.asarray(b), axis, -1)
    d = b[..., None, :] - a[..., :, None]
    return np.median(d.reshape(d.shape[:-2] + (-1,)), axis=-1)


def hodges_lehmann(a: Sequence[float], b: Sequence[float], alpha: float = ALPHA) -> dict:
    """Shift B - A with its (1 - alpha) interval; `method` says which interval."""
    a, b = _arr(a), _arr(b)
    if not len(a) or not len(b):
        raise ValueError(f"the Hodges-Lehmann shift needs two non-empty arms, got {len(a)} and {len(b)} runs")
    d = np.sort((b[None, :] - a[:, None]).ravel())
    delta = float(np.median(d))
    m, n = len(a), len(b)
    if min(m, n) >= EXACT_MIN_N:
        k = moses_rank(m, n, alpha)
        lo, hi, method = float(d[k - 1]), float(d[m * n - k]), "exact"
    elif np.ptp(np.concatenate([a, b])) == 0:
        lo = hi = delta
        method = "bootstrap"
    else:
        from scipy.stats import bootstrap
        r = bootstrap((a, b), _hl_stat, n_resamples=BOOTSTRAP_RESAMPLES, method="percentile", vectorized=True,
                      paired=False, confidence_level=1 - alpha, rng=np.random.default_rng(0))
        lo, hi, method = float(r.confidence_interval.low), float(r.confidence_interval.high), "bootstrap"
    return {"delta": delta, "low": lo, "high": hi, "method": method}


def mann_whitney_p(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided Mann-Whitney p: exact without ties, normal approximation with them; 1.0
    when every value of both arms is equal (no ranking to test)."""
    from scipy.stats import mannwhitneyu
    a, b = _arr(a), _arr(b)
    both = np.concatenate([a, b])
    if np.ptp(both) == 0:
        return 1.0
    ties = len(np.unique(both)) < len(both)
    return float(mannwhitneyu(a, b, alternative="two-sided", method="asymptotic" if ties else "exact").pvalue)


def holm(ps: Sequence[float]) -> list:
    """Holm's step-down adjusted p values, in the input order."""
    ps = [float(p) for p in ps]
    k = len(ps)
    out = [0.0] * k
    running = 0.0
    for j, i in enumerate(sorted(range(k), key=lambda i: ps[i])):
        running = max(running, min(1.0, (k - j) * ps[i]))
        out[i] = running
    return out


def margin(reference: Sequence[float], absolute: float | None = None) -> float:
    """m: `absolute` when given (IV), else 10 % of |median| of the reference arm."""
    return float(absolute) if absolute is not None else MARGIN_SHARE * abs(float(np.median(_arr(reference))))


def compare(a: Sequence[float], b: Sequence[float], m: float) -> dict:
    """One two-group comparison, B against A: n, medians, HL shift with interval (and in %
    of A's median), two-sided p (unadjusted; `adjust` fills p_holm)."""
    a, b = _arr(a), _arr(b)
    out = {"n": [int(len(a)), int(len(b))], "margin": float(m),
           "median": [float(np.median(a)) if len(a) else None, float(np.median(b)) if len(b) else None]}
    if min(len(a), len(b)) < 2:   # no interval from one run (and too weak by section 3 anyway)
        return dict(out, delta=None, low=None, high=None, method=None, percent=None, p=None, p_holm=None)
    hl = hodges_lehmann(a, b)
    ref = abs(float(np.median(a)))
    pct = (lambda x: 100 * x / ref) if ref > 0 else (lambda x: None)
    out.update(hl, percent=pct(hl["delta"]), percent_low=pct(hl["low"]), percent_high=pct(hl["high"]),
               p=mann_whitney_p(a, b))
    out["p_holm"] = out["p"]
    return out


def adjust(comparisons: list) -> list:
    """Holm over the comparisons one verdict rests on (those with a p), in place."""
    have = [c for c in comparisons if c.get("p") is not None]
    for c, q in zip(have, holm([c["p"] for c in have])):
        c["p_holm"] = q
    return comparisons


def _enough(c: dict) -> bool:
    return c.get("delta") is not None and min(c["n"]) >= MIN_RUNS


def directional(c: dict) -> str:
    """Category of one comparison for a claim of B > A (Delta > 0 is the paper's direction)."""
    if not _enough(c):
        return TOO_WEAK
    d, m, p = c["delta"], c["margin"], c["p_holm"]
    if p < ALPHA and d > 0:
        return AGREES
    if p < ALPHA and d < 0:
        return DISAGREES
    if p >= ALPHA and d >= m and d > 0:
        return AGREES_DIR
    if p >= ALPHA and d <= -m and d < 0:
        return DISAGREES_DIR
    if -m < c["low"] and c["high"] < m:
        return NO_DIFFERENCE
    return TOO_WEAK


def null(comparisons: list) -> str:
    """Category of a null claim ("no gain", "no difference") resting on the comparisons."""
    if not comparisons or not all(_enough(c) for c in comparisons):
        return TOO_WEAK
    if all(-c["margin"] < c["low"] and c["high"] < c["margin"] for c in comparisons):
        return AGREES
    if any(c["p_holm"] < ALPHA for c in comparisons):
        return DISAGREES
    if any(abs(c["delta"]) >= c["margin"] for c in comparisons):
        return DISAGREES_DIR
    return TOO_WEAK


def common(categories: Sequence[str]) -> str:
    """The shared category of several parts (or comparisons), else "mixed"; parts not run
    are left out, and a claim with no part run is "not run"."""
    ran = [c for c in categories if c != NOT_RUN]
    if not ran:
        return NOT_RUN
    return ran[0] if all(c == ran[0] for c in ran) else MIXED


def proportion(k: int, n: int) -> dict:
    """Share k/n of runs in a class, its Clopper-Pearson 95 % interval and its category
    against one half (agrees above, disagrees below, direction only by the point estimate,
    too weak with fewer than 3 runs)."""
    from scipy.stats import binomtest
    if n == 0:
        return {"k": 0, "n": 0, "share": None, "low": None, "high": None, "category": TOO_WEAK}
    ci = binomtest(k, n).proportion_ci(confidence_level=1 - ALPHA, method="exact")
    share, lo, hi = k / n, float(ci.low), float(ci.high)
    if n < MIN_RUNS:
        cat = TOO_WEAK
    elif lo > 0.5:
        cat = AGREES
    elif hi < 0.5:
        cat = DISAGREES
    elif share > 0.5:
        cat = AGREES_DIR
    elif share < 0.5:
        cat = DISAGREES_DIR
    else:
        cat = TOO_WEAK
    return {"k": int(k), "n": int(n), "share": share, "low": lo, "high": hi, "category": cat}


def chance_iv(s: int) -> float:
    """Expected IV of two independent random rankings of s individuals: (s + 1) / (3 s)."""
    return (s + 1) / (3 * s)


def chance_snr(s: int) -> float:
    """SNR of a ranking by chance, (0.333 - chance IV) / 0.333, as the paper defines SNR."""
    return (0.333 - chance_iv(s)) / 0.333


def part_label(part: str, statement: int, several: bool) -> str:
    """A verdict part's name in the tables, with its sentence (1-based) where the claim has
    several statements."""
    return part + (f" (sentence {statement + 1})" if several else "")


# ---- the round-3 amendment (RULES.md, A3, A5, A7) ------------------------------------------------

def no_gain(c: dict) -> str:
    """Category of one comparison for a "no gain" claim (RULES.md A5, one-sided): a gain is
    Delta > 0; a significant loss agrees."""
    if not _enough(c):
        return TOO_WEAK
    d, m, p = c["delta"], c["margin"], c["p_holm"]
    if p < ALPHA and d > 0:
        return DISAGREES
    if c["high"] < m:
        return AGREES
    if d >= m:
        return DISAGREES_DIR
    if d <= -m:
        return AGREES_DIR
    return TOO_WEAK


def no_gain_all(comparisons: list) -> str:
    """A "no gain" part over several comparisons (A5): any disagreement decides, then any
    disagreement in direction; agrees when all agree, in direction only when each agrees
    at least in direction; else too weak. Sets each comparison's `category`."""
    if not comparisons:
        return TOO_WEAK
    cats = []
    for c in comparisons:
        c["category"] = no_gain(c)
        cats.append(c["category"])
    for cat in (DISAGREES, DISAGREES_DIR):
        if cat in cats:
            return cat
    if all(x == AGREES for x in cats):
        return AGREES
    if all(x in (AGREES, AGREES_DIR) for x in cats):
        return AGREES_DIR
    return TOO_WEAK


@lru_cache(maxsize=None)
def signed_rank_null_counts(n: int) -> tuple:
    """Number of subsets of the ranks 1..n with each sum T = 0 .. n(n+1)/2."""
    out = [1]
    for r in range(1, n + 1):
        new = out + [0] * r
        for t, c in enumerate(out):
            new[t + r] += c
        out = new
    return tuple(out)


def signed_rank_rank(n: int, alpha: float = ALPHA) -> int:
    """The largest k >= 1 with P(T <= k-1) <= alpha/2 under the signed-rank null (0 when
    none): [W_(k), W_(N+1-k)] of the sorted Walsh averages covers the centre with
    probability >= 1 - alpha for continuous symmetric data."""
    return _lower_rank(signed_rank_null_counts(n), 2 ** n, alpha)


def _walsh(x: np.ndarray) -> np.ndarray:
    i, j = np.triu_indices(x.shape[-1])
    return (x[..., i] + x[..., j]) / 2


def _hl1_stat(x, axis=-1):
    x = np.moveaxis(np.asarray(x), axis, -1)
    return np.median(_walsh(x), axis=-1)


def hodges_lehmann_one(x: Sequence[float], alpha: float = ALPHA) -> dict:
    """One-sample Hodges-Lehmann estimate (median of the Walsh averages) with its interval:
    exact from the signed-rank distribution where one exists (6 or more values), otherwise a
    percentile bootstrap (10 000 resamples, seed 0)."""
    x = _arr(x)
    if not len(x):
        raise ValueError("the one-sample Hodges-Lehmann estimate needs at least one value, got none")
    w = np.sort(_walsh(x))
    delta = float(np.median(w))
    k = signed_rank_rank(len(x), alpha)
    if k >= 1:
        return {"delta": delta, "low": float(w[k - 1]), "high": float(w[len(w) - k]), "method": "exact"}
    if len(x) < 2 or np.ptp(x) == 0:
        return {"delta": delta, "low": delta, "high": delta, "method": "bootstrap"}
    from scipy.stats import bootstrap
    r = bootstrap((x,), _hl1_stat, n_resamples=BOOTSTRAP_RESAMPLES, method="percentile", vectorized=True,
                  confidence_level=1 - alpha, rng=np.random.default_rng(0))
    return {"delta": delta, "low": float(r.confidence_interval.low), "high": float(r.confidence_interval.high),
            "method": "bootstrap"}


def wilcoxon_p(x: Sequence[float], alternative: str = "two-sided") -> float:
    """Wilcoxon signed-rank p of x against 0: exact without zeros and ties, otherwise the
    normal approximation; 1.0 when every value is 0."""
    from scipy.stats import wilcoxon
    x = _arr(x)
    if not np.any(x != 0):
        return 1.0
    exact = np.all(x != 0) and len(np.unique(np.abs(x))) == len(x)
    return float(wilcoxon(x, alternative=alternative, method="exact" if exact else "approx").pvalue)


def one_sample(x: Sequence[float], reference: float, m: float) -> dict:
    """x against a fixed value: n, median, the one-sample HL estimate of x - reference with
    its interval, the two-sided and both one-sided Wilcoxon p (`p` two-sided; `p_holm`
    filled by `adjust`)."""
    x = _arr(x)
    out = {"n": [int(len(x))], "margin": float(m), "reference": float(reference),
           "median": [float(np.median(x)) if len(x) else None]}
    if len(x) < 2:
        return dict(out, delta=None, low=None, high=None, method=None, p=None, p_holm=None, p_greater=None,
                    p_less=None)
    d = x - reference
    out.update(hodges_lehmann_one(d), p=wilcoxon_p(d), p_greater=wilcoxon_p(d, "greater"),
               p_less=wilcoxon_p(d, "less"))
    out["p_holm"] = out["p"]
    return out


def above(c: dict) -> str:
    """Category of a one-sample comparison for "above the reference" (claim 9 against
    chance, A7): one-sided Wilcoxon at ALPHA, else the sign of the HL estimate; no margin."""
    if c.get("delta") is None or c["n"][0] < MIN_RUNS:
        return TOO_WEAK
    if c["p_greater"] < ALPHA:
        return AGREES
    if c["p_less"] < ALPHA:
        return DISAGREES
    return AGREES_DIR if c["delta"] > 0 else DISAGREES_DIR if c["delta"] < 0 else TOO_WEAK


NOT_JUDGED = "not judged"   # round 2's verdict of a sentence no rule judged (claim 1's SNR sentence)
