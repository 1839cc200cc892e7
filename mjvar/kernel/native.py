"""The compiled kernel (`kernel.c`), loaded with ctypes.

An installed mjvar carries the kernel built with the package (`mjvar/kernel/_lib.so`, a
setuptools extension compiled by `pip install` / `pip wheel`): no compiler is needed at
run time. A checkout (the source beside this file) uses the built library while it was
built from that very source against this MuJoCo, and otherwise compiles `kernel.c` on
demand with the system's C compiler into a cache folder (`$MJVAR_CACHE`, default
`~/.cache/mjvar`; `MJVAR_BUILD_KERNEL=1` always does). `build` holds the one
compile recipe.

ctypes releases the GIL during every call, so several Python threads run episodes at
once. MuJoCo's functions are passed in as the addresses of the `libmujoco` that the
`mujoco` package loaded, so the kernel steps the very MjData objects the bindings
created. Before any call, loading checks what the library was built from: the size and
field offsets of every struct passed through ctypes (the `Structure`s below against the
C structs) and the MuJoCo version of the headers it was compiled with.

The kernel's own facts are read from the library, not restated here: its array limits
(`limits()`: MAXJ, MAXC, MAXP, which size the `Robot` struct, declared when the library
is loaded) and its reward formulas with their term names (`reward_kinds()`).
"""
from __future__ import annotations

import ctypes
import glob
import hashlib
import os
import pathlib
import shutil
import stat
import subprocess
import sys
import tempfile
import threading

import mujoco
import numpy as np

from mjvar.kernel import build

PACKAGE = pathlib.Path(__file__).resolve().parent
SOURCE = build.SOURCE
BUILT = PACKAGE / build.LIBRARY
CFLAGS = [*build.COMPILE_FLAGS, "-fPIC", "-shared"]

class KernelError(RuntimeError):
    """The compiled kernel cannot be built or may not be loaded (no compiler, a cache
    folder that is not private, a failed compile, no libmujoco, a library built for
    other structs or another MuJoCo)."""


_lock = threading.Lock()
_lib = None

P = ctypes.POINTER
c_double_p = P(ctypes.c_double)


class Robot(ctypes.Structure):
    """The kernel's Robot. Its arrays have the kernel's sizes (MAXJ, MAXC, MAXP), so its
    fields are declared by `_declare_robot` when the library is first loaded, before any
    Robot is made."""


def _declare_robot(limits: dict) -> None:
    if "_fields_" in Robot.__dict__:
        return
    J, C, P = limits["MAXJ"], limits["MAXC"], limits["MAXP"]
    d, i = ctypes.c_double, ctypes.c_int
    Robot._fields_ = [
        ("nq", i), ("nbody", i), ("nu", i), ("obs_size", i), ("torso", i), ("s_z", i), ("s_linvel", i),
        ("ncontact", i), ("nbad", i), ("s_contact", i * C), ("bad", i * C), ("jq", i * J), ("jv", i * J),
        ("jmid", d * J), ("jhalf", d * J), ("has_z", i), ("has_pitch", i), ("upright_z", d),
        ("pitch_limit", d), ("reward_kind", i), ("rl_ends_early", i), ("alive_bonus", d),
        ("electricity_cost", d), ("stall_cost", d), ("dt", d), ("target_x", d), ("target_y", d),
        ("obs_clip", d), ("joint_limit", d), ("fallen_penalty", d), ("limit_cost", d), ("excess_cost", d),
        ("heading_cost", d), ("velocity_scale", d), ("joint_speed_scale", d), ("nparts", i),
        ("npart_sites", i), ("part_site", i * P), ("has_z0", i), ("z0", d), ("runaway_speed", d)]


class Sim(ctypes.Structure):
    _fields_ = [("data", ctypes.c_void_p), ("qpos", ctypes.c_void_p), ("qvel", ctypes.c_void_p),
                ("ctrl", ctypes.c_void_p), ("sensordata", ctypes.c_void_p), ("site_xpos", ctypes.c_void_p),
                ("xmat", ctypes.c_void_p), ("warning", ctypes.c_void_p)]


MJFUN = ctypes.c_void_p


class Ctx(ctypes.Structure):
    _fields_ = [("model", ctypes.c_void_p), ("reset", MJFUN), ("forward", MJFUN), ("step", MJFUN),
                ("step1", MJFUN), ("step2", MJFUN), ("nsub", ctypes.c_int), ("hidden", ctypes.c_int),
                ("norm_mean", ctypes.c_void_p), ("norm_std", ctypes.c_void_p),
                ("norm_clip", ctypes.c_double), ("sigma", ctypes.c_void_p)]


class Recorder(ctypes.Structure):
    """An instrument's record of one episode (the evaluator's recorder hook, mjvar.bench):
    the applied controls into `ctrl_log` ([T, nu], or NULL), and with `timing` the
    seconds spent inside MuJoCo's step calls added to `physics_s`."""
    _fields_ = [("ctrl_log", ctypes.c_void_p), ("timing", ctypes.c_int), ("physics_s", ctypes.c_double)]


class Episode(ctypes.Structure):
    _fields_ = [("W1", ctypes.c_void_p), ("b1", ctypes.c_void_p), ("W2", ctypes.c_void_p),
                ("b2", ctypes.c_void_p), ("obs_log", ctypes.c_void_p), ("rec", ctypes.c_void_p),
                ("z0", ctypes.c_double), ("dist", ctypes.c_double), ("angle", ctypes.c_double),
                ("ret", ctypes.c_double), ("t", ctypes.c_int), ("done", ctypes.c_int),
                ("diverged", ctypes.c_int)]


def _cache_dir() -> pathlib.Path:
    """$MJVAR_CACHE, else ~/.cache/mjvar, else (no writable home) a folder in /tmp."""
    if os.environ.get("MJVAR_CACHE"):
        return pathlib.Path(os.environ["MJVAR_CACHE"])
    home = pathlib.Path.home() / ".cache" / "mjvar"
    try:
        home.mkdir(parents=True, exist_ok=True)
        if os.access(home, os.W_OK):
            return home
    except OSError:
        pass
    return pathlib.Path(tempfile.gettempdir()) / f"mjvar-{os.getuid()}"


def _check_private(path: pathlib.Path, what: str) -> None:
    """The kernel is code that runs in this process: load it only from a file, and a
    folder, that nobody else owns or can write (another user could plant a library in a
    shared temp folder or an open $MJVAR_CACHE)."""
    st = os.lstat(path)
    fix = "set MJVAR_CACHE to a folder of your own (mode 700)"
    if stat.S_ISLNK(st.st_mode):
        raise KernelError(f"mjvar's kernel {what} {path} is a symbolic link; mjvar loads no code through one: {fix}")
    if st.st_uid != os.getuid():
        raise KernelError(f"mjvar's kernel {what} {path} belongs to uid {st.st_uid}, not to you (uid "
                           f"{os.getuid()}); mjvar loads no code from it: {fix}")
    if st.st_mode & 0o022:
        raise KernelError(f"mjvar's kernel {what} {path} is writable by others (mode {stat.S_IMODE(st.st_mode):o}); "
                           f"mjvar loads no code from it: chmod go-w it, or {fix}")


def _compiler() -> str:
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    raise KernelError("mjvar compiles its evaluation kernel (mjvar/kernel/kernel.c) on first use in a checkout "
                       "and found no C compiler: install one (Debian: apt-get install gcc) or set CC, or "
                       "install mjvar's wheel, which carries the kernel built")


def library_path() -> pathlib.Path:
    """The kernel to load: an installed package's built library; in a checkout, the built
    library while it matches the source and MuJoCo, else the on-demand build."""
    if not SOURCE.exists():   # an installed wheel: its built library is the only kernel
        if not BUILT.exists():
            raise KernelError(f"this mjvar installation has no compiled kernel ({BUILT} is missing): "
                               "reinstall mjvar (pip install --force-reinstall <mjvar wheel>)")
        return BUILT
    if BUILT.exists() and os.environ.get("MJVAR_BUILD_KERNEL") != "1" and _built_from_here(BUILT):
        return BUILT
    return cached_library()


def _built_from_here(path: pathlib.Path) -> bool:
    """Whether a checkout's built library (`pip install -e .` builds it in place) was
    built from the `kernel.c` beside it, against the MuJoCo installed now."""
    so = ctypes.CDLL(str(path))
    if not hasattr(so, "mjv_source_digest"):
        return False
    so.mjv_source_digest.restype = ctypes.c_char_p
    return (so.mjv_source_digest().decode() == build.source_digest()
            and so.mjv_mujoco_version() == installed_mujoco_version())


def cached_library() -> pathlib.Path:
    """The on-demand build of a checkout's `kernel.c` for these flags and this MuJoCo,
    compiled into the cache folder if missing."""
    key = SOURCE.read_bytes() + " ".join(CFLAGS).encode() + str(installed_mujoco_version()).encode()
    digest = hashlib.sha256(key).hexdigest()[:16]
    folder = _cache_dir()
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as e:
        raise KernelError(f"mjvar's kernel cache {folder} cannot be created ({e.strerror}): "
                           "set MJVAR_CACHE to a writable folder of your own") from None
    _check_private(folder, "cache folder")
    out = folder / f"mjvar_kernel_{digest}_{sys.implementation.cache_tag}_{os.uname().machine}.so"
    if os.path.lexists(out):
        _check_private(out, "library")
        return out
    cc = _compiler()
    try:
        include = build.mujoco_include()
    except FileNotFoundError as e:
        raise KernelError(f"mjvar cannot compile its kernel: {e}") from None
    macros = [f"-D{k}={v}" for k, v in build.defines()]
    # build beside the target and rename: concurrent processes never load a partial file
    fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".so.tmp")
    os.close(fd)
    try:
        res = subprocess.run([cc, *CFLAGS, f"-I{include}", *macros, "-o", tmp, str(SOURCE), "-lm"],
                             capture_output=True, text=True)
        if res.returncode != 0:
            raise KernelError(f"compiling {SOURCE} with {cc} failed:\n{res.stderr}")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


STRUCTS = (Robot, Sim, Ctx, Recorder, Episode)   # every struct passed through ctypes


def _predates(so: ctypes.CDLL, path, what: str) -> None:
    if not hasattr(so, what):
        raise KernelError(f"mjvar's kernel {path} predates its {what} export: reinstall mjvar (pip install "
                          "--force-reinstall <mjvar wheel>, or pip install -e . in a checkout)")


def kernel_limits(so: ctypes.CDLL, path="") -> dict:
    """The library's array limits: {"MAXJ": 32, ...}."""
    _predates(so, path, "mjv_limits")
    so.mjv_limits.restype = ctypes.c_char_p
    return {k: int(v) for k, v in (item.split("=") for item in so.mjv_limits().decode().split(",")[:-1])}


def kernel_reward_kinds(so: ctypes.CDLL, path="") -> dict:
    """The library's reward formulas: {name: (kind number, term names in its order)}."""
    _predates(so, path, "mjv_reward_kinds")
    so.mjv_reward_kinds.restype = ctypes.c_char_p
    entries = [e.split(":") for e in so.mjv_reward_kinds().decode().split(";")[:-1]]
    return {name: (kind, tuple(terms.split(","))) for kind, (name, terms) in enumerate(entries)}


def limits() -> dict:
    """The loaded kernel's array limits (MAXJ actuators, MAXC contacts, MAXP part sites)."""
    return _facts()[0]


def reward_kinds() -> dict:
    """The loaded kernel's reward formulas: {"rl" or an R-EA kind: (its number, its term
    names in the order the kernel fills them)}."""
    return _facts()[1]


_facts_cache = None


def _facts():
    global _facts_cache
    if _facts_cache is None:
        so = lib()
        kinds = kernel_reward_kinds(so)
        names = [terms for _, terms in sorted(kinds.values())]
        _facts_cache = kernel_limits(so), kinds, names, max(len(t) for t in names)
    return _facts_cache


def kernel_layout(so: ctypes.CDLL) -> dict:
    """The library's structs as it was compiled: {name: (size, {field: offset})}."""
    so.mjv_layout.argtypes = [ctypes.c_void_p, ctypes.c_int]
    so.mjv_layout.restype = ctypes.c_int
    so.mjv_layout_names.restype = ctypes.c_char_p
    n = so.mjv_layout(None, 0)
    table = (ctypes.c_int * n)()
    so.mjv_layout(table, n)
    numbers, out = iter(table), {}
    for entry in so.mjv_layout_names().decode().split(";")[:-1]:
        name, fields = entry.split(":")
        size, count = next(numbers), next(numbers)
        fields = fields.split(",")[:-1]
        assert len(fields) == count, "the kernel's layout table and its names disagree"
        out[name] = (size, {f: next(numbers) for f in fields})
    return out


def expected_layout(structs=None) -> dict:
    """The same description from the ctypes Structures (default: STRUCTS)."""
    structs = STRUCTS if structs is None else structs
    return {s.__name__: (ctypes.sizeof(s), {f[0]: getattr(s, f[0]).offset for f in s._fields_}) for s in structs}


def _layout_difference(have: dict, want: dict) -> str | None:
    """The first struct, and field, whose size or offset differs (None: the same)."""
    for name, (size, fields) in want.items():
        if name not in have:
            return f"the kernel has no struct {name}"
        csize, cfields = have[name]
        for field, offset in fields.items():
            if field not in cfields:
                return f"{name}.{field} is not in the C struct"
            if cfields[field] != offset:
                return f"{name}.{field} at offset {cfields[field]} in C, {offset} in ctypes"
        extra = [f for f in cfields if f not in fields]
        if extra:
            return f"{name}.{extra[0]} is in the C struct, not in ctypes"
        if csize != size:
            return f"{name}: {csize} bytes in C, {size} bytes in ctypes"
    extra = [n for n in have if n not in want]
    return f"the C struct {extra[0]} has no ctypes Structure" if extra else None


def installed_mujoco_version() -> int:
    """The version of the libmujoco the bindings loaded (mjVERSION_HEADER's form: 4000001)."""
    return mujoco.mj_version()


def _version_name(v: int) -> str:
    return f"{v // 1000000}.{v // 1000 % 1000}.{v % 1000}"


def check_build(so: ctypes.CDLL, path, structs=None) -> None:
    """Refuse a library whose structs differ from the ctypes Structures here, or that was
    compiled against another MuJoCo than the one installed."""
    rebuild = ("reinstall mjvar (pip install --force-reinstall <mjvar wheel>, or pip install -e . in a "
               "checkout)")
    if not hasattr(so, "mjv_layout_names"):
        raise KernelError(f"mjvar's kernel {path} predates its layout check: {rebuild}")
    _declare_robot(kernel_limits(so, path))
    diff = _layout_difference(kernel_layout(so), expected_layout(structs))
    if diff:
        raise KernelError(f"mjvar's kernel {path} does not match mjvar/kernel/native.py's ctypes structs ({diff}): "
                           f"calling it would corrupt memory; {rebuild}")
    so.mjv_mujoco_version.restype = ctypes.c_int
    built, installed = so.mjv_mujoco_version(), installed_mujoco_version()
    if built != installed:
        raise KernelError(f"mjvar's kernel {path} was built against MuJoCo {_version_name(built)}, but MuJoCo "
                           f"{_version_name(installed)} is installed: {rebuild} against this MuJoCo, or "
                           f"pip install mujoco=={_version_name(built)}")


def load(path) -> ctypes.CDLL:
    """The kernel library at `path`, checked, with its functions' signatures."""
    so = ctypes.CDLL(str(path))
    check_build(so, path)
    vp, ip, dp = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    so.mjv_observe.argtypes = [vp, vp, dp, vp, vp, vp]
    so.mjv_observe.restype = None
    so.mjv_start.argtypes = [vp, vp, vp, vp]
    so.mjv_start.restype = None
    so.mjv_reward.argtypes = [vp, vp, dp, vp, vp, vp, vp, vp]
    so.mjv_reward.restype = dp
    so.mjv_policy.argtypes = [ip, ip, ip, ip, vp, vp, ctypes.c_long, vp, vp, vp]
    so.mjv_policy.restype = None
    so.mjv_episode_begin.argtypes = [vp, vp, vp, vp, vp]
    so.mjv_episode_begin.restype = None
    so.mjv_episode_steps.argtypes = [vp, vp, vp, vp, ip, vp, vp]
    so.mjv_episode_steps.restype = ip
    return so


def lib() -> ctypes.CDLL:
    global _lib
    with _lock:
        if _lib is None:
            _lib = load(library_path())
        return _lib


def _libmujoco() -> ctypes.CDLL:
    """The libmujoco shared library that the mujoco package itself loaded."""
    here = pathlib.Path(mujoco.__file__).parent
    found = sorted(glob.glob(str(here / "libmujoco.so*"))) or sorted(glob.glob(str(here / "libmujoco*.dylib")))
    if not found:
        raise KernelError(f"no libmujoco shared library next to {mujoco.__file__}")
    return ctypes.CDLL(found[0])


_mj = None


def mujoco_functions() -> dict:
    global _mj
    if _mj is None:
        so = _libmujoco()
        _mj = {k: ctypes.cast(getattr(so, f), ctypes.c_void_p).value for k, f in
               dict(reset="mj_resetData", forward="mj_forward", step="mj_step", step1="mj_step1",
                    step2="mj_step2").items()}
    return _mj


def make_sim(data: mujoco.MjData) -> Sim:
    """The addresses of an MjData's arrays (stable for the MjData's lifetime)."""
    s = Sim()
    s.data = data._address
    for f in ("qpos", "qvel", "ctrl", "sensordata", "site_xpos", "xmat"):
        setattr(s, f, getattr(data, f).ctypes.data)
    s.warning = data.warning.lastinfo.ctypes.data
    return s


def start(robot: Robot, sim: Sim):
    """At the start of an episode (after the reset's forward): (the height observation's
    origin z0, the distance to the target). The kernel decides z0 (the robot's fixed z0,
    else the torso height now) for the dm_control task and the evaluator alike."""
    z0, dist = ctypes.c_double(), ctypes.c_double()
    lib().mjv_start(ctypes.byref(robot), ctypes.byref(sim), ctypes.byref(z0), ctypes.byref(dist))
    return z0.value, dist.value


def observe(robot: Robot, sim: Sim, z0: float, obs: np.ndarray):
    """The raw observation of `sim`'s current state into `obs` [obs_size]; returns
    (torso height, distance to the target)."""
    z, dist = ctypes.c_double(), ctypes.c_double()
    lib().mjv_observe(ctypes.byref(robot), ctypes.byref(sim), z0, obs.ctypes.data, ctypes.byref(z),
                      ctypes.byref(dist))
    return z.value, dist.value


def reward(robot: Robot, sim: Sim, dist_prev: float, action: np.ndarray):
    """The step's reward after a physics step, for the noisy unclipped `action` [nu]:
    (total, {term name: weighted value}, distance to the target, terminated)."""
    action = np.ascontiguousarray(action, dtype=np.float64)
    names = _term_names()[robot.reward_kind]
    terms, n, dist, done = np.empty(max_terms()), ctypes.c_int(), ctypes.c_double(), ctypes.c_int()
    total = lib().mjv_reward(ctypes.byref(robot), ctypes.byref(sim), dist_prev, action.ctypes.data,
                             terms.ctypes.data, ctypes.byref(n), ctypes.byref(dist), ctypes.byref(done))
    if n.value != len(names):
        raise KernelError(f"the kernel filled {n.value} reward terms for a formula it names {len(names)} "
                          f"({', '.join(names)}): REWARD_KINDS and reward_terms disagree in mjvar/kernel/kernel.c")
    return total, dict(zip(names, terms[:n.value].tolist())), dist.value, bool(done.value)


def max_terms() -> int:
    """The most reward terms the kernel fills in one step (the room a caller gives it)."""
    return _facts()[3]


def _term_names() -> list:
    """Each kind number's term names."""
    return _facts()[2]
