"""The sweep report (`python -m mjvar.report`): figures, tables and statistical tests.

The module's sweep is real and tiny: `python -m mjvar.train -m` over Hopper, both reward
sets, two action-noise conditions (0.01, 0.3) and two seeds (8 runs of 3000 steps, 6
individuals, 8 hidden units) into pytest's tmp dir, then `mjvar.evaluate sweep=...`.
"""
import csv
import itertools
import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
import scipy.stats

from mjvar.apps import evaluate as E
from mjvar.evaluation import protocol as P
from mjvar.apps import report as R
from mjvar.analysis import report_figures as RF
from mjvar.analysis import stats
from mjvar.analysis import sweep as S

REPO = pathlib.Path(__file__).resolve().parents[1]
TINY = ["es.max_steps=3000", "es.pop_size=6", "task.hidden=8", "log.console=false", "parallel.workers=1"]


def run_module(module, *args, timeout=300):
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    return subprocess.run([sys.executable, "-m", module, *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    sweep_dir = tmp_path_factory.mktemp("report") / "multirun"
    proc = run_module("mjvar.train", "-m", "task=hopper", "reward=ea,rl", "noise.action=0.01,0.3",
                      "es.seed=0,1", *TINY, f"hydra.sweep.dir={sweep_dir}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert len(P.find_runs(sweep_dir)) == 8
    assert E.main([f"sweep={sweep_dir}", "tensorboard=false"]) == 0
    return sweep_dir


@pytest.fixture(scope="module")
def report(sweep):
    return R.make_report([sweep])


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ---- outputs ---------------------------------------------------------------------------------------

def test_report_writes_every_figure_as_png_and_pdf_and_every_table(sweep, report):
    out = sweep / "report"                       # the default out=
    assert report["out"] == out
    for name in RF.FIGURES:
        png, pdf = out / f"{name}.png", out / f"{name}.pdf"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert pdf.read_bytes()[:5] == b"%PDF-", pdf
        assert png.stat().st_size < 400_000
    for table in R.TABLES:
        assert (out / table).is_file(), table
    md = (out / "report.md").read_text()
    for name in RF.FIGURES:
        assert f"]({name}.png)" in md
    assert "Kruskal-Wallis" in md and "| task | reward | measure |" in md
    assert report["warnings"] == []


def test_conditions_are_the_overrides_other_than_task_reward_and_seed(sweep, report):
    assert report["conditions"] == ["noise.action=0.01", "noise.action=0.3"]
    perf = read_csv(sweep / "report" / "performance.csv")
    assert len(perf) == 8
    groups = {}
    for r in perf:
        groups.setdefault((r["task"], r["reward"], r["condition"]), []).append(int(r["seed"]))
    assert groups == {(t, w, c): [0, 1] for t, w, c in itertools.product(
        ["hopper"], ["ea", "rl"], ["noise.action=0.01", "noise.action=0.3"])}
    for r in perf:                                # each row is its run's evaluation.json
        ev = json.loads((pathlib.Path(r["run"]) / "evaluation.json").read_text())
        assert float(r["posteval_mean"]) == ev["post_evaluation"]["mean"]
        assert float(r["robustness_mean"]) == ev["robustness"]["overall_mean"]
        assert float(r["robustness_0.55"]) == ev["robustness"]["mean"][-1]


def test_equal_condition_values_written_differently_are_one_condition():
    runs = [S.Run(path=pathlib.Path(f"r{i}"), config={"task": {"name": "hopper"}, "reward": {"name": "ea"},
                                                      "noise": {"action": 0.3}, "es": {"seed": i, "max_steps": 3000}},
                  overrides=[f"noise.action={spelled}", "es.max_steps=3000", f"es.seed={i}", "log.console=false"])
            for i, spelled in enumerate(["0.3", "0.30", "3e-1"])]
    common = S.assign_conditions(runs)
    assert {r.condition for r in runs} == {()}
    assert common == [("es.max_steps", "3000"), ("noise.action", "0.3")]


def test_a_config_group_choice_is_a_condition_by_its_name_and_iv_enabled_is_not_one():
    noise = {"a03": {"init": 0.03, "action": 0.3}, "inc_ep055": {"init": 0.03, "action": 0.01}}
    runs = [S.Run(path=pathlib.Path(f"r{i}"), config={"task": {"name": "hopper"}, "reward": {"name": "ea"}, "es": {"seed": 0},
                                                      "noise": noise[n], "iv": {"enabled": n == "a03"}},
                  overrides=[f"noise={n}", "+experiment=action_noise", "scale=small", "es.seed=0"]
                  + ([] if n == "a03" else ["iv.enabled=false"]))
            for i, n in enumerate(["a03", "inc_ep055"])]
    common = S.assign_conditions(runs)
    assert [r.condition for r in runs] == [(("noise", "a03"),), (("noise", "inc_ep055"),)]
    assert common == [("experiment", "action_noise")]


def test_iv_summary_is_the_mean_over_generations_then_over_replications(sweep, report):
    rows = read_csv(sweep / "report" / "iv_summary.csv")
    assert len(rows) == 4
    perf = read_csv(sweep / "report" / "performance.csv")
    for row in rows:
        runs = [pathlib.Path(p["run"]) for p in perf
                if (p["task"], p["reward"], p["condition"]) == (row["task"], row["reward"], row["condition"])]
        per_run = [np.mean([json.loads(line)["iv"] for line in (r / "progress.jsonl").read_text().splitlines()])
                   for r in runs]
        assert int(row["replications"]) == 2
        assert float(row["iv_mean"]) == pytest.approx(np.mean(per_run))
        assert float(row["iv_std"]) == pytest.approx(np.std(per_run, ddof=1))
        assert 0 < float(row["iv_mean"]) < 1


# ---- statistics -----------------------------------------------------------------------------------

def test_kruskal_wallis_table_equals_scipy_on_the_same_data(sweep, report):
    perf = read_csv(sweep / "report" / "performance.csv")
    kw = read_csv(sweep / "report" / "kruskal_wallis.csv")
    assert {(r["reward"], r["measure"]) for r in kw} == {("ea", "posteval"), ("ea", "robustness"),
                                                         ("rl", "posteval"), ("rl", "robustness")}
    column = {"posteval": "posteval_mean", "robustness": "robustness_mean"}
    for row in kw:
        groups = {}
        for p in perf:
            if (p["task"], p["reward"]) == (row["task"], row["reward"]):
                groups.setdefault(p["condition"], []).append(float(p[column[row["measure"]]]))
        expected = scipy.stats.kruskal(*groups.values())
        assert int(row["df"]) == len(groups) - 1 == 1
        assert int(row["n"]) == 4
        assert float(row["H"]) == pytest.approx(expected.statistic, rel=1e-12)
        assert float(row["p"]) == pytest.approx(expected.pvalue, rel=1e-12)
    # two conditions: no pairwise tests, but the table exists with its header
    assert read_csv(sweep / "report" / "pairwise.csv") == []
    assert (sweep / "report" / "pairwise.csv").read_text().startswith("task,reward,measure,condition_a")


def _average_ranks(values):
    """1-based ranks, ties given their average (the test's own, not scipy's)."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    ranks, i = [0.0] * len(values), 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for t in order[i:j + 1]:
            ranks[t] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def _kruskal_by_hand(groups):
    """H = 12 / (N (N+1)) sum R_i^2 / n_i - 3 (N+1), over the tie correction."""
    pooled = [float(x) for g in groups for x in g]
    ranks, n, at, total = _average_ranks(pooled), len(pooled), 0, 0.0
    for g in groups:
        total += sum(ranks[at:at + len(g)]) ** 2 / len(g)
        at += len(g)
    h = 12 / (n * (n + 1)) * total - 3 * (n + 1)
    ties = sum(t ** 3 - t for t in (pooled.count(v) for v in set(pooled)))
    return h / (1 - ties / (n ** 3 - n))


# (groups, H by hand): 27/7 is the textbook 2 x 3 case without ties
KW_CASES = [([[1, 2, 3], [4, 5, 6]], 27 / 7),
            ([[1, 1, 2], [2, 3, 3]], None),
            ([[0.5, 2.0], [1.0, 3.0, 3.0], [4.0]], None),
            ([[7, 1, 3], [], [2, 2, 9, 4]], None)]   # an empty group is dropped


@pytest.mark.parametrize("case", range(len(KW_CASES)))
def test_kruskal_wallis_is_the_tie_corrected_h_with_its_chi_square_p(case):
    import math
    groups, known = KW_CASES[case]
    h, df, p = stats.kruskal_wallis(groups)
    kept = [g for g in groups if g]
    want = _kruskal_by_hand(kept)
    if known is not None:
        assert want == pytest.approx(known, rel=1e-12)
    assert df == len(kept) - 1
    assert h == pytest.approx(want, rel=1e-12)
    # the chi-square survival function in closed form: 1 df erfc(sqrt(H/2)), 2 df exp(-H/2)
    assert p == pytest.approx(math.erfc(math.sqrt(h / 2)) if df == 1 else math.exp(-h / 2), rel=1e-9)
    # a rank test: any increasing transform of the data, and the groups' order, leave it as it is
    moved = [[math.exp(x) * 3 - 1 for x in g] for g in reversed(groups)]
    assert stats.kruskal_wallis(moved) == pytest.approx((h, df, p), rel=1e-12)


def test_kruskal_wallis_edge_cases():
    h, df, p = stats.kruskal_wallis([[1.0, 1.0], [1.0]])
    assert np.isnan(h) and np.isnan(p) and df == 1
    with pytest.raises(ValueError, match="two non-empty groups"):
        stats.kruskal_wallis([[1.0, 2.0], []])


def _u_by_hand(a, b):
    return sum((x > y) + 0.5 * (x == y) for x in a for y in b)


@pytest.mark.parametrize("a,b", [([0.1, 0.5, 2.0], [1.0, 3.0, 4.0, 5.0]), ([3.2, 1.1, 0.4, 2.2, 5.0], [0.3, 0.2])])
def test_mann_whitney_without_ties_is_the_exact_two_sided_test(a, b):
    import itertools
    u, p = stats.mann_whitney(a, b)
    assert u == _u_by_hand(a, b)
    # exact: every way of drawing len(a) of the pooled values, U counted as for a
    pooled = a + b
    us = [_u_by_hand([pooled[i] for i in pick], [pooled[i] for i in range(len(pooled)) if i not in pick])
          for pick in itertools.combinations(range(len(pooled)), len(a))]
    lo = min(u, len(a) * len(b) - u)
    assert p == pytest.approx(min(1.0, 2 * sum(x <= lo for x in us) / len(us)), rel=1e-12)


def test_mann_whitney_with_ties_is_the_tie_corrected_normal_approximation():
    import math
    a, b = [1, 2, 2, 3, 5, 5, 6], [2, 3, 3, 4, 7, 8, 8, 9]
    u, p = stats.mann_whitney(a, b)
    n1, n2, pooled = len(a), len(b), a + b
    n = n1 + n2
    ties = sum(t ** 3 - t for t in (pooled.count(v) for v in set(pooled)))
    sigma = math.sqrt(n1 * n2 / 12 * ((n + 1) - ties / (n * (n - 1))))
    z = (abs(u - n1 * n2 / 2) - 0.5) / sigma      # with the continuity correction
    assert u == _u_by_hand(a, b)
    assert p == pytest.approx(math.erfc(z / math.sqrt(2)), rel=1e-12)
    assert np.isnan(stats.mann_whitney([2.0, 2.0], [2.0])).all()
    assert stats.bonferroni(0.2, 3) == pytest.approx(0.6) and stats.bonferroni(0.5, 3) == 1.0


def test_the_test_tables_have_the_documented_columns(sweep, report):
    out = sweep / "report"
    for table, columns in (("kruskal_wallis.csv", R.KW_COLUMNS), ("pairwise.csv", R.PAIR_COLUMNS)):
        with open(out / table, newline="") as f:
            assert next(csv.reader(f)) == columns
    assert R.KW_COLUMNS == ["task", "reward", "measure", "conditions", "n", "group_sizes", "H", "df", "p"]
    assert R.PAIR_COLUMNS == ["task", "reward", "measure", "condition_a", "condition_b", "n_a", "n_b", "U",
                              "p", "p_bonferroni", "comparisons"]


def _synthetic_sweep(n_conditions=3, reps=5):
    """Runs with made-up evaluations: condition i scores around 10 i."""
    rng = np.random.default_rng(0)
    runs = []
    for c, seed in itertools.product(range(n_conditions), range(reps)):
        score = 10.0 * c + rng.normal()
        ev = {"post_evaluation": {"mean": score, "std": 1.0, "episodes": 10, "init_noise": 0.1,
                                  "action_noise": 0.01},
              "robustness": {"action_noise_levels": P.ROBUSTNESS_ACTION_NOISE.tolist(),
                             "mean": (score - np.arange(10)).tolist(), "overall_mean": score - 4.5}}
        runs.append(S.Run(path=pathlib.Path(f"run{c}_{seed}"),
                          config={"task": {"name": "hopper"}, "reward": {"name": "ea"}, "es": {"seed": seed},
                                  "noise": {"action": 0.1 * c}},
                          overrides=[f"noise.action={0.1 * c:g}", f"es.seed={seed}"], evaluation=ev,
                          steps=np.arange(1, 6) * 100.0, iv=np.full(5, 0.1 + 0.01 * c)))
    common = S.assign_conditions(runs)
    return S.Sweep(runs, common)


def test_pairwise_mann_whitney_with_bonferroni_when_more_than_two_conditions():
    sw = _synthetic_sweep()
    kw, pairs = R.statistical_tests(sw)
    assert len(kw) == 2 and all(r["df"] == 2 for r in kw)
    assert len(pairs) == 2 * 3
    for row in pairs:
        assert row["comparisons"] == 3
        a = sw.values("hopper", "ea", next(c for c in sw.conditions if sw.label(c) == row["condition_a"]),
                      row["measure"])
        b = sw.values("hopper", "ea", next(c for c in sw.conditions if sw.label(c) == row["condition_b"]),
                      row["measure"])
        expected = scipy.stats.mannwhitneyu(a, b, alternative="two-sided")
        assert row["U"] == pytest.approx(expected.statistic)
        assert row["p"] == pytest.approx(expected.pvalue)
        assert row["p_bonferroni"] == pytest.approx(min(1.0, 3 * expected.pvalue))


def test_spread_is_sample_std_or_t_confidence_interval():
    v = [1.0, 2.0, 4.0, 7.0]
    assert stats.spread_of(v, "std") == pytest.approx(np.std(v, ddof=1))
    lo, hi = scipy.stats.t.interval(0.95, len(v) - 1, loc=np.mean(v), scale=scipy.stats.sem(v))
    assert stats.spread_of(v, "ci95") == pytest.approx((hi - lo) / 2)
    assert stats.spread_of([3.0], "std") == 0.0


def test_synthetic_report_with_three_conditions_and_ci95(tmp_path):
    """The figures also draw from any number of conditions and the other spread."""
    sw = _synthetic_sweep()
    files = []
    kw, _ = R.statistical_tests(sw)
    RF.fig_iv_bars(sw, "ci95", tmp_path, files)
    RF.fig_iv_curves(sw, "ci95", 3, tmp_path, files)
    RF.fig_box(sw, "posteval", kw, tmp_path, files)
    RF.fig_robustness_curves(sw, "ci95", tmp_path, files)
    assert len(files) == 8 and all(f.stat().st_size > 1000 for f in files)


# ---- runs without evaluation, bad input -----------------------------------------------------------

def test_a_run_without_evaluation_is_a_warning_or_evaluated_on_request(sweep, tmp_path, capsys):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep, copy, ignore=shutil.ignore_patterns("report", "tb", "checkpoint.pt"))
    lacking = P.find_runs(copy)[3]
    (lacking / "evaluation.json").unlink()
    res = R.make_report([copy], out=tmp_path / "out1")
    assert len(res["warnings"]) == 1 and str(lacking) in res["warnings"][0]
    assert "evaluation.json" in capsys.readouterr().err
    assert len(read_csv(tmp_path / "out1" / "performance.csv")) == 7
    assert str(lacking) in (tmp_path / "out1" / "report.md").read_text()

    assert R.main([f"sweep={copy}", f"out={tmp_path / 'out2'}", "evaluate=true"]) == 0
    assert (lacking / "evaluation.json").is_file()
    assert len(read_csv(tmp_path / "out2" / "performance.csv")) == 8
    # evaluated with the same default seed: identical to the original evaluation
    original = json.loads((sweep / lacking.name / "evaluation.json").read_text())
    redone = json.loads((lacking / "evaluation.json").read_text())
    assert redone["post_evaluation"]["returns"] == original["post_evaluation"]["returns"]


def test_several_sweeps_make_one_report(sweep, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    runs = P.find_runs(sweep)
    for dst, part in ((a, runs[:4]), (b, runs[4:])):
        for r in part:
            shutil.copytree(r, dst / r.name, ignore=shutil.ignore_patterns("tb", "checkpoint.pt"))
    res = R.make_report([a, b], out=tmp_path / "out")
    assert res["runs"] == 8 and res["conditions"] == ["noise.action=0.01", "noise.action=0.3"]
    assert (tmp_path / "out" / "kruskal_wallis.csv").is_file()


def _one_error_line(capsys):
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert err[0].startswith("mjvar.report: error: ")
    return err[0]


@pytest.mark.parametrize("args,match", [
    ([], "no sweep given"),
    (["sweep=/nonexistent/sweep"], "/nonexistent/sweep does not exist"),
    (["sweep=.", "spread=iqr"], "spread='iqr'"),
    (["sweep=.", "smooth=0"], "smooth=0"),
    (["sweep=.", "colour=red"], "unknown key 'colour'"),
])
def test_bad_arguments_are_one_line_errors(args, match, capsys):
    assert R.main(args) == 2
    assert match in _one_error_line(capsys)


def test_a_sweep_with_no_runs_exits_2_without_traceback(tmp_path):
    (tmp_path / "empty" / "0_hopper_ea").mkdir(parents=True)
    proc = run_module("mjvar.report", f"sweep={tmp_path / 'empty'}")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(tmp_path / "empty") in lines[0] and "no runs" in lines[0]
    assert not (tmp_path / "empty" / "report").exists()
