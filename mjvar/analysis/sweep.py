"""The runs of one or more sweeps, grouped as the paper compares them: by task, reward
set and *condition* (the run's Hydra overrides other than task, reward, seed and
bookkeeping). Reads each run's run.json, progress.jsonl and evaluation.json (running
mjvar.evaluate first where asked); knows nothing of figures or tests."""
from __future__ import annotations

import dataclasses
import json
import pathlib
import sys
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from mjvar.config import upgrade
from mjvar.store.fileio import read_json
from mjvar.evaluation.protocol import EvalSettings, EvaluationError, check_run, evaluate_run, find_runs

from mjvar.tasks.registry import FIGURE_ORDER as TASK_ORDER   # the paper's figures
REWARD_ORDER = ("ea", "rl")
REWARD_LABEL = {"ea": "R-EA", "rl": "R-RL"}
AXIS_KEYS = ("task", "reward", "es.seed")
# keys that do not make a condition: how a run ran and what it logged (iv.enabled only
# switches the IV measurement on; a preset's `scale` is its budget, common to all runs)
BOOKKEEPING_PREFIXES = ("log.", "parallel.", "hydra.", "resume", "iv.enabled", "scale")
# the preset that chose a run (+experiment=...) is not a condition: what it set is in the
# run's config. Runs of one condition started by two presets (a sweep resumed with another
# preset of the same runs) stay one condition; the presets are listed as a common setting.
PRESET_KEYS = ("experiment",)
MEASURES = {"posteval": "post-evaluation", "robustness": "robustness test"}


def warn(msg: str, warnings: List[str]):
    warnings.append(msg)
    print(f"mjvar.report: warning: {msg}", file=sys.stderr, flush=True)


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
        return self.config["task"]["name"]

    @property
    def reward(self) -> str:
        return self.config["reward"]["name"]

    @property
    def seed(self) -> int:
        return int(self.config["es"].get("seed", 0))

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
    """(found, the value) of a Hydra key in the run's configuration (run.json, in
    conf/config.yaml's layout: the key is its path)."""
    node = config
    for p in key.split("."):
        if not isinstance(node, dict) or p not in node:
            return False, None
        node = node[p]
    return True, node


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
            if found and isinstance(v, dict):     # a config-group choice (noise=a03): its name
                col.append(_override_pairs(r.overrides).get(k, "(default)"))
            elif found:
                col.append(_fmt_value(v))
            else:
                col.append(_override_pairs(r.overrides).get(k, "(default)"))
        values[k] = col
    common = [(k, values[k][0] if len(set(values[k])) == 1 else "|".join(sorted(set(values[k]))))
              for k in keys if len(set(values[k])) == 1 or k in PRESET_KEYS]
    varying = [k for k in keys if len(set(values[k])) > 1 and k not in PRESET_KEYS]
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
    from mjvar.store.fileio import loads_json
    rows = []
    for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = loads_json(line, f"{path} line {n}")
        except ValueError as e:
            warn(f"{e} (a run still writing?): ignored", warnings)
            continue
        if not isinstance(row, dict) or not all(
                isinstance(row.get(k), (int, float)) and not isinstance(row.get(k), bool) or (k == "iv" and row.get(k) is None)
                for k in ("steps", "iv")):
            warn(f"{path} line {n} is not a row mjvar.train writes (steps and iv numbers): the run is left out of "
                 "the IV figures", warnings)
            return
        rows.append(row)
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
            config = upgrade(read_json(path / "run.json"))
            if not all(isinstance(config.get(k), dict) and "name" in config[k] for k in ("task", "reward")) \
                    or not isinstance(config.get("es"), dict):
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
                run.evaluation = read_json(eval_path)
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
