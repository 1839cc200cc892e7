"""When each results folder and each version of the verdict rules entered the history (RULES.md,
round 3 amendment A1): the first commit of every `docs/reproduction/*/runs.csv` and of
`docs/learning/summary.csv`, the commit of RULES.md's sections 1-5 (round 2) and of its
round-3 amendment, read from `git log`. `scripts/reproduction.py claims` (and `provenance`)
writes them to docs/reproduction/provenance.json, which `claims.derive` reads, so that the
verdicts stay a function of committed files; a test checks the file against the history.

A folder with no commit yet (data still being collected) has `commit` None: it does not
predate any rules.
"""
from __future__ import annotations

import json
import pathlib
import subprocess

RULES = "docs/reproduction/RULES.md"
AMENDMENT = "## Round 3 amendment: rule changes"
LEARNING = "learning"           # docs/learning/summary.csv, the learning sweep (claim 2)
ROUND2, ROUND3 = "round 2", "round 3 amendment"


def _git(root: pathlib.Path, *args) -> str:
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True).stdout


def _first(root: pathlib.Path, *args) -> dict:
    """The oldest commit `git log` lists for the arguments: {commit, time (UTC, ISO)}."""
    import datetime
    lines = [x for x in _git(root, "log", "--format=%H %ct", *args).splitlines() if x.strip()]
    if not lines:
        return {"commit": None, "time": None}
    sha, when = lines[-1].split()
    utc = datetime.datetime.fromtimestamp(int(when), datetime.timezone.utc)
    return {"commit": sha, "time": utc.strftime("%Y-%m-%dT%H:%M:%SZ")}


def from_git(root: pathlib.Path) -> dict | None:
    """The provenance of the checkout at `root`, None where there is no full history (not a
    git checkout, or a shallow clone whose first commits are cut off)."""
    try:
        if _git(root, "rev-parse", "--is-shallow-repository").strip() != "false":
            return None
    except (OSError, subprocess.CalledProcessError):
        return None
    rep = root / "docs" / "reproduction"
    folders = {p.parent.name: _first(root, "--diff-filter=A", "--", str(p.relative_to(root)))
               for p in sorted(rep.glob("*/runs.csv"))}
    folders[LEARNING] = _first(root, "--diff-filter=A", "--", "docs/learning/summary.csv")
    rules = {ROUND2: _first(root, "--diff-filter=A", "--", RULES),
             ROUND3: _first(root, "-S", AMENDMENT, "--", RULES)}
    return {"rules": rules, "folders": folders}


def write(root: pathlib.Path, out: pathlib.Path) -> dict | None:
    """provenance.json under `out` from the history at `root`; without a full history the
    committed file is kept as it is."""
    p = from_git(root)
    if p is not None:
        (out / "provenance.json").write_text(json.dumps(p, indent=1) + "\n")
    return p


def load(reproduction: pathlib.Path) -> dict | None:
    path = reproduction / "provenance.json"
    return json.loads(path.read_text()) if path.exists() else None


def before(prov: dict | None, folders, rules: str) -> list | None:
    """The folders first committed before `rules` were (None when the provenance is unknown)."""
    if prov is None or prov["rules"].get(rules, {}).get("time") is None:
        return None
    t = prov["rules"][rules]["time"]
    return sorted(f for f in folders if (prov["folders"].get(f) or {}).get("time") and prov["folders"][f]["time"] < t)
