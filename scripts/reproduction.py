"""The reproduction's compact results: what outlives `outputs/` (REPRODUCTION.md).

    python scripts/reproduction.py collect sweep=outputs/experiments/action_noise_small \
        out=docs/reproduction/action_noise_small
    python scripts/reproduction.py claims            # docs/reproduction/claims.{md,json}, figures,
                                                     # tables.md, and REPRODUCTION.md's tables
    python scripts/reproduction.py park sweep=outputs/experiments/action_noise_50m \
        out=docs/reproduction/action_noise_50m       # unfinished runs -> docs/reproduction/parked/
    python scripts/reproduction.py unpark sweep=outputs/experiments/action_noise_50m
    python scripts/reproduction.py provenance        # docs/reproduction/provenance.json from git (claims does it too)

`claims` reads only the committed results (docs/reproduction/*/runs.csv, curves.csv,
evaluations/*.json and docs/learning/summary.csv) and calls mjvar.analysis: every claim's
verdict under docs/reproduction/RULES.md (`mjvar.analysis.claims.derive`) goes to
claims.json and claims.md, the data tables and verdict tables to tables.md and into
REPRODUCTION.md's `<!-- claims:NAME -->` blocks, and the figures beside them
(`budget_hopper.png` once docs/reproduction/action_noise_50m/ exists).

`collect` post-evaluates and robustness-tests (mjvar.evaluate, its default protocol) every
finished run of the sweep that has no evaluation yet, then writes to `out`:
- `runs.csv`: one row per run (finished or not): its condition (task, reward and its
  `reward_alive` / `reward_stall` when set, noise preset/levels and posture distribution
  `init_dist`, episodes, seed, `hidden` units),
  budget, generations, steps, wall time, the training's best post-evaluation, IV and SNR
  means over the generations, the standard post-evaluation (10 episodes) mean and std, the robustness test's overall mean and its ten per-level means;
- `curves.csv`: per run, one row per 100 k steps (and the last generation): steps, best
  post-evaluation so far, the generation's IV;
- `evaluations/<run>.json`: the run's evaluation.json (every episode's return and seed),
  with `without_variations`: one episode of the best controller with no posture and no
  action noise (deterministic): its return, length and the distance its floor position
  moved forward (m). Its behaviour class (walks, stands still, falls in place, dives) is
  mjvar.analysis.behaviour's.
Runs still training are listed with `finished=0` and not evaluated. The rows of runs that
`out` holds and the sweep does not (seeds trained on another machine, whose outputs/ is
gone) are kept, in run order.

`provenance` writes docs/reproduction/provenance.json (or `out=DIR`): the first commit of
every results folder and of each version of RULES.md, from `git log`
(mjvar.analysis.provenance), which the verdicts read to say which of them rest on data that
predate their rules (RULES.md, round 3 amendment A1). `claims` writes it first; without a
full history (a shallow clone) both keep the committed file and `provenance` says so.

`park` packs the resumable state of every run of the sweep that `out` holds no evaluation
of (mjvar.store.parking) into docs/reproduction/parked/<sweep>.tar.gz (or `archive=`), a
file small enough to commit: the way a long sweep outlives its machine. `unpark` puts the
parked runs back into the sweep directory (never over one that is there), and
scripts/reproduce.sh does so before each stage, so the stage resumes them.
"""
from __future__ import annotations

import pathlib
import sys

from mjvar.analysis.results import ResultsError, collect, park, unpark, write_claims
from mjvar.store.parking import ParkingError

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def _kv(argv):
    out = {}
    for a in argv:
        k, sep, v = a.partition("=")
        if not sep:
            raise SystemExit(f"reproduction.py: {a!r} is not key=value")
        out[k] = v
    return out


USAGE = ("usage: python scripts/reproduction.py collect sweep=DIR out=DIR [workers=N] | claims [out=DIR] [doc=FILE]"
         " | park sweep=DIR out=DIR [archive=FILE] | unpark sweep=DIR [archive=FILE] | provenance [out=DIR]")
REQUIRED = {"collect": ("sweep", "out"), "claims": (), "park": ("sweep", "out"), "unpark": ("sweep",),
            "provenance": ()}


def parked_archive(sweep: pathlib.Path) -> pathlib.Path:
    """Where a sweep's unfinished runs are parked: docs/reproduction/parked/<sweep>.tar.gz."""
    return DOCS / "reproduction" / "parked" / f"{pathlib.Path(sweep).name}.tar.gz"


def main(argv):
    if not argv or argv[0] not in REQUIRED:
        raise SystemExit(USAGE)
    kv = _kv(argv[1:])
    missing = [k for k in REQUIRED[argv[0]] if k not in kv]
    if missing:
        raise SystemExit(f"reproduction.py {argv[0]}: missing {', '.join(k + '=' for k in missing)}; {USAGE}")
    try:
        _run(argv[0], kv)
    except (ResultsError, ParkingError) as e:
        raise SystemExit(f"reproduction.py: {e}") from None


def _run(cmd, kv):
    if cmd == "collect":
        collect(pathlib.Path(kv["sweep"]), pathlib.Path(kv["out"]), int(kv.get("workers", 0)))
    elif cmd == "park":
        park(pathlib.Path(kv["sweep"]), pathlib.Path(kv["out"]),
             pathlib.Path(kv.get("archive", parked_archive(kv["sweep"]))))
    elif cmd == "unpark":
        unpark(pathlib.Path(kv.get("archive", parked_archive(kv["sweep"]))), pathlib.Path(kv["sweep"]))
    elif cmd == "provenance":
        from mjvar.analysis import provenance
        out = pathlib.Path(kv.get("out", DOCS / "reproduction"))
        if provenance.write(DOCS.parent, out) is None:
            raise SystemExit(f"reproduction.py provenance: {DOCS.parent} has no full git history (not a checkout, "
                             "or a shallow clone): the committed provenance.json is kept")
        print(f"{out / 'provenance.json'}: first commits of the results folders and of RULES.md's versions")
    else:
        out = pathlib.Path(kv.get("out", DOCS / "reproduction"))
        out.mkdir(parents=True, exist_ok=True)
        c = write_claims(DOCS, out, pathlib.Path(kv.get("doc", DOCS.parent / "REPRODUCTION.md")))
        print(f"{out}: claims.json, claims.md, tables.md and figures for {len(c['claims'])} claims "
              f"({c['runs']} runs)")


if __name__ == "__main__":
    main(sys.argv[1:])
