"""The reproduction's compact results (REPRODUCTION.md), what outlives `outputs/`: a sweep
collected into them (`collect`: post-evaluated, one row per run), a sweep's unfinished runs
parked beside them (`park` / `unpark`, mjvar.store.parking), and the claims written from
them (`write_claims`). `scripts/reproduction.py` is the command line; its docstring says
what each file holds."""
from __future__ import annotations

import json
import pathlib

import numpy as np

THIN_STEPS = 100_000


class ResultsError(ValueError):
    """A sweep with nothing to collect."""


def sweep_runs(sweep: pathlib.Path):
    return sorted(rj.parent for rj in sweep.rglob("run.json") if (rj.parent / "progress.jsonl").exists())


ROW_NUMBERS = ("generation", "steps", "wall_s", "best_posteval", "iv", "snr")   # what collect reads of a row


def _rows(d: pathlib.Path):
    """The run's progress rows; ResultsError naming the line that is not one mjvar.train writes."""
    from mjvar.store.fileio import loads_json
    path = d / "progress.jsonl"
    rows = []
    for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        if not line.strip():
            continue
        try:
            r = loads_json(line, f"{path} line {n}")
        except ValueError as e:
            raise ResultsError(str(e)) from None
        if not isinstance(r, dict) or any(isinstance(r.get(k), bool) or not isinstance(r.get(k), (int, float))
                                          for k in ROW_NUMBERS):
            raise ResultsError(f"{path} line {n} is not a row mjvar.train writes (numbers {', '.join(ROW_NUMBERS)}); "
                               "restore the run's progress.jsonl or leave the run out of the sweep")
        rows.append(r)
    return rows


def _config(d: pathlib.Path) -> dict:
    from mjvar.config import upgrade   # imports torch (seconds): not for park / unpark
    from mjvar.store.fileio import read_json
    try:
        return upgrade(read_json(d / "run.json"))   # conf/config.yaml's layout, old runs too
    except ValueError as e:
        raise ResultsError(f"{' '.join(str(e).split())}; restore the run's run.json") from None


def _committed(out: pathlib.Path, name: str) -> list:
    """The rows of the committed table out/<name> ([] when there is none); ResultsError for
    one that is not a table of runs (no `run` column, a field over csv's limit)."""
    import csv
    path = out / name
    if not path.exists():
        return []
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            if "run" not in (reader.fieldnames or []):
                raise ResultsError(f"{path} has no run column; it must be the table collect writes: restore it, "
                                   "or give another out=")
    except (csv.Error, UnicodeDecodeError) as e:
        raise ResultsError(f"{path} cannot be read as a table ({' '.join(str(e).split())[:200]}); restore it, or "
                           "give another out=") from None
    return rows


def _noise_choice(overrides):
    for o in overrides:
        if o.startswith("noise="):
            return o.split("=", 1)[1]
    return ""


def _finished(cfg: dict, rows) -> bool:
    return bool(rows) and rows[-1]["steps"] >= cfg["es"]["max_steps"] * cfg["es"]["episodes"]


def without_variations(run: pathlib.Path) -> dict:
    """One noiseless episode of the run's best controller in its dm_control environment."""
    from mjvar.store.checkpoint import load_controller
    from mjvar.evaluation.protocol import gait
    g = gait(load_controller(run / "best.npz"), init_noise=0.0, action_noise=0.0, schedule="fixed", action_max=None)
    return {"return": round(g["return"], 3), "length": g["length"], "distance_m": round(g["distance_m"], 3),
            "speed_m_s": round(g["speed_m_s"], 4)}


def collect(sweep: pathlib.Path, out: pathlib.Path, workers: int = 0):
    from mjvar.analysis.data import write_csv
    from mjvar.evaluation.protocol import EvalSettings, evaluate_run
    runs = sweep_runs(sweep) if sweep.is_dir() else []
    if not runs:   # before anything is written
        raise ResultsError(f"no runs under {sweep} (a sweep directory holds run directories, each with "
                           f"run.json and progress.jsonl)" if sweep.is_dir() else f"{sweep}: no such sweep directory")
    read = {d: (_config(d), _rows(d)) for d in runs}   # every run's files, and the committed tables: before
    committed = (_committed(out, "runs.csv"), _committed(out, "curves.csv"))   # anything is written
    out.mkdir(parents=True, exist_ok=True)
    (out / "evaluations").mkdir(exist_ok=True)
    table, curves = [], []
    for d in runs:
        cfg, rows = read[d]
        done = _finished(cfg, rows)
        ev_path = d / "evaluation.json"
        if done and (not ev_path.exists() or ev_path.stat().st_mtime < (d / "best.npz").stat().st_mtime):
            ev = evaluate_run(d, EvalSettings(workers=workers))
            ev["without_variations"] = without_variations(d)
            ev_path.write_text(json.dumps(ev, indent=2))
            print(f"evaluated {d}", flush=True)
        ev = json.loads(ev_path.read_text()) if done and ev_path.exists() else None
        iv = np.array([r["iv"] for r in rows], dtype=float)
        snr = np.array([r["snr"] for r in rows], dtype=float)
        n = cfg["noise"]
        weights = {f"reward_{k}": "" if cfg["reward"][k] is None else cfg["reward"][k] for k in ("alive", "stall")}
        row = dict(run=d.name, task=cfg["task"]["name"], reward=cfg["reward"]["name"], **weights,
                   noise=_noise_choice(cfg["overrides"]),
                   init_noise=n["init"], init_dist=n.get("init_dist", "uniform"), action_noise=n["action"], schedule=n["schedule"],
                   action_max="" if n["action_max"] is None else n["action_max"], episodes=cfg["es"]["episodes"],
                   seed=cfg["es"]["seed"], hidden=cfg["task"]["hidden"] if cfg["task"]["hidden"] is not None else "",
                   max_steps=cfg["es"]["max_steps"], finished=int(done),
                   generations=rows[-1]["generation"] if rows else 0, steps=rows[-1]["steps"] if rows else 0,
                   wall_s=round(rows[-1]["wall_s"], 1) if rows else 0,
                   best_posteval=round(rows[-1]["best_posteval"], 2) if rows else "",
                   iv_mean=round(float(np.nanmean(iv)), 5) if np.isfinite(iv).any() else "",
                   snr_mean=round(float(np.nanmean(snr)), 5) if np.isfinite(snr).any() else "",
                   posteval_mean="", posteval_std="", robustness_mean="", novar_return="", novar_length="",
                   novar_distance_m="")
        for i in range(10):
            row[f"robust_{i}"] = ""
        if ev is not None:
            row.update(posteval_mean=round(ev["post_evaluation"]["mean"], 2),
                       posteval_std=round(ev["post_evaluation"]["std"], 2),
                       robustness_mean=round(ev["robustness"]["overall_mean"], 2))
            nv = ev["without_variations"]
            row.update(novar_return=nv["return"], novar_length=nv["length"], novar_distance_m=nv["distance_m"])
            for i, m in enumerate(ev["robustness"]["mean"]):
                row[f"robust_{i}"] = round(m, 2)
            ev = dict(ev, run=d.name)
            (out / "evaluations" / f"{d.name}.json").write_text(json.dumps(ev, separators=(",", ":")))
        table.append(row)
        last = -THIN_STEPS
        for r in rows:
            if r["steps"] - last >= THIN_STEPS or r is rows[-1]:
                curves.append(dict(run=d.name, generation=r["generation"], steps=r["steps"],
                                   best_posteval=round(r["best_posteval"], 2),
                                   iv="" if not np.isfinite(r["iv"]) else round(r["iv"], 5)))
                last = r["steps"]
    table, curves, kept = _merged(committed, table, curves)
    write_csv(out / "runs.csv", table)
    write_csv(out / "curves.csv", curves)
    print(f"{out}: {len(table)} runs, {sum(int(r['finished']) for r in table)} finished"
          + (f" ({kept} of them kept from the committed results: not in {sweep})" if kept else ""))


def _merged(committed, table, curves):
    """The committed rows (`committed`: runs.csv's and curves.csv's, read by _committed) of
    runs the sweep does not hold (seeds trained on another machine, whose outputs/ is gone)
    kept beside the sweep's own, in run order; the sweep's rows replace the committed ones
    of the same run."""
    new = {r["run"] for r in table}
    old = [r for r in committed[0] if r["run"] not in new]
    if not old:
        return table, curves, 0
    old_curves = [r for r in committed[1] if r.get("run") not in new]
    order = {name: i for i, name in enumerate(sorted(new | {r["run"] for r in old}))}
    table = sorted(old + table, key=lambda r: order[r["run"]])
    curves = sorted(old_curves + curves, key=lambda r: order[r["run"]])   # stable: generations stay in order
    return table, curves, len(old)


def park(sweep: pathlib.Path, results: pathlib.Path, archive: pathlib.Path):
    from mjvar.store.parking import park as _park
    names = _park(sweep, results, archive)
    print(f"{archive}: {len(names)} unfinished runs parked" + (f" ({', '.join(names)})" if names else
                                                             " (none: the archive is removed)"))


def unpark(archive: pathlib.Path, sweep: pathlib.Path):
    from mjvar.store.parking import unpark as _unpark
    if not archive.exists():
        print(f"{archive}: nothing parked")
        return
    names = _unpark(archive, sweep)
    print(f"{sweep}: {len(names)} parked runs unpacked" + (f" ({', '.join(names)})" if names else
                                                         " (every parked run is already there)"))


# ---- claims ---------------------------------------------------------------------------------

def write_claims(docs: pathlib.Path, out: pathlib.Path, doc: pathlib.Path) -> dict:
    """Verdicts (mjvar.analysis.claims), data tables, figures; REPRODUCTION.md's blocks."""
    from mjvar.analysis import claims as cl, descriptive, figures, provenance, tables
    provenance.write(docs.parent, out)     # from git; without a full history the committed file stays
    c = cl.derive(docs)
    (out / "claims.json").write_text(json.dumps(c, indent=1))
    (out / "claims.md").write_text(tables.claims_md(c))
    numbers = descriptive.numbers(docs)
    figures.figures(numbers, out, docs)
    figures.budget_figure(docs, out)
    t = {"glance": tables.glance(c), "amendment": tables.amendment_table(c), "provenance": tables.provenance_table(c),
         "verdicts": tables.verdict_table(c), "causes": tables.causes_table(c), "ten_seeds": tables.ten_seeds(c),
         "claim6": tables.claim6_prose(c), "claim1": tables.iv_prose(c), **descriptive.data_tables(numbers)}
    (out / "tables.md").write_text("\n\n".join(f"## {k}\n\n{v}" for k, v in t.items()) + "\n")
    if doc.exists():
        tables.fill(doc, t)
    return c
