"""Issue 20's study: its committed verdicts and STUDY.md follow from its committed data by
the rules of docs/variations/RULES.md (mjvar.analysis.variations_study), and those rules
give known answers on planted data."""
import csv
import json
import pathlib

import pytest

from mjvar.analysis import rules
from mjvar.analysis import variations_study as study

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs" / "variations"


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _as_committed(v):
    """A verdict as json writes it (tuples become lists, numpy floats floats)."""
    return json.loads(json.dumps(v, default=float))


# every robot of the study: its folder under docs/variations/ and its name in STUDY.md
ROBOTS = pytest.mark.parametrize("folder,robot", [(DOCS, "Hopper"), (DOCS / "halfcheetah", "HalfCheetah")],
                                 ids=["hopper", "halfcheetah"])


@ROBOTS
def test_the_committed_equal_iv_verdicts_follow_from_the_committed_runs(folder, robot):
    rows = _rows(folder / "equal_iv" / "runs.csv")
    committed = json.loads((folder / "equal_iv" / "verdicts.json").read_text())
    assert _as_committed(study.equal_iv_verdicts(rows)) == committed


def test_the_committed_targeted_verdicts_follow_from_the_committed_runs():
    folder = DOCS / "iv_target"      # part 2: Hopper only (RULES.md part 4)
    committed = json.loads((folder / "verdicts.json").read_text())
    assert _as_committed(study.targeted_verdicts(_rows(folder / "runs.csv"))) == committed


@ROBOTS
def test_the_committed_verdicts_at_equal_iv_to_action_0_6_follow_from_the_committed_runs(folder, robot):
    folder = folder / "equal_iv_0.6"
    committed = json.loads((folder / "verdicts.json").read_text())
    assert _as_committed(study.equal_iv_verdicts(_rows(folder / "runs.csv"), high="action0.6")) == committed


@ROBOTS
def test_study_md_is_what_the_committed_data_give(folder, robot):
    rows = _rows(folder / "equal_iv" / "runs.csv")
    matched = json.loads((folder / "matched.json").read_text())
    part2 = None
    if robot == "Hopper":
        rows2 = _rows(folder / "iv_target" / "runs.csv")
        part2 = (rows2, study.targeted_verdicts(rows2))
    rows3 = _rows(folder / "equal_iv_0.6" / "runs.csv")
    part3 = (rows3, study.equal_iv_verdicts(rows3, high="action0.6"))
    text = study.report(matched, rows, study.equal_iv_verdicts(rows), part2, part3, robot)
    assert text == (folder / "STUDY.md").read_text()


def test_the_amplitude_of_equal_iv_is_the_first_crossing_linear_between_grid_points():
    amps, iv = [0.0, 0.1, 0.2, 0.4], [0.10, 0.20, 0.15, 0.30]
    assert study.amplitude_of_iv(amps, iv, 0.15) == pytest.approx(0.05)    # the first crossing, not 0.2
    assert study.amplitude_of_iv(amps, iv, 0.25) == pytest.approx(0.2 + 0.2 * (0.10 / 0.15))
    assert study.amplitude_of_iv(amps, iv, 0.31) is None                   # never reached: unreachable
    assert study.amplitude_of_iv([0.0, 0.1, 0.2], [0.1, 0.2, 0.2], 0.2) == pytest.approx(0.1)


def _arm(name, schedule, post, robust):
    targeted = schedule == "iv_target"
    return [{"arm": name, "schedule": schedule, "posteval_mean": p, "robust_action": r,
             "amplitude_last20": 0.2 if targeted else 0.01, "snr_last20": 0.1 if targeted else ""}
            for p, r in zip(post, robust)]


def test_targeting_is_judged_against_the_best_and_the_worst_fixed_level_of_each_metric():
    tight = [-4, -2, 0, 2, 4]
    rows = (_arm("action0.01", "fixed", [1000 + d for d in tight], [300 + d for d in tight])
            + _arm("action0.3", "fixed", [700 + d for d in tight], [600 + d for d in tight])
            + _arm("action0.6", "fixed", [200 + d for d in tight], [450 + d for d in tight])
            # finds the best level on the post-evaluation, the worst on robustness
            + _arm("target0.1", "iv_target", [1001 + d for d in tight], [299 + d for d in tight])
            # worse than every fixed level on both
            + _arm("target0.3", "iv_target", [100 + d for d in tight], [100 + d for d in tight]))
    v = study.targeted_verdicts(rows)
    post, rob = v["metrics"]["posteval_mean"], v["metrics"]["robust_action"]
    # the best and worst fixed level are chosen per metric, from the data
    assert (post["best_fixed"], post["worst_fixed"]) == ("action0.01", "action0.6")
    assert (rob["best_fixed"], rob["worst_fixed"]) == ("action0.3", "action0.01")
    assert post["targets"]["target0.1"]["vs_best"]["category"] == rules.AGREES        # inside ±10 % of 1000
    assert post["targets"]["target0.1"]["vs_worst"]["category"] == rules.AGREES       # far above 200
    assert rob["targets"]["target0.1"]["vs_best"]["category"] == rules.DISAGREES      # 300 against 600
    assert rob["targets"]["target0.1"]["vs_worst"]["category"] == rules.NO_DIFFERENCE  # as the worst
    for m in (post, rob):
        c = m["targets"]["target0.3"]
        assert c["vs_best"]["category"] == rules.DISAGREES and c["vs_best"]["delta"] < 0
        assert c["vs_worst"]["category"] == rules.DISAGREES
        # Holm over the two targets: the smallest p of 5 against 5 (2/252) doubled
        assert c["vs_best"]["p_holm"] == pytest.approx(2 * 2 / 252)
    assert v["amplitude_last20"]["target0.1"]["median"] == 0.2


def test_too_few_runs_of_a_targeted_arm_are_too_weak():
    rows = (_arm("action0.01", "fixed", [1000, 1001, 1002], [300, 301, 302])
            + _arm("target0.1", "iv_target", [1000, 1001], [300, 301]))
    v = study.targeted_verdicts(rows)
    assert v["metrics"]["posteval_mean"]["targets"]["target0.1"]["vs_best"]["category"] == rules.TOO_WEAK


def _equal_iv_arm(name, kind, post, robust):
    """Rows of one arm: `robust` is its robustness under its own kind and under action noise."""
    return [{"arm": name, "kind": kind, "posteval_mean": p, "robust_action": r,
             **{f"robust_{k}": r for k in study.KINDS}} for p, r in zip(post, robust)]


def test_a_kind_that_behaves_as_the_action_arm_of_its_level_has_the_same_picture():
    tight = [-4, -2, 0, 2, 4]
    rows = (_equal_iv_arm("action0.01", "action", [1000 + d for d in tight], [300 + d for d in tight])
            # the action arm of the level: performance kept (inside ±100), robustness gained
            + _equal_iv_arm("action0.6", "action", [1002 + d for d in tight], [600 + d for d in tight])
            + _equal_iv_arm("strength0.7", "strength", [998 + d for d in tight], [650 + d for d in tight])
            # performance lost: a different picture
            + _equal_iv_arm("length0.1", "length", [500 + d for d in tight], [650 + d for d in tight]))
    v = study.equal_iv_verdicts(rows, high="action0.6")
    assert v["action0.6"]["performance_vs_action0.01"]["category"] == rules.AGREES
    assert v["action0.6"]["own_robustness_vs_action0.01"]["category"] == rules.AGREES
    s, n = v["kinds"]["strength"], v["kinds"]["length"]
    assert s["same_picture_as_action_noise"] == "same"
    assert n["performance_vs_action0.01"]["category"] == rules.DISAGREES
    assert n["same_picture_as_action_noise"] == "different"
    assert "performance_vs_action0.6" in s and "action0.6_robustness_to_it_vs_action0.01" in s


def _columns_arm(name, kind, post, robust):
    """Rows of one arm whose robustness differs by column: `robust` maps a column's test
    ("action" or a kind) to its values; the kinds not named are at 300 +- 4."""
    tight = [-4, -2, 0, 2, 4]
    cols = {t: robust.get(t, 300) for t in study.TESTS}
    return [{"arm": name, "kind": kind, "posteval_mean": post + d, **{f"robust_{t}": cols[t] + d for t in cols}}
            for d in tight]


def test_a_kinds_own_robustness_is_read_under_that_kind_and_its_three_tests_are_holm_adjusted_together():
    """mass gains robustness to mass only (not to action noise), friction gains nothing; the
    action arm gains robustness to action noise only. Each kind's own robustness must be
    read in robust_<kind> (robust_action would give mass no gain), so mass has the action
    arm's picture and friction, which keeps performance but gains nothing, has not."""
    rows = (_columns_arm("action0.01", "action", 1000, {})
            + _columns_arm("action0.3", "action", 1000, {"action": 600})
            + _columns_arm("mass0.5", "mass", 1000, {"mass": 600})
            + _columns_arm("friction0.2", "friction", 1000, {}))
    v = study.equal_iv_verdicts(rows)
    assert v["arms"] == {"action0.01": 5, "action0.3": 5, "mass0.5": 5, "friction0.2": 5}
    assert v["action0.3"]["own_robustness_vs_action0.01"]["category"] == rules.AGREES
    mass, friction = v["kinds"]["mass"], v["kinds"]["friction"]
    own = mass["own_robustness_vs_action0.01"]
    assert own["category"] == rules.AGREES and own["delta"] == 300
    # the smallest p of 5 against 5 (2/252), Holm over the kind's three robustness tests: x 3
    assert own["p"] == pytest.approx(2 / 252) and own["p_holm"] == pytest.approx(3 * 2 / 252)
    assert mass["action_robustness_vs_action0.01"]["category"] == rules.NO_DIFFERENCE
    assert mass["action0.3_robustness_to_it_vs_action0.01"]["category"] == rules.NO_DIFFERENCE
    assert mass["performance_vs_action0.01"]["category"] == rules.AGREES
    assert mass["same_picture_as_action_noise"] == "same"
    assert friction["performance_vs_action0.01"]["category"] == rules.AGREES
    assert friction["own_robustness_vs_action0.01"]["category"] == rules.NO_DIFFERENCE
    assert friction["same_picture_as_action_noise"] == "different"


def test_a_kind_with_too_few_runs_has_no_picture():
    rows = (_columns_arm("action0.01", "action", 1000, {})
            + _columns_arm("action0.3", "action", 1000, {"action": 600})
            + _columns_arm("mass0.5", "mass", 1000, {"mass": 600})[:2])       # 2 runs: fewer than rules.MIN_RUNS
    k = study.equal_iv_verdicts(rows)["kinds"]["mass"]
    assert k["own_robustness_vs_action0.01"]["category"] == rules.TOO_WEAK
    assert k["same_picture_as_action_noise"] == "too weak"
