"""How `kernel.c` is compiled: the one recipe of setup.py (the wheel's extension) and of
`_native`'s on-demand build in a checkout.

Standard library only: setup.py loads this file by its path, before mjvar or its
dependencies can be imported.

Flags: `-O3 -ffp-contract=off` and no `-ffast-math`/`-march`: the kernel's floating point
is a fixed sequence of IEEE operations, the same on every x86-64 or arm64 machine.
"""
from __future__ import annotations

import hashlib
import importlib.util
import pathlib

SOURCE = pathlib.Path(__file__).with_name("kernel.c")
# the extension's module name, and its file in the package: a shared library loaded with
# ctypes, not a Python module (it defines no PyInit and calls no Python C API), so one
# file name for every Python, not _lib<EXT_SUFFIX> (the wheel is py3-none: setup.py)
EXTENSION = "mjvar.kernel._lib"
LIBRARY = "_lib.so"
COMPILE_FLAGS = ["-O3", "-ffp-contract=off", "-fno-fast-math", "-std=c99"]


def source_digest() -> str:
    """The digest of `kernel.c` that the build writes into the library."""
    return hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]


def mujoco_include() -> pathlib.Path:
    """The C headers that the `mujoco` package ships (found without importing it)."""
    spec = importlib.util.find_spec("mujoco")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("the Python package `mujoco` is not installed: pip install mujoco")
    include = pathlib.Path(list(spec.submodule_search_locations)[0]) / "include"
    if not (include / "mujoco" / "mujoco.h").is_file():
        raise FileNotFoundError(f"MuJoCo's C headers are missing ({include}/mujoco/mujoco.h): reinstall mujoco")
    return include


def defines() -> list[tuple[str, str]]:
    """The -D macros of every build: the source digest, as a C string."""
    return [("MJVAR_SOURCE_DIGEST", f'"{source_digest()}"')]
