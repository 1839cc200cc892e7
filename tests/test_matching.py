"""mjvar.analysis.matching: the amplitude at which a scan's IV equals a target, on planted
curves whose crossing is known, and its bootstrap interval over the repeats."""
import numpy as np
import pytest

from mjvar.analysis import matching as M


def test_the_crossing_interpolates_between_the_bracketing_grid_points():
    assert M.crossing([0, 0.1, 0.2], [0.0, 0.2, 0.4], 0.3) == pytest.approx(0.15)
    assert M.crossing([0, 0.1, 0.2], [0.0, 0.2, 0.4], 0.2) == pytest.approx(0.1)
    assert M.crossing([0, 0.1, 0.2], [0.25, 0.3, 0.4], 0.2) == 0.0           # already above at the first point
    assert M.crossing([0, 0.1, 0.2], [0.0, 0.1, 0.15], 0.2) is None          # never reaches it
    # the first upward crossing, where a noisy curve crosses more than once
    assert M.crossing([0, 1, 2, 3], [0.0, 0.5, 0.3, 0.6], 0.4) == pytest.approx(0.8)


@pytest.mark.parametrize("amps, ivs", [([0, 0.1], [0.1]), ([0.1, 0.1, 0.2], [0, 1, 2]), ([0.2, 0.1], [0, 1])])
def test_a_malformed_curve_is_refused_naming_what_is_needed(amps, ivs):
    with pytest.raises(ValueError, match="at least 2 ascending amplitudes"):
        M.crossing(amps, ivs, 0.3)


def _scan(slope, noise, repeats, seed=0, pop=40):
    rng = np.random.default_rng(seed)
    amps = np.array([0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4])
    iv = slope * amps[:, None] + noise * rng.standard_normal((len(amps), repeats))
    return {"format": "mjvar-ivscan-1", "amplitudes": amps.tolist(), "iv": iv.tolist(), "pop_size": pop}


def test_the_interval_covers_a_planted_crossing_and_narrows_with_more_repeats():
    truth = 0.3 / 1.2            # IV = 1.2 a reaches 0.3 at a = 0.25
    few = M.matched_amplitude(_scan(1.2, 0.03, 5), target=0.3, resamples=2000)
    many = M.matched_amplitude(_scan(1.2, 0.03, 80), target=0.3, resamples=2000)
    for r in (few, many):
        assert r["low"] <= truth <= r["high"] and r["unreachable"] == 0.0
    assert many["high"] - many["low"] < few["high"] - few["low"]
    assert abs(many["amplitude"] - truth) < 0.01


def test_a_target_measured_by_another_scan_adds_its_own_uncertainty():
    scan = _scan(1.2, 0.01, 20)
    fixed = M.matched_amplitude(scan, target=0.3, resamples=2000)
    measured = M.matched_amplitude(scan, target_iv=0.3 + 0.05 * np.random.default_rng(1).standard_normal(5),
                                   resamples=2000)
    assert measured["high"] - measured["low"] > fixed["high"] - fixed["low"]


def test_an_unreachable_target_has_no_point_and_no_upper_bound_and_chance_is_marked():
    r = M.matched_amplitude(_scan(0.5, 0.01, 10), target=0.34, resamples=500)   # the curve tops out at 0.2
    assert r["amplitude"] is None and r["high"] is None and r["unreachable"] == 1.0
    assert r["target_at_chance"] and r["chance_iv"] == pytest.approx(41 / 120)
    assert not M.matched_amplitude(_scan(1.2, 0.01, 10), target=0.2, resamples=100)["target_at_chance"]


def test_the_same_scan_and_seed_give_the_same_interval():
    s = _scan(1.2, 0.03, 5)
    assert M.matched_amplitude(s, target=0.3, resamples=500) == M.matched_amplitude(s, target=0.3, resamples=500)
    with pytest.raises(ValueError, match="exactly one of target and target_iv"):
        M.matched_amplitude(s)


def test_scans_of_one_controller_merge_and_disagreeing_ones_are_refused():
    lo = dict(_scan(1.2, 0.03, 4), controller="c", variation="init", seed=0)
    hi = dict(lo, amplitudes=[0.4, 0.5], iv=[lo["iv"][-1], [0.6, 0.6, 0.6, 0.6]])
    m = M.merge_scans(lo, hi)
    assert m["amplitudes"] == lo["amplitudes"] + [0.5] and m["iv"][-1] == [0.6] * 4
    with pytest.raises(ValueError, match="disagree at amplitude 0.4"):
        M.merge_scans(lo, dict(hi, iv=[[0.0] * 4, [0.6] * 4]))
    with pytest.raises(ValueError, match="differ in controller"):
        M.merge_scans(lo, dict(hi, controller="other"))
