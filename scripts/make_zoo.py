"""Writes mjvar's zoo (mjvar/zoo/<robot>.npz and mjvar/zoo/provenance.json) from the
evolved controllers listed in CANDIDATES: for each robot, the candidate with the highest
standard post-evaluation (mjvar.evaluate's: 10 episodes, seed 0, the controller's posture
noise, action noise 0.01) is copied byte for byte, and provenance.json records where it
came from, its scores and its behaviour class.

    .venv/bin/python scripts/make_zoo.py            # all robots with a candidate file
    .venv/bin/python scripts/make_zoo.py hopper     # only these (the others' entries kept)

Candidates are nominal-body controllers evolved under posture noise 0.03 and action noise
0.01 (what `python -m mjvar.view controller=zoo:NAME` then plays by default).
"""
from __future__ import annotations

import hashlib
import json
import os
import pathlib
import shutil
import sys
import tempfile

os.environ.setdefault("MUJOCO_GL", "disable")
REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mjvar.analysis.behaviour import classify  # noqa: E402
from mjvar.config import paper_task  # noqa: E402
from mjvar.evaluation.protocol import EvalSettings, evaluate_run, gait  # noqa: E402
from mjvar.store.checkpoint import load_controller  # noqa: E402
from mjvar.zoo import HERE as ZOO, PROVENANCE  # noqa: E402

SHORT = ("a short-budget controller trained for the zoo on a shared 2-core machine, not at the paper's "
         "budget: it shows what {steps} steps reach, not what the paper's settings reach")
HOPPER_REF = dict(
    command="python -m mjvar.train -m +experiment=round2_ten_seeds_action_noise (its job task=hopper reward=ea "
            "noise=a001 es.seed=5: 5 M steps, IV off, parallel.workers=1)",
    commit="d83b723",
    commit_note="the file was committed in d83b723 (docs/variations/reference/, the variations study's "
                "reference controller); the same run re-trained for docs/reproduction/action_noise_seeds5_9 "
                "(80f7c15, row hopper_ea_a001_seed5) reached the same best post-evaluation, 1280.2",
    note="the variations study's reference controller (docs/variations/RULES.md)")
CHEETAH_REF = dict(
    command="python -m mjvar.train task=halfcheetah reward=ea noise=a001 es.max_steps=5000000 es.seed=5 "
            "iv.enabled=false parallel.workers=1",
    commit="d68d2e3", commit_note="committed in d68d2e3 (docs/variations/halfcheetah/reference/)",
    note="the HalfCheetah variations study's reference controller (docs/variations/RULES.md, part 4)")


def _archived_run(seed: int) -> dict:
    return dict(path=f"docs/variations/runs/halfcheetah/action0.01/seed{seed}/best.npz",
                command="python -m mjvar.train task=halfcheetah reward=ea noise=a001 es.max_steps=5000000 "
                        f"iv.enabled=false log.console=false log.tensorboard=true parallel.workers=1 es.seed={seed}",
                commit="4310f81", commit_note="the variations study's arm action 0.01, archived in 4310f81",
                note="the HalfCheetah variations study, arm action 0.01 (docs/variations/RULES.md, part 4)")


def _trained_here(robot: str) -> dict:
    """A run of outputs/zoo/train_zoo.sh (its command from the run's own run.json)."""
    run = REPO / "outputs" / "zoo" / robot
    if not (run / "run.json").is_file():
        return {}
    overrides = json.loads((run / "run.json").read_text())["overrides"]
    # outputs/zoo/status_at_start_<robot>.txt: time, HEAD and `git status --short` when the run started
    status = REPO / "outputs" / "zoo" / f"status_at_start_{robot}.txt"
    if status.is_file():
        _, head, *changed = status.read_text().splitlines()
        code = sorted({ln.split()[-1] for ln in changed if ln[:2].strip() == "M" and ln.split()[-1].startswith("mjvar/")})
    else:   # the first run (walker2d): HEAD saved beside it, no mjvar/ file modified then
        head, code = (REPO / "outputs" / "zoo" / "commit.txt").read_text().strip(), []
    note = f"trained for the zoo (issue 33) on {head[:7]}"
    if code:
        note += (" with other sessions' uncommitted edits in the shared checkout (" + ", ".join(code) +
                 "; mostly refactors committed soon after, not traced to the byte)")
    return dict(path=f"outputs/zoo/{robot}/best.npz", command="python -m mjvar.train " + " ".join(overrides),
                commit=head[:7], commit_note=note, short=True)


CANDIDATES = {
    "hopper": [dict(path="docs/variations/reference/hopper_ea_a001_seed5.npz", **HOPPER_REF)],
    "walker2d": [_trained_here("walker2d")],
    "halfcheetah": [dict(path="docs/variations/halfcheetah/reference/halfcheetah_ea_a001_seed5.npz", **CHEETAH_REF)]
                   + [_archived_run(s) for s in range(5)],
    "ant": [_trained_here("ant")],
    "humanoid": [_trained_here("humanoid")],
}


def measure(path: pathlib.Path) -> dict:
    """The controller's standard post-evaluation, robustness test and behaviour class."""
    controller = load_controller(path)
    with tempfile.TemporaryDirectory() as tmp:
        ev = evaluate_run(tmp, EvalSettings(tensorboard=False, workers=1), controller=controller)
    g = gait(controller, seed=0, init_noise=0.0, action_noise=0.0)
    post, rob = ev["post_evaluation"], ev["robustness"]
    return dict(
        controller=controller,
        score=dict(posteval_mean=round(post["mean"], 2), posteval_std=round(post["std"], 2),
                   posteval_episodes=post["episodes"], posteval_init_noise=post["init_noise"],
                   posteval_action_noise=post["action_noise"], robustness_mean=round(rob["overall_mean"], 2),
                   eval_seed=ev["seed"], training_best_posteval=round(float(controller.meta["posteval"]), 2),
                   measured_by="mjvar.evaluate's tests (mjvar.evaluation.protocol.evaluate_run, seed 0)"),
        behaviour={"class": classify(g["length"], g["distance_m"]), "return": round(g["return"], 2),
                   "length": g["length"], "distance_m": round(g["distance_m"], 3),
                   "speed_m_s": round(g["speed_m_s"], 3),
                   "measured_by": "one episode without variations, episode seed 0 (mjvar.analysis.behaviour)"})


def entry(robot: str, cand: dict, m: dict) -> dict:
    c = m["controller"]
    paper = paper_task(robot).max_steps
    budget = json.loads((REPO / pathlib.Path(cand["path"]).parent / "run.json").read_text())["es"]["max_steps"] \
        if (REPO / pathlib.Path(cand["path"]).parent / "run.json").is_file() else 5_000_000
    data = (REPO / cand["path"]).read_bytes()
    out = {
        "file": f"{robot}.npz", "sha256": hashlib.sha256(data).hexdigest(), "source": cand["path"],
        "task": c.task, "reward": c.reward, "hidden": c.hidden, "noise": c.noise.to_dict(),
        "seed": int(c.meta["seed"]), "budget_steps": int(budget), "paper_budget_steps": int(paper),
        "best_at": {"generation": int(c.meta["generation"]), "steps": int(c.meta["steps"])},
        "command": cand["command"], "commit": cand["commit"], "commit_note": cand["commit_note"],
        "score": m["score"], "behaviour": m["behaviour"],
        "short_budget": budget < paper,
        "note": (SHORT.format(steps=f"{budget / 1e6:g} M") if cand.get("short")
                 else cand["note"] + f"; {budget / 1e6:g} M steps, a tenth or less of the paper's "
                                     f"{paper / 1e6:g} M"),
    }
    return out


def table(controllers: dict) -> str:
    """docs/reference/zoo.md's table of provenance.json's controllers (tests/test_zoo.py
    holds the page to it)."""
    rows = ["| robot | post-evaluation (10 episodes) | robustness (100) | behaviour | budget (paper's) | seed | from |",
            "|---|---|---|---|---|---|---|"]
    for robot, e in controllers.items():
        sc, be = e["score"], e["behaviour"]
        budget = f"{e['budget_steps'] / 1e6:g} M ({e['paper_budget_steps'] / 1e6:g} M)"
        short = ", for the zoo" if "trained for the zoo" in e["commit_note"] else ""
        rows.append(f"| `zoo:{robot}` | {sc['posteval_mean']:.2f} ± {sc['posteval_std']:.2f} | "
                    f"{sc['robustness_mean']:.2f} | {be['class']} ({be['distance_m']:.1f} m in {be['length']} steps) | "
                    f"{budget}{short} | {e['seed']} | `{e['source']}` ({e['commit']}) |")
    return "\n".join(rows) + "\n"


def main(argv):
    robots = argv or list(CANDIDATES)
    old = json.loads(PROVENANCE.read_text())["controllers"] if PROVENANCE.is_file() else {}
    result = dict(old)
    for robot in robots:
        cands = [c for c in CANDIDATES[robot] if c and (REPO / c["path"]).is_file()]
        if not cands:
            print(f"make_zoo: {robot}: no candidate file yet, skipped", flush=True)
            continue
        scored = []
        for cand in cands:
            m = measure(REPO / cand["path"])
            print(f"make_zoo: {robot}: {cand['path']}: post-evaluation {m['score']['posteval_mean']:.2f}, "
                  f"{m['behaviour']['class']}", flush=True)
            scored.append((m["score"]["posteval_mean"], cand, m))
        _, cand, m = max(scored, key=lambda t: t[0])
        shutil.copyfile(REPO / cand["path"], ZOO / f"{robot}.npz")
        result[robot] = entry(robot, cand, m)
        result[robot]["candidates"] = [{"source": c["path"], "posteval_mean": s} for s, c, _ in scored]
    order = [r for r in CANDIDATES if r in result]
    doc = {"about": "mjvar's pretrained controllers (mjvar.zoo); written by scripts/make_zoo.py",
           "controllers": {r: result[r] for r in order}}
    PROVENANCE.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"make_zoo: wrote {PROVENANCE} ({', '.join(order)}); docs/reference/zoo.md's table:\n")
    print(table(doc["controllers"]))


if __name__ == "__main__":
    main(sys.argv[1:])
