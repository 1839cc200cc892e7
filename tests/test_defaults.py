"""Each default has one source of truth: the Python value objects' defaults (`ESConfig` in
mjvar/esconfig.py, `NoiseConfig` in mjvar/variations.py), and the YAML files a run is
composed from (conf/config.yaml's `es`, conf/noise/default.yaml) must say the same, key for
key, so that an edit of one side without the other fails here instead of silently doing
nothing (a Python user's `ESConfig()` / `NoiseConfig()` and a `python -m mjvar.train` run
would otherwise train different conditions)."""
import dataclasses
import pathlib

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from mjvar.config import from_hydra   # registers the schema conf/config.yaml is composed onto
from mjvar.esconfig import ESConfig
from mjvar.tasks import ROBOTS
from mjvar.variations import NoiseConfig

CONF = pathlib.Path(__file__).resolve().parents[1] / "conf"
# ESConfig's keys that conf/config.yaml sets (the Adam constants beta1, beta2, eps are the
# strategy's alone: no YAML key holds them, so they are written once already)
ES_KEYS = ("pop_size", "sigma", "lr", "weight_decay")


def _composed(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def test_the_es_defaults_of_conf_config_yaml_are_esconfigs():
    es = _composed().es          # the default task (hopper): the paper's population of 40
    assert {k: es[k] for k in ES_KEYS} == {k: getattr(ESConfig(), k) for k in ES_KEYS}
    raw = OmegaConf.load(CONF / "config.yaml").es
    assert not {f.name for f in dataclasses.fields(ESConfig)} - set(ES_KEYS) & set(raw)


@pytest.mark.parametrize("task", ROBOTS)
def test_the_strategy_of_every_task_differs_from_esconfig_only_in_its_population(task):
    """A task's composed `es` section builds the strategy; every key but pop_size (each
    task's own paper setting) is ESConfig's default."""
    strategy = from_hydra(_composed(f"task={task}")).es.strategy
    assert dataclasses.replace(strategy, pop_size=ESConfig.pop_size) == ESConfig()


def test_conf_noise_default_yaml_is_noiseconfigs_defaults_key_for_key():
    raw = OmegaConf.to_container(OmegaConf.load(CONF / "noise" / "default.yaml"))
    defaults = dataclasses.asdict(NoiseConfig())
    assert raw == defaults        # every field, and no key the value object lacks
    composed = OmegaConf.to_container(_composed().noise)
    assert composed == defaults   # as training composes it (the schema's NoiseConfig under the file)


def test_a_default_edited_on_one_side_only_is_caught(tmp_path):
    """The comparison above sees an edit of the YAML side: a copy of conf/ whose noise
    default and es.sigma differ composes to values that are not the dataclasses'."""
    import shutil
    conf = tmp_path / "conf"
    shutil.copytree(CONF, conf)
    noise = conf / "noise" / "default.yaml"
    noise.write_text(noise.read_text().replace("init: 0.1 ", "init: 0.2 "))
    top = conf / "config.yaml"
    top.write_text(top.read_text().replace("sigma: 0.02", "sigma: 0.03"))
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose("config")
    assert cfg.noise.init == 0.2 != NoiseConfig().init
    assert cfg.es.sigma == 0.03 != ESConfig().sigma
