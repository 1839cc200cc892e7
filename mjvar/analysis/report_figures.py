"""The report's figures (PNG and PDF; rows = tasks, columns = R-EA | R-RL), drawn from a
Sweep; the tests' results they print come in as rows of the Kruskal-Wallis table."""
from __future__ import annotations

import itertools
import math
import pathlib
from typing import List

import numpy as np

from mjvar.evaluation.protocol import ROBUSTNESS_ACTION_NOISE
from mjvar.analysis.stats import spread_of, spread_rows
from mjvar.analysis.sweep import REWARD_LABEL, Run, Sweep

FIGURES = ("iv_bars", "iv_curves", "performance_box", "robustness_box", "robustness_curves")


# -- common parts -------------------------------------------------------------------------------------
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
            mean, err = ys.mean(axis=0), spread_rows(ys, spread)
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
            mean, err = ys.mean(axis=0), spread_rows(ys, spread)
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
