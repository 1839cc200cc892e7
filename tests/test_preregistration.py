"""The round-3 designs are pre-registered: each design's rules (docs/reproduction/RULES.md,
"### Design <name>") are committed before its data's first commit, and the power estimate
in docs/reproduction/power.json is what `mjvar.analysis.power` computes from the runs
committed at registration."""
from __future__ import annotations

import json
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

from mjvar.analysis import data, power, rules

ROOT = pathlib.Path(__file__).resolve().parents[1]
REPRO = ROOT / "docs" / "reproduction"


def _git_checkout() -> bool:
    r = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--is-shallow-repository"], capture_output=True, text=True)
    return r.returncode == 0 and r.stdout.strip() == "false"


@pytest.mark.skipif(not _git_checkout(), reason="needs the full git history of a checkout (not an sdist or shallow clone)")
@pytest.mark.parametrize("design", power.DESIGNS, ids=lambda d: d.name)
def test_a_designs_rules_are_committed_before_its_first_data(design):
    reg = power.registration(ROOT, design)
    assert reg["rules"] is not None, f"design {design.name} has no '### Design {design.name}' section in RULES.md"
    assert reg["ok"], (f"design {design.name}: its data's first commit {reg['data']} does not follow its rules' "
                       f"commit {reg['rules']}")


def _commit(repo, msg):
    subprocess.run(["git", "-C", str(repo), "add", "-A"], check=True)
    subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", msg],
                   check=True)


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_the_registration_check_catches_data_committed_before_or_with_its_rules(tmp_path):
    design = power.DESIGNS[0]
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    rules_md = tmp_path / "docs" / "reproduction" / "RULES.md"
    folder = tmp_path / "docs" / "reproduction" / design.folders[0]
    rules_md.parent.mkdir(parents=True)
    rules_md.write_text("# rules\n")
    _commit(tmp_path, "rules without the design")
    assert power.registration(tmp_path, design)["ok"]          # nothing registered, no data: nothing to check
    folder.mkdir()
    (folder / "runs.csv").write_text("run\n")
    _commit(tmp_path, "data first")
    rules_md.write_text(f"# rules\n### Design {design.name}\n")
    _commit(tmp_path, "rules after the data")
    late = power.registration(tmp_path, design)
    assert not late["ok"] and late["rules"] and late["data"]
    # the same commit holding both is not a registration before the data either
    other = tmp_path / "other"
    subprocess.run(["git", "init", "-q", str(other)], check=True)
    (other / "docs" / "reproduction" / design.folders[0]).mkdir(parents=True)
    (other / "docs" / "reproduction" / "RULES.md").write_text(f"### Design {design.name}\n")
    (other / "docs" / "reproduction" / design.folders[0] / "runs.csv").write_text("run\n")
    _commit(other, "both at once")
    assert not power.registration(other, design)["ok"]
    # and rules first, then data, is
    good = tmp_path / "good"
    subprocess.run(["git", "init", "-q", str(good)], check=True)
    (good / "docs" / "reproduction").mkdir(parents=True)
    (good / "docs" / "reproduction" / "RULES.md").write_text(f"### Design {design.name}\n")
    _commit(good, "rules")
    (good / "docs" / "reproduction" / design.folders[0]).mkdir()
    (good / "docs" / "reproduction" / design.folders[0] / "runs.csv").write_text("run\n")
    _commit(good, "data")
    assert power.registration(good, design)["ok"]


COMMITTED = json.loads((REPRO / "power.json").read_text())


def test_the_committed_power_file_names_every_design_and_each_observed_verdict_rederives():
    runs = data.load_runs(REPRO)
    assert [d["name"] for d in COMMITTED["designs"]] == [d.name for d in power.DESIGNS]
    for d, entry in zip(power.DESIGNS, COMMITTED["designs"]):
        assert entry["folders"] == list(d.folders) and entry["runs_per_arm"] == d.n
        for t, te in zip(d.tests, entry["tests"]):
            a, b = power.arms(d, runs, t.metric or "posteval_mean")
            assert [len(a), len(b)] == te["committed_runs"], t.name
            assert {int(r["seed"]) for r in a + b} <= set(d.registered)     # later seeds never enter it
            assert power._clean(power.observed(t, a, b)) == te["observed"], t.name
            for shares in te["categories"].values():
                assert abs(sum(shares.values()) - 1) < 1e-9


@pytest.mark.parametrize("test_index", [0, 2])     # claim 6's score and mechanism tests
def test_the_committed_power_of_claim_6_is_what_the_simulation_gives(test_index):
    d = power.DESIGNS[0]
    runs = data.load_runs(REPRO)
    t = d.tests[test_index]
    a, b = power.arms(d, runs, t.metric or "posteval_mean")
    entry = COMMITTED["designs"][0]["tests"][test_index]
    for m in power.METHODS:
        got = power.simulate(d, t, a, b, m, COMMITTED["simulations"])
        assert power._clean(got) == entry["categories"][m], (t.name, m)


def test_fisher_categories_follow_the_registered_rule():
    assert power.fisher_category(0, 10, 7, 10)[0] == rules.AGREES         # p 0.003
    assert power.fisher_category(7, 10, 0, 10)[0] == rules.DISAGREES
    assert power.fisher_category(0, 5, 3, 5)[0] == rules.AGREES_DIR       # p 0.17, the committed 50 M seeds
    assert power.fisher_category(3, 5, 0, 5)[0] == rules.DISAGREES_DIR
    assert power.fisher_category(2, 5, 2, 5)[0] == rules.TOO_WEAK
    assert power.fisher_category(0, 2, 2, 2)[0] == rules.TOO_WEAK         # fewer than 3 runs in an arm


def test_a_smoothed_bootstrap_draw_stays_near_its_arm_and_has_no_ties():
    rng = np.random.default_rng(0)
    x = np.array([1000.0, 1010.0, 1020.0, 1030.0, 1040.0])
    d = power._smoothed(x, 1000, rng)
    assert len(np.unique(d)) == 1000
    assert abs(np.median(d) - 1020) < 10 and power.silverman(x) > 0
    assert power.silverman(np.array([5.0])) == 0.0


def test_two_arms_are_at_matched_iv_only_when_the_interval_of_their_difference_is_inside_the_margin():
    rng = np.random.default_rng(3)
    a = 0.30 + 0.005 * rng.standard_normal(10)
    assert power.match_category(a, a[::-1] + 0.001) == power.MATCHED
    assert power.match_category(a, a + 0.05) == power.NOT_MATCHED          # centred 0.05 apart
    wide = 0.30 + 0.05 * rng.standard_normal(10)                           # centred, but too spread to tell
    assert power.match_category(wide, wide[::-1]) == power.NOT_MATCHED


def test_a_proxy_arm_is_simulated_whole_and_the_iv_match_centres_it_on_the_other_arm():
    d = next(x for x in power.DESIGNS if x.proxy_a)
    runs = [dict(seed=s, posteval_mean=100.0 + s, iv_mean=0.2 + 0.001 * s, novar_length=1000, novar_distance_m=0.5)
            for s in range(5)]
    far = [dict(r, posteval_mean=r["posteval_mean"] + 1000, iv_mean=r["iv_mean"] + 0.1) for r in runs]
    t_iv = next(t for t in d.tests if t.kind == "iv_match")
    t_score = next(t for t in d.tests if t.kind == "score")
    # centred, the IVs of two tight arms match whatever their distance before centring
    assert power.simulate(d, t_iv, runs, far, "bootstrap", sims=50) == {power.MATCHED: 1.0}
    # the score is not centred: B far above A agrees every time
    assert power.simulate(d, t_score, runs, far, "bootstrap", sims=50) == {rules.AGREES: 1.0}


@pytest.mark.parametrize("reward, preset_amplitude", [("ea", 0.42), ("rl", 0.33)])
def test_claim_10s_registered_amplitude_is_the_committed_scans_crossing(reward, preset_amplitude):
    from mjvar.analysis import matching
    scans = REPRO / "matching_claim10"
    posture = [matching.read_scan(p) for p in sorted(scans.glob(f"posture_{reward}*.json"))]
    action = matching.read_scan(scans / f"action_{reward}.json")
    got = matching.matched_amplitude(matching.merge_scans(*posture), target_iv=matching.iv_at(action, 0.3),
                                     resamples=2000)
    assert round(got["amplitude"], 2) == preset_amplitude
    assert got["low"] < got["amplitude"] < got["high"] and not got["target_at_chance"]
    text = (ROOT / "conf" / "experiment" / f"round3_claim10_posture_{reward}.yaml").read_text()
    assert f"noise.init: {preset_amplitude}\n" in text
