"""mjvar: morphological variation in evolutionary robotics, on MuJoCo.

The names a user needs, importable from ``mjvar`` itself::

    import mjvar
    env = mjvar.load("hopper", reward="ea", init_noise=0.1)        # a dm_control environment
    noise = mjvar.NoiseConfig(init=0.03, action=0.3)                # the variations
    controller = mjvar.zoo.load("hopper")                           # a pretrained controller
    result = mjvar.evaluate_run("runs/hop")                         # the paper's two tests of a run

Each name is the object of the module that defines it (``mjvar.load is
mjvar.tasks.load``), so the deep import paths keep working; ``tests/test_api.py`` holds
the list (:data:`__all__`). Names are imported on first use: ``import mjvar`` itself loads
neither MuJoCo, dm_control nor PyTorch (the OpenGL backend is chosen before dm_control is
first imported: see mjvar.render.camera).
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__version__ = "0.1.0"

# public name -> the module that defines it (the one place it lives)
_HOMES = {
    # robots and tasks
    "load": "mjvar.tasks", "ROBOTS": "mjvar.tasks", "get_spec": "mjvar.tasks", "RobotSpec": "mjvar.tasks",
    # the variations
    "NoiseConfig": "mjvar.variations",
    # the controller and the ES
    "MLPPolicy": "mjvar.policy", "Normalizer": "mjvar.policy",
    "OpenAIES": "mjvar.es", "ESConfig": "mjvar.esconfig", "centered_ranks": "mjvar.es",
    # the Impact of Variations
    "impact_of_variations": "mjvar.iv", "snr": "mjvar.iv",
    # the batched evaluator and its threads
    "PopulationEvaluator": "mjvar.evaluation.evaluator", "EvalResult": "mjvar.evaluation.evaluator",
    "LocalBackend": "mjvar.evaluation.parallel",
    # controller files
    "Controller": "mjvar.store.checkpoint", "load_controller": "mjvar.store.checkpoint",
    "save_controller": "mjvar.store.checkpoint",
    # evaluating a run or a controller (mjvar.evaluate's tests)
    "EvalSettings": "mjvar.evaluation.protocol", "evaluate_run": "mjvar.evaluation.protocol",
    "check_run": "mjvar.evaluation.protocol", "post_evaluate": "mjvar.evaluation.protocol",
    "robustness_test": "mjvar.evaluation.protocol", "gait": "mjvar.evaluation.protocol",
    # the training's configuration (mjvar.train's command line as a dataclass)
    "TrainConfig": "mjvar.config",
}
# sub-packages reached as attributes (`mjvar.zoo.load("hopper")`)
_MODULES = ("zoo", "tasks", "variations", "evaluation", "store", "render", "analysis")

__all__ = sorted(_HOMES) + list(_MODULES) + ["__version__"]


# modules that moved into the sub-packages: the old name is the new module (same object),
# with a DeprecationWarning naming where it lives now
MOVED = {
    "mjvar.evaluator": "mjvar.evaluation.evaluator", "mjvar.parallel": "mjvar.evaluation.parallel",
    "mjvar.rollout": "mjvar.evaluation.rollout", "mjvar.rendering": "mjvar.render.camera",
    "mjvar.clips": "mjvar.render.clips", "mjvar.video": "mjvar.render.video",
    "mjvar.fileio": "mjvar.store.fileio", "mjvar.runlog": "mjvar.store.runlog",
    "mjvar.stats": "mjvar.analysis.stats", "mjvar.sweep": "mjvar.analysis.sweep",
    "mjvar.report_figures": "mjvar.analysis.report_figures", "mjvar.cli": "mjvar.apps.cli",
    "mjvar.cluster": "mjvar.apps.cluster", "mjvar.preflight": "mjvar.apps.preflight",
    "mjvar._native": "mjvar.kernel.native", "mjvar._kernel_build": "mjvar.kernel.build",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds the old names of :data:`MOVED`, and loads each as its new module."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        new = MOVED[spec.name]
        warnings.warn(f"{spec.name} moved to {new}; import {new} (the old name is an alias)",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module(new)

    def exec_module(self, module):
        pass   # the new module ran when it was imported


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.append(_MovedModules())


def moved_names(old: str, *homes: str):
    """The module ``__getattr__`` of an entry-point module (``python -m mjvar.<name>``)
    whose code moved into `homes`: mjvar 0.1's ``from mjvar.checkpoint import
    load_controller`` gets the object from its new module, with a DeprecationWarning
    naming it; a name none of them has is an AttributeError naming where the code went."""
    def __getattr__(name: str):
        if not name.startswith("__"):
            for home in homes:
                module = importlib.import_module(home)
                if hasattr(module, name):
                    value = getattr(module, name)
                    where = getattr(value, "__module__", None)   # the module that defines it, if it says
                    where = where if isinstance(where, str) and where.startswith("mjvar.") else home
                    warnings.warn(f"{old}.{name} moved to {where}.{name}; import it from there",
                                  DeprecationWarning, stacklevel=2)
                    return value
        raise AttributeError(f"module {old!r} has no attribute {name!r} (its code moved to {', '.join(homes)})")
    return __getattr__


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(importlib.import_module(_HOMES[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(f"mjvar.{name}")
    else:
        raise AttributeError(f"module 'mjvar' has no attribute {name!r}")
    globals()[name] = value   # once: later lookups are ordinary attributes
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
