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
    """"Delta [low, high] (pct %)" of one comparison (SNR in percentage points)."""
    if c.get("delta") is None:
        return "-"
    if column == "snr_mean":
        return f"{100 * c['delta']:+.1f} [{100 * c['low']:+.1f}, {100 * c['high']:+.1f}] pp"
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


def _verdict_text(verdict: dict, bold=True, several=None, parts=()) -> str:
    """A claim's verdicts per sentence and budget, a mixed verdict with its parts (a part
    that is mixed by itself with its comparisons' categories, from `parts`)."""
    b = "**" if bold else ""
    several = len(verdict) > 1 if several is None else several
    texts = []
    for s, v in verdict.items():
        lead = f"sentence {int(s) + 1}: " if several else ""
        bits = []
        for budget, x in v.items():
            if budget == "not run":
                bits.append("not run: " + "; ".join(x["parts"]))
            elif x["verdict"] == R.MIXED:
                inner = {k: [c for p in parts if p["part"] == k and str(p["statement"]) == s and p["budget"] and
                             _scale_key(p) == budget for c in p["comparisons"]] for k, cat in x["parts"].items()}
                bits.append(f"{b}mixed{b} at {budget} (" + "; ".join(
                    f"{k}: {cat}" if cat != R.MIXED or len(x["parts"]) > 1 or not inner[k] else
                    "; ".join(f"{c['label']}: {c['category']}" for c in inner[k])
                    for k, cat in x["parts"].items()) + ")")
            else:
                bits.append(f"{b}{x['verdict']}{b} at {budget}")
        texts.append(lead + "; ".join(bits))
    return "<br>".join(texts)


def _scale_key(p: dict) -> str:
    """The budget key of claims.derive's verdicts for a part."""
    return "the paper's budget" if p["scale"] >= 1 else f"{p['scale']:g}x the paper's budget"


def _beside(c: dict) -> str:
    """What the claim shows beside its verdict and decides nothing: claim 1's pooled
    grouping (round 2's reading 4), claim 6's robustness-test set 1 (round 2's metric),
    claim 7's post-evaluation panel, claim 9's progress test (round 2's) and two-sided p."""
    bits = []
    several = len({p["part"] for p in c["parts"]}) > 1 and c["number"] != 1
    for p in c["parts"]:
        tag = (f"{p['part']}, " if several else "") + str(p["budget"])
        if "pooled" in p:
            x = p["pooled"]
            bits.append(f"round 2's pooled grouping, {tag}: Δ {effect(x, 'iv_mean')}, p {_p(x['p'])}, {x['category']}")
        if "robust_0" in p:
            bits.append(f"round 2's metric (robustness set 1, posture 0.1), {tag}: " + "; ".join(
                f"Δ {effect(x, '')}, p {_p(x['p_holm'])}" for x in p["robust_0"]["comparisons"])
                + f", {p['robust_0']['category']}")
        if "posteval_panel" in p:
            x = p["posteval_panel"]["against fixed .3"]
            bits.append(f"the post-evaluation panel, {tag}: {x['category']} (" + "; ".join(
                f"{y['label'].split(' vs ')[0]} {effect(y, '')}, p (Holm) {_p(y['p_holm'])}" for y in x["comparisons"]) + ")")
        if "progress" in p:
            x = p["progress"]
            bits.append(f"round 2's progress test (cannot fail in direction), {tag}: Δ {effect(x, '')}, p {_p(x['p'])}; "
                        f"SNR against chance two-sided p {_p(p['comparisons'][0]['p'])}")
    return "<br>".join(bits)


def glance(out: dict) -> str:
    """One line per claim: its sentences' verdicts per budget (round 3: RULES.md with its
    amendment), a mixed verdict with its parts, the parts not run; round 2's verdict where
    the amendment changes it; what is shown beside and decides nothing."""
    rows = ["| # | claim | verdict (by step budget) | round 2's verdict, where the amendment changes it | "
            "beside (decides nothing) |", "|---|---|---|---|---|"]
    for c in out["claims"]:
        old = c.get("verdict_round2", c["verdict"])
        r2 = "" if old == c["verdict"] else _verdict_text(
            {s: v for s, v in old.items() if v != c["verdict"].get(s)}, bold=False, several=len(old) > 1)
        rows.append(f"| {c['number']} | {c['title']} | {_verdict_text(c['verdict'], parts=c['parts'])} | {r2} | "
                    f"{_beside(c)} |")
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
                        pv = _p_shown(cm)
                        row = (f"| {_label(c, p) if first else ''} | {_budget(p) if first else ''} | {label} | {_ns(p, cm)} | "
                               f"{effect(cm, p['column'])} | {pv} | {cat} |")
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
            out.append(f"- {tag}: \"no gain\" claim, one-sided (RULES.md A5), margin {_num(p['comparisons'][0]['margin'])} ("
                       f"10 % of fixed .3's median): {p['category']} (round 2's two-sided rule: "
                       f"{p['round2']['category']}). Against fixed .01 instead (margin "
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
                    + (" (a loss, not a gain: under A5 it agrees with \"no gain\"; round 2's two-sided rule counted "
                       "it against the claim)" if all(x["delta"] < 0 for x in sig) else "") + ".")
        if p.get("posteval_panel"):
            for ref, x in p["posteval_panel"].items():
                out.append(f"- {tag}: the paper's other panel, the standard post-evaluation {ref} (A6, decides "
                           f"nothing): {x['category']} (margin {_num(x['comparisons'][0]['margin'])}; " + "; ".join(
                               f"{y['label']} {effect(y, '')}, p (Holm) {_p(y['p_holm'])}, {y['category']}"
                               for y in x["comparisons"]) + ").")
        if p.get("pooled"):
            x = p["pooled"]
            out.append(f"- {tag}: round 2's reading 4, chosen after round 1's IV data were seen (beside, decides "
                       f"nothing): {x['label']}, n {_ns(p, x)}, Δ {effect(x, 'iv_mean')}, p {_p(x['p'])}: "
                       f"{x['category']}.")
            out.append(f"- {tag}: every pair of robots (B vs A, Δ [95 %], p unadjusted, decides nothing): "
                       + "; ".join(f"{x['label']} {effect(x, 'iv_mean')}, p {_p(x['p'])}" for x in p["pairwise"]) + ".")
            o = p["snr_order"]
            out.append(f"- {tag}: SNR from highest to lowest: {', '.join(o['highest to lowest'])} (the paper: the "
                       f"Hopper highest, {'yes' if o['hopper highest'] else 'no'}; the Humanoid lowest, "
                       f"{'yes' if o['humanoid lowest'] else 'no'}; beside sentence 2, decides nothing).")
        if p.get("robust_0"):
            out.append(f"- {tag}: round 2's metric, the robustness test's first set (posture 0.1, action 0.01; A4, "
                       f"beside, decides nothing): " + "; ".join(
                           f"{x['label']} {effect(x, '')}, p (Holm) {_p(x['p_holm'])}" for x in p["robust_0"]["comparisons"])
                       + f": {p['robust_0']['category']}.")
        if p.get("progress"):
            x = p["progress"]
            out.append(f"- {tag}: round 2's test (A7: it cannot fail in direction, a best-so-far never decreases; "
                       f"beside, decides nothing): {x['label']}, n {_ns(p, x)}, Δ {effect(x, '')}, p {_p(x['p'])}: "
                       f"{x['category']}. SNR against chance two-sided: p {_p(p['comparisons'][0]['p'])} (the "
                       f"smallest possible with {p['comparisons'][0]['n'][0]} runs is "
                       f"{_p(2 / 2 ** p['comparisons'][0]['n'][0])}).")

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
            + glance(out) + "\n\n## Round 3 amendment\n\n" + amendment_table(out) + "\n\n" + provenance_table(out)
            + "\n\n" + verdict_table(out) + "\n\n## Causes\n\n" + causes_table(out) + "\n\n```json\n"
            + json.dumps(out, indent=1) + "\n```\n")


# ---- the round-3 amendment ------------------------------------------------------------------------

def _p_shown(x: dict) -> str:
    """The p a comparison's category rests on: one-sided for claim 9's test against chance
    (a one-sample comparison without margin, A7), else two-sided after Holm."""
    if x.get("p_greater") is not None and x.get("margin") == 0:
        return f"{_p(x['p_greater'])} (one-sided)"
    return _p(x["p_holm"])


def _comps_text(comps, column) -> str:
    return "; ".join(f"{x['label']} {effect(x, column)}, p {_p_shown(x)}" for x in comps) or "no rule judged it"


def amendment_table(out: dict) -> str:
    """Every verdict the round-3 amendment changes, its round-2 verdict beside, with the
    numbers each rests on (RULES.md, round 3 amendment)."""
    rows = ["| claim | part | budget | rule | round 2: verdict (its numbers) | round 3: verdict (its numbers) |",
            "|---|---|---|---|---|---|"]
    col = {c["number"]: c for c in out["claims"]}
    for e in out["amendment"]["changed"]:
        part = next(p for p in col[e["claim"]]["parts"] if R.part_label(p["part"], p["statement"], len(col[e["claim"]]["verdict"]) > 1) == e["label"]
                    and p["budget"] == e["budget"])
        old_col = {"A2": "iv_mean", "A4": "", "A5": part["column"], "A7": ""}.get(e["rule"], part["column"])
        rows.append(f"| {e['claim']} | {e['label']} | {e['budget']} | {e['rule']} | {e['round2']['category']} "
                    f"({_comps_text(e['round2']['comparisons'], old_col)}) | **{e['round3']['category']}** "
                    f"({_comps_text(e['round3']['comparisons'], part['column'])}) |")
    n_parts = sum(1 for c in out["claims"] for p in c["parts"] if p["category"] != R.NOT_RUN)
    same = [f"claim {c['number']} {R.part_label(p['part'], p['statement'], len(c['verdict']) > 1)}, {p['budget']} "
            f"({p['round2']['rule']}: {p['category']})"
            for c in out["claims"] for p in c["parts"] if "round2" in p and p["round2"]["category"] == p["category"]]
    rows += ["", f"{len(out['amendment']['changed'])} of {n_parts} judged parts change verdict under the amendment. "
             "Judged by an amendment rule with the same verdict as in round 2: " + ("; ".join(same) or "none") + "."]
    return "\n".join(rows)


def provenance_table(out: dict) -> str:
    """When each results folder and each version of the rules was first committed, and every
    verdict that rests on data committed before the rules that judge it (RULES.md A1)."""
    prov = out["amendment"]["provenance"]
    if not prov:
        return "not measured (no docs/reproduction/provenance.json: run `python scripts/reproduction.py claims` in a full git checkout)."
    rules = prov["rules"]
    rows = ["| committed first | what | commit |", "|---|---|---|"]
    items = [(v["time"], f"RULES.md, {k}", v["commit"]) for k, v in rules.items()]
    items += [(v["time"], f"data: {'docs/learning' if k == 'learning' else k}", v["commit"]) for k, v in prov["folders"].items()]
    for when, what, sha in sorted(items, key=lambda x: (x[0] is None, x[0] or "", x[1])):
        rows.append(f"| {when or 'not committed yet'} | {what} | {sha[:7] if sha else '-'} |")
    early = out["amendment"]["on_earlier_data"] or []
    n_parts = sum(1 for c in out["claims"] for p in c["parts"] if p["category"] != R.NOT_RUN)
    rows += ["", f"**{len(early)} of {n_parts} judged parts rest on data committed before the rules that judge them** "
             "(round 2: RULES.md sections 1-5; round 3 amendment: where one of its rules applies):", "",
             "| claim | part | budget | verdict | judged by | folders committed before those rules |", "|---|---|---|---|---|---|"]
    rows += [f"| {e['claim']} | {e['label']} | {e['budget']} | {e['category']} | {e['judged_by']} | {', '.join(e['folders'])} |"
             for e in early]
    return "\n".join(rows)


# ---- prose written from claims.json (RULES.md A8) ---------------------------------------------------

def ten_seeds(out: dict) -> str:
    """What the seeds beyond 0-4 change, one line per part, from the sample-size block."""
    lines = []
    for e in out["causes"].get("sample_size") or []:
        five, every = e["first_seeds"], e["all_seeds"]
        n = len(e["seeds"])
        change = (f"{five['category']} on seeds 0-4 becomes **{every['category']}** on all {n} seeds"
                  if five["category"] != every["category"] else
                  f"**{every['category']}** on seeds 0-4 and on all {n} seeds")
        comps = "; ".join(f"{ca['label']} Δ {effect(ca, e['column'])}, p (Holm) {_p(ca['p_holm'])} (seeds 0-4: "
                          f"{effect(c5, e['column'])}, p {_p(c5['p_holm'])})"
                          for c5, ca in zip(five["comparisons"], every["comparisons"]))
        lines.append(f"- **Claim {e['claim']}, {e['label']}** ({e['budget']}): {change} ({comps}).")
    return "\n".join(lines) or "No part has runs beyond seeds 0-4."


def claim6_prose(out: dict) -> str:
    """Claim 6 per budget: the behaviour counts, the verdict on the paper's metric with its
    numbers, round 2's metric beside, the walk share with Fisher's p, the budget cause."""
    from .behaviour import short
    six = next(c for c in out["claims"] if c["number"] == 6)
    lines = []
    for p in six["parts"]:
        if p["category"] == R.NOT_RUN:
            continue
        (x,) = p["comparisons"]
        beh = "; ".join(f"{k} {short(v)}" for k, v in p["behaviour"].items() if v)
        line = (f"- **{p['budget']}** (seeds {', '.join(map(str, sorted(set(x['seeds'][0]) | set(x['seeds'][1]))))}; "
                f"walks/stands/falls/dives: {beh}): on the standard post-evaluation fixed .3 vs fixed .01 "
                f"Δ {effect(x, '')}, p (Holm) {_p(x['p_holm'])}: **{p['category']}**")
        r0 = p["robust_0"]["comparisons"][0]
        line += f"; on the robustness test's first set Δ {effect(r0, '')}, p {_p(r0['p_holm'])}: {p['robust_0']['category']}"
        w = p.get("walks")
        if w:
            line += (f"; walks at fixed .3 {w['walks']['fixed .3']}/{w['runs']['fixed .3']} against "
                     f"{w['walks']['fixed .01']}/{w['runs']['fixed .01']} at fixed .01, Fisher p {_p(w['fisher_p'])}")
        if p.get("causes"):
            line += f". Causes: budget {p['causes']['budget']}; sample size {p['causes']['sample size']}"
        lines.append(line + ".")
        lines += _walkers(p)
    return "\n".join(lines)


def _walkers(p: dict) -> list:
    """Claim 6's runs that walk at fixed .3, against the fixed-.01 runs: post-evaluation,
    distance, and when each left the fixed-.01 plateau; the fixed-.3 runs that do not walk."""
    from .behaviour import WALKS
    runs = p.get("runs")
    if not runs:
        return []
    low, high = runs["arms"]["fixed .01"], runs["arms"]["fixed .3"]
    walk = [r for r in high if r["class"] == WALKS]
    rest = [r for r in high if r["class"] != WALKS]
    lo = [r["posteval"] for r in low]
    if not walk:
        return [f"  - {p['budget']}: no fixed-.3 run walks."]
    seeds = ", ".join(str(r["seed"]) for r in walk)
    dist = ", ".join(f"{r['distance_m']:.1f}" for r in walk)
    post = ", ".join(f"{r['posteval']:.0f}" for r in walk)
    text = (f"  - {p['budget']}: {'the fixed-.3 runs that walk' if len(walk) > 1 else 'the fixed-.3 run that walks'} "
            f"(seed{'s' if len(walk) > 1 else ''} {seeds}) move{'' if len(walk) > 1 else 's'} {dist} m without variations "
            f"and post-evaluate{'' if len(walk) > 1 else 's'} {post} (fixed .01: {min(lo):.0f}-{max(lo):.0f})")
    passed = [r["passes_first_arm_at"] for r in walk]
    if all(x is not None for x in passed):
        when = ", ".join(f"{x / 1e6:.1f}" for x in passed)
        text += (f"; {'their' if len(walk) > 1 else 'its'} best post-evaluation in training first passes every "
                 f"fixed-.01 run's final best "
                 f"({runs['ceiling']:.0f}) at {when} M steps")
    if rest:
        others = ", ".join(f"{r['posteval']:.0f}" for r in rest)
        below = ", below every fixed-.01 run" if max(r["posteval"] for r in rest) < min(lo) else ""
        text += f"; the other {len(rest)} fixed-.3 runs post-evaluate {others}{below}"
    return [text + "."]


def iv_prose(out: dict) -> str:
    """Claim 1 robot by robot, and its SNR sentence, from claims.json."""
    one = next(c for c in out["claims"] if c["number"] == 1)
    lines = []
    for p in one["parts"]:
        if p["category"] == R.NOT_RUN:
            continue
        comps = "; ".join(f"{x['label']} Δ {effect(x, p['column'])}, p {_p_shown(x)}"
                          + (f", {x['category']}" if x.get("category") else "") for x in p["comparisons"])
        lines.append(f"- {p['part']}, {p['budget']} ({' / '.join(f'{k} {v}' for k, v in p['n'].items() if k in ('walker2d', 'humanoid', 'Hopper, HalfCheetah, Ant') or len(p['n']) == 1)} runs): "
                     f"{comps}: **{p['category']}**"
                     + (f"; posture distribution: {p['causes']['posture distribution']}"
                        if p.get("causes", {}).get("posture distribution", "").startswith(("explains", "does not", "too weak"))
                        else "") + ".")
    return "\n".join(lines)
