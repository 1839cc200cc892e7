"""The descriptive numbers and data tables of REPRODUCTION.md, per results folder:
medians and ranges per condition, Kruskal-Wallis across conditions and two-sided
Mann-Whitney p between two (scipy.stats), the behaviour classes of mjvar.analysis.behaviour
as walks/stands still/falls in place/dives counts. They are shown beside the verdicts
(mjvar.analysis.claims) and decide none of them."""
from __future__ import annotations

import csv
import pathlib

import numpy as np

from . import behaviour as bh

from mjvar.tasks import ROBOTS   # the registry's paper robots, in the paper's order
EXP3 = ("a001", "a03", "a06", "inc_ep036", "inc_ep055", "inc_gen055")
EXP3_LABEL = {"a001": "fixed .01", "a03": "fixed .3", "a06": "fixed .6", "inc_ep036": "inc-ep .36",
              "inc_ep055": "inc-ep .55", "inc_gen055": "inc-gen .55"}
EPISODE_SWEEPS = ("episodes_small", "episodes_short")


def read_runs(docs: pathlib.Path, name: str):
    path = docs / "reproduction" / name / "runs.csv"
    if not path.exists():
        return []
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if r["finished"] == "1" and r["posteval_mean"] != ""]
    for r in rows:
        for k, v in r.items():
            try:
                r[k] = float(v)
            except ValueError:
                pass
    return rows


def read_curves(docs: pathlib.Path, name: str):
    path = docs / "reproduction" / name / "curves.csv"
    if not path.exists():
        return []
    with open(path) as f:
        return [dict(r, steps=int(r["steps"]), best_posteval=float(r["best_posteval"])) for r in csv.DictReader(f)]


def more_seeds(docs: pathlib.Path, name: str) -> tuple:
    """The folders that add seeds to folder `name`'s conditions (round 2's seeds 5-9, issue
    17 C): every run of theirs has a condition of `name`'s runs (mjvar.analysis.data's
    CONDITION, which the verdicts merge folders by) and a seed that `name` does not hold."""
    from . import data
    base = data.read_folder(docs / "reproduction" / name)
    conditions, seeds = {data.condition(r) for r in base}, {r["seed"] for r in base}
    out = []
    for folder in sorted(p for p in (docs / "reproduction").iterdir() if p.name != name):
        rows = data.read_folder(folder)
        if rows and all(data.condition(r) in conditions and r["seed"] not in seeds for r in rows):
            out.append(folder.name)
    return tuple(out)


def read_with_more_seeds(docs: pathlib.Path, name: str, reader=read_runs):
    """`reader`'s rows of folder `name` and of the folders holding more seeds of its
    conditions (`more_seeds`); their run names carry the seed, so they do not collide."""
    return [r for n in (name,) + more_seeds(docs, name) for r in reader(docs, n)]


def _vals(rows, key, **where):
    """The key's values of the rows that match `where`; runs that did not measure it (IV
    off) are left out."""
    return [r[key] for r in rows if all(r[k] == v for k, v in where.items()) and r[key] != ""]


def _kw(groups):
    from scipy.stats import kruskal
    groups = [g for g in groups if len(g)]
    if len(groups) < 2 or len({x for g in groups for x in g}) < 2:
        return None
    h, p = kruskal(*groups)
    return {"H": round(float(h), 3), "df": len(groups) - 1, "p": float(f"{p:.3g}")}


def _mwu(a, b):
    from scipy.stats import mannwhitneyu
    if not a or not b or len(set(a) | set(b)) < 2:
        return None
    u, p = mannwhitneyu(a, b, alternative="two-sided")
    return {"U": float(u), "n": [len(a), len(b)], "p": float(f"{p:.3g}")}


def _stat(v):
    v = np.asarray(v, float)
    if not len(v):
        return None
    return {"n": int(len(v)), "median": round(float(np.median(v)), 4), "mean": round(float(v.mean()), 4),
            "min": round(float(v.min()), 4), "max": round(float(v.max()), 4)}


def _classes(rows):
    """Behaviour class counts (walks/stands still/falls in place/dives) of the episodes
    without variations."""
    return bh.short(bh.counts((r["novar_length"], r["novar_distance_m"]) for r in rows))


def numbers(docs: pathlib.Path) -> dict:
    """The descriptive numbers per sweep (medians, ranges, Kruskal-Wallis and Mann-Whitney
    p) that the data tables of REPRODUCTION.md show; the verdicts are `claims.derive`'s."""
    out = {}
    iv = read_runs(docs, "iv_order_short")
    if iv:
        per = {t: {"iv": _stat(_vals(iv, "iv_mean", task=t)), "snr_percent": _stat([100 * x for x in _vals(iv, "snr_mean", task=t)]),
                   "best_posteval": _stat(_vals(iv, "best_posteval", task=t)), "steps": _stat(_vals(iv, "steps", task=t))}
               for t in ROBOTS if _vals(iv, "iv_mean", task=t)}
        out["iv_order"] = {"per_robot": per, "kruskal_wallis_iv": _kw([_vals(iv, "iv_mean", task=t) for t in ROBOTS])}
    ex3 = [r for r in read_with_more_seeds(docs, "action_noise_small") if r["task"] == "hopper"]
    ex1 = [r for r in read_runs(docs, "posture_small") if r["task"] == "hopper"]
    if ex3:
        a = {}
        for reward in ("ea", "rl"):
            rr = [r for r in ex3 if r["reward"] == reward]
            cond = {c: {"posteval": _stat(_vals(rr, "posteval_mean", noise=c)),
                        "robustness": _stat(_vals(rr, "robustness_mean", noise=c)),
                        "without_variations": _stat(_vals(rr, "novar_return", noise=c)),
                        "iv": _stat(_vals(rr, "iv_mean", noise=c)),
                        "snr_percent": _stat([100 * x for x in _vals(rr, "snr_mean", noise=c)]),
                        "behaviour": _classes([r for r in rr if r["noise"] == c])}
                    for c in EXP3 if _vals(rr, "posteval_mean", noise=c)}
            tests = {"kruskal_wallis_posteval": _kw([_vals(rr, "posteval_mean", noise=c) for c in EXP3]),
                     "kruskal_wallis_robustness": _kw([_vals(rr, "robustness_mean", noise=c) for c in EXP3])}
            for c in ("a03", "a06"):
                for key in ("posteval_mean", "robustness_mean", "novar_return"):
                    tests[f"{c}_vs_a001_{key}"] = _mwu(_vals(rr, key, noise=c), _vals(rr, key, noise="a001"))
            for c in ("inc_ep036", "inc_ep055", "inc_gen055"):
                for ref in ("a001", "a03"):
                    for key in ("posteval_mean", "robustness_mean"):
                        tests[f"{c}_vs_{ref}_{key}"] = _mwu(_vals(rr, key, noise=c), _vals(rr, key, noise=ref))
            a[reward] = {"conditions": cond, "tests": tests}
        out["action_noise_hopper"] = a
    if ex1 and ex3:
        p = {}
        for reward in ("ea", "rl"):
            hi = [r for r in ex1 if r["reward"] == reward and r["init_noise"] == 0.1]
            lo = [r for r in ex3 if r["reward"] == reward and r["noise"] == "a001"]   # posture 0.03, action 0.01
            a03 = [r for r in ex3 if r["reward"] == reward and r["noise"] == "a03"]
            p[reward] = {
                "posture_0.1": {"posteval": _stat(_vals(hi, "posteval_mean")), "robust_posture0.1_action0.01": _stat(_vals(hi, "robust_0")),
                                "iv": _stat(_vals(hi, "iv_mean")), "snr_percent": _stat([100 * x for x in _vals(hi, "snr_mean")]),
                                "behaviour": _classes(hi)},
                "posture_0.03": {"posteval": _stat(_vals(lo, "posteval_mean")), "robust_posture0.1_action0.01": _stat(_vals(lo, "robust_0")),
                                 "iv": _stat(_vals(lo, "iv_mean")), "snr_percent": _stat([100 * x for x in _vals(lo, "snr_mean")]),
                                 "behaviour": _classes(lo)},
                "mwu_posteval": _mwu(_vals(hi, "posteval_mean"), _vals(lo, "posteval_mean")),
                "mwu_robust_posture0.1_action0.01": _mwu(_vals(hi, "robust_0"), _vals(lo, "robust_0")),
                # the two modalities side by side: posture 0.1 (action 0.01) against action 0.3 (posture 0.03)
                "iv_posture0.1_vs_iv_action0.3": _mwu(_vals(hi, "iv_mean"), _vals(a03, "iv_mean")),
                "robust_0_posture0.1_vs_action0.3": _mwu(_vals(hi, "robust_0"), _vals(a03, "robust_0")),
                "novar_posture0.1_vs_action0.3": _mwu(_vals(hi, "novar_return"), _vals(a03, "novar_return")),
            }
        out["posture_hopper"] = p
    eps = {}
    for sweep in EPISODE_SWEEPS:       # 5 M steps per episode, and the token runs at 1 M
        ex2 = read_with_more_seeds(docs, sweep)
        curves = read_with_more_seeds(docs, sweep, read_curves)
        for t in ROBOTS:
            rt = [r for r in ex2 if r["task"] == t]
            if not rt:
                continue
            ks = sorted({r["episodes"] for r in rt})
            # equal compute: the best post-evaluation in training within the 1-episode budget
            budget = {r["run"]: r["max_steps"] for r in rt}
            at = {}
            for row in curves:
                if row["run"] in budget and row["steps"] <= budget[row["run"]] * 1.01:
                    at[row["run"]] = max(at.get(row["run"], -np.inf), row["best_posteval"])
            groups = {"posteval": {k: _vals(rt, "posteval_mean", episodes=k) for k in ks},
                      "robustness": {k: _vals(rt, "robustness_mean", episodes=k) for k in ks},
                      "equal_compute_best_in_training": {k: [at[r["run"]] for r in rt if r["episodes"] == k and r["run"] in at]
                                                         for k in ks}}
            eps[f"{t}/{sweep}"] = {
                "task": t, "sweep": sweep,
                "steps_per_episode_M": round(float(np.median([r["steps"] / r["episodes"] for r in rt])) / 1e6, 2),
                **{m: {"per_episodes": {int(k): _stat(v) for k, v in g.items()},
                       "kruskal_wallis": _kw(list(g.values())),
                       "one_vs_five": _mwu(g.get(1.0, []), g.get(5.0, []))} for m, g in groups.items()}}
    if eps:
        out["episodes"] = eps
    post = read_runs(docs, "posture_small")
    others = sorted({r["task"] for r in post} - {"hopper"})
    if others:
        po = {}
        for t in others:
            for rw in ("ea", "rl"):
                arms = {x: [r for r in post if r["task"] == t and r["reward"] == rw and r["init_noise"] == x] for x in (0.1, 0.03)}
                if not any(arms.values()):
                    continue
                v = {str(x): {"posteval": _stat(_vals(rr, "posteval_mean")), "robust_posture0.1_action0.01": _stat(_vals(rr, "robust_0")),
                              "without_variations": _stat(_vals(rr, "novar_return")),
                              "distance_m_without_variations": _stat(_vals(rr, "novar_distance_m")),
                              "behaviour": _classes(rr)} for x, rr in arms.items()}
                for key in ("posteval_mean", "robust_0", "novar_return"):
                    v[f"mwu_{key}"] = _mwu(_vals(arms[0.1], key), _vals(arms[0.03], key))
                po.setdefault(t, {})[rw] = v
        out["posture_other"] = po
    learn = docs / "learning" / "summary.csv"
    if learn.exists():
        with open(learn) as f:
            ls = list(csv.DictReader(f))
        out["standing_still_learning"] = {f"{t}_{rw}": {"runs": len(sel), "behaviour": bh.short(bh.counts(
            (float(r["best_episode_length"]), float(r["best_distance_m"])) for r in sel))}
                                          for t in ROBOTS for rw in ("ea", "rl")
                                          for sel in [[r for r in ls if r["task"] == t and r["reward"] == rw]] if sel}
    runs = []
    first = ("iv_order_short", "action_noise_small", "posture_small", "episodes_small", "episodes_short")
    others = sorted(p.parent.name for p in (docs / "reproduction").glob("*/runs.csv") if p.parent.name not in first)
    for name in first + tuple(others):
        path = docs / "reproduction" / name / "runs.csv"
        if not path.exists():
            continue
        with open(path) as f:
            training = sum(1 for r in csv.DictReader(f) if r["finished"] != "1")
        rr = read_runs(docs, name)
        if rr or training:
            runs.append({"sweep": name, "runs": len(rr), "training": training, "tasks": sorted({r["task"] for r in rr}),
                         "seeds": sorted({int(r["seed"]) for r in rr}),
                         "steps_per_run_M": round(float(np.median([r["steps"] for r in rr])) / 1e6, 2) if rr else 0,
                         "run_wall_h": round(sum(r["wall_s"] for r in rr) / 3600, 2)})
    out["what_ran"] = runs
    return out




def _m(st, digits=0):
    """median (min-max) of a _stat dict."""
    if not st:
        return "-"
    f = f"{{:.{digits}f}}"
    return f"{f.format(st['median'])} ({f.format(st['min'])}-{f.format(st['max'])})"


def _p(t):
    return "-" if not t else f"{t['p']:.3g}"


PAPER_SNR = {"hopper": "25%", "humanoid": "3%"}


def data_tables(c: dict) -> dict:
    """The tables REPRODUCTION.md shows, as markdown, by name."""
    t = {}
    if c.get("what_ran"):
        rows = ["| results (docs/reproduction/) | runs, post-evaluated | still training | robots | seeds | steps per run | "
                "training wall time, sum over runs |", "|---|---|---|---|---|---|---|"]
        for w in c["what_ran"]:
            rows.append(f"| {w['sweep']} | {w['runs']} | {w['training']} | {', '.join(w['tasks'])} | "
                        f"{', '.join(map(str, w['seeds']))} | {w['steps_per_run_M']} M | {w['run_wall_h']} h |")
        t["what_ran"] = "\n".join(rows)
    if "iv_order" in c:
        rows = ["| robot | runs | steps | IV, mean over generations | SNR % | best post-evaluation in training | paper's SNR |",
                "|---|---|---|---|---|---|---|"]
        for r, v in c["iv_order"]["per_robot"].items():
            rows.append(f"| {r} | {v['iv']['n']} | {v['steps']['median'] / 1e6:.1f} M | {_m(v['iv'], 3)} | "
                        f"{_m(v['snr_percent'], 1)} | {_m(v['best_posteval'])} | {PAPER_SNR.get(r, '')} |")
        kw = c["iv_order"]["kruskal_wallis_iv"]
        rows.append(f"\nKruskal-Wallis across robots on the runs' mean IV: H({kw['df']}) = {kw['H']}, p = {kw['p']:.3g}.")
        t["iv_order"] = "\n".join(rows)
    if "action_noise_hopper" in c:
        for reward, a in c["action_noise_hopper"].items():
            rows = ["| condition | runs | post-evaluation (posture .03, action .01) | robustness test | without variations | "
                    "SNR % | walks/stands/falls/dives |", "|---|---|---|---|---|---|---|"]
            for cn, v in a["conditions"].items():
                snr, n = v["snr_percent"], v["posteval"]["n"]
                some = f" ({snr['n']} IV-on runs)" if snr and snr["n"] != n else ""
                rows.append(f"| {EXP3_LABEL[cn]} | {n} | {_m(v['posteval'])} | {_m(v['robustness'])} | "
                            f"{_m(v['without_variations'])} | {_m(snr, 1)}{some} | {v['behaviour']} |")
            ts = a["tests"]
            kw1, kw2 = ts["kruskal_wallis_posteval"], ts["kruskal_wallis_robustness"]
            rows.append("")
            rows.append(f"Kruskal-Wallis across the six conditions: post-evaluation H({kw1['df']}) = {kw1['H']}, "
                        f"p = {kw1['p']:.3g}; robustness H({kw2['df']}) = {kw2['H']}, p = {kw2['p']:.3g}.")
            rows.append("")
            rows.append("| Mann-Whitney p (two-sided) | post-evaluation | robustness test | without variations |")
            rows.append("|---|---|---|---|")
            for x in ("a03", "a06"):
                rows.append(f"| {EXP3_LABEL[x]} vs fixed .01 | {_p(ts[f'{x}_vs_a001_posteval_mean'])} | "
                            f"{_p(ts[f'{x}_vs_a001_robustness_mean'])} | {_p(ts[f'{x}_vs_a001_novar_return'])} |")
            for x in ("inc_ep036", "inc_ep055", "inc_gen055"):
                for ref in ("a001", "a03"):
                    rows.append(f"| {EXP3_LABEL[x]} vs {EXP3_LABEL[ref]} | {_p(ts[f'{x}_vs_{ref}_posteval_mean'])} | "
                                f"{_p(ts[f'{x}_vs_{ref}_robustness_mean'])} | |")
            t[f"action_noise_hopper_{reward}"] = "\n".join(rows)
    if "posture_hopper" in c:
        rows = ["| reward | posture noise | runs | post-evaluation (own posture) | robustness set 1 (posture .1, action .01) | "
                "SNR % | walks/stands/falls/dives |", "|---|---|---|---|---|---|---|"]
        for reward, v in c["posture_hopper"].items():
            for key in ("posture_0.1", "posture_0.03"):
                x = v[key]
                if not x["posteval"]:
                    continue
                rows.append(f"| R-{reward.upper()} | {key.split('_')[1]} | {x['posteval']['n']} | {_m(x['posteval'])} | "
                            f"{_m(x['robust_posture0.1_action0.01'])} | {_m(x['snr_percent'], 1)} | "
                            f"{x['behaviour']} |")
        rows.append("")
        rows.append("| Mann-Whitney p (two-sided) | R-EA | R-RL |")
        rows.append("|---|---|---|")
        for key, label in (("mwu_posteval", "posture .1 vs .03: post-evaluation"),
                           ("mwu_robust_posture0.1_action0.01", "posture .1 vs .03: robustness set 1"),
                           ("iv_posture0.1_vs_iv_action0.3", "IV: posture .1 (action .01) vs action .3 (posture .03)"),
                           ("robust_0_posture0.1_vs_action0.3", "robustness set 1: posture .1 vs action .3"),
                           ("novar_posture0.1_vs_action0.3", "without variations: posture .1 vs action .3")):
            rows.append(f"| {label} | {_p(c['posture_hopper']['ea'][key])} | {_p(c['posture_hopper']['rl'][key])} |")
        t["posture_hopper"] = "\n".join(rows)
    if "episodes" in c:
        rows = ["| robot | steps per run | episodes per evaluation | runs | post-evaluation (10 episodes) | robustness test | "
                "best in training within the 1-episode budget |", "|---|---|---|---|---|---|---|"]
        kwf = lambda kw: "-" if not kw else f"H({kw['df']}) = {kw['H']}, p = {kw['p']:.3g}"
        for v in c["episodes"].values():
            r, per = v["task"], v["steps_per_episode_M"]
            post, rob, eq = v["posteval"], v["robustness"], v["equal_compute_best_in_training"]
            for k, st in post["per_episodes"].items():
                rows.append(f"| {r} | {per:g} M x {k} | {k} | {st['n']} | {_m(st)} | {_m(rob['per_episodes'][k])} | "
                            f"{_m(eq['per_episodes'][k])} |")
            rows.append(f"| {r} | | Kruskal-Wallis | | {kwf(post['kruskal_wallis'])} | {kwf(rob['kruskal_wallis'])} | |")
            rows.append(f"| {r} | | Mann-Whitney 1 vs 5 | | {_p(post['one_vs_five'])} | {_p(rob['one_vs_five'])} | {_p(eq['one_vs_five'])} |")
        t["episodes"] = "\n".join(rows)
    if "posture_other" in c:
        rows = ["| robot | reward | posture noise | runs | post-evaluation (own posture) | robustness set 1 (posture .1, action .01) | "
                "without variations | distance without variations (m) | walks/stands/falls/dives |", "|---|---|---|---|---|---|---|---|---|"]
        prow = ["| Mann-Whitney p (two-sided), posture .1 vs .03 | post-evaluation | robustness set 1 | without variations |",
                "|---|---|---|---|"]
        for r, rv in c["posture_other"].items():
            for rw, v in rv.items():
                for x in ("0.1", "0.03"):
                    a = v[x]
                    n = a["posteval"]["n"] if a["posteval"] else 0
                    rows.append(f"| {r} | R-{rw.upper()} | {x} | {n} | {_m(a['posteval'])} | {_m(a['robust_posture0.1_action0.01'])} | "
                                f"{_m(a['without_variations'])} | {_m(a['distance_m_without_variations'], 1)} | {a['behaviour']} |")
                prow.append(f"| {r}, R-{rw.upper()} | {_p(v['mwu_posteval_mean'])} | {_p(v['mwu_robust_0'])} | {_p(v['mwu_novar_return'])} |")
        t["posture_other"] = "\n".join(rows + [""] + prow)
    if "standing_still_learning" in c:
        rows = ["| robot | R-EA: walks/stands still/falls in place/dives | R-RL: walks/stands still/falls in place/dives |",
                "|---|---|---|"]
        for r in ROBOTS:
            ea, rl = c["standing_still_learning"].get(f"{r}_ea"), c["standing_still_learning"].get(f"{r}_rl")
            if ea and rl:
                rows.append(f"| {r} | {ea['behaviour']} | {rl['behaviour']} |")
        t["standing_still_learning"] = "\n".join(rows)
    return t


