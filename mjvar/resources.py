"""Where mjvar's data folders are: the robot models (`assets/`) and the Hydra configs
(`conf/`).

A checkout keeps them at its top level, beside `mjvar/`; the wheel carries them inside
the package (`mjvar/assets`, `mjvar/conf`, copied there by setup.py's build step). This
is the one lookup for both, so an installed mjvar never reads a folder of that name
that happens to lie in site-packages.
"""
from __future__ import annotations

import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parent
FOLDERS = ("assets", "conf")


def resource(name: str) -> pathlib.Path:
    """The folder `name` ("assets" or "conf"): the package's own copy (an installed
    wheel), else the checkout's top-level one (a checkout is marked by its pyproject.toml)."""
    if name not in FOLDERS:
        raise ValueError(f"mjvar has no data folder {name!r}; it has {', '.join(FOLDERS)}")
    inside, checkout = PACKAGE / name, PACKAGE.parent / name
    if inside.is_dir():
        return inside
    if checkout.is_dir() and (PACKAGE.parent / "pyproject.toml").is_file():
        return checkout
    raise FileNotFoundError(f"mjvar's {name}/ folder is missing: neither {inside} (an installed mjvar) nor "
                            f"{checkout} (a checkout) exists; reinstall mjvar")
