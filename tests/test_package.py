"""mjvar as a package: the data folders are found in a checkout and in an installed wheel,
the kernel library is checked against the ctypes structs and the installed MuJoCo before
any call, and the wheel carries models, configs and the built kernel."""
import ctypes
import os
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from mjvar import resources
from mjvar.kernel import build as _kernel_build, native as _native

REPO = pathlib.Path(__file__).resolve().parents[1]


# ---- the data folders ---------------------------------------------------------------------

def test_a_checkout_reads_its_top_level_assets_and_conf():
    assert resources.resource("assets") == REPO / "assets"
    assert resources.resource("conf") == REPO / "conf"
    assert (resources.resource("assets") / "hopper.xml").is_file()
    assert (resources.resource("conf") / "config.yaml").is_file()


def test_an_installed_package_reads_its_own_copies(tmp_path, monkeypatch):
    package = tmp_path / "site-packages" / "mjvar"
    (package / "assets").mkdir(parents=True)
    (package / "conf").mkdir()
    (tmp_path / "site-packages" / "assets").mkdir()   # somebody else's folder of that name
    monkeypatch.setattr(resources, "PACKAGE", package)
    assert resources.resource("assets") == package / "assets"
    assert resources.resource("conf") == package / "conf"


def test_a_folder_beside_an_installed_package_is_not_mistaken_for_its_own(tmp_path, monkeypatch):
    # the original failure: an install without models read site-packages/assets
    package = tmp_path / "site-packages" / "mjvar"
    package.mkdir(parents=True)
    (tmp_path / "site-packages" / "assets").mkdir()
    monkeypatch.setattr(resources, "PACKAGE", package)
    with pytest.raises(FileNotFoundError, match=r"assets/ folder is missing.*reinstall mjvar"):
        resources.resource("assets")


def test_only_the_known_data_folders_are_looked_up():
    with pytest.raises(ValueError, match="no data folder 'models'.*assets, conf"):
        resources.resource("models")


# ---- the kernel's build checks ------------------------------------------------------------

def _compile(tmp_path, name, digest):
    """_kernel.c compiled by the recipe, with the source digest `digest`."""
    out = tmp_path / name
    subprocess.run(["cc", *_native.CFLAGS, f"-I{_kernel_build.mujoco_include()}",
                    f'-DMJVAR_SOURCE_DIGEST="{digest}"', "-o", str(out), str(_native.SOURCE), "-lm"], check=True)
    return out


def test_the_kernel_describes_the_same_structs_as_ctypes():
    so = _native.lib()
    have = _native.kernel_layout(so)
    assert list(have) == ["Robot", "Sim", "Ctx", "Recorder", "Episode"]
    assert have == _native.expected_layout()
    assert have["Sim"] == (64, {f[0]: 8 * i for i, f in enumerate(_native.Sim._fields_)})   # 8 pointers
    _native.check_build(so, "the loaded kernel")   # and the check agrees


def _like(struct, fields):
    """A ctypes Structure of `struct`'s name with other fields: what a _native.py that
    drifted from kernel.c would hold."""
    return type(struct.__name__, (ctypes.Structure,), {"_fields_": fields})


SIM, EPISODE, CTX = _native.Sim._fields_, _native.Episode._fields_, _native.Ctx._fields_
SWAPPED_SIM = _like(_native.Sim, [SIM[0], SIM[2], SIM[1], *SIM[3:]])   # qpos, qvel exchanged: same size
WIDER_EPISODE = _like(_native.Episode, [(n, ctypes.c_double if n == "t" else t) for n, t in EPISODE])
SHORT_CTX = _like(_native.Ctx, CTX[:-1])
LONG_CTX = _like(_native.Ctx, CTX + [("extra", ctypes.c_int)])


@pytest.mark.parametrize("structs,message", [
    ((_native.Robot, SWAPPED_SIM, _native.Ctx, _native.Recorder, _native.Episode),
     r"Sim\.qvel at offset 16 in C, 8 in ctypes"),
    ((_native.Robot, _native.Sim, _native.Ctx, _native.Recorder, WIDER_EPISODE),
     r"Episode\.done at offset 84 in C, 88 in ctypes"),
    ((_native.Robot, _native.Sim, SHORT_CTX, _native.Recorder, _native.Episode),
     r"Ctx\.sigma is in the C struct, not in ctypes"),
    ((_native.Robot, _native.Sim, LONG_CTX, _native.Recorder, _native.Episode), r"Ctx\.extra is not in the C struct"),
    ((_native.Robot, _native.Sim, _native.Recorder, _native.Episode), r"the C struct Ctx has no ctypes Structure"),
])
def test_a_library_whose_structs_differ_from_ctypes_is_refused(structs, message):
    with pytest.raises(_native.KernelError, match=message + r".*would corrupt memory.*reinstall mjvar"):
        _native.check_build(_native.lib(), "the loaded kernel", structs=structs)


def test_a_library_built_against_another_mujoco_is_refused(monkeypatch):
    so = _native.lib()
    built = so.mjv_mujoco_version()
    monkeypatch.setattr(_native, "installed_mujoco_version", lambda: built + 1)
    name = _native._version_name(built)
    with pytest.raises(_native.KernelError, match=rf"built against MuJoCo {name}, but MuJoCo "
                                                  rf"{_native._version_name(built + 1)} is installed.*reinstall mjvar"
                                                  rf".*pip install mujoco=={name}"):
        _native.check_build(so, "the loaded kernel")


@pytest.mark.parametrize("patch,message", [
    ("from mjvar.kernel import native as _native; _native.installed_mujoco_version = lambda: 9009009",
     "built against MuJoCo .* but MuJoCo 9.9.9 is installed"),
    ("import ctypes; from mjvar.kernel import native as n\n"
     "n.STRUCTS = (n.Robot, type('Sim', (ctypes.Structure,), {'_fields_': n.Sim._fields_[:-1]}), n.Ctx, n.Episode)",
     r"Sim\.warning is in the C struct, not in ctypes"),
])
def test_a_refused_kernel_is_a_one_line_exit_of_train(tmp_path, patch, message):
    code = patch + "\nimport runpy, sys; sys.argv = ['mjvar.train'] + sys.argv[1:]\n" \
                   "runpy.run_module('mjvar.train', run_name='__main__')\n"
    env = dict(os.environ, MUJOCO_GL="disable", MJVAR_CACHE=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-c", code, f"hydra.run.dir={tmp_path / 'run'}", "es.pop_size=4",
                           "task.hidden=4", "es.max_steps=2000", "log.console=false"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert re.search(message, lines[0]) and "reinstall mjvar" in lines[0], lines[0]


def test_the_recorded_mujoco_version_is_the_installed_one():
    import mujoco
    assert _native.lib().mjv_mujoco_version() == mujoco.mj_version()
    assert _native._version_name(mujoco.mj_version()) == mujoco.__version__.split("+")[0]


def test_a_checkout_uses_its_built_kernel_only_while_it_matches_the_source(tmp_path, monkeypatch):
    monkeypatch.setenv("MJVAR_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("MJVAR_BUILD_KERNEL", raising=False)
    current = _compile(tmp_path, "current.so", _kernel_build.source_digest())
    monkeypatch.setattr(_native, "BUILT", current)
    assert _native.library_path() == current
    monkeypatch.setenv("MJVAR_BUILD_KERNEL", "1")   # asked for the on-demand build
    assert _native.library_path() == _native.cached_library()
    monkeypatch.delenv("MJVAR_BUILD_KERNEL")
    stale = _compile(tmp_path, "stale.so", "0123456789abcdef")   # built from an older kernel.c
    monkeypatch.setattr(_native, "BUILT", stale)
    assert _native.library_path() == _native.cached_library()


def test_an_installed_package_loads_its_built_kernel_and_never_compiles(tmp_path, monkeypatch):
    built = _compile(tmp_path, "built.so", _kernel_build.source_digest())
    monkeypatch.setattr(_native, "SOURCE", tmp_path / "absent.c")   # a wheel carries no source
    monkeypatch.setattr(_native, "BUILT", built)

    def no_compiler():
        raise AssertionError("an installed mjvar looked for a compiler")
    monkeypatch.setattr(_native, "_compiler", no_compiler)
    monkeypatch.setenv("MJVAR_BUILD_KERNEL", "1")
    assert _native.library_path() == built
    monkeypatch.setattr(_native, "BUILT", tmp_path / "missing.so")
    with pytest.raises(_native.KernelError, match=r"has no compiled kernel .*missing\.so is missing.*reinstall"):
        _native.library_path()


# ---- the wheel ----------------------------------------------------------------------------

def _source_copy(tmp_path) -> pathlib.Path:
    """The checkout's source files: no build folders, no in-place kernel, no venv."""
    src = tmp_path / "src"
    try:
        files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO, capture_output=True,
                               text=True, check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):   # not a git checkout (an unpacked sdist)
        shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
            ".git", ".venv", "venv", "build", "dist", "*.egg-info", "*.so", "__pycache__", "outputs", "multirun"))
        return src
    for f in files:
        if (REPO / f).is_file():
            (src / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / f, src / f)
    return src


def _pip_wheel(src, out, **env):
    setuptools = pytest.importorskip("setuptools")
    if tuple(int(x) for x in setuptools.__version__.split(".")[:2]) < (70, 1):
        pytest.skip("building a wheel without isolation needs setuptools >= 70.1 (mjvar's `test` extra)")
    return subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                           "-w", str(out), str(src)], env=dict(os.environ, **env), capture_output=True, text=True,
                          timeout=300)


@pytest.mark.wheel
def test_the_wheel_carries_models_configs_reference_data_and_the_built_kernel(tmp_path):
    res = _pip_wheel(_source_copy(tmp_path), tmp_path / "dist")
    assert res.returncode == 0, res.stdout + res.stderr
    (wheel,) = (tmp_path / "dist").glob("mjvar-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    from mjvar.tasks import ROBOTS
    for robot in ROBOTS:
        assert f"mjvar/assets/{robot}.xml" in names
    conf = {f"mjvar/conf/{p.relative_to(REPO / 'conf')}" for p in (REPO / "conf").rglob("*.yaml")}
    assert "mjvar/conf/config.yaml" in conf and conf <= names        # every config group, every option
    assert "mjvar/data/pybullet_locomotion.json" in names
    from mjvar import zoo   # the pretrained controllers and their provenance
    assert {f"mjvar/zoo/{r}.npz" for r in zoo.names()} | {"mjvar/zoo/provenance.json"} <= names
    # tagged for what it needs: any Python 3 (a ctypes library, no CPython ABI), the kernel's glibc
    import platform
    assert re.fullmatch(rf"mjvar-0\.1\.0-py3-none-manylinux_2_\d+_{platform.machine()}\.whl", wheel.name), wheel.name
    (kernel,) = [n for n in names if n.startswith("mjvar/kernel/_lib") and n.endswith(".so")]
    assert not [n for n in names if n.endswith(".c")]                # nothing an install could compile
    # the shipped library is the kernel this mjvar expects: its structs and this MuJoCo
    so_path = tmp_path / "unpacked" / kernel
    so_path.parent.mkdir(parents=True)
    so_path.write_bytes(zipfile.ZipFile(wheel).read(kernel))
    so = ctypes.CDLL(str(so_path))
    _native.check_build(so, so_path)
    so.mjv_source_digest.restype = ctypes.c_char_p
    assert so.mjv_source_digest().decode() == _kernel_build.source_digest()
    # and computes the same bits as the kernel this test process loaded (same flags)
    so = _native.load(so_path)
    o, h, a, batch = 22, 50, 6, 5
    rng = np.random.default_rng(0)
    x, params = rng.standard_normal((batch, o)), rng.standard_normal((batch, o * h + h + h * a + a))
    rows = np.arange(batch, dtype=np.int64)
    outs = []
    for lib in (so, _native.lib()):
        out, hid = np.empty((batch, a)), np.empty(h)
        lib.mjv_policy(batch, o, h, a, x.ctypes.data, params.ctypes.data, params.shape[1], rows.ctypes.data,
                       hid.ctypes.data, out.ctypes.data)
        outs.append(out)
    assert outs[0].tobytes() == outs[1].tobytes()
    import mujoco
    meta = zipfile.ZipFile(wheel).read("mjvar-0.1.0.dist-info/METADATA").decode()
    assert f"Requires-Dist: mujoco=={mujoco.__version__}" in meta     # the MuJoCo it was built against


@pytest.mark.wheel
def test_a_source_build_without_a_compiler_says_what_to_install(tmp_path):
    res = _pip_wheel(_source_copy(tmp_path), tmp_path / "dist", CC=str(tmp_path / "no-such-cc"))
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert "needs a C compiler" in out and "no-such-cc" in out and "apt-get install gcc" in out, out
    assert "Traceback" not in out, out
    assert not list((tmp_path / "dist").glob("*.whl"))


# the architecture: each sub-package builds only on those below it; the method (the
# top-level modules, tasks/ and kernel/) knows nothing of files, evaluation, rendering,
# analysis or command lines. Within a layer no module may be in an import circle
# (test_no_module_of_mjvar_is_in_an_import_circle): the layers alone cannot see one there
LAYERS = {"store": 1, "zoo": 1, "evaluation": 2, "render": 3, "gym": 4, "analysis": 4, "apps": 5}
ENTRY_POINTS = {"train", "evaluate", "report", "bench", "fidelity", "presets", "checkpoint", "ivscan", "view"}


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1 or parts[1] in ENTRY_POINTS or parts[-1] == "__main__":
        return 9   # mjvar itself and the `python -m mjvar.<name>` entry points: above everything
    return LAYERS.get(parts[1], 0)


def _imports(path: pathlib.Path):
    """Every mjvar module that `path` imports, at the top or inside a function."""
    import ast
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "mjvar":
            yield from ([node.module] if node.module != "mjvar" else [f"mjvar.{a.name}" for a in node.names])
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.split(".")[0] == "mjvar")


def test_no_module_imports_one_of_a_higher_layer():
    package = REPO / "mjvar"
    breaks = []
    for path in sorted(package.rglob("*.py")):
        module = ".".join(path.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
        for target in _imports(path):
            if _layer(target) > _layer(module):
                breaks.append(f"{module} imports {target}")
    assert not breaks, "layers broken (method < store < evaluation < render < gym, analysis < apps): " + "; ".join(breaks)
    # and the check sees imports at all: the apps import the layers below them
    assert "mjvar.evaluation.protocol" in set(_imports(package / "apps" / "evaluate.py"))


def module_graph(package: pathlib.Path = REPO / "mjvar") -> dict:
    """Every mjvar module -> the mjvar modules it imports, at the top or inside a function
    (`from mjvar.tasks import robots` is mjvar.tasks.robots; relative imports resolved)."""
    import ast
    files = {".".join(p.relative_to(package.parent).with_suffix("").parts).removesuffix(".__init__"): p
             for p in sorted(package.rglob("*.py"))}

    def module(name):   # the module a dotted name is, or lies in
        while name and name not in files:
            name = name.rpartition(".")[0]
        return name
    graph = {}
    for name, path in files.items():
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        out = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = ".".join(here[:len(here) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else node.module or ""
                if base.split(".")[0] == "mjvar":
                    out |= {f"{base}.{a.name}" if f"{base}.{a.name}" in files else module(base) for a in node.names}
            elif isinstance(node, ast.Import):
                out |= {module(a.name) for a in node.names if a.name.split(".")[0] == "mjvar"}
        graph[name] = out - {name, ""}
    return graph


def import_circles(graph: dict) -> list:
    """The import circles of `graph` (its strongly connected parts of more than one module),
    each sorted."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):   # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while not part or part[-1] != v:
                part.append(stack.pop())
                on.discard(part[-1])
            if len(part) > 1:
                found.append(sorted(part))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def test_no_module_of_mjvar_is_in_an_import_circle():
    """Imports inside functions count: a circle through them is one the layers cannot see
    when its modules share a layer (kernel/native.py <-> rewards.py <-> tasks/robots.py was)."""
    graph = module_graph()
    assert not import_circles(graph), f"import circles: {import_circles(graph)}"
    # the check sees the real graph: an edge from the kernel back into the method closes one
    assert "mjvar.kernel.native" in graph["mjvar.rewards"] and "mjvar.kernel.native" in graph["mjvar.tasks.robots"]
    closed = {**graph, "mjvar.kernel.native": graph["mjvar.kernel.native"] | {"mjvar.rewards"}}
    assert ["mjvar.kernel.native", "mjvar.rewards"] in import_circles(closed)


def test_the_circle_finder_finds_a_planted_circle_and_only_it():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set(), "f": set()}
    assert import_circles(graph) == [["a", "b", "c"]]


def test_the_entry_points_only_start_their_apps():
    """`python -m mjvar.<name>` modules hold no code of their own: each imports its app's
    main (under __main__ only, so importing them runs nothing)."""
    for name in sorted(ENTRY_POINTS):
        text = (REPO / "mjvar" / f"{name}.py").read_text()
        assert 'if __name__ == "__main__":' in text and "import main" in text, name
        assert "def " not in text and "class " not in text, name
