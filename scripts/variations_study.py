"""Issue 20's study: do body and surface variations behave as action noise does at equal IV?

Stages (each resumable; each writes compact results under docs/variations/;
MJVAR_STUDY_TASK=halfcheetah: RULES.md part 4, under docs/variations/halfcheetah/):

    python scripts/variations_study.py reference  # HalfCheetah only: train its reference controller

    python scripts/variations_study.py scan       # IV against amplitude, every kind, around the reference
    python scripts/variations_study.py match      # the amplitudes of equal IV (docs/variations/matched.json)
    python scripts/variations_study.py train      # 5 seeds per kind at the matched amplitude, and the
                                                  # action-noise arms .01 / .3 re-run (their controllers);
                                                  # JOBS runs at once (2), each finished one archived
    python scripts/variations_study.py train2     # part 2: iv_target on action noise at SNR 0.1 and 0.3,
                                                  # and the fixed action level 0.6
    python scripts/variations_study.py train3     # part 3: every kind at equal IV to action 0.6
    python scripts/variations_study.py evaluate   # each run: the paper's test and robustness=<every kind>
    python scripts/variations_study.py collect    # each part's runs.csv (part 2's under iv_target/ once its
                                                  # runs are evaluated), then report
    python scripts/variations_study.py report     # the verdicts (verdicts.json), amplitude.png and STUDY.md
                                                  # from the committed CSVs alone

Runs go to outputs/variations/ (MJVAR_STUDY_OUT elsewhere); each finished run's best.npz,
run.json and curve.csv (its progress rows thinned) are copied to docs/variations/runs/
(committed; `archive` copies those of a finished study), so that
`MJVAR_STUDY_OUT=docs/variations/runs python scripts/variations_study.py evaluate collect`
finishes the study on a machine where outputs/ is gone.

The rules are fixed in docs/variations/RULES.md before any of the study's data: this file
only applies them. Hopper, R-EA, posture 0.03, action noise 0.01, 5 M steps, IV off, seeds
0-4 (the reproduction's small scale). The reference controller is a committed evolved
Hopper (R-EA, posture 0.03, action 0.01, 5 M steps, seed 5: docs/variations/reference/).
"""
from __future__ import annotations

import concurrent.futures
import csv
import json
import os
import pathlib
import subprocess
import sys

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mjvar.analysis import variations_study as study  # noqa: E402

# the robot (RULES.md: parts 1-3 Hopper, part 4 HalfCheetah under docs/variations/halfcheetah/)
TASK = os.environ.get("MJVAR_STUDY_TASK", "hopper")
if TASK not in ("hopper", "halfcheetah"):
    sys.exit(f"variations_study.py: MJVAR_STUDY_TASK={TASK!r}; allowed: hopper, halfcheetah")
DOCS = REPO / "docs" / "variations" / ("" if TASK == "hopper" else TASK)
REFERENCE = DOCS / "reference" / f"{TASK}_ea_a001_seed5.npz"
# the runs (outputs/ is not committed); MJVAR_STUDY_OUT reads them from another checkout
OUT = pathlib.Path(os.environ.get("MJVAR_STUDY_OUT", REPO / "outputs" / "variations")) / ("" if TASK == "hopper"
                                                                                            else TASK)
KINDS = study.KINDS
# the action-noise levels whose IV the body kinds are matched to (0.01 is the base of every
# condition: its IV is a body kind's at amplitude 0)
ACTION_LEVELS = (0.01, 0.3, 0.6)
MATCHED_LEVEL = 0.3          # part 1's level (part 3: 0.6)
SEEDS = range(5)
REPEATS = 5
PY = os.environ.get("PY", str(REPO / ".venv" / "bin" / "python"))
BUDGET = 5_000_000
JOBS = int(os.environ.get("JOBS", "2"))   # runs trained at once, one core each
BASE = [f"task={TASK}", "reward=ea", "noise=a001", f"es.max_steps={BUDGET}", "iv.enabled=false",
        "log.console=false", "log.tensorboard=true", "parallel.workers=1"]


def _run(args, **kw):
    print("+", " ".join(str(a) for a in args), flush=True)
    subprocess.run([str(a) for a in args], check=True, cwd=REPO, **kw)


# -- scan and match ---------------------------------------------------------------------------
def reference():
    """The reference controller of a robot that has none from the reproduction (HalfCheetah,
    RULES.md part 4): R-EA, posture 0.03, action 0.01, 5 M steps, seed 5, its best.npz."""
    if REFERENCE.exists():
        return
    run = OUT / "reference_seed5"
    _run([PY, "-m", "mjvar.train", *BASE, "parallel.workers=2",
          "es.seed=5", f"hydra.run.dir={run}"])
    REFERENCE.parent.mkdir(parents=True, exist_ok=True)
    REFERENCE.write_bytes((run / "best.npz").read_bytes())


def scan():
    (DOCS / "scan").mkdir(parents=True, exist_ok=True)
    for kind in ("action",) + KINDS:
        out = DOCS / "scan" / f"{kind}.json"
        if out.exists():
            continue
        grid = ["grid=[" + ",".join(f"{a:g}" for a in ACTION_LEVELS) + "]"] if kind == "action" else []
        _run([PY, "-m", "mjvar.ivscan", f"controller={REFERENCE.relative_to(REPO)}", f"variation={kind}", *grid,
              f"repeats={REPEATS}", "others=own", f"out={out}"])


def match():
    action = json.loads((DOCS / "scan" / "action.json").read_text())
    targets = dict(zip(ACTION_LEVELS, action["iv_mean"]))
    out = {"reference": str(REFERENCE.relative_to(REPO)), "action_iv": {f"{k:g}": v for k, v in targets.items()},
           "chance_iv": action["chance_iv"], "kinds": {}}
    for kind in KINDS:
        s = json.loads((DOCS / "scan" / f"{kind}.json").read_text())
        out["kinds"][kind] = {f"{lvl:g}": study.amplitude_of_iv(s["amplitudes"], s["iv_mean"], targets[lvl])
                              for lvl in ACTION_LEVELS[1:]}
        out["kinds"][kind]["max_iv"] = max(s["iv_mean"])
    (DOCS / "matched.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


# -- training and evaluation ------------------------------------------------------------------
def body_arms(level=MATCHED_LEVEL):
    """{arm name: (sweep dir, extra overrides)}: every kind at its amplitude of equal IV to
    action noise `level` (rounded to 3 decimals; a kind that never reaches it is left out)."""
    m = json.loads((DOCS / "matched.json").read_text())
    out = {}
    for kind, v in m["kinds"].items():
        if v[f"{level:g}"] is not None:
            a = f"{round(v[f'{level:g}'], 3):g}"
            out[kind + a] = (OUT / (kind + a), [f"noise.{kind}={a}"])
    return out


def arms():
    """Part 1's arms: the action-noise arms, then every kind at equal IV to action 0.3."""
    return {"action0.01": (OUT / "action0.01", []), "action0.3": (OUT / "action0.3", ["noise.action=0.3"]),
            **body_arms()}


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
    """Every seed of every arm as one queue of single runs, JOBS at a time (a run resumes
    from its checkpoint when started again; a finished one is skipped). Each finished run's
    compact files go to the archive at once (below), so a cut session loses no finished run."""
    jobs = [(sweep / f"seed{s}", [*extra, f"es.seed={s}"])
            for sweep, extra in (which or arms)().values() for s in SEEDS]

    def one(job):
        run, extra = job
        if not _finished(run):
            _run([PY, "-m", "mjvar.train", *BASE, *extra, f"hydra.run.dir={run}"])
        _archive(run)

    with concurrent.futures.ThreadPoolExecutor(JOBS) as pool:
        list(pool.map(one, jobs))


# the archive: what evaluate and collect need of a finished run, committed under
# docs/variations/runs/ in outputs/variations/'s layout: best.npz, run.json and curve.csv
# (progress.csv's rows at every 5th generation and its last, as part 2's curves.csv; an
# iv_target run's every row);
# MJVAR_STUDY_OUT=docs/variations/runs evaluates and collects from it on any machine
ARCHIVE = REPO / "docs" / "variations" / "runs" / ("" if TASK == "hopper" else TASK)


def _archive(run):
    dest = ARCHIVE / run.relative_to(OUT)
    if dest == run or not _finished(run) or (dest / "curve.csv").exists():
        return
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("best.npz", "run.json"):
        (dest / name).write_bytes((run / name).read_bytes())
    rows = _progress(run)
    # an iv_target run keeps every row: part 2 reads its amplitude over the last 20 % of them
    every = json.loads((run / "run.json").read_text())["noise"]["schedule"] == "iv_target"
    with open(dest / "curve.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(r for i, r in enumerate(rows) if every or int(r["generation"]) % 5 == 0 or i == len(rows) - 1)
    print(f"archived {run} -> {dest.relative_to(REPO)}", flush=True)


def archive():
    """Archive every finished run of every arm (train does it as each run finishes)."""
    for sweep, _ in {**arms(), **targeted_arms(), **body_arms(0.6)}.values():
        for s in SEEDS:
            _archive(sweep / f"seed{s}")


def train2():
    train(targeted_arms)


def train3():
    """Part 3: every kind at equal IV to action 0.6; its action arm is part 2's on Hopper and
    is trained here on HalfCheetah (part 4 does not repeat part 2)."""
    action = {} if TASK == "hopper" else {"action0.6": targeted_arms()["action0.6"]}
    train(lambda: {**action, **body_arms(0.6)})


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _progress(run):
    """progress.csv's rows (in the archive, curve.csv's); [] before the first generation."""
    for name in ("progress.csv", "curve.csv"):
        if (run / name).exists():
            return _read_csv(run / name)
    return []


def _finished(run) -> bool:
    """Whether the run spent its budget (its last progress row; a run still training has a
    best.npz too, which must not be evaluated)."""
    rows = _progress(run)
    return bool(rows) and int(rows[-1]["steps"]) >= BUDGET


def _evaluated(runs) -> bool:
    """Whether every run has the paper's test and the robustness test under every kind."""
    from mjvar.evaluation.protocol import evaluation_stem
    return all((r / f"{evaluation_stem(t)}.json").exists() for r in runs for t in study.TESTS)


def evaluate():
    from mjvar.evaluation.protocol import evaluation_stem
    for name, (sweep, _) in {**arms(), **targeted_arms(), **body_arms(0.6)}.items():
        if not all(_finished(sweep / f"seed{s}") for s in SEEDS):
            print(f"(not evaluated: {name}, its runs have not all finished)")
            continue
        for kind in ("action",) + KINDS:
            runs = [sweep / f"seed{s}" for s in SEEDS]
            todo = [r for r in runs if not (r / f"{evaluation_stem(kind)}.json").exists()]
            if todo:
                _run([PY, "-m", "mjvar.evaluate", *[f"run={r}" for r in todo], f"robustness={kind}",
                      "tensorboard=false"])


# -- collect ------------------------------------------------------------------------------------
def _write_csv(path, rows):
    """Write `rows` and return them as read back: the verdicts are computed from the file's
    values, so that the committed runs.csv re-derives them exactly (tests/test_variations_study.py)."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()} for r in rows)
    return _read_csv(path)


def _robustness(run, row):
    from mjvar.evaluation.protocol import evaluation_stem
    paper = json.loads((run / "evaluation.json").read_text())
    row["best_posteval"] = paper["controller"]["posteval"]
    row["posteval_mean"] = paper["post_evaluation"]["mean"]
    for test in study.TESTS:
        r = json.loads((run / f"{evaluation_stem(test)}.json").read_text())
        row[f"robust_{test}"] = r["robustness"]["overall_mean"]
    return row


def _equal_iv_rows(every):
    """runs.csv's rows of part 1 or 3, or None while a run is not evaluated."""
    if not _evaluated([sweep / f"seed{s}" for sweep, _ in every.values() for s in SEEDS]):
        return None
    rows = []
    for name, (sweep, _) in every.items():
        for s in SEEDS:
            run = sweep / f"seed{s}"
            noise = json.loads((run / "run.json").read_text())["noise"]
            kind = next((k for k in KINDS if noise.get(k, 0)), "action")
            rows.append(_robustness(run, {"arm": name, "kind": kind, "amplitude": noise.get(kind, 0.0)
                                          if kind != "action" else noise["action"], "seed": s}))
    return rows


def collect():
    """The runs' compact results (each part's runs.csv, part 2's curves.csv), then `report`."""
    rows = _equal_iv_rows(arms())
    if rows is None:
        sys.exit("variations_study.py collect: part 1's runs are not all evaluated (run the evaluate stage)")
    dest = DOCS / "equal_iv"
    dest.mkdir(parents=True, exist_ok=True)
    rows = _write_csv(dest / "runs.csv", rows)
    print(f"wrote {dest / 'runs.csv'} ({len(rows)} runs)")
    collect2()
    collect3()
    report()


def report():
    """Every part's verdicts.json, part 2's amplitude.png and STUDY.md from the committed
    CSVs alone (no runs needed): what tests/test_variations_study.py re-derives."""
    def verdicts(folder, v):
        (folder / "verdicts.json").write_text(json.dumps(v, indent=1, default=float) + "\n")
        return v
    rows = _read_csv(DOCS / "equal_iv" / "runs.csv")
    verdict = verdicts(DOCS / "equal_iv", study.equal_iv_verdicts(rows))
    part2 = part3 = None
    folder = DOCS / "iv_target"
    if (folder / "runs.csv").exists():
        rows2 = _read_csv(folder / "runs.csv")
        part2 = rows2, verdicts(folder, study.targeted_verdicts(rows2))
        study.amplitude_figure(_read_csv(folder / "curves.csv"), folder / "amplitude.png")
    folder = DOCS / "equal_iv_0.6"
    if (folder / "runs.csv").exists():
        rows3 = _read_csv(folder / "runs.csv")
        part3 = rows3, verdicts(folder, study.equal_iv_verdicts(rows3, high="action0.6"))
    matched = json.loads((DOCS / "matched.json").read_text())
    robot = {"hopper": "Hopper", "halfcheetah": "HalfCheetah"}[TASK]
    (DOCS / "STUDY.md").write_text(study.report(matched, rows, verdict, part2, part3, robot))
    print(f"wrote {DOCS / 'STUDY.md'} and every part's verdicts.json")


def collect3():
    """Part 3 (RULES.md "Part 3"): equal_iv_0.6/runs.csv, once its runs are all evaluated."""
    every = {"action0.01": arms()["action0.01"], "action0.6": targeted_arms()["action0.6"], **body_arms(0.6)}
    rows = _equal_iv_rows(every)
    if rows is None:
        print("(part 3 not collected: its runs are not all evaluated)")
        return
    dest = DOCS / "equal_iv_0.6"
    dest.mkdir(parents=True, exist_ok=True)
    rows = _write_csv(dest / "runs.csv", rows)
    print(f"wrote {dest}/runs.csv ({len(rows)} runs)")


def collect2():
    """Part 2 (RULES.md "Part 2"): runs.csv and curves.csv under docs/variations/iv_target/,
    once its runs are all evaluated."""
    part1, part2 = arms(), targeted_arms()
    every = {"action0.01": part1["action0.01"], "action0.3": part1["action0.3"],
             "action0.6": part2.pop("action0.6"), **part2}
    runs = {a: [sweep / f"seed{s}" for s in SEEDS] for a, (sweep, _) in every.items()}
    if not _evaluated([r for rs in runs.values() for r in rs]):
        print("(part 2 not collected: its runs are not all evaluated)")
        return
    rows, curves = [], []
    for arm, rs in runs.items():
        for s, run in zip(SEEDS, rs):
            noise = json.loads((run / "run.json").read_text())["noise"]
            targeted = noise["schedule"] == "iv_target"
            row = _robustness(run, {"arm": arm, "schedule": noise["schedule"], "action": noise["action"],
                                    "snr_target": noise["snr_target"] if targeted else "", "seed": s})
            prog = _progress(run)
            if targeted:
                last = prog[int(0.8 * len(prog)):]
                row["amplitude_last20"] = float(np.median([float(p["noise_amplitude"]) for p in last]))
                row["snr_last20"] = float(np.median([float(p["snr"]) for p in last]))
                curves += [{"arm": arm, "seed": s, "generation": int(p["generation"]), "steps": int(p["steps"]),
                            "noise_amplitude": float(p["noise_amplitude"]), "snr": float(p["snr"])}
                           for p in prog if int(p["generation"]) % 5 == 0]
            else:
                row.update(amplitude_last20=noise["action"], snr_last20="")
            row["generations"] = len(prog)
            rows.append(row)
    dest = DOCS / "iv_target"
    dest.mkdir(parents=True, exist_ok=True)
    rows = _write_csv(dest / "runs.csv", rows)
    _write_csv(dest / "curves.csv", curves)
    print(f"wrote {dest}/runs.csv, curves.csv ({len(rows)} runs)")


if __name__ == "__main__":
    stages = {"reference": reference, "scan": scan, "match": match, "train": train, "train2": train2,
              "train3": train3, "archive": archive, "evaluate": evaluate, "collect": collect, "report": report}
    todo = sys.argv[1:] or list(stages)
    bad = [s for s in todo if s not in stages]
    if bad:
        sys.exit(f"variations_study.py: unknown stage {bad[0]!r}; stages: {', '.join(stages)}")
    for s in todo:
        stages[s]()
