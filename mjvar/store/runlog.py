"""The run log: TensorBoard events and a per-generation JSONL + CSV, with one set of names.

Every number logged per generation has a stable key (the JSONL/CSV column) and a stable
TensorBoard tag, listed in `TAGS` and documented in docs/reference/tensorboard.md; the x-axis is the
number of environment steps counted against the budget.
"""
from __future__ import annotations

import csv
import json
import math
import pathlib
from typing import Dict, Optional

from mjvar.store.fileio import append_text, atomic_write, check_run_dir, loads_json, remove_stale_temporaries

# JSONL/CSV key -> TensorBoard tag
TAGS = {
    "fitness_best": "fitness/best",
    "fitness_mean": "fitness/mean",
    "fitness_median": "fitness/median",
    "fitness_worst": "fitness/worst",
    "posteval": "fitness/posteval",
    "best_posteval": "fitness/best_posteval",
    "iv": "variations/iv",
    "snr": "variations/snr",
    "action_sigma": "variations/action_sigma",
    "init_noise": "variations/init_noise",
    "mean_length": "episode/mean_length",
    "diverged": "faults/diverged_episodes",
    "steps_per_s": "perf/steps_per_s",
    "grad_norm": "es/grad_norm",
    "update_norm": "es/update_norm",
}
# logged only by the runs that have them (JSONL, TensorBoard, and CSV columns after CSV_KEYS
# in those runs only: the CSV of a run without them keeps its layout)
OPTIONAL_TAGS = {
    "noise_amplitude": "variations/amplitude",   # noise.schedule=iv_target: the generation's amplitude
    # the body and surface variations' amplitudes of a run that has one on (the scheduled one moves)
    **{k: f"variations/{k}" for k in ("friction", "mass", "strength", "length")},
}
# columns that are not plotted (the x-axis and bookkeeping)
INDEX_KEYS = ("generation", "steps", "iv_steps", "wall_s")
CSV_KEYS = list(INDEX_KEYS) + list(TAGS)


def csv_columns(row) -> list:
    """The CSV columns of a run whose rows look like `row`: CSV_KEYS, then the optional
    keys it has."""
    return CSV_KEYS + [k for k in OPTIONAL_TAGS if k in row]


TB_SUFFIX = ".train"
HPARAM_METRIC = "fitness/best_posteval"


class RunLogError(ValueError):
    """A run log that does not fit the checkpoint it is resumed with."""


class RunLog:
    def __init__(self, run_dir, hparams: Dict[str, object], tensorboard: bool = True,
                 resume_generation: Optional[int] = None):
        self.dir = pathlib.Path(run_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.jsonl = self.dir / "progress.jsonl"
        self.csv = self.dir / "progress.csv"
        self.rows = []
        check_run_dir(self.dir)   # nothing below writes through a link out of the directory
        remove_stale_temporaries(self.dir, ("progress.jsonl", "progress.csv", "checkpoint.pt", "best.npz", "run.json"))
        if resume_generation is not None and self.jsonl.exists():
            # a resumed run repeats the generations after its checkpoint: drop their rows
            self.rows = self._kept_rows(resume_generation)
            self._rewrite()
        else:
            for p in (self.jsonl, self.csv):
                if p.exists():
                    p.unlink()
        self.writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter
            tb = self.dir / "tb"
            # the training's own events file is rebuilt from the kept rows on resume (the
            # dropped generations vanish, whatever order TensorBoard reads files in);
            # other tools' event files in tb/ (evaluation, videos) are left alone
            for old in tb.glob("events.out.tfevents.*" + TB_SUFFIX):
                old.unlink()
            self.writer = SummaryWriter(log_dir=str(tb), filename_suffix=TB_SUFFIX)
            self._write_hparams(hparams)
            for row in self.rows:
                self._write_scalars(row)

    def _write_hparams(self, hparams):
        from torch.utils.tensorboard.summary import hparams as hp_summary
        clean = {k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in hparams.items()}
        exp, ssi, sei = hp_summary(clean, {HPARAM_METRIC: 0.0})
        fw = self.writer._get_file_writer()
        for s in (exp, ssi, sei):
            fw.add_summary(s)

    def log(self, row: Dict[str, float]) -> None:
        row = {k: (float(v) if isinstance(v, float) else v) for k, v in row.items()}
        self.rows.append(row)
        import io
        append_text(self.jsonl, json.dumps(row) + "\n")
        buf = io.StringIO(newline="")
        w = csv.DictWriter(buf, fieldnames=csv_columns(row), extrasaction="ignore")
        if not self.csv.exists():
            w.writeheader()
        w.writerow(row)
        append_text(self.csv, buf.getvalue())
        if self.writer is not None:
            self._write_scalars(row)
            self.writer.flush()

    def _write_scalars(self, row):
        step = int(row["steps"])
        for key, tag in {**TAGS, **OPTIONAL_TAGS}.items():
            v = row.get(key)
            if v is not None and math.isfinite(v):
                self.writer.add_scalar(tag, v, step)

    def _kept_rows(self, resume_generation: int) -> list:
        return kept_rows(self.jsonl, resume_generation)

    def _rewrite(self):
        # written whole beside the old file, then renamed over it: a kill keeps one or the other
        atomic_write(self.jsonl, lambda f: f.write("".join(json.dumps(r) + "\n" for r in self.rows).encode()))
        self._write_csv()

    def _write_csv(self):
        import io
        buf = io.StringIO(newline="")
        w = csv.DictWriter(buf, fieldnames=csv_columns(self.rows[0] if self.rows else {}), extrasaction="ignore")
        w.writeheader()
        w.writerows(self.rows)
        atomic_write(self.csv, lambda f: f.write(buf.getvalue().encode()))

    def close(self):
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def kept_rows(jsonl, resume_generation: int) -> list:
    """The rows of generations 1 .. resume_generation of the run log `jsonl` (what a
    resume keeps; checked whole before anything is rewritten, by the preflight too). A
    last line cut short (a kill while appending it) is dropped: its generation came after
    the checkpoint. RunLogError for a line that is not a JSON object of numbers whose
    generation is an integer, or generations that do not run 1 .. resume_generation."""
    jsonl = pathlib.Path(jsonl)
    try:
        text = jsonl.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise RunLogError(f"{jsonl} is not UTF-8 text; the run log was altered") from None
    lines = [x for x in text.splitlines() if x.strip()]
    rows = []
    for i, line in enumerate(lines):
        try:
            row = loads_json(line, f"{jsonl}: line {i + 1}")
        except ValueError as e:
            if i == len(lines) - 1 and "is not JSON" in str(e):
                break
            raise RunLogError(f"{e}; the run log was altered") from None
        if not isinstance(row, dict):
            raise RunLogError(f"{jsonl}: line {i + 1} is a JSON {type(row).__name__}, not an object of the "
                              "generation's numbers; the run log was altered")
        g = row.get("generation")
        if isinstance(g, bool) or not isinstance(g, int):
            raise RunLogError(f"{jsonl}: line {i + 1} has generation={g!r}, which is not an integer; the run log "
                              "was altered")
        bad = sorted(k for k, v in row.items() if isinstance(v, bool) or not isinstance(v, (int, float)))
        if bad:
            raise RunLogError(f"{jsonl}: line {i + 1} has {bad[0]}={row[bad[0]]!r}, which is not a number; the "
                              "run log was altered")
        if g <= resume_generation:
            rows.append(row)
    if [r["generation"] for r in rows] != list(range(1, resume_generation + 1)):
        raise RunLogError(f"{jsonl} holds generations {[r['generation'] for r in rows][:3]}... but the "
                          f"checkpoint is at generation {resume_generation}: the log does not belong to it")
    return rows
