"""The evolved controller: a one-hidden-layer tanh network and its observation normaliser.

Pure numpy. The network maps already-normalised observations to actions; the
:class:`Normalizer` turns raw observations into network inputs. Both are needed to run
a saved controller, so a checkpoint stores the parameters *and* ``Normalizer.state_dict()``.

Flat parameter layout (one individual, float64, ``num_params`` entries, in this order)::

    W1  [obs_size, hidden]   row-major, W1[i, j] connects input i to hidden unit j
    b1  [hidden]
    W2  [hidden, act_size]   row-major
    b2  [act_size]

so ``num_params = obs_size*hidden + hidden + hidden*act_size + act_size``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["normc", "Weights", "MLPPolicy", "Normalizer"]


def _positive_int(name: str, value) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def normc(rng: np.random.Generator, fan_in: int, fan_out: int, scale: float) -> np.ndarray:
    """Gaussian ``[fan_in, fan_out]`` matrix whose every column has Euclidean norm ``scale``.

    Column ``j`` is the incoming weight vector of output unit ``j``; fixing its norm makes
    the unit's initial pre-activation scale independent of ``fan_in`` (the "normc"
    initialisation of OpenAI's ES code, used by the paper).
    """
    fan_in = _positive_int("fan_in", fan_in)
    fan_out = _positive_int("fan_out", fan_out)
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"scale must be a finite number > 0, got {scale!r}")
    w = rng.standard_normal((fan_in, fan_out))
    w *= scale / np.sqrt(np.square(w).sum(axis=0, keepdims=True))
    return w


class Weights(NamedTuple):
    """Per-individual weights of a population, as produced by :meth:`MLPPolicy.unflatten`.

    The arrays are views into the flat parameter matrix when it was C-contiguous float64.
    """

    W1: np.ndarray  # [P, obs_size, hidden]
    b1: np.ndarray  # [P, hidden]
    W2: np.ndarray  # [P, hidden, act_size]
    b2: np.ndarray  # [P, act_size]

    @property
    def pop_size(self) -> int:
        return self.W1.shape[0]


class MLPPolicy:
    """inputs -> ``hidden`` tanh units -> linear outputs, with biases (DESIGN "Controller").

    The object holds only the architecture; parameters live in flat float64 vectors
    (layout in the module docstring) so that the ES can treat them as points in R^D.
    """

    def __init__(self, obs_size: int, act_size: int, hidden: int = 50):
        self.obs_size = _positive_int("obs_size", obs_size)
        self.act_size = _positive_int("act_size", act_size)
        self.hidden = _positive_int("hidden", hidden)
        o, h, a = self.obs_size, self.hidden, self.act_size
        # Offsets of W1 | b1 | W2 | b2 in a flat vector.
        self._splits = np.cumsum([o * h, h, h * a, a])
        self.num_params = int(self._splits[-1])

    def __repr__(self) -> str:
        return (f"MLPPolicy(obs_size={self.obs_size}, act_size={self.act_size}, "
                f"hidden={self.hidden})")

    def init_params(self, rng: np.random.Generator) -> np.ndarray:
        """Initial flat parameters: W1 normc(1.0), W2 normc(0.01), biases 0.

        The tiny output layer makes the initial controller act almost nothing, so early
        selection is not dominated by random large torques.
        """
        w1 = normc(rng, self.obs_size, self.hidden, 1.0)
        w2 = normc(rng, self.hidden, self.act_size, 0.01)
        return np.concatenate([w1.ravel(), np.zeros(self.hidden), w2.ravel(),
                               np.zeros(self.act_size)])

    def unflatten(self, params: np.ndarray) -> Weights:
        """Split ``params`` [P, num_params] (or [num_params], as P=1) into :class:`Weights`.

        Meant to be done once per generation; the result is then reused by every
        :meth:`act` call of that generation.
        """
        params = np.asarray(params)
        if params.ndim == 1:
            params = params[None, :]
        if params.ndim != 2 or params.shape[1] != self.num_params:
            raise ValueError(
                f"params must have shape [P, {self.num_params}] or [{self.num_params}] "
                f"for {self!r}, got {params.shape}")
        if params.shape[0] < 1:
            raise ValueError("params must hold at least one individual, got P=0")
        params = np.ascontiguousarray(params, dtype=np.float64)
        p = params.shape[0]
        o, h, a = self.obs_size, self.hidden, self.act_size
        w1, b1, w2, b2, _ = np.split(params, self._splits, axis=1)
        return Weights(W1=w1.reshape(p, o, h), b1=b1, W2=w2.reshape(p, h, a), b2=b2)

    def act(self, weights: Weights, obs: np.ndarray, rows: np.ndarray | None = None,
            runs=None) -> np.ndarray:
        """Actions [B, act_size] for normalised observations ``obs`` [B, obs_size].

        Batch entry ``b`` is driven by individual ``rows[b]`` of ``weights``; ``rows=None``
        means ``arange(B)`` and then requires ``B == P``.

        Promise: the action of (individual i, observation x) is bit-identical whatever the
        batch size and whatever other entries share the batch. The fast evaluator drops
        finished episodes from its batch and is checked *exactly* against batch-of-1
        dm_control rollouts, so row independence must hold to the last bit. Two choices
        give it: (1) the products are ``np.einsum`` loops, which run one fixed
        per-element summation order and never touch BLAS, whose kernels and thread
        splits may vary with operand size and thread settings; (2) ``rows`` is cut into
        runs of consecutive individuals, each run computed on views of the weights, so
        no gathered copy of the weights is made (a gather of a Humanoid population's W1
        is 44 MB per call). Cost therefore grows with the number of runs: lay batches
        out with consecutive individuals side by side (e.g. ``np.tile(arange(P), k)`` for
        k episodes each) and drop finished entries without reordering.
        """
        obs = np.ascontiguousarray(obs, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != self.obs_size:
            raise ValueError(f"obs must have shape [B, {self.obs_size}], got {obs.shape}")
        if weights.W1.shape[1:] != (self.obs_size, self.hidden) or \
                weights.W2.shape[1:] != (self.hidden, self.act_size):
            raise ValueError(
                f"weights do not match {self!r}: W1 {weights.W1.shape}, W2 {weights.W2.shape}")
        batch, pop = obs.shape[0], weights.pop_size
        if runs is not None:   # precomputed by the caller with runs_of(rows)
            starts, firsts, lengths = runs
        elif rows is None:
            if batch != pop:
                raise ValueError(
                    f"rows=None needs one observation per individual: got B={batch} "
                    f"observations for P={pop} individuals; pass rows to select individuals")
            starts, firsts, lengths = [0], [0], [batch]
        else:
            starts, firsts, lengths = _consecutive_runs(rows, batch, pop)

        if len(starts) == 1:   # the common case: one run, no copy into `out`
            r = firsts[0]
            h = np.einsum("bi,bih->bh", obs, weights.W1[r:r + batch])
            h += weights.b1[r:r + batch]
            np.tanh(h, out=h)
            a = np.einsum("bh,bha->ba", h, weights.W2[r:r + batch])
            a += weights.b2[r:r + batch]
            return a
        out = np.empty((batch, self.act_size))
        for s, r, n in zip(starts, firsts, lengths):
            h = np.einsum("bi,bih->bh", obs[s:s + n], weights.W1[r:r + n])
            h += weights.b1[r:r + n]
            np.tanh(h, out=h)
            a = np.einsum("bh,bha->ba", h, weights.W2[r:r + n])
            a += weights.b2[r:r + n]
            out[s:s + n] = a
        return out


def runs_of(rows, pop: int):
    """Precompute `act`'s runs for `rows` once, for as long as the rows stay the same."""
    return _consecutive_runs(rows, len(rows), pop)


def _consecutive_runs(rows, batch: int, pop: int):
    """Split ``rows`` into maximal runs r, r+1, r+2, ...: (batch starts, first rows, lengths)."""
    rows = np.asarray(rows)
    if rows.ndim != 1 or rows.shape[0] != batch:
        raise ValueError(f"rows must be a 1-D index array of length B={batch}, got shape "
                         f"{rows.shape}")
    if batch == 0:
        return [], [], []
    if not np.issubdtype(rows.dtype, np.integer):
        raise ValueError(f"rows must be integers, got dtype {rows.dtype}")
    lo, hi = int(rows.min()), int(rows.max())
    if lo < 0 or hi >= pop:
        raise ValueError(f"rows must lie in [0, {pop - 1}] (P={pop}), got values in "
                         f"[{lo}, {hi}]")
    starts = np.concatenate(([0], np.flatnonzero(np.diff(rows) != 1) + 1))
    lengths = np.diff(np.append(starts, batch))
    return starts.tolist(), rows[starts].tolist(), lengths.tolist()


class Normalizer:
    """Running mean/std observation normaliser, cumulative over a whole run.

    ``__call__`` maps raw observations to ``clip((obs - mean) / std, -clip, clip)`` with
    ``std`` floored at ``std_floor`` (DESIGN: 0.1 and 5). Statistics are kept as count,
    sum and sum of squares in float64, as in the authors' code.

    The normaliser must stay frozen within a generation so every member of a population
    is judged through the same input mapping: call :meth:`update` only between
    generations. ``mean`` and ``std`` are recomputed on update/load only, which also keeps
    ``__call__`` cheap in the control loop.
    """

    def __init__(self, size: int, std_floor: float = 0.1, clip: float = 5.0):
        self.size = _positive_int("size", size)
        self.std_floor = self._check_positive("std_floor", std_floor)
        self.clip = self._check_positive("clip", clip)
        self.count = 0.0
        self.sum = np.zeros(self.size)
        self.sumsq = np.zeros(self.size)
        self._refresh()

    @staticmethod
    def _check_positive(name: str, value) -> float:
        value = float(value)
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        return value

    def _refresh(self) -> None:
        if self.count == 0:
            self.mean = np.zeros(self.size)
            self.std = np.ones(self.size)
            return
        self.mean = self.sum / self.count
        # E[x^2] - E[x]^2 can come out slightly negative through rounding.
        var = np.maximum(self.sumsq / self.count - np.square(self.mean), 0.0)
        self.std = np.maximum(np.sqrt(var), self.std_floor)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != self.size:
            raise ValueError(f"obs must have shape [B, {self.size}], got {obs.shape}")
        z = (obs - self.mean) / self.std
        # np.clip as two ufunc calls: the same values, less overhead per control step
        np.maximum(z, -self.clip, out=z)
        return np.minimum(z, self.clip, out=z)

    def update(self, batch: np.ndarray) -> None:
        """Add the observations ``batch`` [M, size] to the statistics (between generations)."""
        batch = np.asarray(batch, dtype=np.float64)
        if batch.ndim != 2 or batch.shape[1] != self.size:
            raise ValueError(f"batch must have shape [M, {self.size}], got {batch.shape}")
        if not np.all(np.isfinite(batch)):
            raise ValueError("batch contains NaN or inf; only finite observations are allowed")
        self.count += batch.shape[0]
        self.sum += batch.sum(axis=0)
        self.sumsq += np.square(batch).sum(axis=0)
        self._refresh()

    def state_dict(self) -> dict:
        return {"count": float(self.count), "sum": self.sum.copy(), "sumsq": self.sumsq.copy(),
                "std_floor": self.std_floor, "clip": self.clip}

    def load_state_dict(self, state: dict) -> None:
        missing = {"count", "sum", "sumsq", "std_floor", "clip"} - set(state)
        if missing:
            raise ValueError(f"normaliser state lacks keys {sorted(missing)}")
        sums = {}
        for key in ("sum", "sumsq"):
            arr = np.asarray(state[key], dtype=np.float64)
            if arr.shape != (self.size,):
                raise ValueError(f"normaliser state {key!r} must have shape ({self.size},), "
                                 f"got {arr.shape}")
            sums[key] = arr.copy()
        count = float(state["count"])
        if not np.isfinite(count) or count < 0:
            raise ValueError(f"normaliser state 'count' must be a finite number >= 0, "
                             f"got {count!r}")
        self.std_floor = self._check_positive("std_floor", state["std_floor"])
        self.clip = self._check_positive("clip", state["clip"])
        self.count, self.sum, self.sumsq = count, sums["sum"], sums["sumsq"]
        self._refresh()

    def copy(self) -> "Normalizer":
        other = Normalizer(self.size, self.std_floor, self.clip)
        other.load_state_dict(self.state_dict())
        return other
