import numpy as np
import pytest

from mjvar.policy import MLPPolicy, Normalizer, normc


# ---- normc -------------------------------------------------------------------------------

@pytest.mark.parametrize("scale", [1.0, 0.01, 3.5])
def test_normc_every_output_unit_has_incoming_norm_scale(scale):
    w = normc(np.random.default_rng(0), 13, 7, scale)
    assert w.shape == (13, 7)
    np.testing.assert_allclose(np.linalg.norm(w, axis=0), scale, rtol=1e-12)


@pytest.mark.parametrize("args", [(0, 3, 1.0), (3, -1, 1.0), (3, 3, 0.0), (3, 3, np.nan),
                                  (2.5, 3, 1.0)])
def test_normc_rejects_bad_sizes_and_scales(args):
    with pytest.raises(ValueError):
        normc(np.random.default_rng(0), *args)


# ---- MLPPolicy ---------------------------------------------------------------------------

@pytest.mark.parametrize("o,a,h", [(11, 3, 50), (44, 17, 250), (1, 1, 1)])
def test_num_params_counts_both_layers_with_biases(o, a, h):
    pol = MLPPolicy(o, a, h)
    assert pol.num_params == o * h + h + h * a + a
    assert pol.init_params(np.random.default_rng(0)).shape == (pol.num_params,)


def test_init_params_follow_the_documented_layout():
    pol = MLPPolicy(5, 2, 4)
    params = pol.init_params(np.random.default_rng(1))
    w = pol.unflatten(params)
    np.testing.assert_allclose(np.linalg.norm(w.W1[0], axis=0), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(w.W2[0], axis=0), 0.01, rtol=1e-12)
    assert not w.b1.any() and not w.b2.any()
    # Row-major W1 first, then b1, W2, b2.
    np.testing.assert_array_equal(params[:20].reshape(5, 4), w.W1[0])
    np.testing.assert_array_equal(params[24:32].reshape(4, 2), w.W2[0])


def test_output_layer_is_tiny_at_init():
    pol = MLPPolicy(20, 6, 50)
    rng = np.random.default_rng(2)
    params = np.stack([pol.init_params(rng) for _ in range(8)])
    obs = np.clip(rng.standard_normal((8, 20)) * 3, -5, 5)
    actions = pol.act(pol.unflatten(params), obs)
    # |tanh| <= 1 and the output weights of each unit have norm 0.01.
    assert np.abs(actions).max() <= 0.01 * np.sqrt(50) + 1e-12
    assert np.abs(actions).max() > 0


def test_unflatten_shapes_and_views():
    pol = MLPPolicy(6, 3, 10)
    params = np.random.default_rng(0).standard_normal((4, pol.num_params))
    w = pol.unflatten(params)
    assert w.W1.shape == (4, 6, 10) and w.b1.shape == (4, 10)
    assert w.W2.shape == (4, 10, 3) and w.b2.shape == (4, 3)
    assert all(np.shares_memory(x, params) for x in w)
    single = pol.unflatten(params[2])
    assert single.W1.shape == (1, 6, 10)
    np.testing.assert_array_equal(single.W2[0], w.W2[2])


def test_unflatten_rejects_wrong_length():
    pol = MLPPolicy(6, 3, 10)
    with pytest.raises(ValueError, match=str(pol.num_params)):
        pol.unflatten(np.zeros((2, pol.num_params + 1)))


def test_act_matches_the_textbook_forward_pass():
    pol = MLPPolicy(7, 4, 9)
    rng = np.random.default_rng(3)
    params = rng.standard_normal((5, pol.num_params))
    obs = rng.standard_normal((5, 7))
    w = pol.unflatten(params)
    out = pol.act(w, obs)
    for i in range(5):
        ref = np.tanh(obs[i] @ w.W1[i] + w.b1[i]) @ w.W2[i] + w.b2[i]
        np.testing.assert_allclose(out[i], ref, rtol=1e-12, atol=1e-14)


def _misaligned_copy(a):
    """Same values, stored at an address 8 bytes off the fresh allocation's alignment."""
    buf = np.empty(a.size + 1)
    out = buf[1:].reshape(a.shape)
    out[...] = a
    return out


@pytest.mark.parametrize("o,a,h,pop", [(11, 3, 50, 40), (44, 17, 250, 60), (3, 1, 7, 9)])
def test_act_rows_are_bit_identical_whatever_the_batch(o, a, h, pop):
    pol = MLPPolicy(o, a, h)
    rng = np.random.default_rng(o * 1000 + h)
    params = rng.standard_normal((pop, pol.num_params)) * 0.3
    weights = pol.unflatten(params)
    batch = 3 * pop
    rows = np.concatenate([rng.permutation(pop), rng.integers(0, pop, batch - pop)])
    rng.shuffle(rows)
    obs = rng.uniform(-5, 5, (batch, o))
    big = pol.act(weights, obs, rows)
    # Batch of one, each individual from its own parameter vector (as a dm_control
    # rollout would), sometimes at a different memory alignment.
    for b in range(batch):
        p = params[rows[b]] if b % 2 else _misaligned_copy(params[rows[b]])
        alone = pol.act(pol.unflatten(p), obs[b:b + 1])
        assert np.array_equal(alone[0], big[b]), f"entry {b} (individual {rows[b]}) differs"
    # The evaluator's pattern: whole population, then finished episodes dropped.
    full = pol.act(weights, obs[:pop])
    for _ in range(20):
        keep = np.flatnonzero(rng.random(pop) < rng.random())
        sub = pol.act(weights, obs[:pop][keep], keep)
        assert np.array_equal(sub, full[keep])


def test_act_validates_rows_and_shapes():
    pol = MLPPolicy(4, 2, 3)
    w = pol.unflatten(np.zeros((5, pol.num_params)))
    with pytest.raises(ValueError, match="B=3"):
        pol.act(w, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="obs must have shape"):
        pol.act(w, np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"\[0, 4\]"):
        pol.act(w, np.zeros((2, 4)), rows=np.array([0, 5]))
    with pytest.raises(ValueError, match="length B=2"):
        pol.act(w, np.zeros((2, 4)), rows=np.array([0, 1, 2]))
    with pytest.raises(ValueError, match="integers"):
        pol.act(w, np.zeros((2, 4)), rows=np.array([0.0, 1.0]))
    assert pol.act(w, np.zeros((0, 4)), rows=np.zeros(0, dtype=int)).shape == (0, 2)


def test_bad_architecture_is_rejected():
    with pytest.raises(ValueError, match="hidden"):
        MLPPolicy(4, 2, 0)


# ---- Normalizer --------------------------------------------------------------------------

def test_normalizer_starts_as_identity_before_any_data():
    norm = Normalizer(3)
    np.testing.assert_array_equal(norm.mean, 0.0)
    np.testing.assert_array_equal(norm.std, 1.0)
    x = np.array([[0.5, -2.0, 9.0]])
    np.testing.assert_array_equal(norm(x), [[0.5, -2.0, 5.0]])


def test_normalizer_statistics_match_numpy_over_all_updates():
    rng = np.random.default_rng(4)
    norm = Normalizer(4)
    scale = np.array([1.0, 10.0, 0.5, 3.0])
    chunks = [rng.standard_normal((m, 4)) * scale + [5, -1, 0, 2] for m in (1, 17, 250, 3)]
    for c in chunks:
        norm.update(c)
    data = np.concatenate(chunks)
    assert norm.count == len(data)
    np.testing.assert_allclose(norm.mean, data.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(norm.std, data.std(axis=0), rtol=1e-9)
    x = rng.standard_normal((6, 4))
    np.testing.assert_allclose(
        norm(x), np.clip((x - data.mean(0)) / data.std(0), -5, 5), rtol=1e-9)


def test_normalizer_floors_std_and_clips():
    norm = Normalizer(2, std_floor=0.1, clip=5.0)
    norm.update(np.array([[1.0, 0.0], [1.0, 2.0], [1.0, 4.0]]))
    np.testing.assert_allclose(norm.std, [0.1, np.sqrt(8 / 3)])
    out = norm(np.array([[1.05, 2.0], [3.0, 2.0], [-3.0, 2.0]]))
    np.testing.assert_allclose(out[:, 0], [0.5, 5.0, -5.0])


def test_normalizer_state_round_trip_and_copy_are_independent():
    rng = np.random.default_rng(5)
    norm = Normalizer(3, std_floor=0.2, clip=4.0)
    norm.update(rng.standard_normal((50, 3)))
    other = Normalizer(3)
    other.load_state_dict(norm.state_dict())
    x = rng.standard_normal((7, 3)) * 4
    np.testing.assert_array_equal(other(x), norm(x))
    assert (other.std_floor, other.clip) == (0.2, 4.0)
    dup = norm.copy()
    norm.update(rng.standard_normal((50, 3)) + 10)
    assert dup.count == 50 and not np.array_equal(dup(x), norm(x))
    state = dup.state_dict()
    assert all(isinstance(v, (float, np.ndarray)) for v in state.values())


def test_normalizer_rejects_bad_shapes_and_values():
    norm = Normalizer(3)
    with pytest.raises(ValueError, match=r"\[M, 3\]"):
        norm.update(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"\[B, 3\]"):
        norm(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        norm.update(np.array([[0.0, np.nan, 1.0]]))
    bad = norm.state_dict()
    bad["sum"] = np.zeros(4)
    with pytest.raises(ValueError, match="'sum'"):
        norm.load_state_dict(bad)
    with pytest.raises(ValueError, match="lacks"):
        norm.load_state_dict({"count": 1.0})
    with pytest.raises(ValueError, match="std_floor"):
        Normalizer(3, std_floor=0)
