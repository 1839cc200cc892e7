"""Core-hours of each paper experiment at full scale, from measured training speeds.

    python scripts/cluster/core_hours.py

The speed of a task is the median core-seconds per million counted environment steps of
the finished runs in docs/reproduction/*/runs.csv (each ran on one core:
`parallel.workers=1`, two runs at a time, beside other work), split by whether the run
measured IV (the re-evaluation doubles the evaluations; its steps are not counted). The
presets measure IV (iv.enabled=true): a task with only IV-off runs of full length gets
them times the IV factor measured on Hopper (its IV-on and IV-off runs); a task with only
short IV-on runs (1 M steps, `iv_order_short`: early episodes are short, so the cost per
step is higher) gets those, an upper bound. docs/tutorials/full-scale.md shows the
output.
"""
import csv
import pathlib
import statistics

from mjvar.config import paper_task
from mjvar.tasks import ROBOTS

ROOT = pathlib.Path(__file__).resolve().parents[2]
TASKS = ROBOTS                                      # the registry's paper robots
BUDGET = {t: float(paper_task(t).max_steps) for t in TASKS}   # conf/task/<t>.yaml
SEEDS = 10
# (tasks, reward sets, conditions, budget multiplier per condition): conf/experiment/*.yaml
EXPERIMENTS = {
    "posture": (TASKS, 2, [1, 1]),
    "episodes": (TASKS, 1, [1, 2, 3, 5, 10]),          # es.episodes multiplies the step budget
    "action_noise": (("hopper", "halfcheetah", "ant"), 2, [1] * 6),
    "iv_order": (TASKS, 1, [1]),
}


def speeds():
    runs = {}
    for f in sorted(ROOT.glob("docs/reproduction/*/runs.csv")):
        for r in csv.DictReader(f.open()):
            if r["finished"] != "1" or r["episodes"] != "1":
                continue
            key = (r["task"], r["iv_mean"] != "", int(float(r["max_steps"])) >= 5_000_000)
            runs.setdefault(key, []).append(float(r["wall_s"]) / float(r["steps"]) * 1e6)
    med = {k: statistics.median(v) for k, v in runs.items()}
    iv_factor = med[("hopper", True, True)] / med[("hopper", False, True)]
    out = {}
    for t in TASKS:
        if (t, True, True) in med:
            out[t] = (med[(t, True, True)], "IV-on runs")
        elif (t, False, True) in med:
            out[t] = (med[(t, False, True)] * iv_factor, f"IV-off runs x {iv_factor:.2f}")
        else:
            out[t] = (med[(t, True, False)], "1 M-step IV-on runs (upper bound)")
    return out, iv_factor


def main():
    sp, factor = speeds()
    print(f"{'task':12s} {'core-s per M steps':>18s}  source")
    for t in TASKS:
        print(f"{t:12s} {sp[t][0]:18.1f}  {sp[t][1]}")
    print()
    total = 0.0
    for name, (tasks, rewards, conds) in EXPERIMENTS.items():
        ch = sum(sp[t][0] * BUDGET[t] / 1e6 * m * rewards * SEEDS for t in tasks for m in conds) / 3600
        runs = len(tasks) * rewards * len(conds) * SEEDS
        total += ch
        print(f"{name:12s} {runs:4d} runs {ch:8.0f} core-hours")
    print(f"{'all four':12s}           {total:8.0f} core-hours")


if __name__ == "__main__":
    main()
