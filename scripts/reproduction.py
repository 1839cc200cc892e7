"""The reproduction's compact results: what outlives `outputs/` (REPRODUCTION.md).

    python scripts/reproduction.py collect sweep=outputs/experiments/action_noise_small \
        out=docs/reproduction/action_noise_small
    python scripts/reproduction.py claims            # docs/reproduction/claims.{md,json}, figures,
                                                     # tables.md, and REPRODUCTION.md's tables

`claims` reads only the committed results (docs/reproduction/*/runs.csv and
docs/learning/summary.csv) and writes, for every claim of the paper that those results
bear on, the numbers and tests REPRODUCTION.md quotes (scipy.stats: Kruskal-Wallis across
conditions, two-sided Mann-Whitney U between two), and the figures it shows.

`collect` post-evaluates and robustness-tests (mjvar.evaluate, its default protocol) every
finished run of the sweep that has no evaluation yet, then writes to `out`:
- `runs.csv`: one row per run (finished or not): its condition (task, reward, noise
  preset/levels, episodes, seed), budget, generations, steps, wall time, the training's best
  post-evaluation, IV and SNR means over the generations, the standard post-evaluation
  (10 episodes) mean and std, the robustness test's overall mean and its ten per-level means;
- `curves.csv`: per run, one row per 100 k steps (and the last generation): steps, best
  post-evaluation so far, the generation's IV;
- `evaluations/<run>.json`: the run's evaluation.json (every episode's return and seed),
  with `without_variations`: one episode of the best controller with no posture and no
  action noise (deterministic): its return, length and the distance its floor position
  moved forward (m). A controller lasting 1000 steps while moving under 2 m stands still.
Runs still training are listed with `finished=0` and not evaluated.
"""
from __future__ import annotations

import csv
import json
import pathlib
import sys

import numpy as np

from mjvar.report import write_csv

THIN_STEPS = 100_000


def _kv(argv):
    out = {}
    for a in argv:
        k, sep, v = a.partition("=")
        if not sep:
            raise SystemExit(f"reproduction.py: {a!r} is not key=value")
        out[k] = v
    return out


def sweep_runs(sweep: pathlib.Path):
    return sorted(rj.parent for rj in sweep.rglob("run.json") if (rj.parent / "progress.jsonl").exists())


def _rows(d: pathlib.Path):
    return [json.loads(x) for x in (d / "progress.jsonl").read_text().splitlines() if x.strip()]


def _noise_choice(overrides):
    for o in overrides:
        if o.startswith("noise="):
            return o.split("=", 1)[1]
    return ""


def _finished(cfg: dict, rows) -> bool:
    return bool(rows) and rows[-1]["steps"] >= cfg["max_steps"] * cfg["episodes"]


def without_variations(run: pathlib.Path) -> dict:
    """One noiseless episode of the run's best controller in its dm_control environment."""
    from mjvar.checkpoint import load_controller
    from mjvar.evaluate import gait
    g = gait(load_controller(run / "best.npz"), init_noise=0.0, action_noise=0.0, schedule="fixed", action_max=None)
    return {"return": round(g["return"], 3), "length": g["length"], "distance_m": round(g["distance_m"], 3),
            "speed_m_s": round(g["speed_m_s"], 4)}


def collect(sweep: pathlib.Path, out: pathlib.Path, workers: int = 0):
    from mjvar.evaluate import EvalSettings, evaluate_run
    out.mkdir(parents=True, exist_ok=True)
    (out / "evaluations").mkdir(exist_ok=True)
    table, curves = [], []
    for d in sweep_runs(sweep):
        cfg = json.loads((d / "run.json").read_text())
        rows = _rows(d)
        done = _finished(cfg, rows)
        ev_path = d / "evaluation.json"
        if done and (not ev_path.exists() or ev_path.stat().st_mtime < (d / "best.npz").stat().st_mtime):
            ev = evaluate_run(d, EvalSettings(workers=workers))
            ev["without_variations"] = without_variations(d)
            ev_path.write_text(json.dumps(ev, indent=2))
            print(f"evaluated {d}", flush=True)
        ev = json.loads(ev_path.read_text()) if done and ev_path.exists() else None
        iv = np.array([r["iv"] for r in rows], dtype=float)
        snr = np.array([r["snr"] for r in rows], dtype=float)
        n = cfg["noise"]
        row = dict(run=d.name, task=cfg["task"], reward=cfg["reward"], noise=_noise_choice(cfg["overrides"]),
                   init_noise=n["init"], action_noise=n["action"], schedule=n["schedule"],
                   action_max="" if n["action_max"] is None else n["action_max"], episodes=cfg["episodes"],
                   seed=cfg["seed"], max_steps=cfg["max_steps"], finished=int(done),
                   generations=rows[-1]["generation"] if rows else 0, steps=rows[-1]["steps"] if rows else 0,
                   wall_s=round(rows[-1]["wall_s"], 1) if rows else 0,
                   best_posteval=round(rows[-1]["best_posteval"], 2) if rows else "",
                   iv_mean=round(float(np.nanmean(iv)), 5) if np.isfinite(iv).any() else "",
                   snr_mean=round(float(np.nanmean(snr)), 5) if np.isfinite(snr).any() else "",
                   posteval_mean="", posteval_std="", robustness_mean="", novar_return="", novar_length="",
                   novar_distance_m="")
        for i in range(10):
            row[f"robust_{i}"] = ""
        if ev is not None:
            row.update(posteval_mean=round(ev["post_evaluation"]["mean"], 2),
                       posteval_std=round(ev["post_evaluation"]["std"], 2),
                       robustness_mean=round(ev["robustness"]["overall_mean"], 2))
            nv = ev["without_variations"]
            row.update(novar_return=nv["return"], novar_length=nv["length"], novar_distance_m=nv["distance_m"])
            for i, m in enumerate(ev["robustness"]["mean"]):
                row[f"robust_{i}"] = round(m, 2)
            ev = dict(ev, run=d.name)
            (out / "evaluations" / f"{d.name}.json").write_text(json.dumps(ev, separators=(",", ":")))
        table.append(row)
        last = -THIN_STEPS
        for r in rows:
            if r["steps"] - last >= THIN_STEPS or r is rows[-1]:
                curves.append(dict(run=d.name, generation=r["generation"], steps=r["steps"],
                                   best_posteval=round(r["best_posteval"], 2),
                                   iv="" if not np.isfinite(r["iv"]) else round(r["iv"], 5)))
                last = r["steps"]
    if not table:
        raise SystemExit(f"reproduction.py: no runs under {sweep}")
    write_csv(out / "runs.csv", table)
    write_csv(out / "curves.csv", curves)
    print(f"{out}: {len(table)} runs, {sum(r['finished'] for r in table)} finished")


# ---- claims ---------------------------------------------------------------------------------

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"
ROBOTS = ("hopper", "walker2d", "halfcheetah", "ant", "humanoid")
EXP3 = ("a001", "a03", "a06", "inc_ep036", "inc_ep055", "inc_gen055")
EXP3_LABEL = {"a001": "fixed .01", "a03": "fixed .3", "a06": "fixed .6", "inc_ep036": "inc-ep .36",
              "inc_ep055": "inc-ep .55", "inc_gen055": "inc-gen .55"}
STILL_METRES = 2.0
EPISODE_SWEEPS = ("episodes_small", "episodes_short")


def read_runs(name: str):
    path = DOCS / "reproduction" / name / "runs.csv"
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


def read_curves(name: str):
    path = DOCS / "reproduction" / name / "curves.csv"
    if not path.exists():
        return []
    with open(path) as f:
        return [dict(r, steps=int(r["steps"]), best_posteval=float(r["best_posteval"])) for r in csv.DictReader(f)]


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


def _still(rows):
    return sum(1 for r in rows if r["novar_length"] == 1000 and abs(r["novar_distance_m"]) < STILL_METRES)


def claims() -> dict:
    out = {}
    iv = read_runs("iv_order_short")
    if iv:
        per = {t: {"iv": _stat(_vals(iv, "iv_mean", task=t)), "snr_percent": _stat([100 * x for x in _vals(iv, "snr_mean", task=t)]),
                   "best_posteval": _stat(_vals(iv, "best_posteval", task=t)), "steps": _stat(_vals(iv, "steps", task=t))}
               for t in ROBOTS if _vals(iv, "iv_mean", task=t)}
        from scipy.stats import spearmanr
        xs = [ROBOTS.index(r["task"]) for r in iv]
        rho, p = spearmanr(xs, [r["iv_mean"] for r in iv])
        out["iv_order"] = {"per_robot": per, "kruskal_wallis_iv": _kw([_vals(iv, "iv_mean", task=t) for t in ROBOTS]),
                           "spearman_robot_order_vs_iv": {"rho": round(float(rho), 3), "p": float(f"{p:.3g}")}}
    ex3 = [r for r in read_runs("action_noise_small") if r["task"] == "hopper"]
    ex1 = [r for r in read_runs("posture_small") if r["task"] == "hopper"]
    if ex3:
        a = {}
        for reward in ("ea", "rl"):
            rr = [r for r in ex3 if r["reward"] == reward]
            cond = {c: {"posteval": _stat(_vals(rr, "posteval_mean", noise=c)),
                        "robustness": _stat(_vals(rr, "robustness_mean", noise=c)),
                        "without_variations": _stat(_vals(rr, "novar_return", noise=c)),
                        "iv": _stat(_vals(rr, "iv_mean", noise=c)),
                        "snr_percent": _stat([100 * x for x in _vals(rr, "snr_mean", noise=c)]),
                        "standing_still": _still([r for r in rr if r["noise"] == c])}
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
                                "standing_still": _still(hi)},
                "posture_0.03": {"posteval": _stat(_vals(lo, "posteval_mean")), "robust_posture0.1_action0.01": _stat(_vals(lo, "robust_0")),
                                 "iv": _stat(_vals(lo, "iv_mean")), "snr_percent": _stat([100 * x for x in _vals(lo, "snr_mean")]),
                                 "standing_still": _still(lo)},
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
        ex2 = read_runs(sweep)
        for t in ROBOTS:
            rt = [r for r in ex2 if r["task"] == t]
            if not rt:
                continue
            ks = sorted({r["episodes"] for r in rt})
            # equal compute: the best post-evaluation in training within the 1-episode budget
            budget = {r["run"]: r["max_steps"] for r in rt}
            at = {}
            for row in read_curves(sweep):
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
    post = read_runs("posture_small")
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
                              "standing_still": _still(rr)} for x, rr in arms.items()}
                for key in ("posteval_mean", "robust_0", "novar_return"):
                    v[f"mwu_{key}"] = _mwu(_vals(arms[0.1], key), _vals(arms[0.03], key))
                po.setdefault(t, {})[rw] = v
        out["posture_other"] = po
    learn = DOCS / "learning" / "summary.csv"
    if learn.exists():
        with open(learn) as f:
            ls = list(csv.DictReader(f))
        out["standing_still_learning"] = {f"{t}_{rw}": {"runs": len(sel), "standing_still": sum(int(r["standing_still"]) for r in sel)}
                                          for t in ROBOTS for rw in ("ea", "rl")
                                          for sel in [[r for r in ls if r["task"] == t and r["reward"] == rw]] if sel}
    runs = []
    for name in ("iv_order_short", "action_noise_small", "posture_small", "episodes_small", "episodes_short"):
        rr = read_runs(name)
        if rr:
            runs.append({"sweep": name, "runs": len(rr), "tasks": sorted({r["task"] for r in rr}),
                         "seeds": sorted({int(r["seed"]) for r in rr}),
                         "steps_per_run_M": round(float(np.median([r["steps"] for r in rr])) / 1e6, 2),
                         "run_wall_h": round(sum(r["wall_s"] for r in rr) / 3600, 2)})
    out["what_ran"] = runs
    return out


def _boxes(ax, data, labels):
    """Box plots with every run as a dot."""
    ax.boxplot(data, tick_labels=labels, widths=0.6)
    for k, d in enumerate(data):
        ax.plot(np.full(len(d), k + 1.0), d, "k.", ms=4, alpha=0.7)


def _save(fig, axes, ylabel, path):
    import matplotlib.pyplot as plt
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(ylabel)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


def figures(c: dict, out: pathlib.Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if "iv_order" in c:
        iv = read_runs("iv_order_short")
        fig, ax = plt.subplots(figsize=(6, 3.2))
        for i, t in enumerate(ROBOTS):
            v = [100 * x for x in _vals(iv, "snr_mean", task=t)]
            ax.bar(i, np.mean(v) if v else 0, color="C0", alpha=0.5)
            ax.plot([i] * len(v), v, "k.", ms=5)
        ax.plot([0, 4], [25, 3], "rx", ms=9, label="paper (Hopper 25%, Humanoid 3%)")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xticks(range(5), ROBOTS)
        ax.set_ylabel("SNR % (mean over generations)")
        ax.set_title("R-EA, posture 0.1, action 0.01: 1 M steps, 3 seeds", fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "iv_order.png", dpi=80)
        plt.close(fig)
    if "action_noise_hopper" in c:
        ex3 = [r for r in read_runs("action_noise_small") if r["task"] == "hopper"]
        fig, axes = plt.subplots(2, 4, figsize=(15, 6.4))
        for i, reward in enumerate(("ea", "rl")):
            rr = [r for r in ex3 if r["reward"] == reward]
            for j, (key, title) in enumerate((("posteval_mean", "post-evaluation (posture .03, action .01)"),
                                              ("robustness_mean", "robustness test (posture .1, action .01-.55)"),
                                              ("novar_return", "without variations"), ("snr_mean", "SNR % over generations"))):
                ax = axes[i, j]
                data = [[(100 * x if key == "snr_mean" else x) for x in _vals(rr, key, noise=cn)] for cn in EXP3]
                ax.boxplot(data, tick_labels=[EXP3_LABEL[cn] for cn in EXP3], widths=0.6)
                for k, d in enumerate(data):
                    ax.plot(np.full(len(d), k + 1.0), d, "k.", ms=3, alpha=0.6)
                ax.tick_params(axis="x", labelsize=7, rotation=30)
                ax.set_title(f"R-{reward.upper()}: {title}", fontsize=9)
                ax.grid(alpha=0.3)
        fig.suptitle("Experiment 3 on Hopper (5 M steps per run, 5 seeds per condition)", fontsize=10)
        fig.tight_layout()
        fig.savefig(out / "action_noise_hopper.png", dpi=72)
        plt.close(fig)
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), sharey=False)
        levels = np.round(0.01 + 0.06 * np.arange(10), 2)
        for ax, reward in zip(axes, ("ea", "rl")):
            rr = [r for r in ex3 if r["reward"] == reward]
            for cn in EXP3:
                m = [np.mean([r[f"robust_{i}"] for r in rr if r["noise"] == cn]) for i in range(10)]
                ax.plot(levels, m, marker=".", label=EXP3_LABEL[cn])
            ax.set_xlabel("action noise in the robustness test (posture 0.1)")
            ax.set_ylabel("mean return")
            ax.set_title(f"Hopper, R-{reward.upper()}", fontsize=9)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "robustness_hopper.png", dpi=72)
        plt.close(fig)
    if "posture_other" in c:
        post = read_runs("posture_small")
        panes = [(t, rw) for t, v in c["posture_other"].items() for rw in v]
        fig, axes = plt.subplots(1, len(panes), figsize=(3.2 * len(panes), 3.2), squeeze=False)
        for ax, (t, rw) in zip(axes[0], panes):
            _boxes(ax, [_vals(post, "posteval_mean", task=t, reward=rw, init_noise=x) for x in (0.1, 0.03)],
                   ["posture .1", "posture .03"])
            steps = _vals(post, "steps", task=t, reward=rw)
            ax.set_title(f"{t}, R-{rw.upper()} ({np.median(steps) / 1e6:.0f} M steps)", fontsize=9)
        _save(fig, axes, "post-evaluation (own posture, action .01)", out / "posture.png")
    if "episodes" in c:
        panes = list(c["episodes"].values())
        fig, axes = plt.subplots(1, len(panes), figsize=(3.6 * len(panes), 3.2), squeeze=False)
        for ax, v in zip(axes[0], panes):
            ex2 = read_runs(v["sweep"])
            ks = list(v["posteval"]["per_episodes"])
            _boxes(ax, [_vals(ex2, "posteval_mean", task=v["task"], episodes=float(k)) for k in ks], [str(k) for k in ks])
            ax.set_xlabel("episodes per evaluation")
            ax.set_title(f"{v['task']}, R-EA: {v['steps_per_episode_M']:.0f} M steps x episodes", fontsize=9)
        _save(fig, axes, "post-evaluation (10 episodes)", out / "episodes.png")


def _m(st, digits=0):
    """median (min-max) of a _stat dict."""
    if not st:
        return "-"
    f = f"{{:.{digits}f}}"
    return f"{f.format(st['median'])} ({f.format(st['min'])}-{f.format(st['max'])})"


def _p(t):
    return "-" if not t else f"{t['p']:.3g}"


PAPER_SNR = {"hopper": "25%", "humanoid": "3%"}


def tables(c: dict) -> dict:
    """The tables REPRODUCTION.md shows, as markdown, by name."""
    t = {}
    if c.get("what_ran"):
        rows = ["| results (docs/reproduction/) | runs, post-evaluated | robots | seeds | steps per run | training wall time, sum over runs |",
                "|---|---|---|---|---|---|"]
        for w in c["what_ran"]:
            rows.append(f"| {w['sweep']} | {w['runs']} | {', '.join(w['tasks'])} | {', '.join(map(str, w['seeds']))} | "
                        f"{w['steps_per_run_M']} M | {w['run_wall_h']} h |")
        t["what_ran"] = "\n".join(rows)
    if "iv_order" in c:
        rows = ["| robot | runs | steps | IV, mean over generations | SNR % | best post-evaluation in training | paper's SNR |",
                "|---|---|---|---|---|---|---|"]
        for r, v in c["iv_order"]["per_robot"].items():
            rows.append(f"| {r} | {v['iv']['n']} | {v['steps']['median'] / 1e6:.1f} M | {_m(v['iv'], 3)} | "
                        f"{_m(v['snr_percent'], 1)} | {_m(v['best_posteval'])} | {PAPER_SNR.get(r, '')} |")
        kw, sp = c["iv_order"]["kruskal_wallis_iv"], c["iv_order"]["spearman_robot_order_vs_iv"]
        rows.append(f"\nKruskal-Wallis across robots on the runs' mean IV: H({kw['df']}) = {kw['H']}, p = {kw['p']:.3g}. "
                    f"Spearman correlation of IV with the robot order above: rho = {sp['rho']}, p = {sp['p']:.3g}.")
        t["iv_order"] = "\n".join(rows)
    if "action_noise_hopper" in c:
        for reward, a in c["action_noise_hopper"].items():
            rows = ["| condition | runs | post-evaluation (posture .03, action .01) | robustness test | without variations | "
                    "SNR % | standing still |", "|---|---|---|---|---|---|---|"]
            for cn, v in a["conditions"].items():
                rows.append(f"| {EXP3_LABEL[cn]} | {v['posteval']['n']} | {_m(v['posteval'])} | {_m(v['robustness'])} | "
                            f"{_m(v['without_variations'])} | {_m(v['snr_percent'], 1)} | {v['standing_still']}/{v['posteval']['n']} |")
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
                "SNR % | standing still |", "|---|---|---|---|---|---|---|"]
        for reward, v in c["posture_hopper"].items():
            for key in ("posture_0.1", "posture_0.03"):
                x = v[key]
                if not x["posteval"]:
                    continue
                rows.append(f"| R-{reward.upper()} | {key.split('_')[1]} | {x['posteval']['n']} | {_m(x['posteval'])} | "
                            f"{_m(x['robust_posture0.1_action0.01'])} | {_m(x['snr_percent'], 1)} | "
                            f"{x['standing_still']}/{x['posteval']['n']} |")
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
                "without variations | distance without variations (m) | standing still |", "|---|---|---|---|---|---|---|---|---|"]
        prow = ["| Mann-Whitney p (two-sided), posture .1 vs .03 | post-evaluation | robustness set 1 | without variations |",
                "|---|---|---|---|"]
        for r, rv in c["posture_other"].items():
            for rw, v in rv.items():
                for x in ("0.1", "0.03"):
                    a = v[x]
                    n = a["posteval"]["n"] if a["posteval"] else 0
                    rows.append(f"| {r} | R-{rw.upper()} | {x} | {n} | {_m(a['posteval'])} | {_m(a['robust_posture0.1_action0.01'])} | "
                                f"{_m(a['without_variations'])} | {_m(a['distance_m_without_variations'], 1)} | {a['standing_still']}/{n} |")
                prow.append(f"| {r}, R-{rw.upper()} | {_p(v['mwu_posteval_mean'])} | {_p(v['mwu_robust_0'])} | {_p(v['mwu_novar_return'])} |")
        t["posture_other"] = "\n".join(rows + [""] + prow)
    if "standing_still_learning" in c:
        rows = ["| robot | R-EA standing still | R-RL standing still |", "|---|---|---|"]
        for r in ROBOTS:
            ea, rl = c["standing_still_learning"].get(f"{r}_ea"), c["standing_still_learning"].get(f"{r}_rl")
            if ea and rl:
                rows.append(f"| {r} | {ea['standing_still']}/{ea['runs']} | {rl['standing_still']}/{rl['runs']} |")
        t["standing_still_learning"] = "\n".join(rows)
    return t


def fill(path: pathlib.Path, t: dict) -> None:
    """Rewrite the blocks between `<!-- claims:NAME -->` and `<!-- /claims:NAME -->`."""
    import re
    text = path.read_text()
    for name, body in t.items():
        text = re.sub(rf"(<!-- claims:{name} -->\n).*?(<!-- /claims:{name} -->)",
                      lambda m: m.group(1) + body + "\n" + m.group(2), text, flags=re.S)
    path.write_text(text)


def _md(c: dict) -> str:
    return "# Numbers behind REPRODUCTION.md\n\nWritten by `python scripts/reproduction.py claims` from the committed " \
           "results; p values from scipy.stats.\n\n```json\n" + json.dumps(c, indent=1) + "\n```\n"


def main(argv):
    if not argv or argv[0] not in ("collect", "claims"):
        raise SystemExit("usage: python scripts/reproduction.py collect sweep=DIR out=DIR [workers=N] | claims")
    kv = _kv(argv[1:])
    if argv[0] == "collect":
        collect(pathlib.Path(kv["sweep"]), pathlib.Path(kv["out"]), int(kv.get("workers", 0)))
    else:
        out = pathlib.Path(kv.get("out", DOCS / "reproduction"))
        out.mkdir(parents=True, exist_ok=True)
        c = claims()
        (out / "claims.json").write_text(json.dumps(c, indent=1))
        (out / "claims.md").write_text(_md(c))
        figures(c, out)
        t = tables(c)
        (out / "tables.md").write_text("\n\n".join(f"## {k}\n\n{v}" for k, v in t.items()) + "\n")
        doc = pathlib.Path(kv.get("doc", DOCS.parent / "REPRODUCTION.md"))
        if doc.exists():
            fill(doc, t)
        print(f"{out}: claims.json, claims.md and figures for {', '.join(c)}")


if __name__ == "__main__":
    main(sys.argv[1:])
