"""Amplitudes of equal IV, with their intervals, from `mjvar.ivscan` files.

An ivscan file holds IV at each amplitude of a grid, `repeats` times (each repeat one
ES population and its own episode seeds). The amplitude at which the mean IV curve
crosses a target IV is found by linear interpolation between the two grid points that
bracket it (the first upward crossing; None where the curve never reaches it). Its 95 %
interval is a percentile bootstrap over the repeats: each resample draws, at every
amplitude independently, as many repeats as were measured, with replacement, and the
target too where it is itself a measured IV (a scan of the other variation); a resample
whose curve never reaches the target counts as "unreachable", and the share of those is
reported. Chance is (s + 1)/(3s): a target within `CHANCE_MARGIN` of it is marked, since
matching on a ranking by chance says little.
"""
from __future__ import annotations

import json
import math
import pathlib
from typing import Optional, Sequence

import numpy as np

from . import rules

RESAMPLES = 10_000
CHANCE_MARGIN = rules.IV_MARGIN


def crossing(amplitudes: Sequence[float], iv_mean: Sequence[float], target: float) -> Optional[float]:
    """The smallest amplitude at which the piecewise-linear curve reaches `target` from
    below (the first grid point already at or above it if the curve starts there); None
    when it never does."""
    a, y = np.asarray(amplitudes, dtype=np.float64), np.asarray(iv_mean, dtype=np.float64)
    if len(a) != len(y) or len(a) < 2 or np.any(np.diff(a) <= 0):
        raise ValueError(f"crossing needs at least 2 ascending amplitudes with one IV each, got {len(a)} and {len(y)}")
    if y[0] >= target:
        return float(a[0])
    for i in range(1, len(a)):
        if y[i] >= target:
            return float(a[i - 1] + (target - y[i - 1]) * (a[i] - a[i - 1]) / (y[i] - y[i - 1]))
    return None


def _mean_of_resample(iv: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """[amplitudes, repeats] -> the mean over a resample of the repeats at each amplitude."""
    k = iv.shape[1]
    idx = rng.integers(0, k, size=iv.shape)
    return np.take_along_axis(iv, idx, axis=1).mean(axis=1)


def matched_amplitude(scan: dict, target: float | None = None, target_iv: Sequence[float] | None = None,
                      resamples: int = RESAMPLES, seed: int = 0) -> dict:
    """The amplitude of `scan` (an ivscan JSON) at which its IV equals the target: a fixed
    number `target`, or the mean of measured IVs `target_iv` (the repeats of another scan
    at one amplitude; resampled with the scan's repeats). Returns the point, the 95 %
    interval (None where fewer than 97.5 % of the resamples cross), the share of resamples
    that never reach the target, the target and whether it lies within CHANCE_MARGIN of
    chance."""
    if (target is None) == (target_iv is None):
        raise ValueError("matched_amplitude needs exactly one of target and target_iv")
    amps = np.asarray(scan["amplitudes"], dtype=np.float64)
    iv = np.asarray(scan["iv"], dtype=np.float64)
    if iv.ndim != 2 or iv.shape[0] != len(amps):
        raise ValueError(f"the scan's iv must be [amplitude][repeat] with {len(amps)} amplitudes, got shape {iv.shape}")
    tiv = None if target_iv is None else np.asarray(target_iv, dtype=np.float64)
    point_target = float(target) if tiv is None else float(tiv.mean())
    point = crossing(amps, iv.mean(axis=1), point_target)
    rng = np.random.default_rng(seed)
    found = []
    for _ in range(resamples):
        t = point_target if tiv is None else float(rng.choice(tiv, size=len(tiv)).mean())
        c = crossing(amps, _mean_of_resample(iv, rng), t)
        found.append(math.inf if c is None else c)
    found = np.sort(np.asarray(found))
    unreachable = float(np.mean(~np.isfinite(found)))
    lo, hi = np.quantile(found, [0.025, 0.975])
    chance = rules.chance_iv(int(scan["pop_size"]))
    return {"amplitude": point, "low": float(lo) if math.isfinite(lo) else None,
            "high": float(hi) if math.isfinite(hi) else None, "unreachable": unreachable,
            "target": point_target, "chance_iv": chance,
            "target_at_chance": abs(point_target - chance) < CHANCE_MARGIN,
            "repeats": int(iv.shape[1]), "resamples": resamples}


def read_scan(path: pathlib.Path) -> dict:
    scan = json.loads(pathlib.Path(path).read_text())
    if scan.get("format") != "mjvar-ivscan-1":
        raise ValueError(f"{path}: not an ivscan file (format {scan.get('format')!r}, expected 'mjvar-ivscan-1')")
    return scan


def iv_at(scan: dict, amplitude: float) -> list:
    """The repeats' IVs of `scan` at one of its grid amplitudes."""
    amps = [float(a) for a in scan["amplitudes"]]
    if float(amplitude) not in amps:
        raise ValueError(f"amplitude {amplitude} is not on the scan's grid {amps}")
    return list(scan["iv"][amps.index(float(amplitude))])


def merge_scans(*scans: dict) -> dict:
    """One scan from several of the same controller, variation, population, σ, repeats and
    seed on different grids (an ivscan's repeat r draws the same population and episode
    seeds at every amplitude, so a shared amplitude must hold the same IVs: checked)."""
    if not scans:
        raise ValueError("merge_scans needs at least one scan")
    keys = ("controller", "variation", "pop_size", "sigma", "repeats", "seed", "others", "base_noise")
    first = scans[0]
    for s in scans[1:]:
        for k in keys:
            if s.get(k) != first.get(k):
                raise ValueError(f"scans differ in {k}: {first.get(k)!r} against {s.get(k)!r}; only scans of one "
                                 "controller and settings can be merged")
    rows = {}
    for s in scans:
        for a, iv in zip(s["amplitudes"], s["iv"]):
            a = float(a)
            if a in rows and rows[a] != list(iv):
                raise ValueError(f"scans disagree at amplitude {a}: the same repeat should give the same IV")
            rows[a] = list(iv)
    amps = sorted(rows)
    return dict(first, amplitudes=amps, iv=[rows[a] for a in amps],
                iv_mean=[float(np.mean(rows[a])) for a in amps])
