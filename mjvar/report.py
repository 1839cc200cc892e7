"""`python -m mjvar.report`: the paper's figures, tables and tests from one or more sweeps.

Usage::

    python -m mjvar.report sweep=<multirun dir>                    # report in <sweep>/report
    python -m mjvar.report sweep=[dirA,dirB] out=report_dir evaluate=true spread=ci95

Keys: `sweep` (one or more directories, searched recursively for runs: dirs holding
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
  `report.md`, which embeds the PNGs and the tables.
"""
from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import pathlib
import sys
import time
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from mjvar.iv import CHANCE_IV
from mjvar.evaluate import (ROBUSTNESS_ACTION_NOISE, EvalSettings, EvaluationError, check_run,
                            evaluate_run, find_runs, parse_cli)

TASK_ORDER = ("hopper", "halfcheetah", "ant", "walker2d", "humanoid")   # the paper's figures
REWARD_ORDER = ("ea", "rl")
REWARD_LABEL = {"ea": "R-EA", "rl": "R-RL"}
AXIS_KEYS = ("task", "reward", "es.seed")
BOOKKEEPING_PREFIXES = ("log.", "parallel.", "hydra.", "resume")
FIGURES = ("iv_bars", "iv_curves", "performance_box", "robustness_box", "robustness_curves")
TABLES = ("iv_summary.csv", "performance.csv", "performance_summary.csv", "kruskal_wallis.csv",
          "pairwise.csv")
MEASURES = {"posteval": "post-evaluation", "robustness": "robustness test"}
SPREADS = ("std", "ci95")
CLI_KEYS = {"sweep": "list", "out": "str", "evaluate": "bool", "spread": "str", "smooth": "int",
            "seed": "int", "workers": "int"}


def warn(msg: str, warnings: List[str]):
    warnings.append(msg)
    print(f"mjvar.report: warning: {msg}", file=sys.stderr, flush=True)


# -- statistics ---------------------------------------------------------------------------------
def average_ranks(x) -> np.ndarray:
    """Ranks 1..N of x, tied values sharing the mean of their ranks."""
    x = np.asarray(x, dtype=np.float64)
    _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    upper = np.cumsum(counts)
    return (upper - (counts - 1) / 2.0)[inverse]


def kruskal_wallis(groups: Sequence[Sequence[float]]) -> Tuple[float, int, float]:
    """Kruskal-Wallis H test with the tie correction: (H, degrees of freedom, p).

    H = [12 / (N (N+1)) * sum_i R_i^2 / n_i - 3 (N+1)] / C with R_i the rank sum of group i
    and C = 1 - sum_t (t^3 - t) / (N^3 - N) over tie groups; p = P(chi2_{k-1} >= H).
    H and p are NaN when every value is equal (no ranking to test).
    """
    from scipy.stats import chi2
    groups = [np.asarray(g, dtype=np.float64) for g in groups if len(g)]
    k = len(groups)
    if k < 2:
        raise ValueError(f"the Kruskal-Wallis test needs at least two non-empty groups, got {k}")
    data = np.concatenate(groups)
    n_total = data.size
    ranks = average_ranks(data)
    bounds = np.cumsum([0] + [g.size for g in groups])
    h = sum(ranks[a:b].sum() ** 2 / (b - a) for a, b in zip(bounds[:-1], bounds[1:]))
    h = 12.0 / (n_total * (n_total + 1)) * h - 3.0 * (n_total + 1)
    _, counts = np.unique(data, return_counts=True)
    correction = 1.0 - float(((counts ** 3) - counts).sum()) / (n_total ** 3 - n_total)
    if correction <= 0:
        return math.nan, k - 1, math.nan
    h /= correction
    return float(h), k - 1, float(chi2.sf(h, k - 1))


def mann_whitney(a, b) -> Tuple[float, float]:
    from scipy.stats import mannwhitneyu
    if np.ptp(np.concatenate([a, b])) == 0:
        return math.nan, math.nan
    r = mannwhitneyu(a, b, alternative="two-sided")
    return float(r.statistic), float(r.pvalue)


def spread_of(values, kind: str) -> float:
    """Spread of replication values: sample std, or the 95% CI half-width of their mean."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size < 2:
        return 0.0
    s = float(v.std(ddof=1))
    if kind == "std":
        return s
    from scipy.stats import t
    return float(t.ppf(0.975, v.size - 1) * s / math.sqrt(v.size))


def _spread_rows(arr: np.ndarray, kind: str) -> np.ndarray:
    """Column-wise spread of [replications, points]."""
    return np.array([spread_of(arr[:, j], kind) for j in range(arr.shape[1])])


# -- runs and conditions ------------------------------------------------------------------------
@dataclasses.dataclass
class Run:
    path: pathlib.Path
    config: dict
    overrides: List[str]
    steps: Optional[np.ndarray] = None     # [generations] environment steps
    iv: Optional[np.ndarray] = None        # [generations]
    evaluation: Optional[dict] = None
    condition: Tuple[Tuple[str, str], ...] = ()

    @property
    def task(self) -> str:
        return self.config["task"]

    @property
    def reward(self) -> str:
        return self.config["reward"]

    @property
    def seed(self) -> int:
        return int(self.config.get("seed", 0))

    @property
    def iv_mean(self) -> Optional[float]:
        if self.iv is None or not np.isfinite(self.iv).any():
            return None
        return float(np.nanmean(self.iv))


def _override_pairs(overrides) -> Dict[str, str]:
    out = {}
    for o in overrides:
        o = str(o)
        if "=" not in o or o.startswith("~"):
            continue
        key, value = o.split("=", 1)
        out[key.lstrip("+")] = value
    return out


def _is_condition_key(key: str) -> bool:
    return key not in AXIS_KEYS and not any(key == p or key.startswith(p) for p in BOOKKEEPING_PREFIXES)


def _config_value(config: dict, key: str):
    """The value the run's TrainConfig holds for a Hydra key (noise.action -> noise/action,
    es.max_steps -> max_steps, task.hidden -> hidden, iv.enabled -> iv_enabled)."""
    parts = key.split(".")
    node = config
    for p in parts:
        if isinstance(node, dict) and p in node:
            node = node[p]
        else:
            break
    else:
        return True, node
    if len(parts) == 2:
        group, leaf = parts
        for k in (leaf, f"{group}_{leaf}"):
            if k in config and not isinstance(config[k], dict):
                return True, config[k]
    return False, None


def _fmt_value(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def assign_conditions(runs: List[Run]) -> List[Tuple[str, str]]:
    """Set each run's condition; return the settings common to all runs."""
    keys = sorted({k for r in runs for k in _override_pairs(r.overrides) if _is_condition_key(k)})
    values: Dict[str, List[str]] = {}
    for k in keys:
        col = []
        for r in runs:
            found, v = _config_value(r.config, k)
            if found:
                col.append(_fmt_value(v))
            else:
                col.append(_override_pairs(r.overrides).get(k, "(default)"))
        values[k] = col
    common = [(k, values[k][0]) for k in keys if len(set(values[k])) == 1]
    varying = [k for k in keys if len(set(values[k])) > 1]
    for i, r in enumerate(runs):
        r.condition = tuple((k, values[k][i]) for k in varying)
    return common


def condition_label(cond: Tuple[Tuple[str, str], ...]) -> str:
    return " ".join(f"{k}={v}" for k, v in cond) if cond else "all runs"


def _sort_value(v: str):
    try:
        return (0, float(v), "")
    except ValueError:
        return (1, 0.0, v)


def _condition_sort_key(cond):
    return tuple(_sort_value(v) for _, v in cond)


def _read_progress(run: Run, warnings: List[str]):
    path = run.path / "progress.jsonl"
    if not path.is_file():
        warn(f"{run.path} has no progress.jsonl: left out of the IV figures", warnings)
        return
    rows = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            warn(f"{path} line {n} is not JSON (a run still writing?): ignored", warnings)
    if not rows:
        warn(f"{path} is empty: left out of the IV figures", warnings)
        return
    run.steps = np.array([float(r["steps"]) for r in rows])
    run.iv = np.array([float("nan") if r.get("iv") is None else float(r["iv"]) for r in rows])
    if not np.isfinite(run.iv).any():
        warn(f"{run.path} measured no IV (trained with iv.enabled=false): left out of the IV figures",
             warnings)


def _read_overrides(path: pathlib.Path, config: dict) -> List[str]:
    if "overrides" in config:
        return list(config["overrides"])
    hydra_file = path / ".hydra" / "overrides.yaml"
    if hydra_file.is_file():
        from omegaconf import OmegaConf
        return [str(o) for o in OmegaConf.load(hydra_file)]
    return []


def load_runs(sweeps: Sequence, evaluate: bool, settings: EvalSettings, warnings: List[str]) -> List[Run]:
    paths: List[pathlib.Path] = []
    for s in sweeps:
        paths.extend(find_runs(s))
    seen, runs, backends = set(), [], {}
    for path in paths:
        if path.resolve() in seen:
            continue
        seen.add(path.resolve())
        try:
            config = json.loads((path / "run.json").read_text())
            if not isinstance(config, dict) or "task" not in config or "reward" not in config:
                raise ValueError("it lacks task/reward")
        except (OSError, ValueError) as e:
            warn(f"{path}/run.json is unreadable ({e}): run left out", warnings)
            continue
        run = Run(path=path, config=config, overrides=_read_overrides(path, config))
        _read_progress(run, warnings)
        eval_path = path / "evaluation.json"
        if not eval_path.is_file() and evaluate:
            try:
                result = evaluate_run(path, settings, controller=check_run(path), backends=backends)
                print(f"mjvar.report: evaluated {path} (post-evaluation {result['post_evaluation']['mean']:.1f}, "
                      f"robustness {result['robustness']['overall_mean']:.1f}, {result['wall_s']:.1f} s)",
                      flush=True)
            except EvaluationError as e:
                warn(f"cannot evaluate {path}: {e}; left out of the performance figures", warnings)
        if eval_path.is_file():
            try:
                run.evaluation = json.loads(eval_path.read_text())
                _check_evaluation(run.evaluation)
            except (ValueError, KeyError, TypeError) as e:
                run.evaluation = None
                warn(f"{eval_path} is unreadable ({e}): left out of the performance figures", warnings)
        elif not evaluate:
            warn(f"{path} has no evaluation.json: left out of the performance figures "
                 f"(run python -m mjvar.evaluate run={path}, or pass evaluate=true)", warnings)
        runs.append(run)
    for b in backends.values():
        b.close()
    return runs


def _check_evaluation(ev: dict):
    float(ev["post_evaluation"]["mean"])
    rb = ev["robustness"]
    if len(rb["mean"]) != len(rb["action_noise_levels"]):
        raise ValueError("robustness means and levels differ in length")
    float(rb["overall_mean"])


# -- the collection -------------------------------------------------------------------------------
class Sweep:
    """Runs grouped by (task, reward, condition), with the axes in the paper's order."""

    def __init__(self, runs: List[Run], common: List[Tuple[str, str]]):
        self.runs = runs
        self.common = common
        self.tasks = sorted({r.task for r in runs}, key=lambda t: (TASK_ORDER.index(t) if t in TASK_ORDER
                                                                   else len(TASK_ORDER), t))
        self.rewards = sorted({r.reward for r in runs}, key=lambda t: (REWARD_ORDER.index(t)
                                                                       if t in REWARD_ORDER else 9, t))
        self.conditions = sorted({r.condition for r in runs}, key=_condition_sort_key)
        self.groups: Dict[tuple, List[Run]] = {}
        for r in runs:
            self.groups.setdefault((r.task, r.reward, r.condition), []).append(r)
        for g in self.groups.values():
            g.sort(key=lambda r: r.seed)

    def group(self, task, reward, cond) -> List[Run]:
        return self.groups.get((task, reward, cond), [])

    def label(self, cond) -> str:
        return condition_label(cond)

    def color(self, cond):
        import matplotlib
        cmap = matplotlib.colormaps["tab10"]
        return cmap(self.conditions.index(cond) % 10)

    def measure(self, run: Run, measure: str) -> Optional[float]:
        ev = run.evaluation
        if ev is None:
            return None
        return float(ev["post_evaluation"]["mean"] if measure == "posteval" else ev["robustness"]["overall_mean"])

    def values(self, task, reward, cond, measure) -> List[float]:
        vals = [self.measure(r, measure) for r in self.group(task, reward, cond)]
        return [v for v in vals if v is not None]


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
                              "p_bonferroni": min(1.0, pu * m) if math.isfinite(pu) else math.nan,
                              "comparisons": m})
    return kw, pairs


PAIR_COLUMNS = ["task", "reward", "measure", "condition_a", "condition_b", "n_a", "n_b", "U", "p",
                "p_bonferroni", "comparisons"]
KW_COLUMNS = ["task", "reward", "measure", "conditions", "n", "group_sizes", "H", "df", "p"]


def write_csv(path: pathlib.Path, rows: List[dict], columns: Optional[List[str]] = None):
    columns = columns or (list(dict.fromkeys(k for r in rows for k in r)) if rows else [])
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _csv_value(r.get(k, "")) for k in columns})


def _csv_value(v):
    return repr(float(v)) if isinstance(v, (float, np.floating)) else v


# -- figures -------------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _grid(sw: Sweep, title: str):
    """Rows = tasks, columns = reward sets."""
    plt = _plt()
    nr, nc = len(sw.tasks), len(sw.rewards)
    fig, axes = plt.subplots(nr, nc, figsize=(5.2 * nc + 0.6, 3.3 * nr + 1.2), squeeze=False,
                             layout="constrained")
    _suptitle(fig, title)
    return fig, axes


def _suptitle(fig, title: str):
    import textwrap
    fig.suptitle(textwrap.fill(title, width=int(fig.get_figwidth() * 13)), fontsize=10)


def _spread_name(spread: str) -> str:
    return "±1 std" if spread == "std" else "95% CI"


def _no_data(ax, text):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="gray", fontsize=9,
            wrap=True)


def _save(fig, out: pathlib.Path, name: str, files: List[pathlib.Path]):
    for ext in ("png", "pdf"):
        path = out / f"{name}.{ext}"
        fig.savefig(path, dpi=90 if ext == "png" else None)
        files.append(path)
    _plt().close(fig)


def _legend(fig, sw: Sweep, chance: bool = False):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    handles = [Patch(color=sw.color(c), label=sw.label(c)) for c in sw.conditions]
    if chance:
        handles.append(Line2D([], [], color="gray", ls=":", label="chance level of IV (1/3)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 4), fontsize=8,
               title="condition", title_fontsize=8, frameon=False)


def fig_iv_bars(sw: Sweep, spread: str, out, files):
    plt = _plt()
    nc = len(sw.rewards)
    fig, axes = plt.subplots(1, nc, figsize=(max(4.5, 1.4 * len(sw.tasks) + 2.5) * nc, 4.6), squeeze=False,
                             layout="constrained")
    nrep = sorted({len(g) for g in sw.groups.values()})
    _suptitle(fig, f"Impact of Variations per task: mean over generations and replications "
                   f"(error bars {_spread_name(spread)} across replications; {_reps(nrep)} replications)")
    width = 0.8 / max(1, len(sw.conditions))
    x = np.arange(len(sw.tasks))
    for ax, reward in zip(axes[0], sw.rewards):
        any_data = False
        for j, cond in enumerate(sw.conditions):
            means, errs = [], []
            for task in sw.tasks:
                ivs = [r.iv_mean for r in sw.group(task, reward, cond) if r.iv_mean is not None]
                means.append(np.mean(ivs) if ivs else np.nan)
                errs.append(spread_of(ivs, spread) if ivs else 0.0)
            any_data |= bool(np.isfinite(means).any())
            ax.bar(x - 0.4 + width * (j + 0.5), means, width, yerr=errs, capsize=3, color=sw.color(cond),
                   label=sw.label(cond), edgecolor="black", linewidth=0.4)
        ax.axhline(1 / 3, color="gray", ls=":", lw=1)
        ax.set_xticks(x, [t.capitalize() for t in sw.tasks])
        ax.set_xlabel("task")
        ax.set_ylabel("IV (rank displacement; 0 = none)")
        ax.set_ylim(0, max(0.4, ax.get_ylim()[1]))
        ax.set_title(REWARD_LABEL.get(reward, reward))
        if not any_data:
            _no_data(ax, "no IV measured (iv.enabled=false?)")
    _legend(fig, sw, chance=True)
    _save(fig, out, "iv_bars", files)


def _reps(nrep) -> str:
    return str(nrep[0]) if len(nrep) == 1 else f"{nrep[0]}–{nrep[-1]}"


def _moving_average(y: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or y.size < window:
        return y
    kernel = np.ones(window) / window
    pad = np.concatenate([np.full(window // 2, y[0]), y, np.full(window - 1 - window // 2, y[-1])])
    return np.convolve(pad, kernel, mode="valid")


def _common_curve(runs: List[Run], smooth: int, points: int = 200):
    """Replications' IV interpolated onto the environment steps they all reached."""
    series = []
    for r in runs:
        if r.iv is None:
            continue
        ok = np.isfinite(r.iv)
        if ok.sum() >= 1:
            series.append((r.steps[ok], _moving_average(r.iv[ok], smooth)))
    if not series:
        return None
    lo = max(s[0][0] for s in series)
    hi = min(s[0][-1] for s in series)
    if hi <= lo:
        grid = np.array([lo])
    else:
        grid = np.linspace(lo, hi, points)
    return grid, np.stack([np.interp(grid, s, v) for s, v in series])


def fig_iv_curves(sw: Sweep, spread: str, smooth: int, out, files):
    fig, axes = _grid(sw, f"Impact of Variations across generations (mean over replications, band "
                          f"{_spread_name(spread)}{'' if smooth <= 1 else f'; moving average of {smooth} generations'})")
    for (i, task), (j, reward) in itertools.product(enumerate(sw.tasks), enumerate(sw.rewards)):
        ax, drawn = axes[i][j], False
        for cond in sw.conditions:
            curve = _common_curve(sw.group(task, reward, cond), smooth)
            if curve is None:
                continue
            grid, ys = curve
            mean, err = ys.mean(axis=0), _spread_rows(ys, spread)
            ax.plot(grid, mean, color=sw.color(cond), lw=1.4, marker="o" if grid.size == 1 else None)
            ax.fill_between(grid, mean - err, mean + err, color=sw.color(cond), alpha=0.2, lw=0)
            drawn = True
        ax.axhline(1 / 3, color="gray", ls=":", lw=1)
        ax.set_title(f"{task.capitalize()} — {REWARD_LABEL.get(reward, reward)}", fontsize=10)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("IV")
        ax.set_ylim(bottom=0)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        if not drawn:
            _no_data(ax, "no IV measured")
    _legend(fig, sw, chance=True)
    _save(fig, out, "iv_curves", files)


def _kw_text(kw_rows, task, reward, measure) -> str:
    for r in kw_rows:
        if (r["task"], r["reward"], r["measure"]) == (task, reward, measure):
            if not math.isfinite(r["H"]):
                return "Kruskal-Wallis: all values equal"
            return f"Kruskal-Wallis H({r['df']}) = {r['H']:.2f}, p = {r['p']:.3g}"
    return ""


def fig_box(sw: Sweep, measure: str, kw_rows, out, files):
    name = "performance_box" if measure == "posteval" else "robustness_box"
    what = ("Post-evaluated performance (mean of 10 episodes per run)" if measure == "posteval" else
            "Robustness test (mean of 10 sets × 10 episodes, action-noise σ 0.01–0.55, posture noise 0.1 rad)")
    fig, axes = _grid(sw, f"{what}; box = interquartile range, line = median, whiskers 1.5 IQR, dots = runs")
    rng = np.random.default_rng(0)
    for (i, task), (j, reward) in itertools.product(enumerate(sw.tasks), enumerate(sw.rewards)):
        ax = axes[i][j]
        data = [(c, sw.values(task, reward, c, measure)) for c in sw.conditions]
        data = [(c, v) for c, v in data if v]
        ax.set_title(f"{task.capitalize()} — {REWARD_LABEL.get(reward, reward)}", fontsize=10)
        ax.set_ylabel("fitness (episode return)")
        if not data:
            _no_data(ax, "no evaluation.json\n(run python -m mjvar.evaluate)")
            ax.set_xticks([])
            continue
        bp = ax.boxplot([v for _, v in data], whis=1.5, patch_artist=True, widths=0.55,
                        medianprops={"color": "black"}, showfliers=False)
        for patch, (c, _) in zip(bp["boxes"], data):
            patch.set_facecolor(sw.color(c))
            patch.set_alpha(0.55)
        for k, (c, v) in enumerate(data, 1):
            ax.scatter(k + rng.uniform(-0.12, 0.12, len(v)), v, s=12, color=sw.color(c), edgecolor="black",
                       linewidth=0.4, zorder=3)
        labels = [sw.label(c) for c, _ in data]
        ax.set_xticks(range(1, len(data) + 1), labels, rotation=15 if max(map(len, labels)) > 12 else 0,
                      fontsize=8)
        text = _kw_text(kw_rows, task, reward, measure)
        if text:
            ax.set_title(f"{task.capitalize()} — {REWARD_LABEL.get(reward, reward)}\n{text}", fontsize=9.5)
    _legend(fig, sw)
    _save(fig, out, name, files)


def fig_robustness_curves(sw: Sweep, spread: str, out, files):
    fig, axes = _grid(sw, f"Robustness: performance vs tested action noise (posture noise 0.1 rad; "
                          f"mean over replications of each set's 10-episode mean, band {_spread_name(spread)})")
    for (i, task), (j, reward) in itertools.product(enumerate(sw.tasks), enumerate(sw.rewards)):
        ax, drawn = axes[i][j], False
        for cond in sw.conditions:
            runs = [r for r in sw.group(task, reward, cond) if r.evaluation is not None]
            if not runs:
                continue
            levels = np.asarray(runs[0].evaluation["robustness"]["action_noise_levels"])
            ys = np.array([r.evaluation["robustness"]["mean"] for r in runs])
            mean, err = ys.mean(axis=0), _spread_rows(ys, spread)
            ax.plot(levels, mean, color=sw.color(cond), marker="o", ms=3, lw=1.4)
            ax.fill_between(levels, mean - err, mean + err, color=sw.color(cond), alpha=0.2, lw=0)
            drawn = True
        ax.set_title(f"{task.capitalize()} — {REWARD_LABEL.get(reward, reward)}", fontsize=10)
        ax.set_xlabel("tested action-noise σ")
        ax.set_ylabel("fitness (episode return)")
        ax.set_xticks(ROBUSTNESS_ACTION_NOISE[::2])
        if not drawn:
            _no_data(ax, "no evaluation.json\n(run python -m mjvar.evaluate)")
    _legend(fig, sw)
    _save(fig, out, "robustness_curves", files)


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
def make_report(sweeps: Sequence, out=None, evaluate: bool = False, spread: str = "std", smooth: int = 1,
                settings: EvalSettings = EvalSettings()) -> dict:
    """Write every figure and table of the sweeps into `out`; return what was written."""
    if spread not in SPREADS:
        raise EvaluationError(f"spread={spread!r} is unknown; allowed: {', '.join(SPREADS)}")
    if isinstance(smooth, bool) or not isinstance(smooth, int) or smooth < 1:
        raise EvaluationError(f"smooth={smooth!r} is not allowed: it must be an integer >= 1")
    sweeps = [pathlib.Path(s) for s in sweeps]
    if not sweeps:
        raise EvaluationError("no sweep given: sweep=<multirun dir>")
    for s in sweeps:
        find_runs(s)  # a missing or empty sweep is an error before anything is written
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


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help", "help") for a in argv):
        print(__doc__)
        return 0
    from mjvar.cli import run_guarded
    t0, out = time.perf_counter(), {}

    def report():
        try:
            args = parse_cli(argv, CLI_KEYS, "mjvar.report")
            settings = EvalSettings(seed=args.get("seed", 0), workers=args.get("workers", 0))
            out["res"] = make_report(args.get("sweep", []), out=args.get("out"), evaluate=args.get("evaluate", False),
                                     spread=args.get("spread", "std"), smooth=args.get("smooth", 1), settings=settings)
        except EvaluationError as e:
            print(f"mjvar.report: error: {e}", file=sys.stderr)
            return 2
        return 0
    status = run_guarded("mjvar.report", report)
    if status:
        return status
    res = out["res"]
    print(f"report of {res['runs']} runs, {len(res['conditions'])} conditions "
          f"({'; '.join(res['conditions'])}) in {res['out']}: {len(res['figures'])} figure files, "
          f"{len(res['tables'])} tables, report.md; {len(res['warnings'])} warnings; "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    import os
    # nothing here renders: without a display, letting dm_control probe GLFW only prints a warning
    os.environ.setdefault("MUJOCO_GL", "disable")
    sys.exit(main())
