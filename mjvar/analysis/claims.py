"""The paper's claims, one definition each, and their verdicts from the committed data.

Each `Claim` holds the paper's sentences (quoted from the .tex), the metric (a runs.csv
column, RULES.md section 1) and a function that builds its parts: one verdict per robot,
reward set and step budget. `derive(docs)` applies the rules (mjvar.analysis.rules) and the
behaviour classes (mjvar.analysis.behaviour) to every claim and returns a JSON-able dict;
`scripts/reproduction.py claims` writes it to docs/reproduction/claims.json, and
tests/test_analysis.py re-derives it from the committed data.

Every verdict that is not "agrees" names its causes (RULES.md section 5): the budget (the
same part's verdict at another budget), the sample size (the verdict on seeds 0-4 beside
the verdict on all seeds), the posture distribution (the verdict with the Gaussian arm in
place of the uniform one) and the Humanoid's settings (with the authors' 64 hidden units),
each "not measured yet" where no such runs exist.

The verdicts apply RULES.md's sections 1-5 with its round-3 amendment (A1-A9): claim 1
robot by robot and its SNR sentence against the paper's values, claim 6 on the standard
post-evaluation, one-sided "no gain" claims, claim 9 on SNR above chance. A part one of the
amendment's rules applies to keeps its round-2 verdict, and the comparisons it rested on,
under `round2`; `derive` gives each claim's round-2 verdict beside (`verdict_round2`), the
parts whose verdict changes (`amendment.changed`), and the parts resting on data committed
before the rules that judge them (`amendment.on_earlier_data`, from provenance.json).
"""
from __future__ import annotations

import dataclasses
import pathlib
from typing import Callable

import numpy as np

from . import behaviour as bh
from . import provenance as P
from . import rules as R
from .data import load_curves, load_learning, load_runs, paper_steps, replications, select, values

from mjvar.tasks import ROBOTS   # the registry's paper robots, in the paper's order
POP = {"humanoid": 500}
AUTHORS = {"alive": 1.0, "stall": 0.0, "hidden": 64}   # the authors' code's Humanoid R-EA
PAPER_SNR = {"hopper": 0.25, "humanoid": 0.03}
EXP1 = dict(action_noise=0.01, schedule="fixed", episodes=1.0)
EXP3 = {"fixed .01": dict(action_noise=0.01, schedule="fixed"),
        "fixed .3": dict(action_noise=0.3, schedule="fixed"),
        "fixed .6": dict(action_noise=0.6, schedule="fixed"),
        "inc-ep .36": dict(schedule="inc_episode", action_max=0.36),
        "inc-ep .55": dict(schedule="inc_episode", action_max=0.55),
        "inc-gen .55": dict(schedule="inc_generation", action_max=0.55)}
INCREMENTAL = ("inc-ep .36", "inc-ep .55", "inc-gen .55")
COUNT_DECISIVE = next(n for n in range(1, 50) if R.proportion(n, n)["low"] > 0.5)   # 6 runs


def population(task: str) -> int:
    return POP.get(task, 40)


def default_hidden(task: str) -> float:
    return 250.0 if task == "humanoid" else 50.0


def budget_label(steps: float) -> str:
    return f"{steps / 1e6:g} M"


@dataclasses.dataclass
class Data:
    runs: list
    curves: dict
    learning: list

    @classmethod
    def load(cls, docs: pathlib.Path) -> "Data":
        rep = docs / "reproduction"
        return cls(load_runs(rep), load_curves(rep), load_learning(docs))


@dataclasses.dataclass(frozen=True)
class Claim:
    number: int
    title: str
    paper: tuple          # the paper's sentences, verbatim
    metric: str           # the paper's metric, in words
    column: str           # the per-run number (runs.csv)
    parts: Callable       # Data -> list of part dicts


# ---- helpers shared by the claims ---------------------------------------------------------------

def _paper_arm(runs, task, iv=False, **where):
    """One run per seed (`replications`) of `task` with the paper's hidden units, reward
    weights and uniform posture (the committed default), matching `where`; with `iv`,
    IV-on runs."""
    return select(replications(runs, iv), task=task, hidden=default_hidden(task), reward_alive=None, reward_stall=None,
                  init_dist=where.pop("init_dist", "uniform"), **where)


def _budgets(*arms):
    return sorted({r["max_steps"] for arm in arms for r in arm})


def _at(arm, steps):
    return [r for r in arm if r["max_steps"] == steps]


def _behaviour(arm) -> dict | None:
    ep = [(r["novar_length"], r["novar_distance_m"]) for r in arm if r.get("novar_length") is not None]
    return bh.counts(ep) if ep else None


ONE = "one-sample"   # a spec entry (ONE, arm, reference value, margin, label): the arm's runs against a value


def _one_sample(runs, column, reference, m, label):
    c = R.one_sample(values(runs, column), reference, m)
    c["label"] = label
    c["seeds"] = [sorted({r["seed"] for r in runs})]
    return c


def _build(arms, spec, column):
    """The comparisons of a part from its arms: two-sample entries (A name, B name, sign,
    margin_abs, reference name) and one-sample ones (ONE, arm, reference value, margin, label)."""
    out = []
    for s in spec:
        if s[0] == ONE:
            out.append(_one_sample(arms[s[1]], column, s[2], s[3], s[4]))
        else:
            a, b, sign, mabs, ref = s
            out.append(_comparison(arms[a], arms[b], column, f"{b} vs {a}", sign, mabs, arms[ref] if ref else None))
    return out


def _comparison(a_runs, b_runs, column, label, sign=1, margin_abs=None, ref_runs=None):
    a, b = values(a_runs, column), values(b_runs, column)
    m = R.margin(values(ref_runs if ref_runs is not None else a_runs, column), margin_abs) if a else 0.0
    c = R.compare(a, b, m)
    if sign < 0 and c["delta"] is not None:      # the paper's direction is B < A: report A - B
        c.update(delta=-c["delta"], low=-c["high"], high=-c["low"])
        for k in ("percent", "percent_low", "percent_high"):
            c[k] = None if c[k] is None else -c[k]
        c["percent_low"], c["percent_high"] = c["percent_high"], c["percent_low"]
    c["label"] = label
    c["seeds"] = [sorted({r["seed"] for r in a_runs}), sorted({r["seed"] for r in b_runs})]
    return c


def _judge(comps, kind):
    """Holm over the part's comparisons, then its category: "null" is a "no gain" claim
    (RULES.md A5, one-sided), "equal" a claim of no difference from a value (section 3's
    equivalence, A3), "above" a one-sample claim above a value (A7), "directional"
    section 3's."""
    R.adjust(comps)
    if kind == "null":
        return R.no_gain_all(comps)
    if kind == "equal":
        return R.null(comps)
    for c in comps:
        c["category"] = R.above(c) if kind == "above" else R.directional(c)
    return R.common([c["category"] for c in comps])


def _round2(part, category, comps, rule):
    """The part's round-2 verdict beside its round-3 one (RULES.md, round 3 amendment):
    the category under sections 1-5 and the comparisons it rested on."""
    part["round2"] = {"category": category, "rule": rule, "comparisons": [_compact(c) for c in comps]}


def _part(claim, statement, kind, label, task, steps, arms, comps_spec, column, behaviour=False, note=""):
    """One part: `arms` {name: runs}; `comps_spec` [(A name, B name, sign, margin_abs,
    reference name)] or one-sample entries (`_build`). A "no gain" part keeps its round-2
    category (section 3's two-sided null rule) beside (A5)."""
    comps = _build(arms, comps_spec, column)
    category = _judge(comps, kind)
    part = {"claim": claim, "statement": statement, "kind": kind, "part": label, "task": task,
            "steps": steps, "budget": budget_label(steps), "scale": round(steps / paper_steps(task), 3),
            "column": column, "comparisons": comps, "category": category,
            "n": {name: len(values(arm, column)) for name, arm in arms.items()},
            "median": {name: (float(np.median(values(arm, column))) if values(arm, column) else None)
                       for name, arm in arms.items()},
            "posteval_median": {name: (float(np.median(values(arm, "posteval_mean"))) if values(arm, "posteval_mean") else None)
                                for name, arm in arms.items()}}
    if behaviour:
        part["behaviour"] = {name: _behaviour(arm) for name, arm in arms.items()}
    if note:
        part["note"] = note
    part["folders"] = _folders(arms.values())
    if kind == "null":
        _round2(part, R.null(comps), comps, "A5")
    part["_arms"] = arms
    part["_spec"] = comps_spec
    return part


def _folders(arms) -> list:
    """The results folders a part's runs come from."""
    return sorted({r["sweep"] for v in arms for r in v if "sweep" in r})



def _not_run(claim, statement, kind, label, task, why):
    return {"claim": claim, "statement": statement, "kind": kind, "part": label, "task": task, "steps": None,
            "budget": None, "scale": None, "category": R.NOT_RUN, "note": why, "comparisons": []}


def _kruskal(groups):
    from scipy.stats import kruskal
    groups = [g for g in groups if len(g)]
    if len(groups) < 2 or np.ptp(np.concatenate(groups)) == 0:
        return None
    h, p = kruskal(*groups)
    return {"H": float(h), "df": len(groups) - 1, "p": float(p)}


# ---- the claims ---------------------------------------------------------------------------------

CLAIM1_HIGH = ("walker2d", "humanoid")              # the robots sentence 1 names, each against the other three
CLAIM1_LOW = ("hopper", "halfcheetah", "ant")
CLAIM1_LOW_NAME = "Hopper, HalfCheetah, Ant"
SNR_MARGIN = R.IV_MARGIN / 0.333                     # the IV margin in SNR (reading 9, A3)


def _claim1(d: Data):
    """Sentence 1 (RULES.md A2): Walker2d and the Humanoid, each against the pooled Hopper,
    HalfCheetah and Ant (IV of R-EA runs at posture 0.1, Holm over the two), per budget at
    which all five robots have IV-on runs; the pooled grouping of round 2 (reading 4) and
    every pair of robots beside. Sentence 2 (A3): the SNR of each robot the sentence names
    against the paper's value, a claim of no difference, per budget."""
    arm = {t: _paper_arm(d.runs, t, iv=True, reward="ea", init_noise=0.1, **EXP1) for t in ROBOTS}
    parts = []
    common_steps = set.intersection(*[{r["max_steps"] for r in arm[t] if t != "humanoid"} for t in ROBOTS[:4]])
    for steps in sorted(common_steps):
        hum = [r for r in arm["humanoid"] if r["max_steps"] in (steps, 2 * steps)]
        if not hum:
            continue
        arms = {t: _at(arm[t], steps) if t != "humanoid" else hum for t in ROBOTS}
        arms[CLAIM1_LOW_NAME] = [r for t in CLAIM1_LOW for r in arms[t]]
        p = _part(1, 0, "directional", "Walker2d and Humanoid, each against the other three", "hopper", steps, arms,
                  [(CLAIM1_LOW_NAME, t, 1, R.IV_MARGIN, None) for t in CLAIM1_HIGH], "iv_mean")
        pooled = _comparison(arms[CLAIM1_LOW_NAME], arms["walker2d"] + arms["humanoid"], "iv_mean",
                             f"Walker2d, Humanoid vs {CLAIM1_LOW_NAME}", 1, R.IV_MARGIN)
        _judge([pooled], "directional")
        p["pooled"] = pooled
        _round2(p, pooled["category"], [pooled], "A2")
        p["pairwise"] = [_comparison(arms[a], arms[b], "iv_mean", f"{b} vs {a}", 1, R.IV_MARGIN)
                         for i, a in enumerate(ROBOTS) for b in ROBOTS[i + 1:]]
        p["iv_median"] = {t: float(np.median(values(arms[t], "iv_mean"))) for t in ROBOTS}
        p["snr"] = {t: _snr_summary(arms[t], paper=True) for t in ROBOTS}
        order = sorted(ROBOTS, key=lambda t: -p["snr"][t]["median"])
        p["snr_order"] = {"highest to lowest": order, "hopper highest": order[0] == "hopper",
                          "humanoid lowest": order[-1] == "humanoid"}
        parts.append(p)
    if not parts:
        parts.append(_not_run(1, 0, "directional", "Walker2d and Humanoid, each against the other three", "hopper",
                              "no budget with IV-on R-EA runs of all five robots"))
    for t in PAPER_SNR:
        for steps in _budgets(arm[t]):
            a = {t: _at(arm[t], steps)}
            p = _part(1, 1, "equal", f"{t}, SNR against the paper's {100 * PAPER_SNR[t]:.0f} %", t, steps, a,
                      [(ONE, t, PAPER_SNR[t], SNR_MARGIN, f"SNR - paper's {100 * PAPER_SNR[t]:.0f} %")], "snr_mean")
            p["round2"] = {"category": R.NOT_JUDGED, "rule": "A3", "comparisons": []}
            parts.append(p)
    return parts



def _snr_summary(arm, paper=False):
    """SNR over runs beside chance at the robot's population (and the paper's value at
    posture 0.1, action 0.01, R-EA when `paper`): median, range, runs above chance and the
    Wilcoxon signed-rank p of SNR - chance."""
    snr = values(arm, "snr_mean")
    if not snr:
        return None
    task = arm[0]["task"]
    ch = R.chance_snr(population(task))
    from scipy.stats import wilcoxon
    x = np.asarray(snr) - ch
    p = float(wilcoxon(x).pvalue) if len(x) >= 2 and np.any(x != 0) else None
    return {"n": len(snr), "median": float(np.median(snr)), "min": float(np.min(snr)), "max": float(np.max(snr)),
            "chance": ch, "above_chance": int(np.sum(x > 0)), "wilcoxon_p_vs_chance": p,
            "paper": PAPER_SNR.get(task) if paper else None}


def _claim2(d: Data):
    """R-RL settles on standing still (Humanoid: falls), per robot and budget: the
    experiment-1 conditions (posture 0.1 and 0.03, action 0.01); the learning sweep for a
    robot with no such runs in runs.csv."""
    parts = []
    for t in ROBOTS:
        arm = [r for r in _paper_arm(d.runs, t, reward="rl", **EXP1) if r["init_noise"] in (0.1, 0.03)]
        cls = (bh.DIVES, bh.FALLS) if t == "humanoid" else (bh.STANDS,)
        label = "falls (dives or falls in place)" if t == "humanoid" else "stands still"
        if arm:
            for steps in _budgets(arm):
                a = _at(arm, steps)
                ep = [(r["novar_length"], r["novar_distance_m"]) for r in a]
                parts.append(_count_part(t, steps, ep, cls, label, "runs.csv, the episode without variations",
                                         float(np.median(values(a, "posteval_mean"))), sorted({r["seed"] for r in a}),
                                         folders=_folders([a])))
        else:
            ls = [r for r in d.learning if r["task"] == t and r["reward"] == "rl"]
            if not ls:
                parts.append(_not_run(2, 0, "count", t, t, "no R-RL run"))
                continue
            steps = float(np.median([r["steps"] for r in ls]))
            steps = round(steps / 1e6) * 1e6
            ep = [(r["length"], r["distance_m"]) for r in ls]
            parts.append(_count_part(t, steps, ep, cls, label,
                                     "docs/learning/summary.csv: one episode with the run's variations (posture 0.1), "
                                     "no episode without variations was recorded",
                                     float(np.median([r["best_posteval"] for r in ls])), sorted({r["seed"] for r in ls}),
                                     posteval_key="best post-evaluation in training", folders=[P.LEARNING]))
    return parts


def _count_part(task, steps, episodes, classes, label, source, posteval, seeds, posteval_key="post-evaluation",
                folders=()):
    c = bh.counts(episodes)
    k = sum(c[x] for x in classes)
    prop = R.proportion(k, len(episodes))
    return {"claim": 2, "statement": 0, "kind": "count", "part": task, "task": task, "steps": steps,
            "budget": budget_label(steps), "scale": round(steps / paper_steps(task), 3), "column": "behaviour class",
            "class": label, "proportion": prop, "category": prop["category"], "behaviour": {"R-RL": c},
            "n": {"R-RL": len(episodes)}, "source": source, "posteval_median": {"R-RL": posteval},
            "posteval_measure": posteval_key, "seeds": seeds, "comparisons": [], "folders": list(folders)}



CLAIM3_PARTS = (("humanoid", "ea"), ("ant", "rl"), ("halfcheetah", "rl"), ("humanoid", "rl"))


def _claim3(d: Data):
    parts = []
    for t, rw in CLAIM3_PARTS:
        lo = _paper_arm(d.runs, t, reward=rw, init_noise=0.1, **EXP1)
        hi = _paper_arm(d.runs, t, reward=rw, init_noise=0.03, **EXP1)
        steps_all = sorted(set(_budgets(lo)) & set(_budgets(hi)))
        if not steps_all:
            parts.append(_not_run(3, 0, "directional", f"{t}, R-{rw.upper()}", t, "not run"))
        for steps in steps_all:
            arms = {"posture 0.1": _at(lo, steps), "posture 0.03": _at(hi, steps)}
            parts.append(_part(3, 0, "directional", f"{t}, R-{rw.upper()}", t, steps, arms,
                               [("posture 0.1", "posture 0.03", 1, None, None)], "posteval_mean", behaviour=True))
    return parts


CLAIM4_PARTS = (("hopper", "directional", 1), ("ant", "directional", 1), ("humanoid", "directional", 1),
                ("halfcheetah", "null", 1), ("walker2d", "directional", -1))


def _claim4(d: Data):
    parts = []
    for t, kind, sign in CLAIM4_PARTS:
        arm = _paper_arm(d.runs, t, reward="ea", init_noise=0.1, action_noise=0.01, schedule="fixed")
        one = [r for r in arm if r["episodes"] == 1]
        more = [r for r in arm if r["episodes"] > 1]
        steps_all = sorted(set(_budgets(one)) & set(_budgets(more)))
        if not steps_all:
            parts.append(_not_run(4, 0, kind, t, t, "not run"))
        for steps in steps_all:
            ks = sorted({r["episodes"] for r in _at(more, steps)})
            arms = {"1 episode": _at(one, steps), **{f"{k:g} episodes": [r for r in _at(more, steps) if r["episodes"] == k]
                                                      for k in ks}}
            spec = [("1 episode", f"{k:g} episodes", sign, None, None) for k in ks]
            p = _part(4, 0, kind, t, t, steps, arms, spec, "posteval_mean")
            secondary = {"robustness_mean": [_comparison(arms[a], arms[b], "robustness_mean", f"{b} vs {a}", s)
                                             for a, b, s, _, _ in spec]}
            eq = _equal_compute(d, arms)
            secondary["best_in_training_within_1_episode_budget"] = [
                _comparison(eq["1 episode"], eq[b], "equal", f"{b} vs {a}", s) for a, b, s, _, _ in spec]
            for cs in secondary.values():
                R.adjust(cs)
            p["secondary"] = secondary
            p["kruskal_wallis"] = _kruskal([values(a, "posteval_mean") for n, a in arms.items()])
            parts.append(p)
    return parts


def _equal_compute(d: Data, arms):
    """Each run's best post-evaluation in training within the 1-episode arm's budget, as
    pseudo-runs with the column `equal`."""
    out = {}
    for name, arm in arms.items():
        rows = []
        for r in arm:
            pts = [b for s, b in d.curves.get((r["sweep"], r["run"]), []) if s <= r["max_steps"] * 1.01]
            if pts:
                rows.append({"seed": r["seed"], "equal": max(pts)})
        out[name] = rows
    return out


def _exp3_arms(d: Data, task, reward):
    return {name: _paper_arm(d.runs, task, reward=reward, init_noise=0.03, episodes=1.0, **w)
            for name, w in EXP3.items()}


def _exp3_tasks(d: Data):
    return [t for t in ROBOTS if _paper_arm(d.runs, t, init_noise=0.03, episodes=1.0, action_noise=0.3, schedule="fixed")]


def _exp3_parts(d: Data, claim, rewards, against, column, behaviour=False, statement=0, kind="directional",
                reference="fixed .01"):
    parts = []
    for t in _exp3_tasks(d) or ["hopper"]:
        for rw in rewards:
            arms = _exp3_arms(d, t, rw)
            for steps in _budgets(arms[reference]):
                a = {n: _at(v, steps) for n, v in arms.items()}
                names = [x for x in against if a[x]]
                if not names:
                    continue
                shown = {n: v for n, v in a.items() if v and (n in names or n == reference or
                                                              (behaviour and n.startswith("fixed")))}
                spec = [(reference, x, 1, None, None) for x in names]
                p = _part(claim, statement, kind, f"{t}, R-{rw.upper()}", t, steps, shown, spec, column,
                          behaviour=behaviour)
                if len(names) > 1:
                    p["kruskal_wallis"] = _kruskal([values(a[n], column) for n in [reference] + names])
                parts.append(p)
    if not parts:
        parts.append(_not_run(claim, statement, kind, "hopper", "hopper", "experiment 3 not run"))
    return parts


def _claim5(d):
    return _exp3_parts(d, 5, ("ea", "rl"), ("fixed .3", "fixed .6"), "robustness_mean")


def _claim6(d):
    """The paper's metric (RULES.md A4): the standard post-evaluation (posture 0.03, action
    0.01); round 2's, the robustness test's first set (posture 0.1), beside."""
    parts = _exp3_parts(d, 6, ("rl",), ("fixed .3",), "posteval_mean", behaviour=True)
    for p in parts:
        if "_arms" not in p:
            continue
        beside = _build(p["_arms"], p["_spec"], "robust_0")
        _judge(beside, "directional")
        p["robust_0"] = {"category": R.common([c["category"] for c in beside]), "comparisons": beside}
        _round2(p, p["robust_0"]["category"], beside, "A4")
        p["walks"] = _walk_share(p["behaviour"], "fixed .01", "fixed .3")
        p["runs"] = _run_details(d, p["_arms"], ("fixed .01", "fixed .3"))
    return parts


def _run_details(d: Data, arms: dict, names) -> dict:
    """Each run of the named arms: seed, post-evaluation, behaviour class and distance in
    the episode without variations, and the first step at which its best post-evaluation in
    training passed every run of the first arm's final best (leaving that arm's plateau;
    None if it never did)."""
    ceiling = max((r["best_posteval"] for r in arms[names[0]]), default=None)
    out = {}
    for n in names:
        rows = []
        for r in sorted(arms[n], key=lambda r: r["seed"]):
            curve = d.curves.get((r["sweep"], r["run"]), [])
            passed = next((s for s, b in curve if ceiling is not None and b > ceiling), None)
            rows.append({"seed": r["seed"], "posteval": r["posteval_mean"], "distance_m": r["novar_distance_m"],
                         "class": bh.classify(r["novar_length"], r["novar_distance_m"]),
                         "passes_first_arm_at": passed})
        out[n] = rows
    return {"ceiling": ceiling, "arms": out}



def _walk_share(behaviour: dict, a: str, b: str) -> dict | None:
    """The paper's mechanism sentence, beside (decides nothing here; round 3's design 1
    pre-registers it): runs that walk in arm B against arm A, two-sided Fisher exact p."""
    from scipy.stats import fisher_exact
    if not (behaviour.get(a) and behaviour.get(b)):
        return None
    k = {n: behaviour[n][bh.WALKS] for n in (a, b)}
    n = {x: sum(behaviour[x].values()) for x in (a, b)}
    p = float(fisher_exact([[k[b], n[b] - k[b]], [k[a], n[a] - k[a]]]).pvalue)
    return {"walks": k, "runs": n, "fisher_p": p}



def _claim7(d):
    """Sentence 1 ("no gain"): each incremental schedule against fixed .3 (the paper's
    "fixed-.3 condition", which "leads to the best results overall"), equivalence within
    10 % of fixed .3's median, Holm over the three; beside it the same against fixed .01. Sentence 2 ("best results in
    the fixed condition"): fixed .3 above each incremental schedule (Delta = fixed .3 -
    incremental). Kruskal-Wallis across the six conditions beside."""
    parts = []
    for t in _exp3_tasks(d) or ["hopper"]:
        for rw in ("ea", "rl"):
            arms = _exp3_arms(d, t, rw)
            for steps in _budgets(arms["fixed .3"]):
                a = {n: _at(v, steps) for n, v in arms.items()}
                inc = [x for x in INCREMENTAL if a[x]]
                if not inc:
                    continue
                shown = {n: v for n, v in a.items() if v}
                s1 = _part(7, 0, "null", f"{t}, R-{rw.upper()}", t, steps, shown,
                           [("fixed .3", x, 1, None, None) for x in inc], "robustness_mean")
                # the other reading of RULES.md's reference arm for experiment 3: fixed .01
                alt = [_comparison(a["fixed .01"], a[x], "robustness_mean", f"{x} vs fixed .01", 1) for x in inc]
                R.adjust(alt)
                s1["against_fixed_01"] = {"category": R.no_gain_all(alt), "round2_category": R.null(alt),
                                          "comparisons": alt}
                # the paper's other panel, the standard post-evaluation (A6): beside, decides nothing
                s1["posteval_panel"] = {}
                for ref in ("fixed .3", "fixed .01"):
                    pc = [_comparison(a[ref], a[x], "posteval_mean", f"{x} vs {ref}", 1) for x in inc]
                    R.adjust(pc)
                    s1["posteval_panel"][f"against {ref}"] = {"category": R.no_gain_all(pc), "comparisons": pc}
                s1["kruskal_wallis"] = _kruskal([values(v, "robustness_mean") for v in shown.values()])
                s2 = _part(7, 1, "directional", f"{t}, R-{rw.upper()}", t, steps, shown,
                           [(x, "fixed .3", 1, None, "fixed .3") for x in inc], "robustness_mean")
                parts += [s1, s2]
    if not parts:
        parts = [_not_run(7, 0, "null", "hopper", "hopper", "not run"), _not_run(7, 1, "directional", "hopper", "hopper", "not run")]
    return parts


def _claim8(d):
    return _exp3_parts(d, 8, ("ea", "rl"), ("fixed .3", "fixed .6"), "novar_return", behaviour=True)


CLAIM9_ARM = "fixed .6 (IV on)"


def _claim9(d: Data):
    """At fixed .6 (the highest impact condition), per reward set and budget (RULES.md A7):
    the IV-on runs' SNR above chance at the robot's population, one-sided Wilcoxon signed
    rank. Round 2's test beside: the final best post-evaluation in training against the
    first generation's (it cannot fail in direction: a best-so-far never decreases)."""
    parts = []
    for t in _exp3_tasks(d) or ["hopper"]:
        for rw in ("ea", "rl"):
            arm = _exp3_arms(d, t, rw)["fixed .6"]
            iv_on = _paper_arm(d.runs, t, iv=True, reward=rw, init_noise=0.03, episodes=1.0, **EXP3["fixed .6"])
            chance = R.chance_snr(population(t))
            for steps in _budgets(arm):
                a = _at(arm, steps)
                p = _part(9, 0, "above", f"{t}, R-{rw.upper()}", t, steps, {CLAIM9_ARM: _at(iv_on, steps)},
                          [(ONE, CLAIM9_ARM, chance, 0.0, f"SNR - chance ({100 * chance:.1f} %)")], "snr_mean")
                first = [{"seed": r["seed"], "progress": d.curves[(r["sweep"], r["run"])][0][1]}
                         for r in a if (r["sweep"], r["run"]) in d.curves]
                last = [{"seed": r["seed"], "progress": r["best_posteval"]} for r in a]
                progress = _comparison(first, last, "progress", "end of training vs first generation", 1)
                _judge([progress], "directional")
                p["progress"] = progress
                _round2(p, progress["category"], [progress], "A7")
                p["snr"] = _snr_summary(_at(iv_on, steps))
                parts.append(p)
    if not parts:
        parts.append(_not_run(9, 0, "above", "hopper", "hopper", "fixed .6 not run"))
    return parts



def _claim10(d: Data):
    """At matched IV (the IV interval of the two conditions inside +-0.02), an action-noise
    condition (posture 0.03, fixed action .3 or .6) against a posture-noise one (posture 0.1,
    action 0.01): the action-noise runs post-evaluate higher."""
    parts = []
    for t in ROBOTS:
        for rw in ("ea", "rl"):
            posture = {f"posture 0.1 ({dist})": _paper_arm(d.runs, t, iv=True, reward=rw, init_noise=0.1, init_dist=dist,
                                                           **EXP1) for dist in ("uniform", "gaussian")}
            action = {x: _paper_arm(d.runs, t, iv=True, reward=rw, init_noise=0.03, episodes=1.0, **EXP3[x])
                      for x in ("fixed .3", "fixed .6")}
            for steps in sorted(set(_budgets(*posture.values())) & set(_budgets(*action.values()))):
                pa = {k: _at(v, steps) for k, v in posture.items() if _at(v, steps)}
                aa = {k: _at(v, steps) for k, v in action.items() if _at(v, steps)}
                ivs = []
                for pn, pr in pa.items():
                    for an, ar in aa.items():
                        c = _comparison(pr, ar, "iv_mean", f"{an} vs {pn}", 1, R.IV_MARGIN)
                        c["matched"] = c["delta"] is not None and -R.IV_MARGIN < c["low"] and c["high"] < R.IV_MARGIN
                        ivs.append((pn, an, c))
                matched = [(pn, an) for pn, an, c in ivs if c["matched"]]
                arms = {**pa, **aa}
                if matched:
                    p = _part(10, 0, "directional", f"{t}, R-{rw.upper()}", t, steps, arms,
                              [(pn, an, 1, None, None) for pn, an in matched], "posteval_mean")
                else:
                    p = _part(10, 0, "directional", f"{t}, R-{rw.upper()}", t, steps, arms, [], "posteval_mean",
                              note="no posture-noise and action-noise conditions at matched IV (every IV interval "
                                   "of the difference reaches beyond +-0.02)")
                    p["category"] = R.TOO_WEAK
                p["iv_match"] = [c for _, _, c in ivs]
                gauss = [c for pn, _, c in ivs if "gaussian" in pn]
                p["posture_cause"] = ("not measured yet (no Gaussian posture runs with IV)" if not gauss else
                                      "explains it (the Gaussian arm matches an action-noise arm's IV)"
                                      if any(c["matched"] for c in gauss) else
                                      "does not explain it (the Gaussian arm, IV median "
                                      f"{gauss[0]['median'][0]:.3f}, matches no action-noise arm either)")
                p["iv_median"] = {k: float(np.median(values(v, "iv_mean"))) for k, v in arms.items()}
                parts.append(p)
    if not parts:
        parts.append(_not_run(10, 0, "directional", "hopper", "hopper", "no IV-on runs of both modalities"))
    return parts


CLAIMS = (
    Claim(1, "IV is high and grows with the difficulty of the task",
          ("The IV is generally quite high and correlates with the complexity of the problem (Figures "
           "\\ref{fig:iev-bar} and \\ref{fig:iev-series}). Indeed, it is higher in the case of the Walker and "
           "Humanoid tasks which are more difficult than the other three tasks.",
           "In the experiment with the fitness function designed for evolutionary algorithms and in which the "
           "variance of variation is set to 0.1 rad the signal-to-noise ratio (SNR) ranges from 25\\%, in the case "
           "of the hopper, to 3\\% in the case of the humanoid."),
          "IV per robot (R-EA, posture 0.1): Walker2d and the Humanoid, each above the pooled Hopper, HalfCheetah, "
          "Ant (sentence 1); SNR of the Hopper and the Humanoid against the paper's 25 % and 3 % (sentence 2, "
          "`snr_mean`)", "iv_mean", _claim1),
    Claim(2, "R-RL runs settle on standing still",
          ("The robots evolved with the reward function designed for reinforcement learning, instead, develop a "
           "sub-optimal behavior in most of the replications which consists in quickly assuming a posture from which "
           "they can remain still without moving (Figure \\ref{fig:performance}, right).",
           "In the case of the Humanoid problem, instead, they simply fall down after a few steps."),
          "behaviour of the evolved controllers (share of runs in the class, Clopper-Pearson)", "behaviour class",
          _claim2),
    Claim(3, "posture noise 0.03 beats 0.1",
          ("show that they display an effective walking behavior in all cases with the exception of the Humanoid task "
           "in which the robots fail to walk in the experiments in which the variance of the variations of the "
           "initial posture is 0.1 rad.",
           "In this case the reduction of the distribution of variations to 0.03 rad produces better performance in "
           "the case of the Ant, Halfcheetah and Humanoid experiments"),
          "standard post-evaluation (10 episodes, the run's conditions)", "posteval_mean", _claim3),
    Claim(4, "more episodes per evaluation help Hopper, Ant, Humanoid, not HalfCheetah, hurt Walker2d",
          ("More specifically, the performance is significantly better (Kruskal-Wallis H Test) in the case of the "
           "Hopper ($H(5)=17.864, p<.001$), the Ant ($H(5)=23.250, p<.001$) and the Humanoid ($H(5)=25.840, p<.001$) "
           "tasks. Surprisingly, instead, performing multiple evaluation episodes does not lead to better performance "
           "in the case of the Halfcheetah ($H(5)=5.244, p=0.263$), and produces worse performance in the case of the "
           "Walker ($H(5)=25.646, p<.001$).",),
          "standard post-evaluation (posture 0.1, action 0.01)", "posteval_mean", _claim4),
    Claim(5, "large action noise gives robustness to action noise",
          ("As expected, the exposure to large action perturbations permits the development of solutions that are "
           "robust with respect to this type of perturbation (Figure \\ref{fig:perf-v5} and \\ref{fig:perf-v0}, "
           "right).",),
          "robustness test (10 x 10 episodes, posture 0.1, action 0.01-0.55)", "robustness_mean", _claim5),
    Claim(6, "R-RL: fixed 0.3 beats 0.01 even when tested at 0.01",
          ("Interestingly, with the reward function designed for reinforcement learning algorithm, a fixed "
           "distribution of 0.3 leads to better results than a fixed distribution of 0.01 even when the robots are "
           "post-evaluated in the latter condition (Figure \\ref{fig:perf-v0}, left). This is due to the fact that in "
           "this set of experiments, the exposure to large action perturbations also reduces the probability that the "
           "agents remain trapped in the local minima solutions which consist in standing still without moving.",),
          "the standard post-evaluation (10 episodes at the training posture 0.03, action 0.01; the paper's Figure "
          "perf-v0, left); the robustness test's first set (posture 0.1, action 0.01, `robust_0`) beside",
          "posteval_mean", _claim6),
    Claim(7, "incremental schedules bring no gain over fixed ones; the best results are in the fixed condition",
          ("More specifically, the incremental modalities in which the variance of variations increases during the "
           "evaluation episode or across generations did not lead to better results with respect to the modality in "
           "which the variance is constant.",
           "Indeed, the best results are obtained in the fixed condition by setting the variance to 0.03 rad."),
          "robustness test", "robustness_mean", _claim7),
    Claim(8, "variations give better solutions also without variations",
          ("Moreover, our results show that morphological variations permit generating solutions which perform "
           "better both in varying and non-varying conditions.",
           "Moreover, the results described in this section demonstrate that the introduction of large action "
           "perturbations enables the evolutionary process to discover solutions that are not only robust to "
           "variations but which perform well in general, i.e., which perform well even in the absence of "
           "variations."),
          "the episode without variations", "novar_return", _claim8),
    Claim(9, "variations of very high impact are tolerated",
          ("Our results demonstrate that (i) the evolutionary algorithm can tolerate morphological  variations which "
           "have a very high impact,",),
          "SNR of the IV-on runs at fixed .6 above chance (one-sided Wilcoxon signed-rank); the best post-evaluation "
          "in training at the end against the first generation's beside", "snr_mean", _claim9),
    Claim(10, "action variations are tolerated better than initial-state ones",
          ("(ii) variations affecting the actions of the agent are tolerated much better than variations affecting "
           "the initial state of the agent or of the environment,",),
          "post-evaluation at matched IV, posture noise against action noise", "posteval_mean", _claim10),
)


# ---- causes ---------------------------------------------------------------------------------------

def _recompute(part, replace: dict | None = None, seeds=None):
    """The part's (category, comparisons) with some arms' runs replaced, or restricted to
    some seeds."""
    arms = {n: list(v) for n, v in part["_arms"].items()}
    for n, v in (replace or {}).items():
        arms[n] = v
    if seeds is not None:
        arms = {n: [r for r in v if r["seed"] in seeds] for n, v in arms.items()}
    comps = _build(arms, part["_spec"], part["column"])
    if not comps:
        return R.TOO_WEAK, comps
    return _judge(comps, part["kind"]), comps


def _redo(part, replace: dict | None = None, seeds=None):
    """The part's category with some arms' runs replaced, or restricted to some seeds."""
    return _recompute(part, replace, seeds)[0]


def _explains(cat: str) -> str:
    """Whether a cause explains a verdict, from the verdict with the cause removed: a redo
    that is itself too weak tells nothing either way."""
    return {R.AGREES: "explains it", R.AGREES_DIR: "explains it in direction only",
            R.TOO_WEAK: "too weak to tell"}.get(cat, "does not explain it")


def _n_runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


def _causes(part, parts, d: Data) -> dict:
    out = {}
    # budget: the same statement and part at a larger budget
    others = [p for p in parts if p is not part and p["statement"] == part["statement"] and p["part"] == part["part"]
              and p.get("steps") is not None and p["steps"] > part["steps"]]
    if part["scale"] is not None and part["scale"] >= 1:
        out["budget"] = "not a cause (the paper's budget)"
    elif others:
        big = max(others, key=lambda p: p["steps"])
        if big["scale"] < 1:
            out["budget"] = f"not measured yet (largest budget {big['budget']}: {big['category']})"
        elif big["category"] == R.TOO_WEAK and min(big["n"].values()) < R.MIN_RUNS:
            out["budget"] = f"not measured yet ({_n_runs(min(big['n'].values()))} per arm at {big['budget']})"
        else:
            out["budget"] = f"{_explains(big['category'])} (at {big['budget']}: {big['category']})"
    else:
        out["budget"] = "not measured yet"
    # sample size: more than the first five seeds
    if "_arms" in part:
        seeds = {r["seed"] for v in part["_arms"].values() for r in v}
        if any(s not in FIRST_SEEDS for s in seeds):
            five = _redo(part, seeds=FIRST_SEEDS)
            now = part["category"]
            tail = f"seeds 0-4: {five}; all {len(seeds)} seeds: {now}"
            if now in (R.DISAGREES, R.NO_DIFFERENCE):
                out["sample size"] = f"not a cause (decisive with all seeds; {tail})"
            else:
                out["sample size"] = f"does not explain it ({tail})"
        else:
            n = min((len(v) for v in part["_arms"].values()), default=0)
            out["sample size"] = (f"explains it ({_n_runs(n)} in the smallest arm, {R.MIN_RUNS} needed)" if n < R.MIN_RUNS
                                  else f"not measured yet ({_n_runs(n)} in the smallest arm)" if n < 5
                                  else "not measured yet (5 seeds per arm)")
    elif part.get("kind") == "count":
        n = part["proportion"]["n"]
        out["sample size"] = (f"explains it ({_n_runs(n)}, {R.MIN_RUNS} needed)" if n < R.MIN_RUNS else
                              f"not measured yet ({_n_runs(n)}; a share reaches 'agrees' only from {COUNT_DECISIVE} "
                              "runs, all in the class)" if n < COUNT_DECISIVE else "not measured yet")
    if "_arms" in part:
        # posture distribution: Gaussian counterparts of every uniform posture-0.1 arm
        rep, uses = {}, False
        for n, v in part["_arms"].items():
            if v and all(r["init_noise"] == 0.1 and r["init_dist"] == "uniform" for r in v):
                uses = True
                g = select(replications(d.runs, part["column"] in ("iv_mean", "snr_mean")), task=v[0]["task"], reward=v[0]["reward"], init_noise=0.1, init_dist="gaussian",
                           action_noise=v[0]["action_noise"], schedule=v[0]["schedule"], episodes=v[0]["episodes"],
                           max_steps=v[0]["max_steps"], hidden=v[0]["hidden"])
                rep[n] = g
        if "posture_cause" in part:
            out["posture distribution"] = part["posture_cause"]
        elif not uses:
            out["posture distribution"] = "not applicable (no posture-0.1 arm)"
        elif all(rep.values()):
            out["posture distribution"] = f"{_explains(_redo(part, rep))} (with Gaussian posture noise: {_redo(part, rep)})"
        else:
            out["posture distribution"] = "not measured yet (no Gaussian counterpart of every posture-0.1 arm)"
        # the Humanoid's settings: the authors' alive 1.0 and no stall term (64 hidden units)
        if part["task"] == "humanoid" or any(r["task"] == "humanoid" for v in part["_arms"].values() for r in v):
            alt = {}
            for n, v in part["_arms"].items():
                if v and v[0]["task"] == "humanoid":
                    c = v[0]
                    alt[n] = [r for r in replications(d.runs, part["column"] in ("iv_mean", "snr_mean"))
                              if r["task"] == "humanoid" and r["reward_alive"] == AUTHORS["alive"]
                              and r["reward_stall"] == AUTHORS["stall"]
                              and all(r[k] == c[k] for k in ("reward", "init_noise", "init_dist", "action_noise",
                                                             "schedule", "episodes"))]
            if alt and all(alt.values()):
                hidden = sorted({int(r["hidden"]) for v in alt.values() for r in v})
                cat = _redo(part, alt)
                text = f"{_explains(cat)} (with alive 1.0, no stall term, hidden {'/'.join(map(str, hidden))}: {cat}"
                if part["claim"] == 3 and cat == R.AGREES:
                    text = _common_ground(part, alt, cat, hidden)
                out["Humanoid settings"] = text + ")"

            else:
                out["Humanoid settings"] = "not measured yet"
    return out


def _common_ground(part, alt, cat, hidden) -> str:
    """RULES.md A9: claim 3's redo with the authors' Humanoid settings on the robustness
    test's first set too (posture 0.1, action 0.01 for both arms), with its numbers and the
    redo's behaviour counts; "explains the metric only" unless both agree."""
    arms = {n: alt.get(n, v) for n, v in part["_arms"].items()}
    metric = _build(arms, part["_spec"], part["column"])
    ground = _build(arms, part["_spec"], "robust_0")
    gcat = _judge(ground, "directional")
    _judge(metric, "directional")
    beh = "; ".join(f"{n} {bh.short(_behaviour(v))}" for n, v in arms.items() if _behaviour(v))
    verdict = "explains it" if gcat == R.AGREES else "explains the metric only"
    return (f"{verdict} (with alive 1.0, no stall term, hidden {'/'.join(map(str, hidden))}: post-evaluation "
            f"{cat}, Δ {_fmt(metric[0])}; robustness set 1, posture 0.1: {gcat}, Δ {_fmt(ground[0])}; "
            f"walks/stands/falls/dives {beh}")


def _fmt(c: dict) -> str:
    return f"{c['delta']:+.0f} [{c['low']:.0f}, {c['high']:.0f}], p {c['p_holm']:.2g}"


def _cause_summary(causes: dict) -> str:

    named = [f"{k} {v.split(' (')[0]}" for k, v in causes.items() if v.startswith(("explains", "decided"))]
    if named:
        return "; ".join(named)
    measured = [k for k, v in causes.items() if v.startswith("does not")]
    weak = [k for k, v in causes.items() if v.startswith("too weak")]
    weak_text = "too weak to tell: " + ", ".join(weak) if weak else ""
    if measured:
        return ("none of the measured causes (" + ", ".join(measured) + " measured, not explaining it"
                + (f"; {weak_text}" if weak else "") + ")")
    return "none measured yet" + (f" ({weak_text})" if weak else "")


# ---- cause entries of their own -------------------------------------------------------------------

def posture_distribution(d: Data) -> dict | None:
    """Hopper R-EA, posture 0.1, IV on: Gaussian N(0, 0.1^2) against uniform U(-0.1, 0.1),
    SNR and IV per budget, beside the paper's 25 %."""
    out = []
    for steps in sorted({r["max_steps"] for r in d.runs if r["init_dist"] == "gaussian"}):
        arms = {dist: _at(_paper_arm(d.runs, "hopper", iv=True, reward="ea", init_noise=0.1, init_dist=dist, **EXP1), steps)
                for dist in ("uniform", "gaussian")}
        common_seeds = {r["seed"] for r in arms["uniform"]} & {r["seed"] for r in arms["gaussian"]}
        arms = {k: [r for r in v if r["seed"] in common_seeds] for k, v in arms.items()}   # at equal seeds
        if not all(arms.values()):
            continue
        snr = _comparison(arms["uniform"], arms["gaussian"], "snr_mean", "gaussian vs uniform", 1, R.IV_MARGIN / 0.333)
        iv = _comparison(arms["uniform"], arms["gaussian"], "iv_mean", "gaussian vs uniform", 1, R.IV_MARGIN)
        post = _comparison(arms["uniform"], arms["gaussian"], "posteval_mean", "gaussian vs uniform", 1)
        # toward the paper's 25 %: positive when the Gaussian runs' SNR moves toward it
        toward = np.sign(PAPER_SNR["hopper"] - snr["median"][0])
        oriented = dict(snr, delta=toward * snr["delta"], low=min(toward * snr["low"], toward * snr["high"]),
                        high=max(toward * snr["low"], toward * snr["high"]))
        cat = R.directional(oriented)
        out.append({"steps": steps, "budget": budget_label(steps), "snr": snr, "iv": iv, "posteval": post,
                    "snr_summary": {k: _snr_summary(v, paper=True) for k, v in arms.items()}, "paper_snr": PAPER_SNR["hopper"],
                    "toward_paper": cat,
                    "verdict": (f"Gaussian posture noise moves Hopper's SNR toward the paper's 25 % ({cat}): the posture "
                                f"distribution {_explains(cat)}, the gap to 25 %"
                                if cat in (R.AGREES, R.AGREES_DIR) else
                                f"too weak to tell whether the posture distribution explains the gap to the paper's 25 % "
                                f"(Gaussian median {100 * snr['median'][1]:.1f} %, uniform {100 * snr['median'][0]:.1f} %)"
                                if cat == R.TOO_WEAK else
                                f"the posture distribution does not explain the gap to the paper's 25 % (toward it: {cat})")})
    return out or None


HUMANOID_PICTURE = ("the robots fail to walk in the experiments in which the variance of the variations of the "
                    "initial posture is 0.1 rad. Reducing the amplitude of the variations to 0.03 rad enables the "
                    "evolving robots to develop effective behaviors also in the case of this task in most of the "
                    "replications.")


def humanoid_settings(d: Data) -> list | None:
    """The Humanoid R-EA of experiment 1 (posture 0.1 and 0.03, action 0.01) under the
    paper's settings (250 hidden units, alive 0.75, stall -0.01) and the authors' code's
    (64 hidden units, alive 1.0, no stall term), per settings and budget: the behaviour
    classes at each posture, the paper's picture as two shares (walks at 0.03 in most runs;
    does not walk at 0.1), and the post-evaluation at 0.03 against 0.1 (directional)."""
    base = select(replications(d.runs), task="humanoid", reward="ea", init_dist="uniform", **EXP1)
    groups = {"paper's": select(base, reward_alive=None, reward_stall=None, hidden=default_hidden("humanoid")),
              "authors'": select(base, reward_alive=AUTHORS["alive"], reward_stall=AUTHORS["stall"])}
    out = []
    for name, arm in groups.items():
        for steps in _budgets(arm):
            lo = [r for r in _at(arm, steps) if r["init_noise"] == 0.1]
            hi = [r for r in _at(arm, steps) if r["init_noise"] == 0.03]
            if not (lo and hi):
                continue
            arms = {"posture 0.1": lo, "posture 0.03": hi}
            classes = {k: _behaviour(v) for k, v in arms.items()}
            walks = {k: c[bh.WALKS] if c else 0 for k, c in classes.items()}
            shares = {"walks at 0.03": R.proportion(walks["posture 0.03"], len(hi)),
                      "does not walk at 0.1": R.proportion(len(lo) - walks["posture 0.1"], len(lo))}
            post = _comparison(lo, hi, "posteval_mean", "posture 0.03 vs 0.1", 1)
            post_cat = _judge([post], "directional")
            picture = R.common([v["category"] for v in shares.values()])
            out.append({"settings": name, "steps": steps, "budget": budget_label(steps),
                        "hidden": sorted({int(r["hidden"]) for v in arms.values() for r in v}),
                        "arms": {k: {"n": len(v), "seeds": sorted({r["seed"] for r in v}), "behaviour": classes[k],
                                     "posteval_median": float(np.median(values(v, "posteval_mean")))}
                                 for k, v in arms.items()},
                        "shares": shares, "picture": picture, "posteval": post, "posteval_category": post_cat,
                        "verdict": (f"the paper's picture (walks at 0.03 in most runs, not at 0.1): {picture}; "
                                    f"post-evaluation at 0.03 against 0.1: {post_cat}")})
    return out or None


FIRST_SEEDS = frozenset(range(5))   # round 1's seeds; the sample-size cause compares them with all


def _compact(c: dict) -> dict:
    return {k: c[k] for k in ("label", "n", "margin", "reference", "delta", "low", "high", "percent", "p", "p_holm",
                              "p_greater", "p_less", "category") if k in c}



def sample_size(parts) -> list:
    """Every part with runs beyond seeds 0-4, judged on seeds 0-4 and on all its seeds by
    the same rules: the verdict, each comparison's effect and Holm p, and the runs per arm,
    so that a verdict which changes with the seeds (or does not) is shown beside its
    numbers, "agrees" included (an "agrees" part names no causes)."""
    rows, several = [], len({p["statement"] for p in parts}) > 1
    for p in parts:
        arms = p.get("_arms")
        if not arms or not p["_spec"]:
            continue
        seeds = sorted({r["seed"] for v in arms.values() for r in v})
        if not any(s not in FIRST_SEEDS for s in seeds):
            continue
        cat5, comps5 = _recompute(p, seeds=FIRST_SEEDS)
        rows.append({"claim": p["claim"], "statement": p["statement"], "part": p["part"],
                     "label": R.part_label(p["part"], p["statement"], several), "budget": p["budget"],
                     "column": p["column"], "seeds": seeds,
                     "first_seeds": {"category": cat5, "n": {n: len([r for r in v if r["seed"] in FIRST_SEEDS])
                                                             for n, v in arms.items()},
                                     "comparisons": [_compact(c) for c in comps5]},
                     "all_seeds": {"category": p["category"], "n": dict(p["n"]),
                                   "comparisons": [_compact(c) for c in p["comparisons"]]}})
    return rows


def budgets(d: Data, claims_out) -> list:
    """Claims 5, 6, 8 at every budget, side by side."""
    rows = []
    for c in claims_out:
        if c["number"] not in (5, 6, 8):
            continue
        for p in c["parts"]:
            if p.get("steps") is not None:
                rows.append({"claim": c["number"], "part": p["part"], "budget": p["budget"], "category": p["category"],
                             "n": p["n"]})
    return rows


# ---- everything -----------------------------------------------------------------------------------

def _public(part: dict) -> dict:
    return {k: v for k, v in part.items() if not k.startswith("_")}


def _overall(parts, statement):
    """{budget: {"verdict": the parts' common category or "mixed", "parts": {part: category}}},
    budgets as fractions of the paper's; parts not run under "not run"."""
    by_budget = {}
    for p in sorted((p for p in parts if p["statement"] == statement), key=lambda p: (p["scale"] is None, p["scale"] or 0)):
        key = "not run" if p["scale"] is None else ("the paper's budget" if p["scale"] >= 1
                                                    else f"{p['scale']:g}x the paper's budget")
        by_budget.setdefault(key, {})[p["part"]] = p["category"]
    return {k: {"verdict": R.common(list(v.values())), "parts": v} for k, v in by_budget.items()}


def _judged_by(part: dict, prov: dict | None) -> None:
    """Which rules judge the part (round 2's sections 1-5, or the round-3 amendment where
    one of its rules applies) and which of the part's folders were committed before them."""
    rules = P.ROUND3 if "round2" in part else P.ROUND2
    part["judged_by"] = rules
    if part["category"] != R.NOT_RUN:
        part["folders_before_rules"] = P.before(prov, part.get("folders", []), rules)


def _round2_view(part: dict) -> dict:
    return dict(part, category=part["round2"]["category"]) if "round2" in part else part


def changed(claims_out) -> list:
    """Every part whose verdict the round-3 amendment changes, its round-2 verdict beside."""
    rows = []
    for c in claims_out:
        several = len(c["verdict"]) > 1
        for p in c["parts"]:
            if "round2" in p and p["round2"]["category"] != p["category"]:
                rows.append({"claim": c["number"], "statement": p["statement"],
                             "label": R.part_label(p["part"], p["statement"], several), "budget": p["budget"],
                             "rule": p["round2"]["rule"], "round2": p["round2"], "round3": {
                                 "category": p["category"], "comparisons": [_compact(x) for x in p["comparisons"]]}})
    return rows


def on_earlier_data(claims_out) -> list:
    """Every judged part resting on a folder committed before the rules that judge it."""
    return [{"claim": c["number"], "label": R.part_label(p["part"], p["statement"], len(c["verdict"]) > 1),
             "budget": p["budget"], "category": p["category"], "judged_by": p["judged_by"],
             "folders": p["folders_before_rules"]}
            for c in claims_out for p in c["parts"] if p.get("folders_before_rules")]


def derive(docs: pathlib.Path) -> dict:
    """Every claim's verdicts from the committed data under `docs`, as a JSON-able dict:
    the verdicts (round 3: sections 1-5 with the amendment) and, beside them, round 2's."""
    d = Data.load(docs)
    prov = P.load(docs / "reproduction")
    claims_out, seeds = [], []
    for c in CLAIMS:
        parts = c.parts(d)
        for p in parts:
            if p["category"] not in (R.AGREES, R.NOT_RUN):
                p["causes"] = _causes(p, parts, d)
                p["cause"] = _cause_summary(p["causes"])
            _judged_by(p, prov)
        seeds += sample_size(parts)
        statements = sorted({p["statement"] for p in parts})
        claims_out.append({"number": c.number, "title": c.title, "paper": list(c.paper), "metric": c.metric,
                           "column": c.column,
                           "verdict": {str(s): _overall(parts, s) for s in statements},
                           "verdict_round2": {str(s): _overall([_round2_view(p) for p in parts], s) for s in statements},
                           "parts": [_public(p) for p in parts]})
    return {"rules": "docs/reproduction/RULES.md", "claims": claims_out,
            "amendment": {"changed": changed(claims_out), "provenance": prov,
                          "on_earlier_data": on_earlier_data(claims_out) if prov else None},
            "causes": {"posture_distribution": posture_distribution(d), "humanoid_settings": humanoid_settings(d),
                       "budget": budgets(d, claims_out), "sample_size": seeds},
            "runs": len(d.runs)}
