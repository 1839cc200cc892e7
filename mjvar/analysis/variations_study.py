"""The verdicts of issue 20's variations study (docs/variations/RULES.md), as functions of
its committed data: `scripts/variations_study.py` runs the study and writes the data; this
module turns the data into verdicts and STUDY.md, and the re-derivation test checks that
the committed verdicts are what the committed data give.

Part 1 (equal IV): each body kind at the amplitude whose IV matches action noise σ 0.3,
against the action arms 0.01 and 0.3. Part 2 (the targeted schedule): `iv_target` on
action noise at two SNR targets against the best and the worst fixed action level."""
from __future__ import annotations

import numpy as np

from . import rules

KINDS = ("friction", "mass", "strength", "length")
TESTS = ("action",) + KINDS
METRICS = {"posteval_mean": "post-evaluation", "robust_action": "robustness to action noise"}


def amplitude_of_iv(amplitudes, iv_mean, target):
    """The amplitude where a scan's mean IV first reaches `target`, linear between grid
    points (RULES.md); None when the grid never reaches it."""
    a, v = np.asarray(amplitudes, float), np.asarray(iv_mean, float)
    for i in range(1, len(a)):
        if v[i] >= target:
            if v[i] == v[i - 1]:
                return float(a[i])
            return float(a[i - 1] + (target - v[i - 1]) * (a[i] - a[i - 1]) / (v[i] - v[i - 1]))
    return None


def _by_arm(rows) -> dict:
    by = {}
    for r in rows:
        by.setdefault(r["arm"], []).append(r)
    return by


def _col(runs, c):
    return [float(r[c]) for r in runs]


def _median(runs, c) -> float:
    return float(np.median(_col(runs, c)))


# -- part 1: equal IV ---------------------------------------------------------------------------
def equal_iv_verdicts(rows, high: str = "action0.3") -> dict:
    """RULES.md's comparisons of part 1 (part 3 with `high="action0.6"`), from the rows of
    its runs.csv: every body arm against action 0.01, and against the action arm `high` of
    the IV it was matched to."""
    by = _by_arm(rows)
    low, hi = by["action0.01"], by[high]
    out = {"rules": "docs/variations/RULES.md", "arms": {a: len(v) for a, v in by.items()}, "kinds": {}}
    # the action-noise picture in the study's own runs (the paper's experiment 3 at this scale)
    a_perf = rules.compare(_col(low, "posteval_mean"), _col(hi, "posteval_mean"),
                           rules.margin(_col(low, "posteval_mean")))
    a_rob = rules.compare(_col(low, "robust_action"), _col(hi, "robust_action"),
                          rules.margin(_col(low, "robust_action")))
    out[high] = {"performance_vs_action0.01": {**a_perf, "category": rules.null([a_perf])},
                 "own_robustness_vs_action0.01": {**a_rob, "category": rules.directional(a_rob)}}
    for arm, runs in by.items():
        if arm.startswith("action"):
            continue
        kind = runs[0]["kind"]
        m = rules.margin(_col(low, "posteval_mean"))
        # rules.compare(A, B, m): B against A (delta = HL shift of B - A)
        perf_vs_low = rules.compare(_col(low, "posteval_mean"), _col(runs, "posteval_mean"), m)
        own_vs_low = rules.compare(_col(low, f"robust_{kind}"), _col(runs, f"robust_{kind}"),
                                   rules.margin(_col(low, f"robust_{kind}")))
        act_vs_low = rules.compare(_col(low, "robust_action"), _col(runs, "robust_action"),
                                   rules.margin(_col(low, "robust_action")))
        perf_vs_action = rules.compare(_col(hi, "posteval_mean"), _col(runs, "posteval_mean"),
                                       rules.margin(_col(hi, "posteval_mean")))
        action_own = rules.compare(_col(low, f"robust_{kind}"), _col(hi, f"robust_{kind}"),
                                   rules.margin(_col(low, f"robust_{kind}")))
        adj = rules.adjust([own_vs_low, act_vs_low, action_own])
        k = out["kinds"][kind] = {
            "arm": arm,
            "performance_vs_action0.01": {**perf_vs_low, "category": rules.null([perf_vs_low])},
            f"performance_vs_{high}": {**perf_vs_action, "category": rules.null([perf_vs_action])},
            "own_robustness_vs_action0.01": {**adj[0], "category": rules.directional(adj[0])},
            "action_robustness_vs_action0.01": {**adj[1], "category": rules.directional(adj[1])},
            f"{high}_robustness_to_it_vs_action0.01": {**adj[2], "category": rules.directional(adj[2])},
        }
        # (this kind's category, the action arm's) of the two tests the picture rests on
        pairs = [(k[c]["category"], out[high][c]["category"])
                 for c in ("performance_vs_action0.01", "own_robustness_vs_action0.01")]
        weak = rules.TOO_WEAK in [c for pair in pairs for c in pair]
        k["same_picture_as_action_noise"] = ("too weak" if weak else
                                             "same" if all(a == b for a, b in pairs) else "different")
    return out


# -- part 2: the targeted schedule --------------------------------------------------------------
def targeted_verdicts(rows) -> dict:
    """RULES.md part 2, from the rows of iv_target/runs.csv: each target against the best
    (null claim) and the worst (directional) fixed level, per metric, Holm over the targets."""
    by = _by_arm(rows)
    fixed = [a for a in by if by[a][0]["schedule"] == "fixed"]
    targets = [a for a in by if a not in fixed]
    out = {"rules": "docs/variations/RULES.md (Part 2)", "arms": {a: len(v) for a, v in by.items()}, "metrics": {}}
    for metric in METRICS:
        med = {a: _median(by[a], metric) for a in fixed}
        best, worst = max(fixed, key=med.get), min(fixed, key=med.get)
        vs_best = rules.adjust([rules.compare(_col(by[best], metric), _col(by[t], metric),
                                              rules.margin(_col(by[best], metric))) for t in targets])
        vs_worst = rules.adjust([rules.compare(_col(by[worst], metric), _col(by[t], metric),
                                               rules.margin(_col(by[worst], metric))) for t in targets])
        out["metrics"][metric] = {
            "fixed_medians": med, "best_fixed": best, "worst_fixed": worst,
            "targets": {t: {"median": _median(by[t], metric),
                            "vs_best": {**b, "category": rules.null([b])},
                            "vs_worst": {**w, "category": rules.directional(w)}}
                        for t, b, w in zip(targets, vs_best, vs_worst)}}
    out["amplitude_last20"] = {t: {"median": _median(by[t], "amplitude_last20"),
                                   "runs": _col(by[t], "amplitude_last20")} for t in targets}
    out["snr_last20"] = {t: _median(by[t], "snr_last20") for t in targets}
    return out


# -- STUDY.md -------------------------------------------------------------------------------------
def _cmp(c: dict) -> str:
    if c.get("delta") is None:
        return f"{c['category']} (n {c['n'][0]}/{c['n'][1]})"
    return (f"{c['category']}: Δ {c['delta']:+.0f} [{c['low']:+.0f}, {c['high']:+.0f}], "
            f"p {c['p']:.3g} (Holm {c['p_holm']:.3g}), m {c['margin']:.0f}")


def report(matched: dict, rows, verdict: dict, part2=None, part3=None, robot: str = "Hopper") -> str:
    """docs/variations/STUDY.md: the matched amplitudes, part 1's verdicts and cross-kind
    matrix, and the sections of parts 2 and 3 when `part2` / `part3` = (their rows, their
    verdicts) are given."""
    m = matched
    lines = ["# The variations study (issue 20): body and surface variations at equal IV", "",
             ("Rules: [RULES.md](RULES.md), fixed before the data. Regenerate: `python scripts/variations_study.py` "
              if robot == "Hopper" else "Rules: [RULES.md](../RULES.md), fixed before the data. Regenerate: "
              f"`MJVAR_STUDY_TASK={robot.lower()} python scripts/variations_study.py` ")
             + ("(stages scan, match, train, train2, train3, evaluate, collect" if robot == "Hopper"
                else "(stages reference, scan, match, train, train3, evaluate, collect")
             + "; this file is written by the `report` stage, which `collect` ends with, from the committed CSVs "
             "alone).", "",
             _scope(part2, part3, robot), "",
             "## Equal IV (`mjvar.ivscan` around the reference controller, population 40, σ 0.02, 5 repeats)", "",
             "Action noise: IV " + ", ".join(f"{v:.3f} at σ {k}" for k, v in m["action_iv"].items())
             + f"; chance IV {m['chance_iv']:.3f}.", "",
             "| kind | amplitude of equal IV to σ 0.3 | to σ 0.6 | largest mean IV on its grid |", "|---|---|---|---|"]
    for kind, v in m["kinds"].items():
        f = lambda a: "unreachable" if a is None else f"{a:.3f}"   # noqa: E731
        lines.append(f"| {kind} | {f(v['0.3'])} | {f(v['0.6'])} | {v['max_iv']:.3f} |")
    lines += ["", "Figures: `scan/<kind>.png`.", ""]
    lines += _report_equal_iv(rows, verdict, "action0.3", "## Verdicts (5 seeds an arm; reference arm: action σ 0.01)")
    if part2:
        lines += _report_targeted(*part2)
    if part3:
        lines += [""] + _report_equal_iv(*part3, "action0.6", "## Part 3: equal IV to action σ 0.6 (RULES.md, part 3; "
                                         "files `equal_iv_0.6/`; reference arm: action σ 0.01)")
    return "\n".join(lines) + "\n"


def _scope(part2, part3, robot="Hopper") -> str:
    if robot != "Hopper":     # RULES.md part 4: parts 1 and 3 on another robot
        return (f"**Scope:** {robot}, R-EA, 5 seeds, 5 M steps (RULES.md part 4): the amplitudes of equal IV to "
                "action σ 0.3" + (" and 0.6." if part3 else "; the σ 0.6 level not yet run."))
    if not (part2 or part3):
        return ("**Scope of this part:** Hopper only, R-EA, the amplitudes of equal IV to action σ 0.3 only, "
                "5 seeds, 5 M steps. Not yet run: HalfCheetah, the σ 0.6 level, and the `iv_target` "
                "comparison (issue 20, item 4).")
    parts = ["part 1, the amplitudes of equal IV to action σ 0.3"]
    if part2:
        parts.append("part 2, `iv_target` on action noise against the fixed levels 0.01, 0.3 and 0.6")
    if part3:
        parts.append("part 3, the amplitudes of equal IV to σ 0.6")
    missing = (["HalfCheetah"] + ([] if part2 else ["the `iv_target` comparison"])
               + ([] if part3 else ["the σ 0.6 level"]))
    return (f"**Scope:** Hopper only, R-EA, 5 seeds, 5 M steps: {'; '.join(parts)}. "
            f"Not yet run: {', '.join(missing)} (issue 20, item 4).")


def _report_equal_iv(rows, verdict, high, title) -> list:
    """The verdict table and the every-arm-under-every-test matrix of part 1 or 3."""
    h = high[len("action"):]
    lines = [title, "",
             f"| arm | tolerated (post-evaluation vs σ .01) | robustness to its own kind vs σ .01 | "
             f"robustness to action noise vs σ .01 | σ {h.lstrip('0')} arm's robustness to this kind vs σ .01 | "
             "same picture |",
             "|---|---|---|---|---|---|"]
    a = verdict[high]
    lines.append(f"| action σ {h} | {_cmp(a['performance_vs_action0.01'])} | {_cmp(a['own_robustness_vs_action0.01'])} "
                 "| (same) | | |")
    for kind, k in verdict["kinds"].items():
        lines.append(f"| {k['arm']} | {_cmp(k['performance_vs_action0.01'])} | "
                     f"{_cmp(k['own_robustness_vs_action0.01'])} | {_cmp(k['action_robustness_vs_action0.01'])} | "
                     f"{_cmp(k[high + '_robustness_to_it_vs_action0.01'])} | {k['same_picture_as_action_noise']} |")
    lines += ["", "## Every arm under every test (medians over seeds; robustness: mean of 100 episodes)"
              if high == "action0.3" else "Every arm under every test (medians over seeds):", "",
              "| arm | n | post-evaluation | " + " | ".join(f"robustness: {t}" for t in TESTS) + " |",
              "|---|---|---|" + "---|" * len(TESTS)]
    for arm, runs in _by_arm(rows).items():
        lines.append(f"| {arm} | {len(runs)} | {_median(runs, 'posteval_mean'):.0f} | "
                     + " | ".join(f"{_median(runs, 'robust_' + t):.0f}" for t in TESTS) + " |")
    return lines


def _report_targeted(rows, v) -> list:
    lines = ["", "## Part 2: the targeted schedule (`noise.schedule=iv_target` on action noise)", "",
             "Rules: RULES.md, part 2. Files: `iv_target/runs.csv` (every run), `iv_target/curves.csv` (the "
             "amplitude and SNR of every 5th generation), `iv_target/verdicts.json`, `iv_target/amplitude.png`.", "",
             "| arm | n | amplitude (median of the last 20 % of generations) | SNR there | post-evaluation | "
             + " | ".join(f"robustness: {t}" for t in TESTS) + " |",
             "|---|---|---|---|---|" + "---|" * len(TESTS)]
    for arm, rs in _by_arm(rows).items():
        snr = f"{_median(rs, 'snr_last20'):.3f}" if rs[0]["snr_last20"] != "" else "(IV off)"
        lines.append(f"| {arm} | {len(rs)} | {_median(rs, 'amplitude_last20'):.3f} | {snr} | "
                     f"{_median(rs, 'posteval_mean'):.0f} | "
                     + " | ".join(f"{_median(rs, 'robust_' + t):.0f}" for t in TESTS) + " |")
    lines += ["", "| metric | best fixed level (median) | worst fixed level | target | targeted arm's median | "
              "vs the best fixed level (null claim) | vs the worst (directional) |", "|---|---|---|---|---|---|---|"]
    for metric, m in v["metrics"].items():
        for t, c in m["targets"].items():
            lines.append(f"| {METRICS[metric]} | {m['best_fixed']} ({m['fixed_medians'][m['best_fixed']]:.0f}) | "
                         f"{m['worst_fixed']} ({m['fixed_medians'][m['worst_fixed']]:.0f}) | {t} | {c['median']:.0f} | "
                         f"{_cmp(c['vs_best'])} | {_cmp(c['vs_worst'])} |")
    return lines


def amplitude_figure(curves, path, levels=(0.01, 0.3, 0.6)):
    """The amplitude each targeted run ran at against its steps, the fixed levels dotted."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for k, arm in enumerate(sorted({c["arm"] for c in curves})):
        seeds = sorted({c["seed"] for c in curves if c["arm"] == arm})
        for s in seeds:
            pts = [c for c in curves if c["arm"] == arm and c["seed"] == s]
            ax.plot([float(c["steps"]) / 1e6 for c in pts], [float(c["noise_amplitude"]) for c in pts],
                    color=f"C{k}", lw=0.9, alpha=0.8,
                    label=f"iv_target, SNR target {arm[len('target'):]}" if s == seeds[0] else None)
    for lvl in levels:
        ax.axhline(lvl, color="k", lw=0.6, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel("steps (M)")
    ax.set_ylabel("action noise σ (dotted: the fixed arms)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)
