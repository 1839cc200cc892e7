"""The evolved controller: a one-hidden-layer tanh network and its observation normaliser.

Numpy, with the forward pass in the compiled kernel. The network maps already-normalised
observations to actions; the :class:`Normalizer` turns raw observations into network
inputs. Both are needed to run a saved controller, so a checkpoint stores the parameters
*and* ``Normalizer.state_dict()``.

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

from mjvar.kernel import native as _native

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
    """inputs -> ``hidden`` tanh units -> linear outputs, with biases (the paper's controller).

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

    def act(self, weights: Weights, obs: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Actions [B, act_size] for normalised observations ``obs`` [B, obs_size].

        Batch entry ``b`` is driven by individual ``rows[b]`` of ``weights``; ``rows=None``
        means ``arange(B)`` and then requires ``B == P``.

        Promise: the action of (individual i, observation x) is bit-identical whatever the
        batch size and whatever other entries share the batch, and identical to the
        population evaluator's: the forward pass is the compiled kernel's
        (`mjvar/kernel/kernel.c`, the one the evaluator runs), one fixed summation order per
        output, never BLAS (whose kernels and thread splits vary with operand size).
        Each row reads its individual's parameters in place: no gathered copy is made.
        """
        obs = np.ascontiguousarray(obs, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != self.obs_size:
            raise ValueError(f"obs must have shape [B, {self.obs_size}], got {obs.shape}")
        if weights.W1.shape[1:] != (self.obs_size, self.hidden) or \
                weights.W2.shape[1:] != (self.hidden, self.act_size):
            raise ValueError(
                f"weights do not match {self!r}: W1 {weights.W1.shape}, W2 {weights.W2.shape}")
        batch, pop = obs.shape[0], weights.pop_size
        if rows is None:
            if batch != pop:
                raise ValueError(
                    f"rows=None needs one observation per individual: got B={batch} "
                    f"observations for P={pop} individuals; pass rows to select individuals")
            rows = np.arange(batch, dtype=np.int64)
        else:
            rows = np.asarray(rows)
            if rows.ndim != 1 or rows.shape[0] != batch:
                raise ValueError(f"rows must be a 1-D index array of length B={batch}, got shape "
                                 f"{rows.shape}")
            if batch and not np.issubdtype(rows.dtype, np.integer):
                raise ValueError(f"rows must be integers, got dtype {rows.dtype}")
            if batch and (rows.min() < 0 or rows.max() >= pop):
                raise ValueError(f"rows must lie in [0, {pop - 1}] (P={pop}), got values in "
                                 f"[{rows.min()}, {rows.max()}]")
            rows = np.ascontiguousarray(rows, dtype=np.int64)
        start, stride, _keep = self._flat(weights)
        out = np.empty((batch, self.act_size))
        hid = np.empty(self.hidden)
        _native.lib().mjv_policy(batch, self.obs_size, self.hidden, self.act_size, obs.ctypes.data,
                                 start, stride, rows.ctypes.data, hid.ctypes.data, out.ctypes.data)
        return out

    def _flat(self, weights: Weights):
        """(address, row stride in elements, owner) of the flat [P, num_params] layout the
        weights lie in: their own memory when they are `unflatten`'s views, else a copy."""
        h, a = self.hidden, self.act_size
        arrays = (weights.W1, weights.b1, weights.W2, weights.b2)
        inner = ((h * 8, 8), (8,), (a * 8, 8), (8,))
        row = weights.W1.strides[0]
        start = weights.W1.ctypes.data
        if (all(x.dtype == np.float64 and x.strides[0] == row and x.strides[1:] == st
                for x, st in zip(arrays, inner))
                and row % 8 == 0 and row >= self.num_params * 8
                and all(x.ctypes.data == start + off * 8 for x, off in zip(arrays[1:], self._splits[:3]))):
            return start, row // 8, weights
        p = weights.pop_size
        flat = np.ascontiguousarray(np.concatenate([x.reshape(p, -1) for x in arrays], axis=1),
                                    dtype=np.float64)
        return flat.ctypes.data, flat.shape[1], flat


class Normalizer:
    """Running mean/std observation normaliser, cumulative over a whole run.

    ``__call__`` maps raw observations to ``clip((obs - mean) / std, -clip, clip)`` with
    ``std`` floored at ``std_floor`` (0.1, with clip 5). Statistics are kept as count,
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
