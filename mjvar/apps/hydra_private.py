"""Hydra's private API, in one place: what mjvar needs of Hydra that its public API does not
offer, each a function of one call, held to the pinned Hydra (pyproject: hydra-core 1.3.x)
by tests/test_cli.py.

* :func:`args_parser`: `python -m mjvar.train`'s own command line as Hydra will read it
  (preflight checks it before Hydra starts).
* :func:`split_sweeps`: a command line's sweeps expanded into jobs, in the basic sweeper's
  order (preflight and `mjvar.presets` list the jobs of `-m` without launching them).
* :func:`apply_overrides` and :func:`overrides_dirname`: the value overrides of one job
  applied to a composed config, and the job's `override_dirname`, as Hydra's launcher
  does it (preflight composes a sweep's jobs without a composition each).

The other Hydra calls (`hydra.main`, `initialize`, `compose`, the override parser, the
ConfigStore, callbacks) are public.
"""
from __future__ import annotations

from typing import List, Optional, Sequence

# the sweeper whose job order split_sweeps reproduces (the default of hydra-core 1.3)
BASIC_SWEEPER = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"
# the launchers mjvar is tested with (hydra/launcher=<name>) and their classes, the only ones a
# composed config may name (preflight.check_hydra_config)
LAUNCHERS = {
    "basic": "hydra._internal.core_plugins.basic_launcher.BasicLauncher",
    "joblib": "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
    "submitit_local": "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher",
    "submitit_slurm": "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher",
}
TESTED = "1.3"   # the Hydra series these calls are tested against (pyproject pins it)


def args_parser():
    """Hydra's own argparse parser of an `@hydra.main` app's command line."""
    from hydra._internal.utils import get_args_parser
    return get_args_parser()


def split_sweeps(lines: Sequence[str]) -> List[List[str]]:
    """Each job's overrides of the override lines `lines` (sweeps such as `a=1,2` expanded
    and combined), in the order Hydra's basic sweeper launches them."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    # the config loader of an initialised Hydra lists a group's options for glob(): task=glob(*)
    gh = GlobalHydra.instance()
    loader = gh.config_loader() if gh.is_initialized() else None
    [jobs] = BasicSweeper.split_arguments(OverridesParser.create(config_loader=loader).parse_overrides(list(lines)), None)
    return jobs


def initialize_with_config_dir(conf_dir: str, extra_dir: Optional[str], job_name: str):
    """`hydra.initialize_config_dir(conf_dir)` with a `--config-dir` searched as
    `@hydra.main` searches it (after mjvar's conf and Hydra's, before the structured
    configs), for composing what `python -m mjvar.train --config-dir DIR` will compose."""
    import contextlib
    from hydra import initialize_config_dir
    from hydra.core.config_search_path import SearchPathQuery
    from hydra.core.global_hydra import GlobalHydra

    @contextlib.contextmanager
    def ctx():
        with initialize_config_dir(config_dir=conf_dir, version_base="1.3", job_name=job_name):
            if extra_dir is not None:
                loader = GlobalHydra.instance().config_loader()
                loader.config_search_path.prepend(provider="command-line", path=f"file://{extra_dir}",
                                                  anchor=SearchPathQuery(provider="schema"))
                loader.repository.initialize_sources(loader.config_search_path)
            yield
    return ctx()


def apply_overrides(parsed, cfg) -> None:
    """The parsed value overrides `parsed` applied to the composed config `cfg`, in place,
    as Hydra applies them after composing the defaults list."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    ConfigLoaderImpl._apply_overrides_to_config(list(parsed), cfg)


def overrides_dirname(parsed, kv_sep: str, item_sep: str, exclude_keys: Sequence[str]) -> str:
    """A job's `hydra.job.override_dirname` of its parsed overrides."""
    from hydra._internal.config_loader_impl import get_overrides_dirname
    return get_overrides_dirname(overrides=list(parsed), kv_sep=kv_sep, item_sep=item_sep,
                                 exclude_keys=list(exclude_keys))
