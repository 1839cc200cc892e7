"""Power of the round-3 designs (docs/reproduction/RULES.md, "Round 3 designs"), estimated
before their runs from the runs already committed.

A design brings two arms (A, the reference, and B) to `n` runs each, adding seeds to the
runs committed at registration (or, for a proxy arm, standing in committed runs of a
nearby condition for a condition not yet run: those are simulated from, never kept). Its decisive verdict is "agrees" or "disagrees" (Holm p < 0.05 under
RULES.md's categories); the power is the share of simulated outcomes that are decisive,
and the share of each category is reported too.

Two ways to simulate the new runs, both from the committed arms alone:
* `bootstrap`: each new run is a committed run of its arm drawn at random, its metric
  moved by a Gaussian of Silverman's bandwidth (a smoothed bootstrap: the new seeds are
  like the old ones, without copying ties into the rank tests); its behaviour class is the
  drawn run's.
* `mixture`: the arm's walk share is uncertain: each new run walks with a probability
  drawn once per simulated study from Beta(k + 1/2, n - k + 1/2) (Jeffreys), k of the
  arm's n committed runs walking; a walker's metric is drawn (smoothed) from its arm's
  walkers, or from both arms' where its arm has fewer than 2, and a non-walker's likewise.
  This lets an arm with no walker so far produce one, which the bootstrap cannot.

Both are conditional on what was committed at registration (the seeds in
`Design.registered`): the final analysis pools those seeds with the new ones, as the
design's verdict will. `python -m mjvar.analysis.power` writes
docs/reproduction/power.json (2 000 simulated studies per design and method, seed 0) and
prints one line per test.
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
from dataclasses import dataclass, field
from typing import Dict, List, Tuple

import numpy as np

from . import behaviour, data, rules

SIMULATIONS = 2000
SEED = 0
METHODS = ("bootstrap", "mixture")
DECISIVE = (rules.AGREES, rules.DISAGREES)
WALKS = "walks"


@dataclass(frozen=True)
class Test:
    """One pre-registered test of a design: a metric compared B against A in the paper's
    direction (`kind="score"`), or the share of walkers by Fisher's exact test
    (`kind="walk_share"`)."""
    claim: int
    name: str
    kind: str                  # "score" | "walk_share"
    metric: str = ""           # runs.csv column for kind "score"


@dataclass(frozen=True)
class Design:
    name: str
    title: str
    where: Dict[str, object]   # the condition both arms share (data.select keys)
    a: Dict[str, object]       # the reference arm's own condition
    b: Dict[str, object]       # the other arm's
    n: int                     # runs per arm in the design's final analysis
    registered: Tuple[int, ...]  # the arms' seeds committed when the design was registered
    folders: Tuple[str, ...]   # docs/reproduction/<folder>: where the design's runs land
    tests: Tuple[Test, ...] = field(default_factory=tuple)
    proxy_a: str = ""          # set: A's committed runs only stand in for A's condition (named here), not yet run;
                               # every one of A's runs is then simulated, none kept


HOPPER_50M = {"task": "hopper", "init_noise": 0.03, "schedule": "fixed", "max_steps": 50_000_000, "episodes": 1}
HOPPER_5M = {"task": "hopper", "init_dist": "uniform", "schedule": "fixed", "max_steps": 5_000_000, "episodes": 1}
FIXED_01, FIXED_3 = {"action_noise": 0.01}, {"action_noise": 0.3}
MATCHED = "matched"
NOT_MATCHED = "not matched"


def _claim10(reward: str) -> Design:
    return Design(
        f"claim10_matched_{reward}",
        f"Claim 10 at matched IV (R-{reward.upper()}): fixed action .3 against posture noise of fixed .3's IV, 10 seeds",
        dict(HOPPER_5M, reward=reward), {"init_noise": 0.1, "action_noise": 0.01}, {"init_noise": 0.03, **FIXED_3},
        10, tuple(range(10)), ("posture_matched_small", "action_noise_iv_seeds5_9"),
        (Test(10, "IV matched (reading 7), the posture arm centred on fixed .3's IV", "iv_match", "iv_mean"),
         Test(10, "score: standard post-evaluation, fixed .3 against the matched posture arm", "score",
              "posteval_mean")),
        proxy_a="posture noise at the amplitude of fixed .3's IV (posture 0.1's runs stand in)")


DESIGNS = (
    Design("claim6_50m", "Claim 6's mechanism at the paper's budget (R-RL, fixed .3 against .01, seeds 5-9)",
           dict(HOPPER_50M, reward="rl"), FIXED_01, FIXED_3, 10, tuple(range(5)), ("action_noise_50m_rl_seeds5_9",),
           (Test(6, "score: standard post-evaluation", "score", "posteval_mean"),
            Test(6, "score: posture 0.1, action 0.01 (round 2's metric, beside)", "score", "robust_0"),
            Test(6, "mechanism: share of walkers (Fisher)", "walk_share"),
            Test(5, "R-RL: robustness test", "score", "robustness_mean"),
            Test(8, "R-RL: episode without variations", "score", "novar_return"))),
    Design("claim8_50m", "Claims 5 and 8 at the paper's budget for R-EA (fixed .3 against .01, seeds 5-9)",
           dict(HOPPER_50M, reward="ea"), FIXED_01, FIXED_3, 10, tuple(range(5)), ("action_noise_50m_ea_seeds5_9",),
           (Test(8, "R-EA: episode without variations", "score", "novar_return"),
            Test(5, "R-EA: robustness test", "score", "robustness_mean"))),
    _claim10("ea"),
    _claim10("rl"),
)


def walks(run: dict) -> bool:
    return behaviour.classify(run["novar_length"], run["novar_distance_m"]) == WALKS


def silverman(x: np.ndarray) -> float:
    """Silverman's rule-of-thumb bandwidth, 0.9 min(sd, IQR / 1.34) n^(-1/5); the sd alone
    where the IQR is 0, and 0 for one value or identical values."""
    if len(x) < 2:
        return 0.0
    sd = float(np.std(x, ddof=1))
    iqr = float(np.subtract(*np.percentile(x, [75, 25]))) / 1.34
    s = min(sd, iqr) if iqr > 0 else sd
    return 0.9 * s * len(x) ** -0.2


def _smoothed(values: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    return rng.choice(values, size=k) + rng.normal(0.0, silverman(values), size=k)


def _draw_bootstrap(arm: List[dict], metric: str, k: int, rng) -> Tuple[np.ndarray, np.ndarray]:
    idx = rng.integers(0, len(arm), size=k)
    x = np.array([arm[i][metric] for i in idx], dtype=np.float64)
    x = x + rng.normal(0.0, silverman(np.array([r[metric] for r in arm], dtype=np.float64)), size=k)
    return x, np.array([walks(arm[i]) for i in idx])


def _draw_mixture(arm: List[dict], both: List[dict], metric: str, k: int, rng) -> Tuple[np.ndarray, np.ndarray]:
    n, w = len(arm), sum(walks(r) for r in arm)
    p = rng.beta(w + 0.5, n - w + 0.5)
    walk = rng.random(k) < p
    def pool(walking: bool) -> np.ndarray:
        own = [r[metric] for r in arm if walks(r) == walking]
        return np.array(own if len(own) >= 2 else [r[metric] for r in both if walks(r) == walking], dtype=np.float64)
    walkers, still = pool(True), pool(False)
    x = np.empty(k)
    nw = int(walk.sum())
    if nw:
        x[walk] = _smoothed(walkers, nw, rng) if len(walkers) else _smoothed(still, nw, rng)
    if k - nw:
        x[~walk] = _smoothed(still, k - nw, rng) if len(still) else _smoothed(walkers, k - nw, rng)
    return x, walk


def fisher_category(walk_a: int, n_a: int, walk_b: int, n_b: int) -> Tuple[str, float]:
    """Category of "B has more walkers than A" by Fisher's exact test (two-sided): agrees /
    disagrees at p < 0.05 by the direction of the shares, else direction only by the shares,
    too weak where they are equal or an arm has fewer than 3 runs."""
    from scipy.stats import fisher_exact
    if min(n_a, n_b) < rules.MIN_RUNS:
        return rules.TOO_WEAK, math.nan
    p = float(fisher_exact([[walk_b, n_b - walk_b], [walk_a, n_a - walk_a]], alternative="two-sided")[1])
    sa, sb = walk_a / n_a, walk_b / n_b
    if sb == sa:
        return rules.TOO_WEAK, p
    if p < rules.ALPHA:
        return (rules.AGREES if sb > sa else rules.DISAGREES), p
    return (rules.AGREES_DIR if sb > sa else rules.DISAGREES_DIR), p


def score_category(a: np.ndarray, b: np.ndarray) -> str:
    """RULES.md's directional category of B against A, margin 10 % of A's median."""
    return rules.directional(rules.compare(a, b, rules.margin(a)))


def arms(design: Design, runs: list, metric: str = "posteval_mean") -> Tuple[List[dict], List[dict]]:
    """The two arms' runs of the seeds committed at registration that measured `metric`
    (later seeds, the design's own data, never enter its power estimate, so power.json
    stays as registered). IV comes from IV-on runs, anything else from one run per seed."""
    reps = data.replications(runs, iv=metric == "iv_mean")
    here = data.select(reps, seed=lambda s: int(s) in design.registered, **design.where)
    return tuple([r for r in data.select(here, **arm) if r.get(metric) is not None] for arm in (design.a, design.b))


def match_category(a: np.ndarray, b: np.ndarray) -> str:
    """RULES.md's reading 7: two conditions are at matched IV when the 95 % interval of
    their IV difference lies inside +-0.02."""
    c = rules.compare(a, b, rules.IV_MARGIN)
    ok = c["delta"] is not None and -rules.IV_MARGIN < c["low"] and c["high"] < rules.IV_MARGIN
    return MATCHED if ok else NOT_MATCHED


def observed(test: Test, a: List[dict], b: List[dict]) -> dict:
    if test.kind == "walk_share":
        wa, wb = sum(map(walks, a)), sum(map(walks, b))
        cat, p = fisher_category(wa, len(a), wb, len(b))
        return {"category": cat, "p": p, "walkers": [wa, wb], "n": [len(a), len(b)]}
    va, vb = (np.array(data.values(x, test.metric), dtype=np.float64) for x in (a, b))
    m = rules.IV_MARGIN if test.kind == "iv_match" else rules.margin(va)
    c = rules.compare(va, vb, m)
    cat = match_category(va, vb) if test.kind == "iv_match" else rules.directional(c)
    return {"category": cat, "p": c["p"], "delta": c["delta"], "low": c["low"], "high": c["high"], "n": c["n"]}


def simulate(design: Design, test: Test, a: List[dict], b: List[dict], method: str,
             sims: int = SIMULATIONS, seed: int = SEED) -> Dict[str, float]:
    """Shares of each category over `sims` simulated completions of the design: each arm's
    committed runs (none for a proxy arm) and as many drawn runs as bring it to `n`. For the
    IV match the proxy arm's drawn IVs are moved so that their arm's median is B's: the
    chance that the realised IVs match when the matched amplitude is right on average."""
    rng = np.random.default_rng([seed, DESIGNS.index(design), design.tests.index(test), METHODS.index(method)])
    metric = test.metric or "posteval_mean"
    both = a + b
    shift = (float(np.median([r[metric] for r in b])) - float(np.median([r[metric] for r in a]))
             if test.kind == "iv_match" else 0.0)
    counts: Dict[str, int] = {}
    for _ in range(sims):
        drawn = []
        for i, arm in enumerate((a, b)):
            kept = [] if (i == 0 and design.proxy_a) else arm
            k = design.n - len(kept)
            if method == "bootstrap":
                x, w = _draw_bootstrap(arm, metric, k, rng)
            else:
                x, w = _draw_mixture(arm, both, metric, k, rng)
            if i == 0:
                x = x + shift
            drawn.append((np.concatenate([[r[metric] for r in kept], x]), int(sum(map(walks, kept)) + w.sum()),
                          len(kept) + k))
        (xa, wa, na), (xb, wb, nb) = drawn
        if test.kind == "walk_share":
            cat = fisher_category(wa, na, wb, nb)[0]
        elif test.kind == "iv_match":
            cat = match_category(xa, xb)
        else:
            cat = score_category(xa, xb)
        counts[cat] = counts.get(cat, 0) + 1
    return {k: counts[k] / sims for k in sorted(counts)}


def estimate(reproduction: pathlib.Path, sims: int = SIMULATIONS) -> dict:
    """Every design's observed verdict on its committed seeds and its power by both methods."""
    runs = data.load_runs(reproduction)
    out = {"simulations": sims, "seed": SEED, "methods": list(METHODS), "designs": []}
    for d in DESIGNS:
        entry = {"name": d.name, "title": d.title, "folders": list(d.folders), "runs_per_arm": d.n,
                 "proxy_a": d.proxy_a or None, "tests": []}
        for t in d.tests:
            a, b = arms(d, runs, t.metric or "posteval_mean")
            if not a or not b:
                raise ValueError(f"design {d.name}: no committed runs in one of its arms ({len(a)} and {len(b)})")
            shares = {m: simulate(d, t, a, b, m, sims) for m in METHODS}
            entry["tests"].append({"claim": t.claim, "test": t.name, "metric": t.metric or "walks",
                                   "committed_runs": [len(a), len(b)],
                                   "observed": observed(t, a, b), "categories": shares,
                                   "power": {m: round(sum(s.get(c, 0.0) for c in DECISIVE + (MATCHED,)), 4)
                                             for m, s in shares.items()}})
        out["designs"].append(entry)
    return out


def _git(repo: pathlib.Path, *args: str) -> str:
    import subprocess
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout.strip()


def registration(repo: pathlib.Path, design: Design, rules_file: str = "docs/reproduction/RULES.md",
                 results: str = "docs/reproduction") -> dict:
    """When a design was registered and when its data first came: the first commit whose
    `rules_file` holds the line "### Design <name>", and the first commit touching any of its
    data folders (None when none has yet). `ok` is True when the registration is an ancestor of,
    and not the same commit as, the data's first commit (or no data is committed)."""
    marker = f"### Design {design.name}"
    rules_commits = _git(repo, "log", "--reverse", "--format=%H", "-S", marker, "--", rules_file).split()
    data_commits = _git(repo, "log", "--reverse", "--format=%H", "--",
                        *(f"{results}/{f}" for f in design.folders)).split()
    rules_at = rules_commits[0] if rules_commits else None
    data_at = data_commits[0] if data_commits else None
    if data_at is None:
        ok = True
    elif rules_at is None or rules_at == data_at:
        ok = False
    else:
        import subprocess
        ok = subprocess.run(["git", "-C", str(repo), "merge-base", "--is-ancestor", rules_at, data_at]).returncode == 0
    return {"design": design.name, "rules": rules_at, "data": data_at, "ok": ok}


def _clean(x):
    if isinstance(x, float):
        return None if not math.isfinite(x) else round(x, 6)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    return x


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mjvar.analysis.power", description=__doc__.split("\n\n")[0])
    ap.add_argument("--reproduction", default="docs/reproduction", help="the committed results (default %(default)s)")
    ap.add_argument("--out", default=None, help="write the estimate here as JSON (default: print only)")
    ap.add_argument("--sims", type=int, default=SIMULATIONS, help="simulated studies per test (default %(default)s)")
    a = ap.parse_args(argv)
    if a.sims < 1:
        print(f"power: --sims must be a positive integer, got {a.sims}", file=sys.stderr)
        return 2
    est = _clean(estimate(pathlib.Path(a.reproduction), a.sims))
    for d in est["designs"]:
        print(f"{d['name']}: {d['title']} ({d['runs_per_arm']} runs per arm)")
        for t in d["tests"]:
            pw = ", ".join(f"{m} {100 * v:.0f} %" for m, v in t["power"].items())
            print(f"  claim {t['claim']}, {t['test']}: now {t['observed']['category']}; power {pw}")
    if a.out:
        pathlib.Path(a.out).write_text(json.dumps(est, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
