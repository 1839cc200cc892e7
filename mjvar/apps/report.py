"""`python -m mjvar.report`: the paper's figures, tables and tests from one or more sweeps.

Usage (mjvar.apps.cli's convention: `--help`, `--cfg job`, `-m`)::

    python -m mjvar.report sweep=<multirun dir>                    # report in <sweep>/report
    python -m mjvar.report sweep=[dirA,dirB] out=report_dir evaluate=true spread=ci95
    python -m mjvar.report -m sweep=dirA,dirB                      # one report per sweep

Keys (:class:`ReportConfig`): `sweep` (one or more directories, searched recursively for runs: dirs holding
run.json), `out` (default `<first sweep>/report`), `evaluate` (false: runs without
evaluation.json are left out of the performance figures with a warning; true: run
`mjvar.evaluate` on them first, with `seed` and `workers`), `spread` (`std`: sample
standard deviation across replications, default; `ci95`: half-width of the t-based 95%
confidence interval of the mean), `smooth` (moving-average window, in generations, of
the IV curves; 1 = raw).

**Conditions.** Runs are grouped by (task, reward, condition). The condition is the set of
Hydra overrides of the run other than `task`, `reward`, `es.seed` and bookkeeping
(`log.*`, `parallel.*`, `hydra.*`, `resume`), read back from the run's configuration so
that `noise.action=0.3` and `noise.action=0.30` are one condition; keys equal in every run
are listed once as common settings, and the rest label the condition
(e.g. `noise.action=0.3`). The replications of a condition are its seeds.

**Outputs** (PNG and PDF for each figure; rows = tasks, columns = R-EA | R-RL):

* `iv_bars`: IV per task and condition, mean over generations and replications, error
  bars = spread across replications (one value per replication: its mean IV), R-EA and
  R-RL side by side, tasks on the x axis, conditions as grouped bars.
* `iv_curves`: IV across generations (x = environment steps), mean and spread band over
  replications, interpolated onto the steps common to all replications.
* `performance_box`: post-evaluated performance (mean of the 10 standard post-evaluation
  episodes per run), one box per condition (whiskers 1.5 IQR, as the paper), points = runs.
* `robustness_box`: the robustness test (mean of its 10 sets of 10 episodes per run).
* `robustness_curves`: performance vs tested action-noise sigma, mean and spread band over
  replications.
* `iv_summary.csv` (task, reward, condition: replications, IV mean/std/CI, SNR),
  `performance.csv` (one row per run: post-evaluation, robustness overall and per level),
  `performance_summary.csv` (per condition), `kruskal_wallis.csv` (per task, reward and
  measure `posteval` | `robustness`: H, df = conditions - 1, p, with the tie correction),
  `pairwise.csv` (two-sided Mann-Whitney U between each pair of conditions, p and
  Bonferroni-corrected p, only where there are more than two conditions), and
  `report.md`, which embeds the PNGs and the tables. The tests are scipy.stats' (see
  mjvar.analysis.stats for their options: chi-square p for Kruskal-Wallis, exact Mann-Whitney p
  for small samples without ties).

Where the parts live: mjvar.analysis.sweep (finding and grouping runs), mjvar.analysis.stats (the tests),
mjvar.analysis.report_figures (the figures); this module writes the tables, report.md, and is the
entry point.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import pathlib
import sys
import time
from typing import List, Optional, Sequence, Tuple

import numpy as np

from mjvar.settings import UsageError, check_value, check_values, key
from mjvar.apps.cli import about_of, check_writable_dir, hydra_app
from mjvar.evaluation.protocol import ROBUSTNESS_ACTION_NOISE, EvalSettings, EvaluationError, find_runs
from mjvar.iv import CHANCE_IV
from mjvar.analysis.report_figures import fig_box, fig_iv_bars, fig_iv_curves, fig_robustness_curves
from mjvar.analysis.stats import bonferroni, kruskal_wallis, mann_whitney, spread_of
from mjvar.analysis.data import write_csv
from mjvar.analysis.sweep import MEASURES, REWARD_LABEL, Sweep, assign_conditions, load_runs, warn

TABLES = ("iv_summary.csv", "performance.csv", "performance_summary.csv", "kruskal_wallis.csv",
          "pairwise.csv")
SPREADS = ("std", "ci95")


# -- tables ------------------------------------------------------------------------------------------
def iv_table(sw: Sweep, spread: str) -> List[dict]:
    rows = []
    for task, reward, cond in itertools.product(sw.tasks, sw.rewards, sw.conditions):
        runs = sw.group(task, reward, cond)
        ivs = [r.iv_mean for r in runs if r.iv_mean is not None]
        if not runs:
            continue
        mean = float(np.mean(ivs)) if ivs else math.nan
        rows.append({"task": task, "reward": reward, "condition": sw.label(cond), "replications": len(ivs),
                     "iv_mean": mean, "iv_spread": spread_of(ivs, spread) if ivs else math.nan,
                     "iv_std": spread_of(ivs, "std") if ivs else math.nan,
                     "iv_ci95": spread_of(ivs, "ci95") if ivs else math.nan,
                     "snr_mean": (CHANCE_IV - mean) / CHANCE_IV if ivs else math.nan,
                     "generations_mean": float(np.mean([len(r.iv) for r in runs if r.iv is not None]))
                     if ivs else math.nan})
    return rows


def performance_table(sw: Sweep) -> List[dict]:
    rows = []
    for task, reward, cond in itertools.product(sw.tasks, sw.rewards, sw.conditions):
        for r in sw.group(task, reward, cond):
            if r.evaluation is None:
                continue
            ev, rb = r.evaluation, r.evaluation["robustness"]
            row = {"task": task, "reward": reward, "condition": sw.label(cond), "seed": r.seed,
                   "posteval_mean": float(ev["post_evaluation"]["mean"]),
                   "posteval_std": float(ev["post_evaluation"]["std"]),
                   "robustness_mean": float(rb["overall_mean"]),
                   "training_best_posteval": ev.get("controller", {}).get("posteval", math.nan),
                   "generations": len(r.iv) if r.iv is not None else "",
                   "steps": int(r.steps[-1]) if r.steps is not None else ""}
            for level, m in zip(rb["action_noise_levels"], rb["mean"]):
                row[f"robustness_{level:.2f}"] = float(m)
            row["run"] = str(r.path)
            rows.append(row)
    return rows


def performance_summary(sw: Sweep, spread: str) -> List[dict]:
    rows = []
    for task, reward, cond in itertools.product(sw.tasks, sw.rewards, sw.conditions):
        if not sw.group(task, reward, cond):
            continue
        row = {"task": task, "reward": reward, "condition": sw.label(cond)}
        for m in MEASURES:
            v = sw.values(task, reward, cond, m)
            row[f"{m}_n"] = len(v)
            row[f"{m}_median"] = float(np.median(v)) if v else math.nan
            row[f"{m}_mean"] = float(np.mean(v)) if v else math.nan
            row[f"{m}_spread"] = spread_of(v, spread) if v else math.nan
        rows.append(row)
    return rows


def statistical_tests(sw: Sweep) -> Tuple[List[dict], List[dict]]:
    kw, pairs = [], []
    for task, reward, measure in itertools.product(sw.tasks, sw.rewards, MEASURES):
        conds = [c for c in sw.conditions if sw.values(task, reward, c, measure)]
        if len(conds) < 2:
            continue
        groups = [sw.values(task, reward, c, measure) for c in conds]
        h, df, p = kruskal_wallis(groups)
        kw.append({"task": task, "reward": reward, "measure": measure, "conditions": len(conds),
                   "n": sum(len(g) for g in groups), "group_sizes": " ".join(str(len(g)) for g in groups),
                   "H": h, "df": df, "p": p})
        if len(conds) > 2:
            m = len(conds) * (len(conds) - 1) // 2
            for (ca, a), (cb, b) in itertools.combinations(zip(conds, groups), 2):
                u, pu = mann_whitney(a, b)
                pairs.append({"task": task, "reward": reward, "measure": measure,
                              "condition_a": sw.label(ca), "condition_b": sw.label(cb),
                              "n_a": len(a), "n_b": len(b), "U": u, "p": pu,
                              "p_bonferroni": bonferroni(pu, m),
                              "comparisons": m})
    return kw, pairs


PAIR_COLUMNS = ["task", "reward", "measure", "condition_a", "condition_b", "n_a", "n_b", "U", "p",
                "p_bonferroni", "comparisons"]
KW_COLUMNS = ["task", "reward", "measure", "conditions", "n", "group_sizes", "H", "df", "p"]


# -- report.md ---------------------------------------------------------------------------------------
def _md_table(rows: List[dict], columns: List[str], digits: int = 3) -> str:
    if not rows:
        return "_(none)_\n"

    def fmt(v):
        if isinstance(v, (float, np.floating)):
            if not math.isfinite(v):
                return "–"
            return f"{v:.1f}" if abs(v) >= 100 else f"{v:.{digits}g}"
        return str(v)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_markdown(path: pathlib.Path, sw: Sweep, sweeps, spread, tables: dict, warnings: List[str],
                   settings_seen: List[str]):
    iv_rows, summ, kw, pairs = tables["iv"], tables["summary"], tables["kw"], tables["pairs"]
    L = ["# mjvar sweep report", "",
         f"Sweeps: {', '.join(f'`{s}`' for s in sweeps)}  ",
         f"Runs: {len(sw.runs)}; tasks: {', '.join(sw.tasks)}; reward sets: "
         f"{', '.join(REWARD_LABEL.get(r, r) for r in sw.rewards)}; conditions: {len(sw.conditions)}  ",
         "Spread across replications: " + ("sample standard deviation" if spread == "std"
                                           else "95% confidence interval of the mean (t)") + ".", ""]
    L += ["## Conditions", "", "Condition = Hydra overrides other than task, reward and seed.", ""]
    for c in sw.conditions:
        n = [len(sw.group(t, r, c)) for t in sw.tasks for r in sw.rewards]
        L.append(f"- `{sw.label(c)}`: {sum(n)} runs")
    if sw.common:
        L += ["", "Common to every run: " + ", ".join(f"`{k}={v}`" for k, v in sw.common)]
    if settings_seen:
        L += ["", "Post-evaluation settings found: " + "; ".join(settings_seen) +
              ". Robustness test: posture noise 0.1 rad, 10 sets of 10 episodes at action-noise σ "
              + ", ".join(f"{x:g}" for x in ROBUSTNESS_ACTION_NOISE) + "."]
    if warnings:
        L += ["", "### Warnings", ""] + [f"- {w}" for w in warnings]
    L += ["", "## Impact of Variations", "", "![IV bars](iv_bars.png)", "", "![IV curves](iv_curves.png)", "",
          _md_table(iv_rows, ["task", "reward", "condition", "replications", "iv_mean", "iv_spread", "snr_mean"]),
          "## Performance (standard post-evaluation)", "", "![performance](performance_box.png)", "",
          "## Robustness test", "", "![robustness box](robustness_box.png)", "",
          "![robustness curves](robustness_curves.png)", "",
          "Per condition, over replications (each run's mean of its post-evaluation episodes, and of its "
          "100 robustness episodes):", "",
          _md_table(summ, ["task", "reward", "condition", "posteval_n", "posteval_median", "posteval_mean",
                           "posteval_spread", "robustness_median", "robustness_mean", "robustness_spread"]),
          "## Statistical tests", "",
          "Kruskal-Wallis H test between the conditions of each task and reward set (df = conditions − 1), "
          "on the runs' post-evaluation means (`posteval`) and robustness-test means (`robustness`).", "",
          _md_table(kw, KW_COLUMNS),
          "Pairwise two-sided Mann-Whitney U tests, Bonferroni-corrected over the pairs of a test "
          "(only where there are more than two conditions):", "",
          _md_table(pairs, PAIR_COLUMNS)]
    L += ["Tables: " + ", ".join(f"[`{t}`]({t})" for t in TABLES) + "; figures also as PDF.", ""]
    path.write_text("\n".join(L))


# -- entry point ----------------------------------------------------------------------------------------
@dataclasses.dataclass
class ReportConfig:
    """The command line (`python -m mjvar.report --help`)."""
    sweep: List[str] = key([], "multirun directories, searched for runs (dirs with run.json): sweep=DIR, "
                               "sweep=[a,b], sweep=a,b (-m: one report each)")
    out: Optional[str] = key(None, "output directory (null: <first sweep>/report)")
    evaluate: bool = key(False, "run mjvar.evaluate (with seed, workers) on runs without evaluation.json")
    spread: str = key("std", "spread across replications", choices=SPREADS)
    smooth: int = key(1, "moving-average window of the IV curves, in generations (1 = raw)", ge=1)
    seed: int = key(0, "evaluate=true: the evaluation's episode seeds", ge=0)
    workers: int = key(0, "evaluate=true: physics threads (0 = all cores)", ge=0)

    def __post_init__(self):
        check_values(self, EvaluationError)

    def settings(self) -> EvalSettings:
        """The evaluation's settings for evaluate=true."""
        return EvalSettings(seed=self.seed, workers=self.workers)


def check_sweeps(sweeps: Sequence) -> List[pathlib.Path]:
    """The sweep directories, each holding runs, or EvaluationError naming the first that does not."""
    if not sweeps:
        raise EvaluationError("no sweep given: sweep=<multirun dir>")
    for s in sweeps:
        find_runs(s)
    return [pathlib.Path(s) for s in sweeps]


def make_report(sweeps: Sequence, out=None, evaluate: bool = False, spread: str = "std", smooth: int = 1,
                settings: EvalSettings = EvalSettings()) -> dict:
    """Write every figure and table of the sweeps into `out`; return what was written."""
    check_value(ReportConfig, "spread", spread, EvaluationError)
    check_value(ReportConfig, "smooth", smooth, EvaluationError)
    sweeps = check_sweeps(sweeps)  # a missing or empty sweep is an error before anything is written
    out = pathlib.Path(out) if out else sweeps[0] / "report"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise EvaluationError(f"cannot create the output directory {out} ({e.strerror})") from None
    warnings: List[str] = []
    runs = load_runs(sweeps, evaluate, settings, warnings)
    if not runs:
        raise EvaluationError(f"no readable runs in {', '.join(map(str, sweeps))}")
    common = assign_conditions(runs)
    sw = Sweep(runs, common)
    for (task, reward, cond), g in sw.groups.items():
        seeds = [r.seed for r in g]
        if len(set(seeds)) < len(seeds):
            warn(f"{task}/{reward} {sw.label(cond)}: seeds {seeds} repeat (the same run twice?)", warnings)

    iv_rows = iv_table(sw, spread)
    perf_rows = performance_table(sw)
    summ_rows = performance_summary(sw, spread)
    kw_rows, pair_rows = statistical_tests(sw)
    write_csv(out / "iv_summary.csv", iv_rows)
    write_csv(out / "performance.csv", perf_rows)
    write_csv(out / "performance_summary.csv", summ_rows)
    write_csv(out / "kruskal_wallis.csv", kw_rows, KW_COLUMNS)
    write_csv(out / "pairwise.csv", pair_rows, PAIR_COLUMNS)

    files: List[pathlib.Path] = []
    fig_iv_bars(sw, spread, out, files)
    fig_iv_curves(sw, spread, smooth, out, files)
    fig_box(sw, "posteval", kw_rows, out, files)
    fig_box(sw, "robustness", kw_rows, out, files)
    fig_robustness_curves(sw, spread, out, files)

    settings_seen = sorted({f"{r.evaluation['post_evaluation']['episodes']} episodes, posture "
                            f"{r.evaluation['post_evaluation']['init_noise']:g} rad, action σ "
                            f"{r.evaluation['post_evaluation']['action_noise']:g}, seed "
                            f"{r.evaluation.get('seed', '?')}" for r in runs if r.evaluation is not None})
    write_markdown(out / "report.md", sw, sweeps, spread,
                   {"iv": iv_rows, "summary": summ_rows, "kw": kw_rows, "pairs": pair_rows},
                   warnings, settings_seen)
    return {"out": out, "runs": len(runs), "conditions": [sw.label(c) for c in sw.conditions],
            "figures": files, "tables": [out / t for t in TABLES], "warnings": warnings,
            "kruskal_wallis": kw_rows}


ABOUT = about_of("mjvar.report", __doc__)


def check_options(cfg: ReportConfig) -> None:
    """What the command line asks for, before anything is read or written."""
    check_sweeps(cfg.sweep)   # the keys' own rules were checked when cfg was made
    if cfg.out is not None:
        try:
            check_writable_dir(cfg.out, f"out={cfg.out}")
        except UsageError as e:
            raise EvaluationError(str(e)) from None


def report(cfg: ReportConfig) -> int:
    t0 = time.perf_counter()
    res = make_report(cfg.sweep, out=cfg.out, evaluate=cfg.evaluate, spread=cfg.spread, smooth=cfg.smooth,
                      settings=cfg.settings())
    print(f"report of {res['runs']} runs, {len(res['conditions'])} conditions "
          f"({'; '.join(res['conditions'])}) in {res['out']}: {len(res['figures'])} figure files, "
          f"{len(res['tables'])} tables, report.md; {len(res['warnings'])} warnings; "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    return hydra_app("mjvar.report", ReportConfig, report, argv, about=ABOUT, check=check_options)
