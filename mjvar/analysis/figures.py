"""The figures of REPRODUCTION.md, drawn from the committed results alone, at DPI dots per
inch. A box is drawn only for an arm of at least BOX_MIN runs; smaller arms are their runs
as points with the median marked. Every panel names its runs per arm."""
from __future__ import annotations

import pathlib

import numpy as np

from .descriptive import EXP3, EXP3_LABEL, ROBOTS, _vals, read_curves, read_runs, read_with_more_seeds
from .rules import chance_iv, chance_snr

DPI = 150
BOX_MIN = 5


def _boxes(ax, data, labels):
    """Every run as a dot; a box (quartiles, whiskers 1.5 IQR) for arms of BOX_MIN runs or
    more, a median bar for smaller ones; n under each label."""
    big = [k for k, d in enumerate(data) if len(d) >= BOX_MIN]
    if big:
        ax.boxplot([data[k] for k in big], positions=[k + 1.0 for k in big], widths=0.6, showfliers=False,
                   medianprops={"color": "C1", "lw": 1.5})
    for k, d in enumerate(data):
        if d and len(d) < BOX_MIN:
            ax.plot([k + 0.7, k + 1.3], [np.median(d)] * 2, color="C1", lw=1.5)
        ax.plot(np.full(len(d), k + 1.0), d, "k.", ms=5, alpha=0.7)
    ax.set_xticks(range(1, len(data) + 1), [f"{lab}\n(n={len(d)})" for lab, d in zip(labels, data)])
    ax.set_xlim(0.4, len(data) + 0.6)


def _save(fig, axes, ylabel, path):
    import matplotlib.pyplot as plt
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(ylabel)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def figures(c: dict, out: pathlib.Path, docs: pathlib.Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if "iv_order" in c:
        iv = read_runs(docs, "iv_order_short")
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        for i, t in enumerate(ROBOTS):
            v = _vals(iv, "iv_mean", task=t)
            high = t in ("walker2d", "humanoid")
            ax.plot([i] * len(v), v, "o", color="C3" if high else "C0", ms=6, alpha=0.8,
                    label=None if t not in ("hopper", "walker2d") else
                    ("Walker2d, Humanoid (the paper: higher IV)" if high else "Hopper, HalfCheetah, Ant"))
            if v:
                ax.plot([i - 0.25, i + 0.25], [np.median(v)] * 2, "k-", lw=1.5, label="median" if i == 0 else None)
            pop = 500 if t == "humanoid" else 40     # IV of a ranking by chance at the robot's population
            ax.plot([i - 0.4, i + 0.4], [chance_iv(pop)] * 2, "k:", lw=1.2,
                    label="chance ((s+1)/3s: 0.342, Humanoid 0.334)" if i == 0 else None)
        n = sorted({len(_vals(iv, "iv_mean", task=t)) for t in ROBOTS})
        ax.set_xticks(range(5), [f"{t}\n(n={len(_vals(iv, 'iv_mean', task=t))})" for t in ROBOTS])
        ax.set_ylabel("IV, mean over generations")
        ax.set_title(f"Claim 1's metric: IV per robot (R-EA, posture 0.1, action 0.01; 1 M steps, "
                     f"{'/'.join(map(str, n))} seeds)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
        fig.tight_layout()
        fig.savefig(out / "iv_order.png", dpi=DPI)
        plt.close(fig)
    if "action_noise_hopper" in c:
        ex3 = [r for r in read_with_more_seeds(docs, "action_noise_small") if r["task"] == "hopper"]
        counts = [len([r for r in ex3 if r["reward"] == rw and r["noise"] == cn]) for rw in ("ea", "rl") for cn in EXP3]
        per = f"{min(counts)}" if min(counts) == max(counts) else f"{min(counts)}-{max(counts)}"
        fig, axes = plt.subplots(2, 4, figsize=(19, 7.4))
        for i, reward in enumerate(("ea", "rl")):
            rr = [r for r in ex3 if r["reward"] == reward]
            for j, (key, title) in enumerate((("posteval_mean", "post-evaluation (posture .03, action .01)"),
                                              ("robustness_mean", "robustness test (posture .1, action .01-.55)"),
                                              ("novar_return", "without variations"), ("snr_mean", "SNR % over generations"))):
                ax = axes[i, j]
                data = [[(100 * x if key == "snr_mean" else x) for x in _vals(rr, key, noise=cn)] for cn in EXP3]
                _boxes(ax, data, [EXP3_LABEL[cn] for cn in EXP3])
                ax.tick_params(axis="x", labelsize=7.5)
                if key == "snr_mean":     # claim 9: SNR of a ranking by chance at population 40
                    ax.axhline(100 * chance_snr(40), color="k", ls=":", lw=1, label="chance (-2.6 %)")
                    ax.legend(fontsize=7, loc="upper right")
                ax.set_title(f"R-{reward.upper()}: {title}", fontsize=9)
                ax.grid(alpha=0.3)
        fig.suptitle(f"Experiment 3 on Hopper (5 M steps per run, {per} seeds per condition; SNR: IV-on runs)",
                     fontsize=10)
        fig.tight_layout()
        fig.savefig(out / "action_noise_hopper.png", dpi=DPI)
        plt.close(fig)
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=False)
        levels = np.round(0.01 + 0.06 * np.arange(10), 2)
        for ax, reward in zip(axes, ("ea", "rl")):
            rr = [r for r in ex3 if r["reward"] == reward]
            for k, cn in enumerate(EXP3):
                ys = np.array([[r[f"robust_{i}"] for i in range(10)] for r in rr if r["noise"] == cn])
                if not len(ys):
                    continue
                q1, med, q3 = np.percentile(ys, [25, 50, 75], axis=0)
                ax.plot(levels, med, marker=".", color=f"C{k}", label=f"{EXP3_LABEL[cn]} (n={len(ys)})")
                ax.fill_between(levels, q1, q3, color=f"C{k}", alpha=0.12, lw=0)
            ax.set_xlabel("action noise in the robustness test (posture 0.1)")
            ax.set_ylabel("return: median over runs (band: quartiles)")
            ax.set_title(f"Hopper, R-{reward.upper()}", fontsize=9)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "robustness_hopper.png", dpi=DPI)
        plt.close(fig)
    if "posture_other" in c:
        post = read_runs(docs, "posture_small")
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
            ex2 = read_with_more_seeds(docs, v["sweep"])
            ks = list(v["posteval"]["per_episodes"])
            _boxes(ax, [_vals(ex2, "posteval_mean", task=v["task"], episodes=float(k)) for k in ks], [str(k) for k in ks])
            ax.set_xlabel("episodes per evaluation")
            ax.set_title(f"{v['task']}, R-EA: {v['steps_per_episode_M']:.0f} M steps x episodes", fontsize=9)
        _save(fig, axes, "post-evaluation (10 episodes)", out / "episodes.png")




def budget_figure(docs: pathlib.Path, out: pathlib.Path, small="action_noise_small", paper="action_noise_50m") -> bool:
    """Learning curves (best post-evaluation in training against steps) of Hopper's fixed
    .01 and .3 runs at 5 M steps and at the paper's 50 M, side by side per reward set; runs
    still training are drawn as far as they got; a dotted line marks the small budget on the
    50 M panels. False when the 50 M folder is absent."""
    import csv
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rep = docs / "reproduction"
    if not (rep / paper / "curves.csv").exists():
        return False
    from .descriptive import more_seeds
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.4), squeeze=False, sharey="row")
    for j, folder in enumerate((small, paper)):
        folders = (folder,) + more_seeds(docs, folder)      # the 5 M panels: seeds 0-4 and the added seeds
        cond, curves = {}, {}
        for name in folders:
            with open(rep / name / "runs.csv") as f:
                cond.update({(name, r["run"]): r for r in csv.DictReader(f)})
            for r in read_curves(docs, name):
                curves.setdefault((name, r["run"]), []).append((r["steps"] / 1e6, r["best_posteval"]))
        if j == 0:
            cond0 = cond
        for i, reward in enumerate(("ea", "rl")):
            ax = axes[i, j]
            for k, noise in enumerate(("a001", "a03")):
                runs = [n for n, c in cond.items() if c["reward"] == reward and c["noise"] == noise and n in curves]
                for n in runs:
                    x, y = np.array(curves[n]).T
                    ax.plot(x, y, color=f"C{k}", lw=1, alpha=0.8,
                            label=f"{EXP3_LABEL[noise]} ({len(runs)} runs)" if n == runs[0] else None)
            steps = {float(c["max_steps"]) for c in cond.values()}
            seeds = sorted({int(float(c["seed"])) for c in cond.values() if c["reward"] == reward})
            ax.set_title(f"Hopper, R-{reward.upper()}: {max(steps) / 1e6:g} M steps per run, seeds "
                         f"{seeds[0]}-{seeds[-1]} ({', '.join(folders)})", fontsize=9)
            if j == 1:
                ax.axvline(max(float(c["max_steps"]) for c in cond0.values()) / 1e6, color="k", lw=0.8, ls=":")
            ax.set_xlabel("environment steps (M)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        axes[0, 0].set_ylabel("best post-evaluation in training")
        axes[1, 0].set_ylabel("best post-evaluation in training")
    fig.tight_layout()
    fig.savefig(out / "budget_hopper.png", dpi=DPI)
    plt.close(fig)
    return True
