"""The committed results, read once: every finished, evaluated run of every
`docs/reproduction/*/runs.csv`, so that a condition's runs are all its runs across folders
(later seeds may land in a folder of their own).

A run's condition is its task, reward, posture noise and its distribution, action noise,
schedule and maximum, episodes per evaluation, step budget per episode and hidden units.
Runs of one condition and seed found twice with the same IV setting are the same run (it
is deterministic): the first folder's copy is kept. A condition and seed run both with IV
on and off (two valid runs: IV-on runs committed before the second sitting drew IV's
variations from the episode-seed stream) count once: `replications` keeps the IV-off run,
or the IV-on one where the claim's metric is IV. Columns a folder's runs.csv lacks
(`init_dist`, `hidden`, `reward_alive`, `reward_stall`: written by `collect` since issue
17) come from the run's evaluation file (`post_evaluation.init_dist`, `reward_alive`,
`reward_stall`, present there when set) or are the defaults (uniform; the reward set's own
weights; 250 hidden units for the Humanoid, 50 otherwise: the evaluation file does not
record the hidden units, so a folder of other-sized runs needs the `hidden` column).
"""
from __future__ import annotations

import csv
import json
import pathlib
from typing import List, Optional

NUMERIC = ("init_noise", "action_noise", "action_max", "episodes", "seed", "max_steps", "generations", "steps",
           "wall_s", "best_posteval", "iv_mean", "snr_mean", "posteval_mean", "posteval_std", "robustness_mean",
           "novar_return", "novar_length", "novar_distance_m", "hidden", "reward_alive",
           "reward_stall") + tuple(f"robust_{i}" for i in range(10))
CONDITION = ("task", "reward", "reward_alive", "reward_stall", "init_noise", "init_dist", "action_noise", "schedule",
             "action_max", "episodes", "max_steps", "hidden")
PAPER_HIDDEN = {"humanoid": 250}
PAPER_STEPS = {"humanoid": 100_000_000}   # the paper's budget per run; 50 M for the others


def paper_steps(task: str) -> int:
    return PAPER_STEPS.get(task, 50_000_000)


def _num(v: str):
    if v == "":
        return None
    try:
        return float(v)
    except ValueError:
        return v


def _evaluation(folder: pathlib.Path, run: str) -> dict:
    ev = folder / "evaluations" / f"{run}.json"
    return json.loads(ev.read_text()) if ev.exists() else {}


def read_folder(folder: pathlib.Path) -> list:
    """The finished, evaluated runs of one results folder, values as numbers (None where
    the run did not measure it, e.g. IV off)."""
    path = folder / "runs.csv"
    if not path.exists():
        return []
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if r["finished"] == "1" and r["posteval_mean"] != ""]
    out = []
    for r in rows:
        x = {k: (_num(v) if k in NUMERIC else v) for k, v in r.items()}
        x["sweep"] = folder.name
        missing = [k for k in ("init_dist", "reward_alive", "reward_stall") if k not in r]
        ev = _evaluation(folder, r["run"]) if missing else {}
        if "init_dist" in missing or not x["init_dist"]:
            x["init_dist"] = ev.get("post_evaluation", {}).get("init_dist", "uniform") if ev else "uniform"
        for k in ("reward_alive", "reward_stall"):       # None: the reward set's own weight
            if k in missing:
                x[k] = None if ev.get(k) is None else float(ev[k])
        if x.get("hidden") is None:
            x["hidden"] = float(PAPER_HIDDEN.get(x["task"], 50))
        x["seed"] = int(x["seed"])
        x["iv_on"] = x["iv_mean"] is not None
        out.append(x)
    return out


def condition(run: dict) -> tuple:
    return tuple(run[k] for k in CONDITION)


def load_runs(reproduction: pathlib.Path) -> list:
    """Every folder's runs, deduplicated by (condition, seed, IV on)."""
    seen, out = set(), []
    for folder in sorted(p for p in reproduction.iterdir() if (p / "runs.csv").exists()):
        for r in read_folder(folder):
            key = condition(r) + (r["seed"], r["iv_on"])
            if key not in seen:
                seen.add(key)
                out.append(r)
    return out


def load_curves(reproduction: pathlib.Path) -> dict:
    """{(sweep, run): [(steps, best post-evaluation so far), ...]} from every curves.csv."""
    out = {}
    for path in sorted(reproduction.glob("*/curves.csv")):
        with open(path) as f:
            for r in csv.DictReader(f):
                out.setdefault((path.parent.name, r["run"]), []).append((int(r["steps"]), float(r["best_posteval"])))
    return out


def load_learning(docs: pathlib.Path) -> list:
    """docs/learning/summary.csv: the learning sweep (every robot, both reward sets, posture
    0.1, action 0.01, 5 M steps). Its behaviour episode is one episode *with* the run's
    variations (episode seed 0), not the episode without variations."""
    path = docs / "learning" / "summary.csv"
    if not path.exists():
        return []
    with open(path) as f:
        return [dict(r, seed=int(r["seed"]), steps=float(r["steps"]), best_posteval=float(r["best_posteval"]),
                     length=float(r["best_episode_length"]), distance_m=float(r["best_distance_m"]))
                for r in csv.DictReader(f)]


def replications(runs: list, iv: bool = False) -> list:
    """One run per condition and seed (a seed is one replication). With `iv` only IV-on
    runs; otherwise the IV-off run where both exist (it evolves as mjvar does now,
    identically with IV on or off), else the IV-on one."""
    best = {}
    for r in runs:
        if iv and not r["iv_on"]:
            continue
        key = condition(r) + (r["seed"],)
        if key not in best or (best[key]["iv_on"] and not r["iv_on"]):
            best[key] = r
    return list(best.values())


def select(runs: list, **where) -> list:
    """The runs matching every key = value of `where` (a callable value is a predicate)."""
    def ok(r):
        return all(v(r[k]) if callable(v) else r[k] == v for k, v in where.items())
    return [r for r in runs if ok(r)]


def values(runs: list, key: str) -> list:
    """The key's values of the runs that measured it."""
    return [r[key] for r in runs if r.get(key) is not None]


def write_csv(path: pathlib.Path, rows: List[dict], columns: Optional[List[str]] = None):
    """Rows as a CSV file, the columns in first-seen order (or `columns`); floats as
    Python's repr (the shortest text that reads back to the same number)."""
    columns = columns or (list(dict.fromkeys(k for r in rows for k in r)) if rows else [])
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _csv_value(r.get(k, "")) for k in columns})


def _csv_value(v):
    import numpy as np
    return repr(float(v)) if isinstance(v, (float, np.floating)) else v
