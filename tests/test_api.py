"""`import mjvar` is the public API: the list of its names, each the object of the module
that defines it, nothing heavy loaded by the import itself, and the old deep paths of
moved modules still importable as the new modules."""
import importlib
import os
import subprocess
import sys
import warnings

import pytest

import mjvar

# the public API, each name at its deep path (the module that defines it)
PUBLIC_PATHS = """
mjvar.tasks.load mjvar.tasks.ROBOTS mjvar.tasks.get_spec mjvar.tasks.RobotSpec mjvar.variations.NoiseConfig
mjvar.policy.MLPPolicy mjvar.policy.Normalizer mjvar.es.OpenAIES mjvar.esconfig.ESConfig mjvar.es.centered_ranks
mjvar.iv.impact_of_variations mjvar.iv.snr mjvar.evaluation.evaluator.PopulationEvaluator
mjvar.evaluation.evaluator.EvalResult mjvar.evaluation.parallel.LocalBackend mjvar.store.checkpoint.Controller
mjvar.store.checkpoint.load_controller mjvar.store.checkpoint.save_controller
mjvar.evaluation.protocol.EvalSettings mjvar.evaluation.protocol.evaluate_run mjvar.evaluation.protocol.check_run
mjvar.evaluation.protocol.post_evaluate mjvar.evaluation.protocol.robustness_test mjvar.evaluation.protocol.gait
mjvar.config.TrainConfig
""".split()
PUBLIC = {p.rsplit(".", 1)[1]: p.rsplit(".", 1)[0] for p in PUBLIC_PATHS}
SUBPACKAGES = ["zoo", "tasks", "variations", "evaluation", "store", "render", "analysis"]
# other deep paths users have written, re-exports included (mjvar.es re-exports ESConfig)
ALSO_AT = {"ESConfig": "mjvar.es", "NoiseConfig": "mjvar.tasks"}


def test_the_public_names_are_this_list():
    assert sorted(mjvar.__all__) == sorted([*PUBLIC, *SUBPACKAGES, "__version__"])
    assert set(mjvar.__all__) <= set(dir(mjvar))


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_a_public_name_is_the_object_of_its_deep_path(name):
    home = importlib.import_module(PUBLIC[name])
    assert getattr(mjvar, name) is getattr(home, name)
    if name in ALSO_AT:
        assert getattr(mjvar, name) is getattr(importlib.import_module(ALSO_AT[name]), name)


def test_a_subpackage_is_an_attribute():
    for name in SUBPACKAGES:
        assert getattr(mjvar, name) is importlib.import_module(f"mjvar.{name}")
    assert mjvar.zoo.load is importlib.import_module("mjvar.zoo").load


def test_an_unknown_name_is_an_attribute_error_naming_it():
    with pytest.raises(AttributeError, match="module 'mjvar' has no attribute 'nonesuch'"):
        mjvar.nonesuch


def test_import_mjvar_loads_neither_mujoco_dm_control_nor_torch():
    # dm_control fixes its OpenGL backend on first import: `import mjvar` must not make that choice
    code = ("import sys, mjvar; heavy = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('mujoco', 'dm_control', 'torch', 'hydra', 'mjvar') and m != 'mjvar'); print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, MUJOCO_GL="disable"), check=True).stdout.strip()
    assert out == "[]", out


@pytest.mark.parametrize("old,new", sorted(mjvar.MOVED.items()))
def test_a_moved_module_keeps_its_old_path_and_names_the_new_one(old, new):
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)
    assert any(issubclass(w.category, DeprecationWarning) and f"{old} moved to {new}" in str(w.message)
               for w in caught), [str(w.message) for w in caught]


def test_the_docstring_example_runs(tmp_path):
    """What mjvar's own docstring shows: a task, a noise config, a zoo controller acting in it."""
    env = mjvar.load("hopper", reward="ea", init_noise=0.1)
    noise = mjvar.NoiseConfig(init=0.03, action=0.3)
    controller = mjvar.zoo.load("hopper")
    ts = env.reset()
    action = controller.act(ts.observation["observations"])
    assert action.shape == (mjvar.get_spec("hopper").act_size,) and noise.action == 0.3
    g = mjvar.gait(controller, seed=0, init_noise=0.0, action_noise=0.0)
    assert g["length"] == 1000 and g["distance_m"] > 2, g   # the zoo's Hopper walks


# mjvar 0.1's entry-point modules held their code; `from mjvar.<name> import X` still works
OLD_NAMES = [("mjvar.checkpoint", "load_controller", "mjvar.store.checkpoint"),
             ("mjvar.checkpoint", "Controller", "mjvar.store.checkpoint"),
             ("mjvar.evaluate", "evaluate_run", "mjvar.evaluation.protocol"),
             ("mjvar.evaluate", "EvaluateConfig", "mjvar.apps.evaluate"),
             ("mjvar.train", "TrainConfig", "mjvar.config"),
             ("mjvar.report", "main", "mjvar.apps.report"),
             ("mjvar.ivscan", "IvscanConfig", "mjvar.apps.ivscan")]


@pytest.mark.parametrize("old,name,new", OLD_NAMES)
def test_a_name_of_an_old_entry_module_is_its_new_object_with_a_warning_naming_it(old, name, new):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = getattr(importlib.import_module(old), name)
    assert value is getattr(importlib.import_module(new), name)
    assert [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)] == [
        f"{old}.{name} moved to {new}.{name}; import it from there"]


def test_a_name_no_new_module_has_is_an_attribute_error_naming_where_the_code_went():
    import mjvar.checkpoint
    with pytest.raises(AttributeError, match=r"module 'mjvar.checkpoint' has no attribute 'nonesuch' "
                                             r"\(its code moved to mjvar.store.checkpoint\)"):
        mjvar.checkpoint.nonesuch
