"""Issue 20's study: do body and surface variations behave as action noise does at equal IV?

Stages (each resumable; each writes compact results under docs/variations/):

    python scripts/variations_study.py scan       # IV against amplitude, every kind, around the reference
    python scripts/variations_study.py match      # the amplitudes of equal IV (docs/variations/matched.json)
    python scripts/variations_study.py train      # 5 seeds per kind at the matched amplitude, and the
                                                  # action-noise arms .01 / .3 re-run (their controllers)
    python scripts/variations_study.py train2     # part 2: iv_target on action noise at SNR 0.1 and 0.3,
                                                  # and the fixed action level 0.6
    python scripts/variations_study.py evaluate   # each run: the paper's test and robustness=<every kind>
    python scripts/variations_study.py collect    # runs.csv, the verdicts (verdicts.json, STUDY.md tables);
                                                  # part 2's under iv_target/ once its runs are evaluated

The rules are fixed in docs/variations/RULES.md before any of the study's data: this file
only applies them. Hopper, R-EA, posture 0.03, action noise 0.01, 5 M steps, IV off, seeds
0-4 (the reproduction's small scale). The reference controller is a committed evolved
Hopper (R-EA, posture 0.03, action 0.01, 5 M steps, seed 5: docs/variations/reference/).
"""
from __future__ import annotations

import csv
import json
import os
import pathlib
import subprocess
import sys

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

DOCS = REPO / "docs" / "variations"
REFERENCE = DOCS / "reference" / "hopper_ea_a001_seed5.npz"
OUT = REPO / "outputs" / "variations"
KINDS = ("friction", "mass", "strength", "length")
# the action-noise levels whose IV the body kinds are matched to (0.01 is the base of every
# condition: its IV is a body kind's at amplitude 0)
ACTION_LEVELS = (0.01, 0.3, 0.6)
MATCHED_LEVEL = 0.3          # the level trained at this scale (0.6: the next stage)
SEEDS = range(5)
REPEATS = 5
PY = os.environ.get("PY", str(REPO / ".venv" / "bin" / "python"))
BASE = ["task=hopper", "reward=ea", "noise=a001", "es.max_steps=5000000", "iv.enabled=false",
        "log.console=false", "log.tensorboard=true", "hydra/launcher=joblib",
        f"hydra.launcher.n_jobs={os.environ.get('JOBS', '2')}", "parallel.workers=1"]


def _run(args, **kw):
    print("+", " ".join(str(a) for a in args), flush=True)
    subprocess.run([str(a) for a in args], check=True, cwd=REPO, **kw)


# -- scan and match ---------------------------------------------------------------------------
def scan():
    (DOCS / "scan").mkdir(parents=True, exist_ok=True)
    for kind in ("action",) + KINDS:
        out = DOCS / "scan" / f"{kind}.json"
        if out.exists():
            continue
        grid = ["grid=[" + ",".join(f"{a:g}" for a in ACTION_LEVELS) + "]"] if kind == "action" else []
        _run([PY, "-m", "mjvar.ivscan", f"controller={REFERENCE}", f"variation={kind}", *grid,
              f"repeats={REPEATS}", "others=own", f"out={out}"])


def amplitude_of_iv(amplitudes, iv_mean, target):
    """The amplitude where the scan's mean IV first reaches `target`, linear between grid
    points (RULES.md); None when the grid never reaches it."""
    a, v = np.asarray(amplitudes, float), np.asarray(iv_mean, float)
    for i in range(1, len(a)):
        if v[i] >= target:
            if v[i] == v[i - 1]:
                return float(a[i])
            return float(a[i - 1] + (target - v[i - 1]) * (a[i] - a[i - 1]) / (v[i] - v[i - 1]))
    return None


def match():
    action = json.loads((DOCS / "scan" / "action.json").read_text())
    targets = dict(zip(ACTION_LEVELS, action["iv_mean"]))
    out = {"reference": str(REFERENCE.relative_to(REPO)), "action_iv": {f"{k:g}": v for k, v in targets.items()},
           "chance_iv": action["chance_iv"], "kinds": {}}
    for kind in KINDS:
        s = json.loads((DOCS / "scan" / f"{kind}.json").read_text())
        out["kinds"][kind] = {f"{lvl:g}": amplitude_of_iv(s["amplitudes"], s["iv_mean"], targets[lvl])
                              for lvl in ACTION_LEVELS[1:]}
        out["kinds"][kind]["max_iv"] = max(s["iv_mean"])
    (DOCS / "matched.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


# -- training and evaluation ------------------------------------------------------------------
def _matched():
    m = json.loads((DOCS / "matched.json").read_text())
    return {k: v[f"{MATCHED_LEVEL:g}"] for k, v in m["kinds"].items()}


def arms():
    """{arm name: (sweep dir, extra overrides)}: the action-noise arms, then every kind at its
    amplitude of equal IV (rounded to 3 decimals; a kind that never reaches it is left out)."""
    out = {"action0.01": (OUT / "action0.01", []), "action0.3": (OUT / "action0.3", ["noise.action=0.3"])}
    for kind, amp in _matched().items():
        if amp is not None:
            a = f"{round(amp, 3):g}"
            out[kind + a] = (OUT / (kind + a), [f"noise.{kind}={a}"])
    return out


# part 2 (RULES.md "Part 2"): the fixed action level 0.6 and iv_target on action noise
SNR_TARGETS = (0.1, 0.3)


def targeted_arms():
    """{arm name: (sweep dir, extra overrides)} of part 2."""
    out = {}
    for t in SNR_TARGETS:
        out[f"target{t:g}"] = (OUT / f"target{t:g}", ["iv.enabled=true", "noise.schedule=iv_target",
                                                       "noise.scheduled=action", f"noise.snr_target={t:g}"])
    out["action0.6"] = (OUT / "action0.6", ["noise.action=0.6"])
    return out


def train(which=None):
    for name, (sweep, extra) in (which or arms)().items():
        _run([PY, "-m", "mjvar.train", "-m", *BASE, *extra, "es.seed=" + ",".join(map(str, SEEDS)),
              f"hydra.sweep.dir={sweep}", "hydra.sweep.subdir=seed${es.seed}"])


def train2():
    train(targeted_arms)


def evaluate():
    from mjvar.evaluation.protocol import evaluation_stem
    for name, (sweep, _) in {**arms(), **targeted_arms()}.items():
        if not all((sweep / f"seed{s}" / "progress.csv").exists() for s in SEEDS):
            print(f"(not evaluated: {name}, its runs are not all there)")
            continue
        for kind in ("action",) + KINDS:
            runs = [sweep / f"seed{s}" for s in SEEDS]
            todo = [r for r in runs if not (r / f"{evaluation_stem(kind)}.json").exists()]
            if todo:
                _run([PY, "-m", "mjvar.evaluate", *[f"run={r}" for r in todo], f"robustness={kind}",
                      "tensorboard=false"])


# -- collect ------------------------------------------------------------------------------------
def collect():
    from mjvar.evaluation.protocol import evaluation_stem
    rows = []
    for name, (sweep, _) in arms().items():
        for s in SEEDS:
            run = sweep / f"seed{s}"
            noise = json.loads((run / "run.json").read_text())["noise"]
            kind = next((k for k in KINDS if noise.get(k, 0)), "action")
            paper = json.loads((run / "evaluation.json").read_text())
            row = {"arm": name, "kind": kind,
                   "amplitude": noise.get(kind, 0.0) if kind != "action" else noise["action"], "seed": s,
                   "best_posteval": paper["controller"]["posteval"],
                   "posteval_mean": paper["post_evaluation"]["mean"]}
            for test in ("action",) + KINDS:
                r = json.loads((run / f"{evaluation_stem(test)}.json").read_text())
                row[f"robust_{test}"] = r["robustness"]["overall_mean"]
            rows.append(row)
    dest = DOCS / "equal_iv"
    dest.mkdir(parents=True, exist_ok=True)
    _write_csv(dest / "runs.csv", rows)
    print(f"wrote {dest / 'runs.csv'} ({len(rows)} runs)")
    part2 = collect2()
    verdicts(rows, part2)


def _write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()} for r in rows)


def _progress(run):
    with open(run / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def collect2():
    """Part 2 (RULES.md "Part 2"): runs.csv, curves.csv, verdicts.json and amplitude.png under
    docs/variations/iv_target/; None while its runs are not all evaluated."""
    from mjvar.evaluation.protocol import evaluation_stem
    fixed = {a: arms()[a] for a in ("action0.01", "action0.3")}
    part2 = targeted_arms()
    every = {**fixed, "action0.6": part2.pop("action0.6"), **part2}
    runs = {a: [sweep / f"seed{s}" for s in SEEDS] for a, (sweep, _) in every.items()}
    if not all((r / f"{evaluation_stem(t)}.json").exists() for rs in runs.values() for r in rs
               for t in ("action",) + KINDS):
        print("(part 2 not collected: its runs are not all evaluated)")
        return None
    rows, curves = [], []
    for arm, rs in runs.items():
        for s, run in zip(SEEDS, rs):
            noise = json.loads((run / "run.json").read_text())["noise"]
            targeted = noise["schedule"] == "iv_target"
            paper = json.loads((run / "evaluation.json").read_text())
            row = {"arm": arm, "schedule": noise["schedule"], "action": noise["action"],
                   "snr_target": noise["snr_target"] if targeted else "", "seed": s,
                   "best_posteval": paper["controller"]["posteval"],
                   "posteval_mean": paper["post_evaluation"]["mean"]}
            for test in ("action",) + KINDS:
                r = json.loads((run / f"{evaluation_stem(test)}.json").read_text())
                row[f"robust_{test}"] = r["robustness"]["overall_mean"]
            if targeted:
                prog = _progress(run)
                last = prog[int(0.8 * len(prog)):]
                row["amplitude_last20"] = float(np.median([float(p["noise_amplitude"]) for p in last]))
                row["snr_last20"] = float(np.median([float(p["snr"]) for p in last]))
                row["generations"] = len(prog)
                curves += [{"arm": arm, "seed": s, "generation": int(p["generation"]), "steps": int(p["steps"]),
                            "noise_amplitude": float(p["noise_amplitude"]), "snr": float(p["snr"])}
                           for p in prog if int(p["generation"]) % 5 == 0]
            else:
                row.update(amplitude_last20=noise["action"], snr_last20="", generations=len(_progress(run)))
            rows.append(row)
    dest = DOCS / "iv_target"
    dest.mkdir(parents=True, exist_ok=True)
    _write_csv(dest / "runs.csv", rows)
    _write_csv(dest / "curves.csv", curves)
    out = verdicts2(rows)
    (dest / "verdicts.json").write_text(json.dumps(out, indent=1, default=float) + "\n")
    amplitude_figure(curves, dest / "amplitude.png")
    print(f"wrote {dest}/runs.csv, curves.csv, verdicts.json, amplitude.png ({len(rows)} runs)")
    return rows, out


def verdicts2(rows):
    """RULES.md part 2: each target against the best (and the worst) fixed level, per metric."""
    from mjvar.analysis import rules
    by = {}
    for r in rows:
        by.setdefault(r["arm"], []).append(r)
    fixed = [a for a in by if by[a][0]["schedule"] == "fixed"]
    targets = [a for a in by if a not in fixed]
    col = lambda arm, c: [float(r[c]) for r in by[arm]]   # noqa: E731
    out = {"rules": "docs/variations/RULES.md (Part 2)", "arms": {a: len(v) for a, v in by.items()}, "metrics": {}}
    for metric in ("posteval_mean", "robust_action"):
        med = {a: float(np.median(col(a, metric))) for a in fixed}
        best, worst = max(fixed, key=med.get), min(fixed, key=med.get)
        vs_best = rules.adjust([rules.compare(col(best, metric), col(t, metric), rules.margin(col(best, metric)))
                                for t in targets])
        vs_worst = rules.adjust([rules.compare(col(worst, metric), col(t, metric),
                                               rules.margin(col(worst, metric))) for t in targets])
        out["metrics"][metric] = {
            "fixed_medians": med, "best_fixed": best, "worst_fixed": worst,
            "targets": {t: {"median": float(np.median(col(t, metric))),
                            "vs_best": {**b, "category": rules.null([b])},
                            "vs_worst": {**w, "category": rules.directional(w)}}
                        for t, b, w in zip(targets, vs_best, vs_worst)}}
    out["amplitude_last20"] = {t: {"median": float(np.median(col(t, "amplitude_last20"))),
                                   "runs": col(t, "amplitude_last20")} for t in targets}
    out["snr_last20"] = {t: float(np.median(col(t, "snr_last20"))) for t in targets}
    return out


def amplitude_figure(curves, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    arms_ = sorted({c["arm"] for c in curves})
    for k, arm in enumerate(arms_):
        for s in SEEDS:
            pts = [c for c in curves if c["arm"] == arm and c["seed"] == s]
            ax.plot([c["steps"] / 1e6 for c in pts], [c["noise_amplitude"] for c in pts], color=f"C{k}", lw=0.9,
                    alpha=0.8, label=f"iv_target, SNR target {arm[len('target'):]}" if s == SEEDS[0] else None)
    for lvl in (0.01, 0.3, 0.6):
        ax.axhline(lvl, color="k", lw=0.6, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel("steps (M)")
    ax.set_ylabel("action noise σ (dotted: the fixed arms)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


def verdicts(rows, part2=None):
    """RULES.md's comparisons, by mjvar.analysis.rules."""
    from mjvar.analysis import rules
    by = {}
    for r in rows:
        by.setdefault(r["arm"], []).append(r)
    low, high = by["action0.01"], by["action0.3"]
    col = lambda arm, c: [float(r[c]) for r in arm]   # noqa: E731
    out = {"rules": "docs/variations/RULES.md", "arms": {a: len(v) for a, v in by.items()}, "kinds": {}}
    # the action-noise picture in the study's own runs (the paper's experiment 3 at this scale)
    a_perf = rules.compare(col(low, "posteval_mean"), col(high, "posteval_mean"),
                           rules.margin(col(low, "posteval_mean")))
    a_rob = rules.compare(col(low, "robust_action"), col(high, "robust_action"),
                          rules.margin(col(low, "robust_action")))
    out["action0.3"] = {"performance_vs_action0.01": {**a_perf, "category": rules.null([a_perf])},
                        "own_robustness_vs_action0.01": {**a_rob, "category": rules.directional(a_rob)}}
    for arm, runs in by.items():
        if arm.startswith("action"):
            continue
        kind = runs[0]["kind"]
        m = rules.margin(col(low, "posteval_mean"))
        # rules.compare(A, B, m): B against A (delta = HL shift of B - A)
        perf_vs_low = rules.compare(col(low, "posteval_mean"), col(runs, "posteval_mean"), m)
        own_vs_low = rules.compare(col(low, f"robust_{kind}"), col(runs, f"robust_{kind}"),
                                   rules.margin(col(low, f"robust_{kind}")))
        act_vs_low = rules.compare(col(low, "robust_action"), col(runs, "robust_action"),
                                   rules.margin(col(low, "robust_action")))
        perf_vs_action = rules.compare(col(high, "posteval_mean"), col(runs, "posteval_mean"),
                                       rules.margin(col(high, "posteval_mean")))
        action_own = rules.compare(col(low, f"robust_{kind}"), col(high, f"robust_{kind}"),
                                   rules.margin(col(low, f"robust_{kind}")))
        adj = rules.adjust([own_vs_low, act_vs_low, action_own])
        out["kinds"][kind] = {
            "arm": arm,
            "performance_vs_action0.01": {**perf_vs_low, "category": rules.null([perf_vs_low])},
            "performance_vs_action0.3": {**perf_vs_action, "category": rules.null([perf_vs_action])},
            "own_robustness_vs_action0.01": {**adj[0], "category": rules.directional(adj[0])},
            "action_robustness_vs_action0.01": {**adj[1], "category": rules.directional(adj[1])},
            "action0.3_robustness_to_it_vs_action0.01": {**adj[2], "category": rules.directional(adj[2])},
        }
        k = out["kinds"][kind]
        same = [k["performance_vs_action0.01"]["category"] == out["action0.3"]["performance_vs_action0.01"]["category"],
                k["own_robustness_vs_action0.01"]["category"]
                == out["action0.3"]["own_robustness_vs_action0.01"]["category"]]
        weak = rules.TOO_WEAK in (k["performance_vs_action0.01"]["category"],
                                  k["own_robustness_vs_action0.01"]["category"],
                                  out["action0.3"]["performance_vs_action0.01"]["category"],
                                  out["action0.3"]["own_robustness_vs_action0.01"]["category"])
        k["same_picture_as_action_noise"] = "too weak" if weak else ("same" if all(same) else "different")
    (DOCS / "equal_iv" / "verdicts.json").write_text(json.dumps(out, indent=1, default=float) + "\n")
    report(rows, out, part2)


def _cmp(c: dict) -> str:
    if c.get("delta") is None:
        return f"{c['category']} (n {c['n'][0]}/{c['n'][1]})"
    return (f"{c['category']}: Δ {c['delta']:+.0f} [{c['low']:+.0f}, {c['high']:+.0f}], "
            f"p {c['p']:.3g} (Holm {c['p_holm']:.3g}), m {c['margin']:.0f}")


def report(rows, verdict, part2=None):
    """docs/variations/STUDY.md: the matched amplitudes, the verdicts, the cross-kind matrix."""
    m = json.loads((DOCS / "matched.json").read_text())
    lines = ["# The variations study (issue 20): body and surface variations at equal IV", "",
             "Rules: [RULES.md](RULES.md), fixed before the data. Regenerate: `python scripts/variations_study.py` "
             "(stages scan, match, train, evaluate, collect; this file is collect's).", "",
             "**Scope of this part:** Hopper only, R-EA, the amplitudes of equal IV to action σ 0.3 only, "
             "5 seeds, 5 M steps. Not yet run: HalfCheetah, the σ 0.6 level"
             + (" (but see part 2's fixed action 0.6 arm)" if part2 else ", and the `iv_target` comparison")
             + " (issue 20, item 4).", "",
             "## Equal IV (`mjvar.ivscan` around the reference controller, population 40, σ 0.02, 5 repeats)", "",
             "Action noise: IV " + ", ".join(f"{v:.3f} at σ {k}" for k, v in m["action_iv"].items())
             + f"; chance IV {m['chance_iv']:.3f}.", "",
             "| kind | amplitude of equal IV to σ 0.3 | to σ 0.6 | largest mean IV on its grid |", "|---|---|---|---|"]
    for kind, v in m["kinds"].items():
        f = lambda a: "unreachable" if a is None else f"{a:.3f}"   # noqa: E731
        lines.append(f"| {kind} | {f(v['0.3'])} | {f(v['0.6'])} | {v['max_iv']:.3f} |")
    lines += ["", "Figures: `scan/<kind>.png`.", "", "## Verdicts (5 seeds an arm; reference arm: action σ 0.01)", "",
              "| arm | tolerated (post-evaluation vs σ .01) | robustness to its own kind vs σ .01 | "
              "robustness to action noise vs σ .01 | σ .3 arm's robustness to this kind vs σ .01 | same picture |",
              "|---|---|---|---|---|---|"]
    a = verdict["action0.3"]
    lines.append(f"| action σ 0.3 | {_cmp(a['performance_vs_action0.01'])} | {_cmp(a['own_robustness_vs_action0.01'])} "
                 "| (same) | | |")
    for kind, k in verdict["kinds"].items():
        lines.append(f"| {k['arm']} | {_cmp(k['performance_vs_action0.01'])} | "
                     f"{_cmp(k['own_robustness_vs_action0.01'])} | {_cmp(k['action_robustness_vs_action0.01'])} | "
                     f"{_cmp(k['action0.3_robustness_to_it_vs_action0.01'])} | {k['same_picture_as_action_noise']} |")
    tests = ("action",) + KINDS
    lines += ["", "## Every arm under every test (medians over seeds; robustness: mean of 100 episodes)", "",
              "| arm | n | post-evaluation | " + " | ".join(f"robustness: {t}" for t in tests) + " |",
              "|---|---|---|" + "---|" * len(tests)]
    by = {}
    for r in rows:
        by.setdefault(r["arm"], []).append(r)
    for arm, runs in by.items():
        med = lambda c: float(np.median([float(r[c]) for r in runs]))   # noqa: E731
        lines.append(f"| {arm} | {len(runs)} | {med('posteval_mean'):.0f} | "
                     + " | ".join(f"{med('robust_' + t):.0f}" for t in tests) + " |")
    if part2:
        lines += report2(*part2)
    (DOCS / "STUDY.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {DOCS / 'STUDY.md'}")


def report2(rows, v):
    """STUDY.md's part 2 section."""
    names = {"posteval_mean": "post-evaluation", "robust_action": "robustness to action noise"}
    lines = ["", "## Part 2: the targeted schedule (`noise.schedule=iv_target` on action noise)", "",
             "Rules: RULES.md, part 2. Files: `iv_target/runs.csv` (every run), `iv_target/curves.csv` (the "
             "amplitude and SNR of every 5th generation), `iv_target/verdicts.json`, `iv_target/amplitude.png`.", "",
             "| arm | n | amplitude (median of the last 20 % of generations) | SNR there | post-evaluation | "
             "robustness: action | " + " | ".join(f"robustness: {k}" for k in KINDS) + " |",
             "|---|---|---|---|---|---|" + "---|" * len(KINDS)]
    by = {}
    for r in rows:
        by.setdefault(r["arm"], []).append(r)
    for arm, rs in by.items():
        med = lambda c: float(np.median([float(r[c]) for r in rs]))   # noqa: E731
        snr = f"{med('snr_last20'):.3f}" if rs[0]["snr_last20"] != "" else "(IV off)"
        lines.append(f"| {arm} | {len(rs)} | {med('amplitude_last20'):.3f} | {snr} | {med('posteval_mean'):.0f} | "
                     f"{med('robust_action'):.0f} | " + " | ".join(f"{med('robust_' + k):.0f}" for k in KINDS) + " |")
    lines += ["", "| metric | best fixed level (median) | worst fixed level | target | targeted arm's median | "
              "vs the best fixed level (null claim) | vs the worst (directional) |", "|---|---|---|---|---|---|---|"]
    for metric, m in v["metrics"].items():
        for t, c in m["targets"].items():
            lines.append(f"| {names[metric]} | {m['best_fixed']} ({m['fixed_medians'][m['best_fixed']]:.0f}) | "
                         f"{m['worst_fixed']} ({m['fixed_medians'][m['worst_fixed']]:.0f}) | {t} | {c['median']:.0f} | "
                         f"{_cmp(c['vs_best'])} | {_cmp(c['vs_worst'])} |")
    return lines


if __name__ == "__main__":
    stages = {"scan": scan, "match": match, "train": train, "train2": train2, "evaluate": evaluate,
              "collect": collect}
    todo = sys.argv[1:] or list(stages)
    bad = [s for s in todo if s not in stages]
    if bad:
        sys.exit(f"variations_study.py: unknown stage {bad[0]!r}; stages: {', '.join(stages)}")
    for s in todo:
        stages[s]()
