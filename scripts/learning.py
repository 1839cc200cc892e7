"""Learning results of a training sweep: a compact CSV per run and generation, a summary,
and the learning-curves figure.

    python scripts/learning.py sweep=outputs/multirun/learning out=docs/learning

Reads every run (a directory with run.json and progress.jsonl) under the sweep and writes
to `out`:
- `curves.csv`: task, reward, seed, generation, steps, best post-evaluation so far, the
  generation's post-evaluation and mean episode length (every generation's row, thinned
  to one per 50 k steps), the data the figure is drawn from;
- `summary.csv` / `summary.md`: per run the final best post-evaluation, the steps at which
  it first passed 1000, wall time, and how the run's best controller behaves over one
  noiseless-variation episode (length, distance walked, mean speed): a controller that
  lasts 1000 steps while walking less than 2 m is *standing still*, the R-RL plateau the
  paper describes (the alive bonus alone pays ~1000, Humanoid ~2000);
- `learning_curves.png`: best post-evaluation vs steps, one panel per robot and reward set.

`python scripts/learning.py curves=docs/learning/curves.csv summary=docs/learning/summary.csv
out=docs/learning` redraws the figure and summary table from the committed CSVs alone.
"""
from __future__ import annotations

import csv
import json
import pathlib
import sys

import numpy as np

from mjvar.analysis.data import write_csv
from mjvar.tasks import ROBOTS

THIN_STEPS = 50_000
STILL_METRES = 2.0


def runs(sweep: pathlib.Path):
    for rj in sorted(sweep.rglob("run.json")):
        d = rj.parent
        if (d / "progress.jsonl").exists():
            yield d


def read_run(d: pathlib.Path):
    from mjvar.config import upgrade
    c = upgrade(json.loads((d / "run.json").read_text()))   # conf/config.yaml's layout, old runs too
    rows = [json.loads(x) for x in (d / "progress.jsonl").read_text().splitlines() if x.strip()]
    return c, rows


def behaviour(d: pathlib.Path):
    """One episode of the run's best controller (its own noise settings, episode seed 0):
    length, displacement of PyBullet's floor position, mean speed."""
    from mjvar.store.checkpoint import load_controller
    from mjvar.evaluation.protocol import gait
    g = gait(load_controller(d / "best.npz"))
    return g["length"], g["distance_m"], g["speed_m_s"]


def collect(sweep: pathlib.Path):
    curves, summary = [], []
    for d in runs(sweep):
        c, rows = read_run(d)
        task, reward, seed = c["task"]["name"], c["reward"]["name"], c["es"]["seed"]
        last = -THIN_STEPS
        for r in rows:
            if r["steps"] - last >= THIN_STEPS or r is rows[-1]:
                curves.append(dict(task=task, reward=reward, seed=seed, generation=r["generation"],
                                   steps=r["steps"], best_posteval=r["best_posteval"], posteval=r["posteval"],
                                   mean_length=r["mean_length"]))
                last = r["steps"]
        first = next((r["steps"] for r in rows if r["best_posteval"] >= 1000), None)
        length, dx, speed = behaviour(d)
        summary.append(dict(task=task, reward=reward, seed=seed, generations=rows[-1]["generation"],
                            steps=rows[-1]["steps"], best_posteval=round(rows[-1]["best_posteval"], 1),
                            steps_to_1000=first if first is not None else "", wall_s=round(rows[-1]["wall_s"], 1),
                            best_episode_length=length, best_distance_m=round(dx, 2),
                            best_speed_m_s=round(speed, 3),
                            standing_still=int(length == 1000 and abs(dx) < STILL_METRES)))
    return curves, summary


def read_csv(path: pathlib.Path):
    with open(path) as f:
        return list(csv.DictReader(f))


ORDER = ROBOTS   # the registry's paper robots, in the paper's order


def figure(curves, path: pathlib.Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 5, figsize=(17, 6.2), sharex=False)
    for j, task in enumerate(ORDER):
        for i, reward in enumerate(("ea", "rl")):
            ax = axes[i, j]
            sel = [r for r in curves if r["task"] == task and r["reward"] == reward]
            for seed in sorted({int(r["seed"]) for r in sel}):
                pts = [(float(r["steps"]), float(r["best_posteval"])) for r in sel if int(r["seed"]) == seed]
                x, y = np.array(pts).T
                ax.plot(x / 1e6, y, lw=1.2, label=f"seed {seed}")
            ax.set_title(f"{task}, R-{reward.upper()}", fontsize=10)
            ax.grid(alpha=0.3)
            if i == 1:
                ax.set_xlabel("environment steps (M)")
            if j == 0:
                ax.set_ylabel("best post-evaluation")
            if sel and i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.suptitle("OpenAI-ES on PyBullet's bodies in MuJoCo: posture noise 0.1, action noise 0.01, "
                 "paper populations, 5 M steps", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def summary_md(summary) -> str:
    lines = ["| robot | reward | seeds | best post-evaluation (per seed) | steps to 1000 (M) | "
             "best controller: speed m/s (per seed) | standing still | wall s (median) |",
             "|---|---|---|---|---|---|---|---|"]
    for task in ORDER:
        for reward in ("ea", "rl"):
            sel = sorted((r for r in summary if r["task"] == task and r["reward"] == reward),
                         key=lambda r: int(r["seed"]))
            if not sel:
                continue
            best = " / ".join(f"{float(r['best_posteval']):.0f}" for r in sel)
            reach = " / ".join(f"{int(r['steps_to_1000']) / 1e6:.2f}" if r["steps_to_1000"] not in ("", None) else "—"
                               for r in sel)
            speed = " / ".join(f"{float(r['best_speed_m_s']):.2f}" for r in sel)
            still = sum(int(r["standing_still"]) for r in sel)
            wall = np.median([float(r["wall_s"]) for r in sel])
            lines.append(f"| {task} | R-{reward.upper()} | {len(sel)} | {best} | {reach} | {speed} | "
                         f"{still}/{len(sel)} | {wall:.0f} |")
    return "\n".join(lines) + "\n"


def main(argv):
    opts = dict(a.split("=", 1) for a in argv)
    out = pathlib.Path(opts.get("out", "docs/learning"))
    out.mkdir(parents=True, exist_ok=True)
    if "sweep" in opts:
        curves, summary = collect(pathlib.Path(opts["sweep"]))
        if not summary:
            sys.exit(f"no finished runs under {opts['sweep']}")
        write_csv(out / "curves.csv", curves)
        write_csv(out / "summary.csv", summary)
    else:
        curves, summary = read_csv(pathlib.Path(opts["curves"])), read_csv(pathlib.Path(opts["summary"]))
    (out / "summary.md").write_text(summary_md(summary))
    figure(curves, out / "learning_curves.png")
    print((out / "summary.md").read_text())


if __name__ == "__main__":
    main(sys.argv[1:])
