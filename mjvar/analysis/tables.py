"""REPRODUCTION.md's verdict tables, rendered from `claims.derive`'s output, and the block
filler that writes every generated table between `<!-- claims:NAME -->` markers."""
from __future__ import annotations

import json
import pathlib
import re

from . import rules as R

IV_COLUMNS = ("iv_mean",)


def _num(x, column=""):
    if x is None:
        return "-"
    if column in IV_COLUMNS:
        return f"{x:.3f}"
    a = abs(x)
    return f"{x:.0f}" if a >= 100 else f"{x:.1f}" if a >= 10 else f"{x:.2f}" if a >= 0.1 else f"{x:.3f}"


def _p(p):
    return "-" if p is None else f"{p:.2g}" if p >= 0.001 else f"{p:.1e}"


def effect(c: dict, column: str) -> str:
    """"Delta [low, high] (pct %)" of one comparison."""
    if c.get("delta") is None:
        return "-"
    s = f"{_num(c['delta'], column)} [{_num(c['low'], column)}, {_num(c['high'], column)}]"
    if c.get("percent") is not None and column not in IV_COLUMNS:
        s += f" ({c['percent']:+.0f} %)"
    return s


def _behaviour(part) -> str:
    """Per arm: walks/stands still/falls in place/dives, and the median post-evaluation."""
    b = part.get("behaviour")
    if not b:
        return ""
    from .behaviour import short
    post = part.get("posteval_median", {})
    return "; ".join(f"{name} {short(v)}" + (f" ({_num(post[name])})" if post.get(name) is not None else "")
                     for name, v in b.items() if v)


def _label(c, p):
    """The part's name, with its sentence where the claim has several."""
    return R.part_label(p["part"], p["statement"], len(c["verdict"]) > 1)


def _budget(p):
    return p["budget"] or "-"


def _ns(p, c) -> str:
    return " / ".join(str(x) for x in c["n"])


def glance(out: dict) -> str:
    """One line per claim: its sentences' verdicts per budget, a mixed verdict with its
    parts, and the parts not run."""
    rows = ["| # | claim | verdict (by step budget) |", "|---|---|---|"]
    for c in out["claims"]:
        texts = []
        for s, v in c["verdict"].items():
            lead = f"sentence {int(s) + 1}: " if len(c["verdict"]) > 1 else ""
            bits = []
            for budget, x in v.items():
                if budget == "not run":
                    bits.append("not run: " + "; ".join(x["parts"]))
                elif x["verdict"] == R.MIXED:
                    bits.append(f"**mixed** at {budget} (" + "; ".join(f"{k}: {cat}" for k, cat in x["parts"].items()) + ")")
                else:
                    bits.append(f"**{x['verdict']}** at {budget}")
            texts.append(lead + "; ".join(bits))
        rows.append(f"| {c['number']} | {c['title']} | {'<br>'.join(texts)} |")
    return "\n".join(rows)


def verdict_table(out: dict) -> str:
    """Per claim: the paper's sentences, the metric, and one row per comparison of each part:
    n per arm, the Hodges-Lehmann shift with its 95 % interval, p (Holm), the category,
    the behaviour counts (walks/stands still/falls in place/dives) and the cause."""
    blocks = []
    for c in out["claims"]:
        lines = [f"#### Claim {c['number']}: {c['title']}", ""]
        for s in c["paper"]:
            lines.append(f"> {s}")
            lines.append(">")
        lines[-1] = ""
        lines.append(f"Metric: {c['metric']} (`{c['column']}`).")
        lines.append("")
        if c["number"] == 2:
            lines += ["| part | budget | source | class claimed | runs in it / runs | share [95 % Clopper-Pearson] | category | "
                      "walks/stands/falls/dives | median post-evaluation | cause |", "|---|---|---|---|---|---|---|---|---|---|"]
            for p in c["parts"]:
                if p["category"] == R.NOT_RUN:
                    lines.append(f"| {p['part']} | - | | | | | not run | | | |")
                    continue
                pr = p["proportion"]
                src = "learning sweep" if p["source"].startswith("docs/learning") else "runs.csv"
                lines.append(f"| {p['part']} | {_budget(p)} | {src} | {p['class']} | {pr['k']}/{pr['n']} | "
                             f"{pr['share']:.2f} [{pr['low']:.2f}, {pr['high']:.2f}] | {p['category']} | "
                             f"{_behaviour(p).split(' ', 1)[1].split(' (')[0]} | {_num(p['posteval_median']['R-RL'])} | "
                             f"{p.get('cause', '')} |")
            sources = sorted({p["source"] for p in c["parts"] if "source" in p})
            lines += [""] + [f"- source: {s}" for s in sources] + _notes(c)[1:]
        else:
            lines += ["| part | budget | comparison (B vs A) | n (A / B) | Δ = HL(B - A) [95 %] (% of A) | p (Holm) | "
                      "comparison | part's verdict | behaviour: walks/stands/falls/dives (median post-evaluation) | cause |",
                      "|---|---|---|---|---|---|---|---|---|---|"]
            for p in c["parts"]:
                if p["category"] == R.NOT_RUN:
                    lines.append(f"| {p['part']} | - | {p.get('note', '')} | | | | | not run | | |")
                    continue
                comps = p["comparisons"] or [None]
                for k, cm in enumerate(comps):
                    first = k == 0
                    if cm is None:
                        row = f"| {_label(c, p)} | {_budget(p)} | {p.get('note', '')} | | | | |"
                    else:
                        cat = cm.get("category", "-" if p["kind"] == "null" else "")
                        label = cm["label"]
                        if p["kind"] == "directional" and p.get("claim") == 7:
                            label += " (Δ = fixed .3 - incremental)"
                        row = (f"| {_label(c, p) if first else ''} | {_budget(p) if first else ''} | {label} | {_ns(p, cm)} | "
                               f"{effect(cm, p['column'])} | {_p(cm['p_holm'])} | {cat} |")
                    row += (f" {p['category'] if first else ''} | {_behaviour(p) if first else ''} | "
                            f"{p.get('cause', '') if first else ''} |")
                    lines.append(row)
            lines += _notes(c)
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def _notes(c) -> list:
    out = []
    for p in c["parts"]:
        tag = f"{_label(c, p)}, {p['budget']}"
        if p.get("kind") == "null" and c["number"] == 7:
            out.append(f"- {tag}: null claim, equivalence within ±{_num(p['comparisons'][0]['margin'])} ("
                       f"10 % of fixed .3's median): {p['category']}. Against fixed .01 instead (margin "
                       f"±{_num(p['against_fixed_01']['comparisons'][0]['margin'])}): "
                       f"{p['against_fixed_01']['category']} ("
                       + "; ".join(f"{x['label']} {effect(x, '')}, p (Holm) {_p(x['p_holm'])}"
                                   for x in p['against_fixed_01']['comparisons']) + "). "
                       + (f"Kruskal-Wallis across the six conditions: H({p['kruskal_wallis']['df']}) = "
                          f"{p['kruskal_wallis']['H']:.2f}, p = {_p(p['kruskal_wallis']['p'])}." if p.get("kruskal_wallis") else ""))
        if p.get("kind") == "null":
            sig = [x for x in p["comparisons"] if x.get("p_holm") is not None and x["p_holm"] < R.ALPHA]
            if sig:
                out.append(f"- {tag}: the significant differences: " + "; ".join(
                    f"{x['label']}: B {'above' if x['delta'] > 0 else 'below'} A" for x in sig)
                    + (" (a loss, not a gain: RULES.md's null rule counts a difference in either direction)"
                       if all(x["delta"] < 0 for x in sig) else "") + ".")
        if p.get("snr"):
            snrs = p["snr"] if c["number"] == 1 else {p["part"]: p["snr"]}
            bits = [f"{k} {100 * v['median']:.1f} % ({v['above_chance']}/{v['n']} runs above chance "
                    f"{100 * v['chance']:.1f} %, Wilcoxon p {_p(v['wilcoxon_p_vs_chance'])}"
                    + (f"; paper {100 * v['paper']:.0f} %" if v.get("paper") else "") + ")"
                    for k, v in snrs.items() if v]
            out.append(f"- {tag}: SNR, median over runs of the mean over generations: " + ", ".join(bits) + ".")
        if p.get("kruskal_wallis") and c["number"] == 4:
            kw = p["kruskal_wallis"]
            sec = p["secondary"]
            out.append(f"- {tag}: Kruskal-Wallis H({kw['df']}) = {kw['H']:.2f}, p = {_p(kw['p'])}. Secondary (decide "
                       "nothing): robustness test " + "; ".join(f"{x['label']} {effect(x, '')}, p (Holm) {_p(x['p_holm'])}"
                                                                for x in sec["robustness_mean"])
                       + "; best in training within the 1-episode budget " +
                       "; ".join(f"{x['label']} {effect(x, '')}, p (Holm) {_p(x['p_holm'])}"
                                 for x in sec["best_in_training_within_1_episode_budget"]) + ".")
        if p.get("kruskal_wallis") and c["number"] not in (4, 7):
            kw = p["kruskal_wallis"]
            out.append(f"- {tag}: Kruskal-Wallis across the compared arms: H({kw['df']}) = {kw['H']:.2f}, "
                       f"p = {_p(kw['p'])}.")
        if p.get("iv_median"):
            out.append(f"- {tag}: IV medians " + ", ".join(f"{k} {v:.3f}" for k, v in p["iv_median"].items())
                       + (f"; {p['note']}" if p.get("note") else "") + ".")
        if p.get("causes"):
            out.append(f"- {tag}, causes: " + "; ".join(f"{k}: {v}" for k, v in p["causes"].items()
                                                          if not v.startswith("not applicable")) + ".")
    return [""] + out if out else []


def causes_table(out: dict) -> str:
    rows = []
    pd = out["causes"]["posture_distribution"]
    rows.append("**Posture distribution** (Hopper, R-EA, posture 0.1, IV on: uniform U(-0.1, 0.1) against "
                "Gaussian N(0, 0.1²)):")
    rows.append("")
    if not pd:
        rows.append("not measured yet (no Gaussian posture runs committed).")
    else:
        rows += ["| budget | measure | uniform median (n) | Gaussian median (n) | Δ = HL(Gaussian - uniform) [95 %] | p | "
                 "paper |", "|---|---|---|---|---|---|---|"]
        for e in pd:
            for key, label, scale, paper in (("snr", "SNR (%)", 100, "25 %"), ("iv", "IV", 1, ""),
                                             ("posteval", "post-evaluation", 1, "")):
                cm = e[key]
                col = "iv_mean" if key == "iv" else ""
                sc = {k: (None if cm[k] is None else scale * cm[k]) for k in ("delta", "low", "high")}
                rows.append(f"| {e['budget']} | {label} | {_num(scale * cm['median'][0], col)} ({cm['n'][0]}) | "
                            f"{_num(scale * cm['median'][1], col)} ({cm['n'][1]}) | "
                            f"{effect(dict(cm, **sc, percent=None), col)} | {_p(cm['p'])} | {paper} |")
        rows.append("")
        rows += [f"- {e['budget']}: {e['verdict']}." for e in pd]
    rows.append("")
    rows += humanoid_settings_table(out["causes"].get("humanoid_settings"))
    rows.append("")
    rows.append("**Budget** (the same claim and part at 5 M and at the paper's 50 M steps):")
    rows.append("")
    bud = out["causes"]["budget"]
    if not any(b["budget"] == "50 M" for b in bud):
        rows.append("not measured yet (no 50 M run committed).")
    else:
        rows += ["| claim | part | budget | runs per arm | verdict |", "|---|---|---|---|---|"]
        for b in bud:
            rows.append(f"| {b['claim']} | {b['part']} | {b['budget']} | "
                        f"{', '.join(f'{k} {v}' for k, v in b['n'].items())} | {b['category']} |")
    rows.append("")
    rows += sample_size_table(out["causes"].get("sample_size"))
    return "\n".join(rows)


def sample_size_table(ss) -> list:
    """The rows of the sample-size block: each part with seeds beyond 0-4, its comparisons
    on seeds 0-4 and on all its seeds, and the part's verdict both ways."""
    rows = ["**Sample size** (the same claim and part on round 1's seeds 0-4 and on all its seeds, by the same "
            "rules; Δ = HL(B - A) [95 %] (% of A), p after Holm):", ""]
    if not ss:
        return rows + ["not measured yet (no part has runs beyond seeds 0-4)."]
    rows += ["| claim | part | budget | comparison (B vs A) | n (A / B), seeds 0-4 → all | seeds 0-4: Δ, p | "
             "all seeds: Δ, p | verdict, seeds 0-4 | verdict, all seeds |", "|---|---|---|---|---|---|---|---|---|"]
    for e in ss:
        label = e["label"]
        for i, (c5, ca) in enumerate(zip(e["first_seeds"]["comparisons"], e["all_seeds"]["comparisons"])):
            first = i == 0
            rows.append(f"| {e['claim'] if first else ''} | {label if first else ''} | {e['budget'] if first else ''} | "
                        f"{ca['label']} | {' / '.join(map(str, c5['n']))} → {' / '.join(map(str, ca['n']))} | "
                        f"{effect(c5, e['column'])}, {_p(c5['p_holm'])} | {effect(ca, e['column'])}, {_p(ca['p_holm'])} | "
                        f"{e['first_seeds']['category'] if first else ''} | {e['all_seeds']['category'] if first else ''} |")
    changed = [e for e in ss if e["first_seeds"]["category"] != e["all_seeds"]["category"]]
    rows += ["", f"- {len(changed)} of {len(ss)} parts change verdict with the added seeds"
             + (": " + "; ".join(f"claim {e['claim']} {e['label']}, {e['budget']}: {e['first_seeds']['category']} → {e['all_seeds']['category']}"
                                 for e in changed) if changed else "") + "."]
    return rows


def _share(s: dict) -> str:
    return f"{s['k']}/{s['n']} [{100 * s['low']:.0f}, {100 * s['high']:.0f} %]" if s["n"] else "-"


def humanoid_settings_table(hs) -> list:
    """The rows of the Humanoid-settings block: per settings, budget and posture the behaviour
    classes and the post-evaluation, then one line per settings and budget."""
    from .behaviour import short
    from .claims import HUMANOID_PICTURE
    rows = ["**Humanoid settings** (R-EA, experiment 1: posture 0.1 against 0.03, action 0.01; the paper's "
            "settings, 250 hidden units, alive 0.75, stall -0.01, against the authors' code's, 64 hidden units, "
            f"alive 1.0, no stall term). The paper: \"{HUMANOID_PICTURE}\"", ""]
    if not hs:
        return rows + ["not measured yet (no Humanoid R-EA runs at both postures committed)."]
    rows += ["| settings | hidden | budget | posture | n | walks / stands / falls / dives | post-evaluation median |",
             "|---|---|---|---|---|---|---|"]
    for e in hs:
        for arm, a in e["arms"].items():
            rows.append(f"| {e['settings']} | {'/'.join(map(str, e['hidden']))} | {e['budget']} | {arm} | {a['n']} | "
                        f"{short(a['behaviour']) if a['behaviour'] else '-'} | {_num(a['posteval_median'])} |")
    rows.append("")
    for e in hs:
        pc = e["posteval"]
        rows.append(f"- {e['settings']} settings, {e['budget']}: walks at 0.03 {_share(e['shares']['walks at 0.03'])} "
                    f"({e['shares']['walks at 0.03']['category']}); does not walk at 0.1 "
                    f"{_share(e['shares']['does not walk at 0.1'])} ({e['shares']['does not walk at 0.1']['category']}): "
                    f"the paper's picture {e['picture']}. Post-evaluation at 0.03 against 0.1: "
                    f"Δ {effect(pc, '')}, p {_p(pc['p'])} ({e['posteval_category']}).")
    if not any(e["settings"] == "authors'" for e in hs):
        rows.append("- authors' settings: not measured yet (`bash scripts/reproduce.sh round2_humanoid_authors`).")
    return rows


def fill(path: pathlib.Path, t: dict) -> None:
    """Rewrite the blocks between `<!-- claims:NAME -->` and `<!-- /claims:NAME -->`."""
    text = path.read_text()
    for name, body in t.items():
        text = re.sub(rf"(<!-- claims:{name} -->\n).*?(<!-- /claims:{name} -->)",
                      lambda m: m.group(1) + body + "\n" + m.group(2), text, flags=re.S)
    path.write_text(text)


def claims_md(out: dict) -> str:
    return ("# Verdicts behind REPRODUCTION.md\n\nWritten by `python scripts/reproduction.py claims` from the committed "
            "results by `mjvar.analysis` under the rules of docs/reproduction/RULES.md.\n\n"
            + glance(out) + "\n\n" + verdict_table(out) + "\n\n## Causes\n\n" + causes_table(out) + "\n\n```json\n"
            + json.dumps(out, indent=1) + "\n```\n")
