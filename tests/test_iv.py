import numpy as np
import pytest

from mjvar.iv import CHANCE_IV, impact_of_variations, rank_positions, snr


def reversed_iv(s):
    """Largest possible IV: positions i and s-1-i, summed in closed form."""
    total = s * s // 2 if s % 2 == 0 else (s * s - 1) // 2
    return total / (s - 1) / s


def test_rank_positions_count_from_the_best():
    np.testing.assert_array_equal(rank_positions([10.0, 30.0, 20.0]), [2, 0, 1])


def test_rank_positions_break_ties_by_index_order():
    np.testing.assert_array_equal(rank_positions([1.0, 2.0, 1.0, 2.0]), [2, 0, 3, 1])


@pytest.mark.parametrize("seed", range(10))
def test_rank_positions_are_a_permutation(seed):
    x = np.random.default_rng(seed).standard_normal(37)
    assert sorted(rank_positions(x)) == list(range(37))


@pytest.mark.parametrize("s", [2, 3, 7, 40, 500])
def test_identical_rankings_have_zero_impact(s):
    x = np.random.default_rng(s).standard_normal(s)
    assert impact_of_variations(x, x) == 0.0
    assert impact_of_variations(x, 2 * x + 1) == 0.0


@pytest.mark.parametrize("s", [2, 3, 4, 7, 40, 41])
def test_reversed_ranking_has_the_maximum_impact(s):
    x = np.arange(float(s))
    assert impact_of_variations(x, -x) == pytest.approx(reversed_iv(s), rel=1e-12)
    rng = np.random.default_rng(s)
    for _ in range(200):
        iv = impact_of_variations(rng.standard_normal(s), rng.standard_normal(s))
        assert 0.0 <= iv <= reversed_iv(s) + 1e-12


def test_examples_by_hand():
    assert impact_of_variations([1, 2], [2, 1]) == 1.0
    # Positions [0,1,2] vs [1,0,2]: displacement 1+1+0 over (s-1)=2 and s=3.
    assert impact_of_variations([3, 2, 1], [2, 3, 1]) == pytest.approx(1 / 3)


def test_independent_random_rankings_average_the_chance_level():
    rng = np.random.default_rng(0)
    s = 40
    ivs = [impact_of_variations(rng.standard_normal(s), rng.standard_normal(s))
           for _ in range(2000)]
    mean = np.mean(ivs)
    assert abs(mean - 0.333) < 0.01  # the paper's figure
    assert abs(mean - (s + 1) / (3 * s)) < 0.004  # the exact expectation


@pytest.mark.parametrize("seed", range(20))
def test_impact_ignores_strictly_increasing_transforms(seed):
    rng = np.random.default_rng(seed)
    s = int(rng.integers(2, 80))
    a, b = rng.uniform(-2, 2, s), rng.uniform(-2, 2, s)
    b[: s // 4] = a[: s // 4]  # some shared values, some ties
    iv = impact_of_variations(a, b)
    for f in (np.exp, lambda z: z ** 3 + 7, lambda z: 10 * z - 3):
        assert impact_of_variations(f(a), f(b)) == iv
        assert impact_of_variations(f(a), b) == iv
    assert impact_of_variations(b, a) == iv


def test_snr_endpoints():
    assert snr(0.0) == 1.0
    assert snr(0.333) == 0.0
    assert snr(CHANCE_IV / 2) == pytest.approx(0.5)


@pytest.mark.parametrize("a,b,match", [
    ([1.0, 2.0], [1.0, 2.0, 3.0], "same population"),
    ([1.0], [1.0], "s >= 2"),
    ([1.0, np.nan], [1.0, 2.0], r"NaN at rows \[1\]"),
    (np.zeros((2, 2)), np.zeros((2, 2)), "1-D"),
])
def test_bad_input_is_rejected(a, b, match):
    with pytest.raises(ValueError, match=match):
        impact_of_variations(a, b)


@pytest.mark.parametrize("bad", [float("nan"), -0.1, float("inf")])
def test_snr_rejects_impossible_iv(bad):
    with pytest.raises(ValueError, match="iv must be"):
        snr(bad)
