"""The build steps pyproject.toml cannot declare: the compiled kernel and the data folders.

* `mjvar/kernel/kernel.c` becomes the extension `mjvar/kernel/_lib.so` (a plain shared library
  that mjvar loads with ctypes), compiled against the headers of the `mujoco` build
  requirement with `mjvar/kernel/build.py`'s recipe. Without a C compiler the build
  stops with one line saying what to install.
* The wheel is tagged for what it needs (:class:`WheelTag`): `py3-none` (the library uses
  no CPython ABI, so one wheel serves every Python 3 that mjvar supports) and the
  manylinux platform of the newest glibc symbol version the library links
  (`manylinux_2_<N>_<arch>`, read with binutils' `readelf`; `scripts/smoke_wheel.sh` checks
  it against `auditwheel show`).
* The checkout's top-level `assets/` and `conf/` are copied into the package, as
  `mjvar/assets` and `mjvar/conf` (mjvar.resources finds either place).
"""
import importlib.util
import pathlib
import platform
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.bdist_wheel import bdist_wheel
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py
from setuptools.errors import PlatformError

HERE = pathlib.Path(__file__).resolve().parent
DATA_FOLDERS = ("assets", "conf")


def _recipe():
    """mjvar/kernel/build.py, loaded by path: mjvar itself cannot be imported yet."""
    spec = importlib.util.spec_from_file_location("_kernel_build", HERE / "mjvar" / "kernel" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildKernel(build_ext):
    def build_extensions(self):
        cc = self.compiler.compiler_so[0] if getattr(self.compiler, "compiler_so", None) else None
        if cc is not None and shutil.which(cc) is None:
            raise PlatformError(
                f"mjvar: building from source compiles its evaluation kernel (mjvar/kernel/kernel.c) and needs a C "
                f"compiler; {cc!r} was not found. Install one (Debian/Ubuntu: apt-get install gcc libc6-dev; "
                f"Fedora: dnf install gcc; macOS: xcode-select --install) or set CC, or install a built "
                f"mjvar wheel (it needs no compiler)")
        recipe = _recipe()
        try:
            include = str(recipe.mujoco_include())
        except FileNotFoundError as e:
            raise PlatformError(f"mjvar: the kernel is compiled against MuJoCo's headers: {e}") from None
        for ext in self.extensions:
            ext.include_dirs.append(include)
            ext.define_macros += recipe.defines()
        super().build_extensions()

    def get_export_symbols(self, ext):
        return ext.export_symbols   # a ctypes library, not a Python module: no PyInit_ to export

    def get_ext_filename(self, fullname):
        # one file name for every Python (build.LIBRARY); get_ext_fullpath asks with the last part
        recipe = _recipe()
        if fullname in (recipe.EXTENSION, recipe.EXTENSION.rpartition(".")[2]):
            return str(pathlib.Path(*fullname.split(".")[:-1], recipe.LIBRARY))
        return super().get_ext_filename(fullname)


def glibc_tag(library: pathlib.Path) -> str:
    """The manylinux platform tag of `library`: the newest GLIBC_2.N symbol version it links
    (at least 2.17, manylinux's oldest PEP 600 tag); `linux_<arch>` without readelf."""
    arch = platform.machine()
    try:
        out = subprocess.run(["readelf", "-V", "--wide", str(library)], capture_output=True, text=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"mjvar: cannot read the kernel's glibc versions ({e}); tagging the wheel linux_{arch}",
              file=sys.stderr)
        return f"linux_{arch}"
    minor = max([17] + [int(m) for m in re.findall(r"GLIBC_2\.(\d+)", out)])
    return f"manylinux_2_{minor}_{arch}"


class WheelTag(bdist_wheel):
    """py3-none-<the kernel's manylinux platform>: see the module's docstring."""

    def get_tag(self):
        impl, abi, plat = super().get_tag()
        if not plat.startswith("linux"):
            return impl, abi, plat   # macOS: its own platform tag, set by the build
        library = pathlib.Path(self.get_finalized_command("build_ext").get_ext_fullpath(_recipe().EXTENSION))
        return "py3", "none", glibc_tag(library) if library.is_file() else plat


class BuildPyWithData(build_py):
    def run(self):
        super().run()
        if self.editable_mode:   # an editable install reads the checkout's own folders
            return
        for name in DATA_FOLDERS:
            target = pathlib.Path(self.build_lib) / "mjvar" / name
            if target.exists():   # a reused build folder: no file removed from the checkout lingers
                shutil.rmtree(target)
            self.copy_tree(str(HERE / name), str(target))


recipe = _recipe()
setup(
    ext_modules=[Extension(recipe.EXTENSION, sources=["mjvar/kernel/kernel.c"], libraries=["m"],
                           extra_compile_args=recipe.COMPILE_FLAGS, depends=["mjvar/kernel/kernel.c"])],
    cmdclass={"build_ext": BuildKernel, "build_py": BuildPyWithData, "bdist_wheel": WheelTag},
)
