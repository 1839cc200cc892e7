import io

import numpy as np
import pytest
import torch

from mjvar.es import ESConfig, OpenAIES, centered_ranks


def make_es(dim=10, seed=0, init=None, **cfg):
    init = np.zeros(dim) if init is None else init
    return OpenAIES(dim, ESConfig(**cfg), seed=seed, init_params=init)


# ---- centred ranks -----------------------------------------------------------------------

def test_centered_ranks_follow_the_design_formula():
    np.testing.assert_array_equal(centered_ranks(np.array([10.0, 30.0, 20.0])), [-0.5, 0.5, 0.0])
    np.testing.assert_array_equal(centered_ranks(np.array([2.0, 1.0])), [0.5, -0.5])
    x = np.array([5.0, -1.0, 3.0, 8.0, 0.0])
    np.testing.assert_array_equal(centered_ranks(x), np.array([3, 0, 2, 4, 1]) / 4 - 0.5)


def test_centered_ranks_break_ties_by_index_order():
    np.testing.assert_array_equal(centered_ranks(np.array([1.0, 1.0, 0.0, 1.0])),
                                  np.array([1, 2, 0, 3]) / 3 - 0.5)


@pytest.mark.parametrize("seed", range(10))
def test_centered_ranks_are_a_permutation_of_the_grid(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 60))
    x = rng.standard_normal(n) * 100
    u = centered_ranks(x)
    np.testing.assert_allclose(np.sort(u), np.linspace(-0.5, 0.5, n), atol=1e-15)
    assert np.argmax(u) == np.argmax(x) and np.argmin(u) == np.argmin(x)


@pytest.mark.parametrize("seed", range(10))
def test_centered_ranks_ignore_strictly_increasing_transforms(seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, 40)
    x[rng.integers(0, 40, 5)] = x[0]  # ties must survive the transform too
    u = centered_ranks(x)
    for f in (np.exp, lambda z: z ** 3 + 7, lambda z: 2.5 * z - 100, np.arctan):
        np.testing.assert_array_equal(centered_ranks(f(x)), u)


@pytest.mark.parametrize("bad", [np.array([1.0]), np.zeros((2, 2)), np.array([0.0, np.nan])])
def test_centered_ranks_reject_bad_input(bad):
    with pytest.raises(ValueError):
        centered_ranks(bad)


# ---- config ------------------------------------------------------------------------------

@pytest.mark.parametrize("key,value", [
    ("pop_size", 41), ("pop_size", 0), ("pop_size", 2.0), ("sigma", 0.0), ("sigma", -1.0),
    ("lr", 0.0), ("weight_decay", -0.1), ("beta1", 1.0), ("beta2", -0.1), ("eps", 0.0),
    ("sigma", float("nan")), ("lr", "0.01"),
])
def test_config_validation_names_the_key_and_value(key, value):
    with pytest.raises(ValueError, match=rf"es\.{key} must be .*got {value!r}"):
        ESConfig(**{key: value}).validate()


def test_default_config_is_the_papers():
    cfg = ESConfig().validate()
    assert (cfg.pop_size, cfg.sigma, cfg.lr, cfg.weight_decay) == (40, 0.02, 0.01, 0.005)
    assert (cfg.beta1, cfg.beta2, cfg.eps) == (0.9, 0.999, 1e-8)


def test_constructor_rejects_bad_config_and_init():
    with pytest.raises(ValueError, match="pop_size"):
        make_es(pop_size=3)
    with pytest.raises(ValueError, match=r"\(10,\)"):
        make_es(dim=10, init=np.zeros(9))
    with pytest.raises(ValueError, match="seed"):
        make_es(seed=-1)


# ---- ask / tell --------------------------------------------------------------------------

def test_ask_returns_mirrored_pairs_around_the_centre():
    rng = np.random.default_rng(0)
    theta = rng.standard_normal(30)
    es = make_es(dim=30, init=theta, pop_size=8, sigma=0.1)
    pop = es.ask()
    assert pop.shape == (8, 30) and pop.dtype == np.float64
    np.testing.assert_allclose(pop[0::2] + pop[1::2], np.broadcast_to(2 * theta, (4, 30)),
                               rtol=0, atol=1e-14)
    # eps_i are the seeded generator's standard normal draws, one row per pair.
    eps = torch.randn(4, 30, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    np.testing.assert_allclose(pop[0::2] - theta, 0.1 * eps.numpy(), rtol=0, atol=1e-14)
    assert not np.allclose(pop[0], pop[2])  # different pairs, different directions
    assert not np.array_equal(es.ask(), pop)  # every ask draws new directions


def test_tell_rejects_missing_ask_wrong_length_and_non_finite():
    es = make_es(pop_size=4)
    with pytest.raises(ValueError, match="ask"):
        es.tell(np.zeros(4))
    es.ask()
    with pytest.raises(ValueError, match=r"\(4,\)"):
        es.tell(np.zeros(5))
    with pytest.raises(ValueError, match=r"rows \[2\]"):
        es.tell(np.array([0.0, 1.0, np.nan, 2.0]))
    with pytest.raises(ValueError, match="finite"):
        es.tell(np.array([0.0, np.inf, 1.0, 2.0]))
    es.tell(np.arange(4.0))
    with pytest.raises(ValueError, match="ask"):
        es.tell(np.arange(4.0))  # one tell per ask


def test_gradient_estimate_is_the_design_formula():
    es = make_es(dim=6, pop_size=6, weight_decay=0.0)
    pop = es.ask()
    eps = (pop[0::2] - pop[1::2]) / (2 * es.config.sigma)
    fitness = np.array([3.0, -1.0, 0.5, 7.0, 2.0, 2.5])
    info = es.tell(fitness)
    u = np.array([4, 0, 1, 5, 2, 3]) / 5 - 0.5
    g = sum((u[2 * i] - u[2 * i + 1]) * eps[i] for i in range(3)) / 6
    np.testing.assert_allclose(es.last_gradient, g, rtol=1e-9)
    assert info["grad_norm"] == pytest.approx(np.linalg.norm(g))


def test_first_update_moves_uphill_along_each_coordinate():
    # Adam's first step is lr * sign(descent direction), coordinate-wise.
    es = make_es(dim=12, pop_size=40, weight_decay=0.0)
    es.ask()
    es.tell(np.random.default_rng(1).standard_normal(40))
    g = es.last_gradient
    np.testing.assert_allclose(es.center, 0.01 * np.sign(g), rtol=1e-3)


def test_weight_decay_pulls_the_centre_towards_zero():
    theta = np.full(5, 2.0)
    es = make_es(dim=5, init=theta, pop_size=4, weight_decay=0.5)
    es.ask()
    es.tell(np.zeros(4))  # equal fitnesses still have ranks; decay dominates
    assert np.all(es.center < theta)


def test_linear_objective_gradient_points_along_w():
    dim = 20
    w = np.random.default_rng(0).standard_normal(dim)
    es = make_es(dim=dim, seed=3, pop_size=400)
    grads = []
    for _ in range(20):
        es.tell(es.ask() @ w)
        grads.append(es.last_gradient)
    cos = [g @ w / np.linalg.norm(g) / np.linalg.norm(w) for g in grads]
    mean = np.mean(grads, axis=0)
    assert min(cos) > 0.8
    assert mean @ w / np.linalg.norm(mean) / np.linalg.norm(w) > 0.99


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_converges_on_a_100d_quadratic(seed):
    target = np.random.default_rng(seed).standard_normal(100)
    es = make_es(dim=100, seed=seed, weight_decay=0.0)  # otherwise the paper's settings
    start = np.linalg.norm(es.center - target)
    for _ in range(500):
        pop = es.ask()
        es.tell(-np.square(pop - target).sum(axis=1))
    assert np.linalg.norm(es.center - target) < start / 50


def test_converges_with_the_papers_weight_decay_too():
    target = np.random.default_rng(7).standard_normal(100)
    es = make_es(dim=100, seed=7)
    for _ in range(500):
        pop = es.ask()
        es.tell(-np.square(pop - target).sum(axis=1))
    assert np.linalg.norm(es.center - target) < np.linalg.norm(target) / 10


# ---- state -------------------------------------------------------------------------------

def _run(es, gens, rng):
    out = []
    for _ in range(gens):
        pop = es.ask()
        es.tell(-np.square(pop - 1.0).sum(axis=1) + rng.standard_normal(len(pop)))
        out.append(pop)
    return np.stack(out)


@pytest.mark.parametrize("pending_ask", [False, True])
def test_state_round_trip_continues_bit_identically(pending_ask):
    dim = 15
    ref = make_es(dim=dim, seed=11, pop_size=10)
    _run(ref, 5, np.random.default_rng(0))
    if pending_ask:
        ref.ask()
    buf = io.BytesIO()
    torch.save(ref.state_dict(), buf)
    buf.seek(0)
    state = torch.load(buf, weights_only=True)

    copy = make_es(dim=dim, seed=999, pop_size=10, init=np.ones(dim))
    copy.load_state_dict(state)
    rebuilt = OpenAIES.from_state_dict(state)
    if pending_ask:
        for es in (ref, copy, rebuilt):
            es.tell(np.arange(10.0))
    assert copy.generation == ref.generation
    a = _run(ref, 5, np.random.default_rng(1))
    for es in (copy, rebuilt):
        b = _run(es, 5, np.random.default_rng(1))
        assert np.array_equal(a, b)
        assert np.array_equal(es.center, ref.center)


def test_state_dict_is_a_snapshot_not_a_view():
    es = make_es(pop_size=4)
    state = es.state_dict()
    es.ask()
    es.tell(-np.arange(4.0))
    assert torch.equal(state["center"], torch.zeros(10))


def test_load_state_dict_rejects_mismatches():
    state = make_es(dim=10, pop_size=4).state_dict()
    with pytest.raises(ValueError, match="num_params=10"):
        make_es(dim=11, pop_size=4).load_state_dict(state)
    with pytest.raises(ValueError, match="pop_size"):
        make_es(dim=10, pop_size=6).load_state_dict(state)
    bad = dict(state, center=torch.zeros(3))
    with pytest.raises(ValueError, match="'center'"):
        make_es(dim=10, pop_size=4).load_state_dict(bad)
    with pytest.raises(ValueError, match="lacks"):
        make_es(dim=10, pop_size=4).load_state_dict({"center": torch.zeros(10)})
