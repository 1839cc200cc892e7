"""The ES's hyper-parameters (`ESConfig`), apart from the strategy itself (mjvar.es) so that
the configuration layer, and a command line refused before any compute, never import torch."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

__all__ = ["ESConfig"]


@dataclass
class ESConfig:
    """Hyper-parameters; defaults are the paper's (population 500 for the Humanoid). conf/config.yaml's
    `es` keys say the same (tests/test_defaults.py holds the two equal)."""

    pop_size: int = 40
    sigma: float = 0.02
    lr: float = 0.01
    weight_decay: float = 0.005
    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8

    def validate(self) -> "ESConfig":
        p = self.pop_size
        if isinstance(p, bool) or not isinstance(p, (int, np.integer)) or p < 2 or p % 2:
            raise ValueError(f"es.pop_size must be an even integer >= 2 (mirrored pairs), got {p!r}")
        checks = [
            ("sigma", lambda x: x > 0, "a number > 0"),
            ("lr", lambda x: x > 0, "a number > 0"),
            ("weight_decay", lambda x: x >= 0, "a number >= 0"),
            ("beta1", lambda x: 0 <= x < 1, "in [0, 1)"),
            ("beta2", lambda x: 0 <= x < 1, "in [0, 1)"),
            ("eps", lambda x: x > 0, "a number > 0"),
        ]
        for key, ok, allowed in checks:
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                    or not math.isfinite(value) or not ok(value):
                raise ValueError(f"es.{key} must be {allowed}, got {value!r}")
        return self
