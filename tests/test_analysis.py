"""mjvar.analysis: the verdict rules of docs/reproduction/RULES.md on synthetic data with
known answers, the behaviour classes on their boundaries, and every committed verdict
re-derived from the committed data."""
from __future__ import annotations

import csv
import json
import math
import pathlib
import re
import shutil

import numpy as np
import pytest

from mjvar.analysis import behaviour as bh
from mjvar.analysis import rules as R
from mjvar.analysis.claims import derive

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _one(a, b, m=None):
    c = R.compare(a, b, R.margin(a) if m is None else m)
    R.adjust([c])
    return c


# ---- two-group comparisons -------------------------------------------------------------------

def test_planted_difference_is_found_and_its_reverse_disagrees():
    rng = np.random.default_rng(1)
    a = 100 + 5 * rng.standard_normal(8)
    b = a[::-1] + 50 + rng.standard_normal(8)
    up = _one(a, b)
    assert R.directional(up) == R.AGREES
    assert 40 < up["delta"] < 60 and up["low"] < up["delta"] < up["high"]
    assert up["method"] == "exact"
    down = _one(b, a, m=up["margin"])
    assert R.directional(down) == R.DISAGREES
    # symmetry: the reversed comparison mirrors the shift and its interval, p unchanged
    assert down["delta"] == pytest.approx(-up["delta"])
    assert (down["low"], down["high"]) == pytest.approx((-up["high"], -up["low"]))
    assert down["p"] == pytest.approx(up["p"])


def test_direction_only_is_symmetric():
    a = [100.0, 130.0, 90.0, 120.0, 80.0]
    b = [x + 20 for x in [100.0, 60.0, 150.0, 95.0, 85.0]]
    up = _one(a, b, m=10.0)
    down = _one(b, a, m=10.0)
    assert up["p"] >= 0.05 and up["delta"] >= 10
    assert R.directional(up) == R.AGREES_DIR
    assert R.directional(down) == R.DISAGREES_DIR


def test_planted_null_with_a_tight_interval():
    rng = np.random.default_rng(2)
    a = 1000 + rng.standard_normal(10)
    b = 1000 + rng.standard_normal(10)
    c = _one(a, b)                      # m = 100, interval about +-1
    assert -c["margin"] < c["low"] and c["high"] < c["margin"]
    assert R.null([c]) == R.AGREES
    assert R.directional(c) == R.NO_DIFFERENCE


def test_null_claim_with_a_wide_interval_is_too_weak_and_a_clear_difference_disagrees():
    rng = np.random.default_rng(3)
    a = 1000 + 300 * rng.standard_normal(5)
    b = a[::-1] + 30 * rng.standard_normal(5)
    wide = _one(a, b, m=50.0)
    assert wide["high"] - wide["low"] > 100 and abs(wide["delta"]) < 50 and wide["p"] >= 0.05
    assert R.null([wide]) == R.TOO_WEAK
    assert R.directional(wide) == R.TOO_WEAK
    far = _one(a[:5], a[:5] + 2000, m=50.0)
    assert R.null([far]) == R.DISAGREES


def test_small_sample_is_too_weak_whatever_the_effect():
    c = _one([1.0, 2.0], [100.0, 200.0, 300.0])
    assert c["method"] == "bootstrap"
    assert R.directional(c) == R.TOO_WEAK and R.null([c]) == R.TOO_WEAK
    assert R.proportion(2, 2)["category"] == R.TOO_WEAK
    # one run in an arm: no interval exists (a bootstrap needs two), and no error either
    one = _one([1.0], [100.0, 200.0, 300.0])
    assert one["delta"] is None and one["n"] == [1, 3] and one["median"] == [1.0, 200.0]
    assert R.directional(one) == R.TOO_WEAK and R.null([one]) == R.TOO_WEAK


def test_holm_matches_a_hand_computed_case():
    # sorted 0.01, 0.03, 0.04 -> 3*0.01 = 0.03, 2*0.03 = 0.06, max(0.06, 1*0.04) = 0.06
    assert R.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert R.holm([0.5, 0.6]) == pytest.approx([1.0, 1.0])
    assert R.holm([0.02]) == [0.02]


def test_mann_whitney_null_distribution_and_the_exact_interval_rank():
    assert R.mwu_null_counts(2, 2) == (1, 1, 2, 1, 1)
    for m, n in ((4, 4), (5, 5), (5, 7), (10, 10)):
        assert sum(R.mwu_null_counts(m, n)) == math.comb(m + n, m)
    # 5 against 5: P(U <= 2) = 4/252 <= 0.025 < P(U <= 3) = 7/252, so [D_(3), D_(23)]
    assert R.moses_rank(5, 5) == 3
    assert R.moses_rank(4, 4) == 1          # 1/70 <= 0.025 < 2/70: min and max of the differences
    assert R.moses_rank(3, 3) == 0          # 1/20 > 0.025: no exact interval, hence the bootstrap
    # the tail agrees with scipy's exact Mann-Whitney p on a sample with U = 2
    from scipy.stats import mannwhitneyu
    a, b = [1.0, 2.0, 3.0, 4.0, 6.5], [5.0, 6.0, 7.0, 8.0, 9.0]
    counts = R.mwu_null_counts(5, 5)
    assert mannwhitneyu(a, b, method="exact").pvalue == pytest.approx(2 * sum(counts[:3]) / 252)


def test_mann_whitney_p_uses_the_normal_approximation_with_ties():
    from scipy.stats import mannwhitneyu
    a, b = [1.0, 2.0, 2.0, 3.0], [2.0, 4.0, 5.0, 6.0]
    assert R.mann_whitney_p(a, b) == pytest.approx(mannwhitneyu(a, b, method="asymptotic").pvalue)
    assert R.mann_whitney_p([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]) == pytest.approx(0.1)
    assert R.mann_whitney_p([1.0, 1.0, 1.0], [1.0, 1.0, 1.0]) == 1.0


def test_hodges_lehmann_interval_covers_the_shift_about_95_percent():
    """Exact interval, 5 against 5: nominal coverage 1 - 2 * 4/252 = 0.968."""
    rng = np.random.default_rng(0)
    hits = 0
    trials = 2000
    for _ in range(trials):
        a = rng.standard_normal(5)
        b = rng.standard_normal(5) + 1.5
        hl = R.hodges_lehmann(a, b)
        hits += hl["low"] <= 1.5 <= hl["high"]
    assert 0.955 <= hits / trials <= 0.98


def test_bootstrap_interval_is_seeded():
    a, b = [1.0, 3.0, 2.0], [5.0, 9.0, 7.0]
    x, y = R.hodges_lehmann(a, b), R.hodges_lehmann(a, b)
    assert x == y and x["method"] == "bootstrap"
    assert x["low"] <= x["delta"] <= x["high"]


def test_several_comparisons_share_a_category_or_are_mixed():
    assert R.common([R.AGREES, R.AGREES]) == R.AGREES
    assert R.common([R.AGREES, R.AGREES_DIR]) == R.MIXED
    assert R.common([R.AGREES, R.NOT_RUN]) == R.AGREES
    assert R.common([R.NOT_RUN]) == R.NOT_RUN


def test_counts_by_clopper_pearson():
    assert R.proportion(10, 10)["category"] == R.AGREES          # interval [0.69, 1]
    assert R.proportion(0, 10)["category"] == R.DISAGREES
    five = R.proportion(5, 5)                                       # [0.478, 1]: not above one half
    assert five["low"] == pytest.approx(0.4782, abs=1e-3) and five["category"] == R.AGREES_DIR
    assert R.proportion(1, 3)["category"] == R.DISAGREES_DIR


def test_chance_level():
    assert R.chance_iv(40) == pytest.approx(41 / 120)
    assert 100 * R.chance_snr(40) == pytest.approx(-2.6, abs=0.05)
    assert 100 * R.chance_snr(500) == pytest.approx(-0.3, abs=0.05)


# ---- behaviour classes ------------------------------------------------------------------------

@pytest.mark.parametrize("length, distance, cls", [
    (99, 40.0, bh.DIVES), (17, 0.1, bh.DIVES), (100, 2.0, bh.WALKS), (100, 1.99, bh.FALLS),
    (999, 0.0, bh.FALLS), (1000, 1.99, bh.STANDS), (1000, -3.0, bh.STANDS), (1000, 2.0, bh.WALKS)])
def test_behaviour_classes_on_their_boundaries(length, distance, cls):
    assert bh.classify(length, distance) == cls


def test_behaviour_rejects_an_impossible_episode():
    with pytest.raises(ValueError, match="1 to 1000 control steps"):
        bh.classify(0, 1.0)
    assert bh.counts([(1000, 0.1), (50, 0.0), (400, 1.0)]) == {bh.WALKS: 0, bh.STANDS: 1, bh.FALLS: 1, bh.DIVES: 1}


# ---- the claims on a synthetic results tree ---------------------------------------------------

HEADER = ROOT / "docs" / "reproduction" / "action_noise_small" / "runs.csv"


def _write(folder: pathlib.Path, rows, extra=()):
    """runs.csv with the committed header (round 1's columns) and the `extra` ones."""
    with open(HEADER) as f:
        cols = next(csv.reader(f)) + list(extra)
    folder.mkdir(parents=True)
    with open(folder / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in cols})


def _run(noise, action, reward, seed, steps, robust, length=1000, distance=10.0):
    return dict(run=f"hopper_{reward}_{noise}_{steps}_seed{seed}", task="hopper", reward=reward, noise=noise,
                init_noise=0.03, action_noise=action, schedule="fixed", episodes=1, seed=seed, max_steps=steps,
                finished=1, steps=steps, best_posteval=1000, posteval_mean=robust, robustness_mean=robust,
                novar_return=robust, novar_length=length, novar_distance_m=distance, robust_0=robust)


def test_claims_over_folders_budgets_and_partial_seeds(tmp_path):
    rep = tmp_path / "reproduction"
    small = [_run("a001", 0.01, rw, s, 5_000_000, 400 + s) for rw in ("ea", "rl") for s in range(5)]
    small += [_run("a03", 0.3, rw, s, 5_000_000, 700 + s) for rw in ("ea", "rl") for s in range(5)]
    _write(rep / "action_noise_small", small)
    # seeds 5-9 of the same conditions in a folder of their own, and 2 seeds at 50 M
    _write(rep / "action_noise_more", [_run("a001", 0.01, "ea", s, 5_000_000, 400 + s) for s in range(5, 10)]
           + [_run("a03", 0.3, "ea", s, 5_000_000, 700 + s) for s in range(5, 10)])
    _write(rep / "action_noise_50m", [_run(n, a, "ea", s, 50_000_000, v + s) for n, a, v in
                                      (("a001", 0.01, 400), ("a03", 0.3, 700)) for s in range(2)]
           + [_run("a001", 0.01, "rl", 0, 50_000_000, 400), _run("a03", 0.3, "rl", 0, 50_000_000, 700)])
    c = {x["number"]: x for x in derive(tmp_path)["claims"]}
    parts = {(p["part"], p["budget"]): p for p in c[5]["parts"]}
    ea5, ea50, rl5 = parts[("hopper, R-EA", "5 M")], parts[("hopper, R-EA", "50 M")], parts[("hopper, R-RL", "5 M")]
    assert ea5["n"] == {"fixed .01": 10, "fixed .3": 10} and ea5["category"] == R.AGREES
    assert rl5["n"] == {"fixed .01": 5, "fixed .3": 5} and rl5["category"] == R.AGREES
    assert ea50["n"] == {"fixed .01": 2, "fixed .3": 2} and ea50["category"] == R.TOO_WEAK
    assert ea50["causes"]["budget"].startswith("not a cause")
    assert parts[("hopper, R-RL", "50 M")]["category"] == R.TOO_WEAK   # one seed: too weak, no error
    # claim 8 (no difference without variations planted? no: the same values) and claim 6's
    # behaviour counts come from the same runs
    six = {p["budget"]: p for p in c[6]["parts"]}
    assert six["5 M"]["behaviour"]["fixed .3"] == {bh.WALKS: 5, bh.STANDS: 0, bh.FALLS: 0, bh.DIVES: 0}
    assert c[1]["parts"][0]["category"] == R.NOT_RUN


def test_a_too_weak_verdict_names_the_budget_when_the_paper_budget_decides(tmp_path):
    rep = tmp_path / "reproduction"
    rows = [_run("a001", 0.01, "rl", s, 5_000_000, v) for s, v in enumerate((400, 700, 500, 650, 560))]
    rows += [_run("a03", 0.3, "rl", s, 5_000_000, v) for s, v in enumerate((410, 690, 520, 640, 555))]
    rows += [_run("a001", 0.01, "rl", s, 50_000_000, 400 + s) for s in range(5)]
    rows += [_run("a03", 0.3, "rl", s, 50_000_000, 900 + s) for s in range(5)]
    _write(rep / "x", rows)
    six = {p["budget"]: p for p in next(x for x in derive(tmp_path)["claims"] if x["number"] == 6)["parts"]}
    assert six["50 M"]["category"] == R.AGREES
    assert six["5 M"]["category"] in (R.TOO_WEAK, R.NO_DIFFERENCE)
    assert six["5 M"]["causes"]["budget"].startswith("explains it")
    assert six["5 M"]["cause"].startswith("budget explains it")

def test_the_sample_size_block_judges_a_part_on_seeds_0_4_and_on_all_its_seeds(tmp_path):
    """Seeds 0-4 planted to overlap (claim 5, R-EA: direction only) and seeds 5-9 to separate
    (agrees on all ten): the block shows both verdicts with their effects, names the change,
    and leaves out a part with seeds 0-4 only (R-RL)."""
    rep = tmp_path / "reproduction"
    lo, hi = (400, 700, 500, 650, 560), (520, 800, 620, 760, 680)
    rows = [_run("a001", 0.01, "ea", s, 5_000_000, v) for s, v in enumerate(lo)]
    rows += [_run("a03", 0.3, "ea", s, 5_000_000, v) for s, v in enumerate(hi)]
    rows += [_run(n, a, "rl", s, 5_000_000, v + s) for n, a, v in (("a001", 0.01, 400), ("a03", 0.3, 700))
             for s in range(5)]
    _write(rep / "action_noise_small", rows)
    _write(rep / "action_noise_more", [_run("a001", 0.01, "ea", s, 5_000_000, 400 + s) for s in range(5, 10)]
           + [_run("a03", 0.3, "ea", s, 5_000_000, 900 + s) for s in range(5, 10)])
    out = derive(tmp_path)
    ss = [e for e in out["causes"]["sample_size"] if e["claim"] == 5]
    assert [e["part"] for e in ss] == ["hopper, R-EA"]
    (e,) = ss
    assert e["seeds"] == list(range(10))
    assert e["first_seeds"]["category"] == R.AGREES_DIR and e["all_seeds"]["category"] == R.AGREES
    assert e["first_seeds"]["n"] == {"fixed .01": 5, "fixed .3": 5} and e["all_seeds"]["n"] == {"fixed .01": 10, "fixed .3": 10}
    (c5,), (ca,) = e["first_seeds"]["comparisons"], e["all_seeds"]["comparisons"]
    assert c5["delta"] == pytest.approx(120) and c5["p_holm"] >= 0.05 and ca["p_holm"] < 0.05
    five = next(p for c in out["claims"] if c["number"] == 5 for p in c["parts"] if p["part"] == "hopper, R-EA")
    assert five["category"] == R.AGREES and "causes" not in five     # an agreeing part names no cause ...
    from mjvar.analysis.tables import sample_size_table
    text = "\n".join(sample_size_table(out["causes"]["sample_size"]))
    assert "| 5 | hopper, R-EA | 5 M | fixed .3 vs fixed .01 | 5 / 5 → 10 / 10 |" in text   # ... the block shows it
    assert "claim 5 hopper, R-EA, 5 M: agrees (direction only) → agrees" in text
    assert "hopper, R-RL" not in text
    assert sample_size_table([])[-1].startswith("not measured yet")


def test_the_data_tables_show_a_folders_runs_with_those_of_its_added_seeds(tmp_path):
    """Experiment 3's data table counts seeds 0-4 (action_noise_small, IV on) and 5-9
    (action_noise_seeds5_9, IV off) together; its SNR column says it has the IV-on runs only."""
    from mjvar.analysis.descriptive import data_tables, numbers
    rep = tmp_path / "reproduction"
    arms = [(rw, n, a, v) for rw in ("ea", "rl") for n, a, v in (("a001", 0.01, 400), ("a03", 0.3, 700))]
    _write(rep / "action_noise_small", [dict(_run(n, a, rw, s, 5_000_000, v + s), iv_mean=0.3, snr_mean=0.1, wall_s=1)
                                        for rw, n, a, v in arms for s in range(5)])
    _write(rep / "action_noise_seeds5_9", [dict(_run(n, a, rw, s, 5_000_000, v + s), wall_s=1)
                                           for rw, n, a, v in arms for s in range(5, 10)])
    # the added seeds are found by their conditions, not by their folder's name; a folder
    # of another budget, or of seeds the folder already has, adds nothing
    _write(rep / "any_name", [dict(_run(n, a, rw, s, 5_000_000, v + s), wall_s=1)
                              for rw, n, a, v in arms for s in (10, 11)])
    _write(rep / "other_budget", [dict(_run(n, a, rw, s, 50_000_000, v + s), wall_s=1)
                                  for rw, n, a, v in arms for s in (12, 13)])
    _write(rep / "same_seeds", [dict(_run(n, a, rw, s, 5_000_000, v + s), wall_s=1)
                                for rw, n, a, v in arms for s in (0, 14)])
    from mjvar.analysis.descriptive import more_seeds
    assert more_seeds(tmp_path, "action_noise_small") == ("action_noise_seeds5_9", "any_name")
    for extra in ("any_name", "other_budget", "same_seeds"):
        shutil.rmtree(rep / extra)
    c = numbers(tmp_path)
    cond = c["action_noise_hopper"]["rl"]["conditions"]
    assert cond["a001"]["posteval"]["n"] == 10 and cond["a001"]["posteval"]["median"] == pytest.approx(404.5)
    assert cond["a03"]["snr_percent"]["n"] == 5
    assert c["action_noise_hopper"]["rl"]["tests"]["a03_vs_a001_posteval_mean"]["n"] == [10, 10]
    table = data_tables(c)["action_noise_hopper_rl"]
    assert "| fixed .3 | 10 | 704 (700-709) |" in table and "(5 IV-on runs)" in table
    assert [w["sweep"] for w in c["what_ran"]] == ["action_noise_small", "action_noise_seeds5_9"]   # folders stay apart here


def _posture_run(seed, dist, iv, snr, posteval):
    return dict(run=f"hopper_ea_init0.1_seed{seed}", task="hopper", reward="ea", init_noise=0.1, action_noise=0.01,
                schedule="fixed", episodes=1, seed=seed, max_steps=5_000_000, finished=1, steps=5_000_000,
                best_posteval=posteval, iv_mean=iv, snr_mean=snr, posteval_mean=posteval, robustness_mean=posteval,
                novar_return=posteval, novar_length=1000, novar_distance_m=10.0, robust_0=posteval)


def test_gaussian_posture_runs_are_told_apart_by_their_evaluation_file(tmp_path):
    """runs.csv written before `init_dist` was a column: the distribution comes from the
    run's evaluation file, so Gaussian runs are never pooled with uniform ones."""
    rep = tmp_path / "reproduction"
    _write(rep / "posture_small", [_posture_run(s, "uniform", 0.21 + 0.001 * s, 0.36 - 0.003 * s, 1300 + s)
                                   for s in range(5)])
    _write(rep / "posture_gauss_small", [_posture_run(s, "gaussian", 0.25 + 0.001 * s, 0.25 - 0.003 * s, 1200 + s)
                                         for s in range(5)])
    (rep / "posture_gauss_small" / "evaluations").mkdir()
    for s in range(5):
        (rep / "posture_gauss_small" / "evaluations" / f"hopper_ea_init0.1_seed{s}.json").write_text(
            json.dumps({"post_evaluation": {"init_dist": "gaussian"}}))
    from mjvar.analysis.data import load_runs
    runs = load_runs(rep)
    assert sorted(r["init_dist"] for r in runs) == ["gaussian"] * 5 + ["uniform"] * 5
    pd = derive(tmp_path)["causes"]["posture_distribution"]
    assert len(pd) == 1 and pd[0]["snr"]["n"] == [5, 5]
    assert pd[0]["snr"]["delta"] == pytest.approx(-0.11) and pd[0]["snr"]["p"] < 0.05
    assert pd[0]["toward_paper"] == R.AGREES      # 0.35 -> 0.24, toward the paper's 0.25


def _humanoid_run(seed, posture, posteval, length, distance):
    return dict(run=f"humanoid_ea_init{posture}_seed{seed}", task="humanoid", reward="ea", init_noise=posture,
                action_noise=0.01, schedule="fixed", episodes=1, seed=seed, max_steps=10_000_000, finished=1,
                steps=10_000_000, best_posteval=posteval, posteval_mean=posteval, robustness_mean=posteval,
                novar_return=posteval, novar_length=length, novar_distance_m=distance, robust_0=posteval)


def test_the_humanoid_settings_cause_reads_the_reward_weights_from_the_evaluation_files(tmp_path):
    rep = tmp_path / "reproduction"
    paper = [_humanoid_run(s, p, 100 + s, 110, 1.0) for p in (0.1, 0.03) for s in range(5)]
    _write(rep / "posture_small", paper)
    authors = [_humanoid_run(s, 0.1, 150 + s, 120, 1.0) for s in range(5)]
    authors += [_humanoid_run(s, 0.03, 900 + s, 1000, 12.0) for s in range(5)]
    _write(rep / "posture_authors", authors)
    (rep / "posture_authors" / "evaluations").mkdir()
    for r in authors:
        (rep / "posture_authors" / "evaluations" / f"{r['run']}.json").write_text(json.dumps(
            {"reward_alive": 1.0, "reward_stall": 0.0, "post_evaluation": {"init_dist": "uniform"}}))
    three = next(c for c in derive(tmp_path)["claims"] if c["number"] == 3)
    (part,) = [p for p in three["parts"] if p["part"] == "humanoid, R-EA"]
    # the paper's settings alone (the authors' runs are another condition, not pooled)
    assert part["n"] == {"posture 0.1": 5, "posture 0.03": 5} and part["median"]["posture 0.03"] == 102
    assert part["category"] == R.NO_DIFFERENCE
    assert part["causes"]["Humanoid settings"].startswith("explains it")
    assert part["cause"].startswith("Humanoid settings explains it")


def test_a_cause_whose_redo_is_too_weak_is_too_weak_to_tell_not_ruled_out(tmp_path):
    """Two runs an arm with the authors' settings: the redo of claim 3 is too weak, so the
    Humanoid settings neither explain the verdict nor are ruled out."""
    rep = tmp_path / "reproduction"
    _write(rep / "posture_small", [_humanoid_run(s, p, 100 + s, 110, 1.0) for p in (0.1, 0.03) for s in range(5)])
    authors = [dict(_humanoid_run(s, p, 900 + s, 1000, 12.0), hidden=64, reward_alive=1.0, reward_stall=0.0)
               for p in (0.1, 0.03) for s in range(2)]
    _write(rep / "humanoid_authors_small", authors, extra=("hidden", "reward_alive", "reward_stall"))
    three = next(c for c in derive(tmp_path)["claims"] if c["number"] == 3)
    (part,) = [p for p in three["parts"] if p["part"] == "humanoid, R-EA"]
    assert part["causes"]["Humanoid settings"].startswith("too weak to tell")
    assert "too weak to tell: Humanoid settings" in part["cause"]


def test_the_humanoid_settings_block_finds_a_planted_picture_and_keeps_the_settings_apart(tmp_path):
    """The authors' settings (64 hidden units, alive 1.0, no stall) planted to walk at 0.03 in
    6/6 runs and in none at 0.1, the paper's to fall at both: the block gives the paper's
    picture "agrees" for the authors' runs only, each group from its own runs."""
    rep = tmp_path / "reproduction"
    _write(rep / "posture_small", [_humanoid_run(s, p, 100 + s, 110, 1.0) for p in (0.1, 0.03) for s in range(6)])
    authors = [dict(_humanoid_run(s, 0.1, 150 + s, 120, 1.0), hidden=64, reward_alive=1.0, reward_stall=0.0)
               for s in range(6)]
    authors += [dict(_humanoid_run(s, 0.03, 900 + s, 1000, 12.0), hidden=64, reward_alive=1.0, reward_stall=0.0)
                for s in range(6)]
    _write(rep / "humanoid_authors_small", authors, extra=("hidden", "reward_alive", "reward_stall"))
    hs = {e["settings"]: e for e in derive(tmp_path)["causes"]["humanoid_settings"]}
    assert set(hs) == {"paper's", "authors'"}
    a, p = hs["authors'"], hs["paper's"]
    assert a["hidden"] == [64] and p["hidden"] == [250]
    assert a["arms"]["posture 0.03"]["behaviour"][bh.WALKS] == 6 and a["arms"]["posture 0.1"]["behaviour"][bh.WALKS] == 0
    assert a["shares"]["walks at 0.03"]["category"] == R.AGREES and a["picture"] == R.AGREES
    assert a["posteval_category"] == R.AGREES and a["posteval"]["delta"] == pytest.approx(750)
    assert p["shares"]["walks at 0.03"]["category"] == R.DISAGREES and p["picture"] == R.MIXED
    assert p["arms"]["posture 0.03"]["posteval_median"] == pytest.approx(102.5)
    from mjvar.analysis.tables import humanoid_settings_table
    text = "\n".join(humanoid_settings_table(list(hs.values())))
    assert "| authors' | 64 | 10 M | posture 0.03 | 6 | 6/0/0/0 |" in text and "not measured yet" not in text


# ---- the round-3 amendment (RULES.md A1-A9) -----------------------------------------------------

def test_no_gain_is_one_sided_a_significant_loss_agrees_and_a_gain_disagrees():
    """A5: round 2's two-sided null rule made a significant loss disagree with "no gain";
    the one-sided rule agrees with it, disagrees with a significant gain, and has both
    direction-only categories."""
    rng = np.random.default_rng(3)
    a = 1000 + 10 * rng.standard_normal(10)
    loss, gain = _one(a, a - 300 + rng.standard_normal(10)), _one(a, a + 300 + rng.standard_normal(10))
    assert loss["p_holm"] < 0.05 and R.null([loss]) == R.DISAGREES       # round 2
    assert R.no_gain(loss) == R.AGREES and R.no_gain_all([loss]) == R.AGREES
    assert R.no_gain(gain) == R.DISAGREES
    wide = [100.0, 900.0, 300.0, 700.0, 500.0]
    up = _one(wide, [x + 150 for x in wide[::-1]], m=100.0)
    down = _one(wide, [x - 150 for x in wide[::-1]], m=100.0)
    assert up["p_holm"] >= 0.05 and R.no_gain(up) == R.DISAGREES_DIR
    assert down["high"] >= 100 and R.no_gain(down) == R.AGREES_DIR
    # a part: any disagreement decides; agreement needs every comparison
    assert R.no_gain_all([_one(a, a - 300), _one(a, a + 300)]) == R.DISAGREES
    assert R.no_gain_all([_one(a, a - 300), down]) == R.AGREES_DIR
    assert R.no_gain_all([_one(wide, wide[::-1], m=100.0)]) == R.TOO_WEAK


def test_signed_rank_distribution_and_the_one_sample_interval():
    import itertools
    for n in (1, 4, 7):
        brute = [0] * (n * (n + 1) // 2 + 1)
        for signs in itertools.product((0, 1), repeat=n):
            brute[sum(r for r, s in zip(range(1, n + 1), signs) if s)] += 1
        assert list(R.signed_rank_null_counts(n)) == brute
    assert R.signed_rank_rank(5) == 0 and R.signed_rank_rank(6) == 1 and R.signed_rank_rank(10) == 9
    rng = np.random.default_rng(4)
    cover = 0
    for _ in range(400):
        x = 2.0 + rng.standard_normal(10)
        c = R.hodges_lehmann_one(x)
        assert c["method"] == "exact" and c["low"] <= c["delta"] <= c["high"]
        cover += c["low"] <= 2.0 <= c["high"]
    assert 0.92 <= cover / 400 <= 0.99
    five = R.hodges_lehmann_one([1.3, 1.5, 1.9, 2.0, 1.7])
    assert five["method"] == "bootstrap" and five == R.hodges_lehmann_one([1.3, 1.5, 1.9, 2.0, 1.7])


def test_claim_9_can_fail_one_run_at_chance_is_enough():
    """A7: five runs above chance agree (one-sided p = 1/32); one of them below chance and
    the claim no longer agrees, although evolution still 'progresses' (round 2's test)."""
    ch = R.chance_snr(40)
    above = R.one_sample([ch + d for d in (0.01, 0.02, 0.015, 0.03, 0.025)], ch, 0.0)
    assert above["p_greater"] == pytest.approx(1 / 32) and above["p"] == pytest.approx(1 / 16)
    assert R.above(above) == R.AGREES
    one_low = R.one_sample([ch + d for d in (-0.01, 0.02, 0.015, 0.03, 0.025)], ch, 0.0)
    assert R.above(one_low) == R.AGREES_DIR
    below = R.one_sample([ch - d for d in (0.01, 0.02, 0.015, 0.03, 0.025)], ch, 0.0)
    assert R.above(below) == R.DISAGREES
    assert R.above(R.one_sample([ch + 0.01, ch + 0.02], ch, 0.0)) == R.TOO_WEAK


def _fixed06(seed, reward, snr, iv_on=True):
    r = _run("a06", 0.6, reward, seed, 5_000_000, 500 + seed)
    return dict(r, run=r["run"] + ("_iv" if iv_on else ""), best_posteval=900 + seed,
                snr_mean=snr if iv_on else "", iv_mean=0.33 if iv_on else "")


def test_claim_9_is_decided_on_snr_against_chance_beside_round_2s_progress(tmp_path):
    rep = tmp_path / "reproduction"
    ch = R.chance_snr(40)
    rows = [_fixed06(s, "ea", ch + 0.01 * (s + 1)) for s in range(5)]
    rows += [_fixed06(s, "rl", ch + (0.01 if s else -0.005) * (s + 1)) for s in range(5)]
    rows += [_run("a03", 0.3, rw, s, 5_000_000, 700) for rw in ("ea", "rl") for s in range(5)]
    _write(rep / "action_noise_small", rows)
    with open(rep / "action_noise_small" / "curves.csv", "w") as f:
        f.write("run,generation,steps,best_posteval,iv\n")
        for r in rows:
            f.write(f"{r['run']},1,1000,10.0,\n")
    out = derive(tmp_path)
    nine = {p["part"]: p for p in next(c for c in out["claims"] if c["number"] == 9)["parts"]}
    assert nine["hopper, R-EA"]["category"] == R.AGREES and nine["hopper, R-EA"]["n"] == {"fixed .6 (IV on)": 5}
    rl = nine["hopper, R-RL"]
    assert rl["category"] == R.AGREES_DIR                         # one run below chance
    assert rl["round2"]["category"] == R.AGREES and rl["progress"]["category"] == R.AGREES   # progress cannot fail
    changed = [(e["claim"], e["label"]) for e in out["amendment"]["changed"]]
    assert (9, "hopper, R-RL") in changed and (9, "hopper, R-EA") not in changed
    from mjvar.analysis.tables import amendment_table, glance
    assert "| 9 | hopper, R-RL | 5 M | A7 | agrees (" in amendment_table(out)
    assert "agrees at 0.1x the paper's budget" in glance(out).split("| 9 |")[1].split("\n")[0]   # round 2's beside


def _iv_run(task, seed, iv, snr=0.1):
    return dict(run=f"{task}_ea_iv_seed{seed}", task=task, reward="ea", init_noise=0.1, action_noise=0.01,
                schedule="fixed", episodes=1, seed=seed, max_steps=1_000_000, finished=1, steps=1_000_000,
                best_posteval=100, iv_mean=iv, snr_mean=snr, posteval_mean=100, robustness_mean=100,
                novar_return=100, novar_length=1000, novar_distance_m=1.0, robust_0=100)


def test_claim_1_is_decided_robot_by_robot_and_the_pooled_grouping_is_round_2s(tmp_path):
    """A2: Walker2d far above the other three and the Humanoid among them: pooled (round 2)
    the grouping agrees, robot by robot it is mixed; A3: the Hopper's SNR against 25 %."""
    iv = {"hopper": 0.20, "halfcheetah": 0.26, "ant": 0.24, "walker2d": 0.40, "humanoid": 0.25}
    _write(tmp_path / "reproduction" / "iv_order_short",
           [_iv_run(t, s, v + 0.003 * s, snr=0.25 + 0.2 + 0.01 * s) for t, v in iv.items() for s in range(4)])
    out = derive(tmp_path)
    one = next(c for c in out["claims"] if c["number"] == 1)
    (s1,) = [p for p in one["parts"] if p["statement"] == 0]
    cats = {c["label"].split(" vs ")[0]: c["category"] for c in s1["comparisons"]}
    assert cats == {"walker2d": R.AGREES, "humanoid": R.TOO_WEAK} and s1["category"] == R.MIXED
    assert s1["pooled"]["category"] == R.AGREES and s1["round2"]["category"] == R.AGREES
    assert one["verdict_round2"]["0"] != one["verdict"]["0"]
    hop = next(p for p in one["parts"] if p["statement"] == 1 and p["task"] == "hopper")
    assert hop["comparisons"][0]["delta"] == pytest.approx(0.215) and hop["category"] == R.DISAGREES_DIR
    assert hop["round2"]["category"] == R.NOT_JUDGED


def test_claim_6_is_decided_on_the_standard_post_evaluation(tmp_path):
    """A4: the post-evaluation (posture 0.03) says fixed .3 is better, the robustness test's
    first set (posture 0.1) says it is worse: the verdict follows the post-evaluation, round
    2's metric is beside."""
    rep = tmp_path / "reproduction"
    rows = [dict(_run("a001", 0.01, "rl", s, 5_000_000, 400 + s), robust_0=900 + s) for s in range(5)]
    rows += [dict(_run("a03", 0.3, "rl", s, 5_000_000, 800 + s), robust_0=300 + s) for s in range(5)]
    _write(rep / "action_noise_small", rows)
    (six,) = next(c for c in derive(tmp_path)["claims"] if c["number"] == 6)["parts"]
    assert six["column"] == "posteval_mean" and six["category"] == R.AGREES
    assert six["robust_0"]["category"] == R.DISAGREES and six["round2"]["category"] == R.DISAGREES
    assert six["walks"]["walks"] == {"fixed .01": 5, "fixed .3": 5} and six["walks"]["fisher_p"] == 1.0


def test_which_verdicts_rest_on_data_older_than_their_rules(tmp_path):
    """A1: a part lists the folders committed before the rules that judge it."""
    from mjvar.analysis import provenance as P
    prov = {"rules": {P.ROUND2: {"commit": "b", "time": "2026-12-17T12:00:00Z"},
                      P.ROUND3: {"commit": "c", "time": "2026-12-25T12:00:00Z"}},
            "folders": {"old": {"commit": "a", "time": "2026-12-14T00:00:00Z"},
                        "mid": {"commit": "d", "time": "2026-12-20T00:00:00Z"},
                        "new": {"commit": None, "time": None}}}
    assert P.before(prov, ["old", "mid", "new"], P.ROUND2) == ["old"]
    assert P.before(prov, ["old", "mid", "new"], P.ROUND3) == ["mid", "old"]
    assert P.before(None, ["old"], P.ROUND2) is None
    rep = tmp_path / "reproduction"
    _write(rep / "old", [_run(n, a, "ea", s, 5_000_000, v + s) for n, a, v in (("a001", 0.01, 400), ("a03", 0.3, 700))
                         for s in range(5)])
    (rep / "provenance.json").write_text(json.dumps(prov))
    out = derive(tmp_path)
    five = next(p for c in out["claims"] if c["number"] == 5 for p in c["parts"])
    assert five["judged_by"] == P.ROUND2 and five["folders_before_rules"] == ["old"]
    assert any(e["claim"] == 5 for e in out["amendment"]["on_earlier_data"])


def test_the_committed_provenance_is_the_historys():
    """docs/reproduction/provenance.json is what `git log` says (a data folder committed
    since the file was written fails here: run scripts/reproduction.py claims again)."""
    from mjvar.analysis import provenance as P
    now = P.from_git(ROOT)
    if now is None:
        pytest.skip("no full git history here (not a checkout, or a shallow clone)")
    committed = json.loads((ROOT / "docs" / "reproduction" / "provenance.json").read_text())
    assert now == committed, "docs/reproduction/provenance.json is stale: run scripts/reproduction.py claims"


LABELED_SECTIONS = ("## The rules", "## Round 1's verdicts")   # where labels are defined or round 1's are quoted
LABEL = re.compile(r"\b(agrees|disagrees|too weak|mixed)\b")
STAT = re.compile(r"Δ\s*[−+-]?\d|\bp\s*[=<≤]?\s*[01]?\.\d|\bp\s+\d")


def hand_prose(doc: str) -> str:
    """REPRODUCTION.md without its generated blocks and the sections that define labels."""
    doc = re.sub(r"<!-- claims:(\w+) -->.*?<!-- /claims:\1 -->", "", doc, flags=re.S)
    keep, skip = [], False
    for line in doc.splitlines():
        if line.startswith("## "):
            skip = line.startswith(LABELED_SECTIONS)
        if not skip:
            keep.append(line)
    return "\n".join(keep)


def test_the_prose_states_no_verdict_effect_or_p_by_hand():
    """A8: sentences with a verdict label, an effect or a p are generated from claims.json;
    the hand-written prose of REPRODUCTION.md has none (round 2's file had, and went stale)."""
    prose = hand_prose((ROOT / "REPRODUCTION.md").read_text())
    assert not LABEL.findall(prose), [m.group(0) for m in LABEL.finditer(prose)][:5]
    assert not STAT.findall(prose), [prose[max(0, m.start() - 40):m.end() + 20] for m in STAT.finditer(prose)][:5]
    old = "the picture is the paper's: at fixed .3, 3/5 walk (Δ +690 [-294, 1445], p 0.69), agrees (direction only)"
    assert LABEL.findall(hand_prose(old)) and STAT.findall(hand_prose(old))


def test_committed_figures_are_at_least_150_dpi():
    from PIL import Image
    pngs = sorted((ROOT / "docs" / "reproduction").glob("*.png"))
    assert pngs
    for png in pngs:
        dpi = Image.open(png).info.get("dpi", (0, 0))
        assert min(dpi) >= 149.9, f"{png.name}: {dpi} dpi"


# ---- the committed verdicts --------------------------------------------------------------------

def test_committed_verdicts_follow_from_the_committed_data():
    """claims.json is what the rules give on the committed data: a stale claims.json (or a
    REPRODUCTION.md table regenerated from it) fails here."""
    committed = json.loads((ROOT / "docs" / "reproduction" / "claims.json").read_text())
    assert json.loads(json.dumps(derive(ROOT / "docs"))) == committed
    doc = (ROOT / "REPRODUCTION.md").read_text()
    from mjvar.analysis.tables import (amendment_table, causes_table, claim6_prose, glance, iv_prose,
                                       provenance_table, ten_seeds, verdict_table)
    for table in (glance, amendment_table, provenance_table, verdict_table, causes_table, ten_seeds, claim6_prose,
                  iv_prose):
        assert table(committed) in doc, f"REPRODUCTION.md's {table.__name__} is stale: run scripts/reproduction.py claims"


def test_collect_writes_the_posture_distribution_and_hidden_units(tmp_path):
    """A real tiny run (Gaussian posture noise, 8 hidden units) through `collect`: runs.csv
    names both, and mjvar.analysis reads them back (no pooling with the paper's uniform,
    50-unit runs)."""
    import subprocess
    import sys
    from test_evaluate import OVERRIDES, make_run
    from mjvar.analysis.data import read_folder
    make_run(tmp_path / "sweep" / "hopper_ea_gauss", OVERRIDES + ["noise.init_dist=gaussian"])
    out = tmp_path / "results"
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "reproduction.py"), "collect",
                        f"sweep={tmp_path / 'sweep'}", f"out={out}"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with open(out / "runs.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert (row["init_dist"], row["hidden"], row["finished"]) == ("gaussian", "8", "1")
    assert (row["reward_alive"], row["reward_stall"]) == ("", "")      # the reward set's own weights
    (run,) = read_folder(out)
    assert (run["init_dist"], run["hidden"]) == ("gaussian", 8.0)
    assert bh.classify(run["novar_length"], run["novar_distance_m"]) in bh.CLASSES
