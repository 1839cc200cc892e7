"""OpenAI-ES with mirrored sampling, centred ranks, weight decay and Adam (the paper's; docs/guide/training.md).

An ask/tell strategy with explicit state. It sees parameter vectors and fitness numbers
only; who evaluates the population, and how, is the caller's business. Arithmetic is in
float64 torch tensors; the interface speaks numpy.
"""

from __future__ import annotations

import math
from dataclasses import asdict, fields

import numpy as np
import torch

from mjvar.esconfig import ESConfig

__all__ = ["centered_ranks", "ESConfig", "OpenAIES"]


def centered_ranks(x: np.ndarray) -> np.ndarray:
    """Centred ranks ``u = rank/(N-1) - 0.5`` of the fitnesses ``x`` [N], N >= 2.

    Rank 0 is the lowest fitness, so the best individual gets +0.5 and the worst -0.5.
    Ties are broken by index order (a stable sort): among equal fitnesses the earlier
    index gets the lower rank. Ranks make the update invariant to any strictly
    increasing transform of the fitness.
    """
    x = np.asarray(x)
    if x.ndim != 1 or x.shape[0] < 2:
        raise ValueError(f"fitness must be a 1-D array of at least 2 values, got shape {x.shape}")
    if np.isnan(x).any():
        raise ValueError("fitness contains NaN; ranks need comparable values")
    n = x.shape[0]
    ranks = np.empty(n, dtype=np.float64)
    ranks[np.argsort(x, kind="stable")] = np.arange(n)
    return ranks / (n - 1) - 0.5


class OpenAIES:
    """OpenAI-ES (Salimans et al. 2017) as used by Carvalho & Nolfi.

    Each generation: ``ask()`` draws N/2 directions eps_i ~ N(0, I) and returns the
    population with rows ``2i = theta + sigma*eps_i`` and ``2i+1 = theta - sigma*eps_i``
    (both members of a pair should meet the same variations). ``tell(fitness)`` turns
    fitnesses into centred ranks u, estimates the ascent direction
    ``g = sum_i (u[2i] - u[2i+1]) * eps_i / N`` and feeds the descent direction
    ``-g + weight_decay * theta`` to Adam, so theta moves uphill in fitness.

    All state (centre, Adam moments, step count, generation, the generator and a pending
    ask's directions) is in :meth:`state_dict`; a restored strategy continues
    bit-identically.
    """

    def __init__(self, num_params: int, config: ESConfig, seed: int, init_params: np.ndarray):
        if isinstance(num_params, bool) or not isinstance(num_params, (int, np.integer)) \
                or num_params < 1:
            raise ValueError(f"num_params must be a positive integer, got {num_params!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        if not isinstance(config, ESConfig):
            raise ValueError(f"config must be an ESConfig, got {type(config).__name__}")
        self.num_params = int(num_params)
        self.config = ESConfig(**asdict(config)).validate()
        init = np.asarray(init_params, dtype=np.float64)
        if init.shape != (self.num_params,):
            raise ValueError(f"init_params must have shape ({self.num_params},), got {init.shape}")
        if not np.all(np.isfinite(init)):
            raise ValueError("init_params contains NaN or inf")
        self._theta = torch.tensor(init, dtype=torch.float64)
        self._m = torch.zeros(self.num_params, dtype=torch.float64)
        self._v = torch.zeros(self.num_params, dtype=torch.float64)
        self.t = 0  # Adam steps taken
        self.generation = 0  # completed ask/tell rounds
        self._gen = torch.Generator().manual_seed(int(seed))
        self._eps: torch.Tensor | None = None  # directions of the pending ask
        self._last_grad: torch.Tensor | None = None

    @property
    def center(self) -> np.ndarray:
        return self._theta.numpy().copy()

    @property
    def last_gradient(self) -> np.ndarray | None:
        """The ascent estimate g of the last ``tell`` (before weight decay), or None."""
        return None if self._last_grad is None else self._last_grad.numpy().copy()

    def ask(self) -> np.ndarray:
        """Population [N, D] float64 of mirrored pairs; a second ask replaces the first."""
        half = self.config.pop_size // 2
        eps = torch.randn(half, self.num_params, generator=self._gen, dtype=torch.float64)
        self._eps = eps
        noise = self.config.sigma * eps
        pop = torch.empty(2 * half, self.num_params, dtype=torch.float64)
        pop[0::2] = self._theta + noise
        pop[1::2] = self._theta - noise
        return pop.numpy()

    def tell(self, fitness: np.ndarray) -> dict:
        """Update the centre from the fitnesses of the last ``ask``'s rows; returns diagnostics.

        Diagnostics (floats): ``grad_norm`` (|g|), ``update_norm`` (|change of theta|),
        ``center_norm`` (|theta| after the update), ``step_size`` (Adam's bias-corrected
        learning rate this step).
        """
        if self._eps is None:
            raise ValueError("tell() needs a preceding ask(): no population is pending")
        cfg = self.config
        fitness = np.asarray(fitness, dtype=np.float64)
        if fitness.shape != (cfg.pop_size,):
            raise ValueError(f"fitness must have shape ({cfg.pop_size},) (one value per "
                             f"asked individual), got {fitness.shape}")
        if not np.all(np.isfinite(fitness)):
            bad = np.flatnonzero(~np.isfinite(fitness)).tolist()
            raise ValueError(f"fitness must be finite; NaN/inf at rows {bad}")

        u = torch.from_numpy(centered_ranks(fitness))
        grad = (u[0::2] - u[1::2]) @ self._eps / cfg.pop_size
        descent = -grad + cfg.weight_decay * self._theta

        # Adam with the bias correction folded into the step size (Kingma & Ba's cheaper
        # ordering at the end of their section 2, also OpenAI's ES code): eps is added to
        # the uncorrected sqrt(v), a negligible difference from the textbook form.
        self.t += 1
        self._m.mul_(cfg.beta1).add_(descent, alpha=1 - cfg.beta1)
        self._v.mul_(cfg.beta2).addcmul_(descent, descent, value=1 - cfg.beta2)
        step_size = cfg.lr * math.sqrt(1 - cfg.beta2 ** self.t) / (1 - cfg.beta1 ** self.t)
        update = -step_size * self._m / (self._v.sqrt() + cfg.eps)
        self._theta = self._theta + update

        self._eps = None
        self._last_grad = grad
        self.generation += 1
        return {"grad_norm": float(grad.norm()), "update_norm": float(update.norm()),
                "center_norm": float(self._theta.norm()), "step_size": step_size}

    def state_dict(self) -> dict:
        """Tensors, ints and a config dict only (no pickled objects: mjvar's checkpoint format
        and ``torch.load(weights_only=True)`` both read it)."""
        return {
            "num_params": self.num_params,
            "config": asdict(self.config),
            "center": self._theta.clone(),
            "adam_m": self._m.clone(),
            "adam_v": self._v.clone(),
            "adam_t": self.t,
            "generation": self.generation,
            "rng_state": self._gen.get_state(),
            "pending_eps": None if self._eps is None else self._eps.clone(),
            "last_grad": None if self._last_grad is None else self._last_grad.clone(),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore a state saved by :meth:`state_dict` of a strategy with the same shape.

        The saved config must equal this strategy's, so a resumed run cannot silently
        change its hyper-parameters; use :meth:`from_state_dict` to take the saved ones.
        """
        missing = {"num_params", "config", "center", "adam_m", "adam_v", "adam_t",
                   "generation", "rng_state", "pending_eps", "last_grad"} - set(state)
        if missing:
            raise ValueError(f"ES state lacks keys {sorted(missing)}")
        if state["num_params"] != self.num_params:
            raise ValueError(f"ES state is for num_params={state['num_params']}, this "
                             f"strategy has num_params={self.num_params}")
        try:
            saved = ESConfig(**state["config"])
        except TypeError as err:
            raise ValueError(f"ES state 'config' does not describe an ESConfig: {err}") from None
        if saved != self.config:
            diff = {f.name: (getattr(saved, f.name), getattr(self.config, f.name))
                    for f in fields(ESConfig)
                    if getattr(saved, f.name) != getattr(self.config, f.name)}
            raise ValueError(f"ES state was saved with a different config "
                             f"(key: (saved, this)): {diff}")
        vectors = {}
        for key in ("center", "adam_m", "adam_v", "last_grad"):
            vectors[key] = self._vector(state, key, (self.num_params,))
        eps = self._vector(state, "pending_eps", (self.config.pop_size // 2, self.num_params))
        self._gen.set_state(state["rng_state"])
        self._theta, self._m, self._v = vectors["center"], vectors["adam_m"], vectors["adam_v"]
        self._last_grad, self._eps = vectors["last_grad"], eps
        self.t, self.generation = int(state["adam_t"]), int(state["generation"])

    @staticmethod
    def _vector(state: dict, key: str, shape: tuple) -> torch.Tensor | None:
        value = state[key]
        if value is None and key in ("pending_eps", "last_grad"):
            return None
        value = torch.as_tensor(value, dtype=torch.float64)
        if tuple(value.shape) != shape:
            raise ValueError(f"ES state {key!r} must have shape {shape}, got {tuple(value.shape)}")
        return value.clone()

    @classmethod
    def from_state_dict(cls, state: dict) -> "OpenAIES":
        """A strategy rebuilt entirely from a saved state (its config included)."""
        es = cls(state["num_params"], ESConfig(**state["config"]), 0,
                 np.zeros(state["num_params"]))
        es.load_state_dict(state)
        return es
