"""The build steps pyproject.toml cannot declare: the compiled kernel and the data folders.

* `mjvar/kernel/kernel.c` becomes the extension `mjvar/kernel/_lib*.so` (a plain shared library
  that mjvar loads with ctypes), compiled against the headers of the `mujoco` build
  requirement with `mjvar/kernel/build.py`'s recipe. Without a C compiler the build
  stops with one line saying what to install.
* The checkout's top-level `assets/` and `conf/` are copied into the package, as
  `mjvar/assets` and `mjvar/conf` (mjvar.resources finds either place).
"""
import importlib.util
import pathlib
import shutil

from setuptools import Extension, setup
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
    cmdclass={"build_ext": BuildKernel, "build_py": BuildPyWithData},
)
