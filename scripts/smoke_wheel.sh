#!/usr/bin/env bash
# The installed wheel, away from the checkout. Builds the source distribution and, from
# it, the wheel (an isolated build: pyproject's build requirements only); installs the
# wheel in a fresh virtual environment; then, from a folder outside the checkout, with no
# C compiler on PATH and an empty kernel cache, runs the tasks, a tiny training, an
# evaluation, a report, a bench, one rendered clip and a pretrained (zoo) controller, and
# checks what each wrote. The wheel's tag is checked against `auditwheel show` (py3-none and
# the manylinux platform the kernel needs), and the wheel is installed in a venv of every
# other CPython this machine has (PYTHONS, default: pyenv's versions and /usr/bin/python3.*):
# those below pyproject's requires-python must refuse it naming it; the others run the
# tasks, the kernel, an evaluation of zoo:hopper and a rendered clip (without PyTorch,
# which only training needs: its CPU build is installed for PYTHON alone, from this
# machine's wheels).
#   scripts/smoke_wheel.sh [WORK_DIR]   (default: a new temporary folder; PYTHON=python3)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$(mktemp -d)}
mkdir -p "$work" && work=$(cd "$work" && pwd)
PYTHON=${PYTHON:-python3}
case "$work/" in "$repo"/*) echo "smoke_wheel: WORK_DIR must lie outside the checkout" >&2; exit 2;; esac
fail() { echo "smoke_wheel: FAILED: $*" >&2; exit 1; }
t0=$(date +%s)

echo "smoke_wheel: building sdist and wheel into $work/dist"
"$PYTHON" -m venv "$work/venv"
venv=$work/venv
pip() { "$venv/bin/pip" install -q "$@" >>"$work/pip.log" 2>&1 || { tail -30 "$work/pip.log"; fail "pip install $*"; }; }
pip build
"$venv/bin/python" -m build -q --outdir "$work/dist" "$repo" >"$work/build.log" 2>&1 || { tail -30 "$work/build.log"; fail "build"; }
sdist=$(ls "$work"/dist/mjvar-*.tar.gz)
wheel=$(ls "$work"/dist/mjvar-*.whl)
tar -tzf "$sdist" >"$work/sdist.txt"
for f in assets/hopper.xml conf/config.yaml mjvar/kernel/kernel.c setup.py MANIFEST.in tests/conftest.py; do
  grep -q "^mjvar-[^/]*/$f\$" "$work/sdist.txt" || fail "the sdist lacks $f"
done
echo "smoke_wheel: $(basename "$wheel"): $(( $(stat -c %s "$wheel") / 1024 )) KiB, sdist $(( $(stat -c %s "$sdist") / 1024 )) KiB"

# the tag says what the wheel needs: any Python 3 (the kernel is a ctypes library), and the
# manylinux platform auditwheel finds for the glibc symbols the kernel links
tag=$(basename "$wheel" .whl); plat=${tag##*-}
case "$tag" in mjvar-*-py3-none-manylinux_2_*) ;; *) fail "the wheel is tagged $tag, not py3-none-manylinux_2_N";; esac
pip auditwheel
"$venv/bin/auditwheel" show "$wheel" >"$work/auditwheel.txt" 2>&1 || { cat "$work/auditwheel.txt"; fail "auditwheel show"; }
tr '\n' ' ' <"$work/auditwheel.txt" | grep -q "consistent with the following platform tag: \"$plat\"" \
  || { cat "$work/auditwheel.txt"; fail "auditwheel show does not find the wheel's tag $plat"; }
echo "smoke_wheel: auditwheel show: consistent with $plat"

echo "smoke_wheel: installing it into a fresh venv"
# the CPU build of PyTorch first: a plain `torch` requirement would pull a CUDA build
pip torch==2.13.0
pip "$wheel"
t1=$(date +%s)

away=$work/away
mkdir -p "$away" "$work/cache"
cd "$away"
# no compiler on PATH, no checkout on sys.path, a kernel cache that must stay empty
run() { env -u PYTHONPATH PATH="$venv/bin" MJVAR_CACHE="$work/cache" MUJOCO_GL=egl "$venv/bin/python" "$@"; }
[ -z "$(env PATH="$venv/bin" sh -c 'command -v cc gcc clang' 2>/dev/null)" ] || fail "a C compiler is on the smoke PATH"

run - <<'EOF'
import pathlib, mjvar, mjvar.kernel.native as native
from mjvar.tasks import ROBOTS, load
site = pathlib.Path(mjvar.__file__).parent
assert "site-packages" in str(site), site
assert native.library_path().parent == site / "kernel", native.library_path()
for name in ROBOTS:
    env = load(name, seed=0)
    ts = env.step(env.action_spec().generate_value())
    assert ts.observation["observations"].ndim == 1
print("smoke_wheel: tasks ok from", site)
EOF
run -m mjvar.train es.max_steps=20000 es.pop_size=8 task.hidden=8 log.console=false hydra.run.dir="$away/runs/hop" \
  >"$away/train.log" 2>&1 || { tail -20 "$away/train.log"; fail "mjvar.train"; }
[ -s runs/hop/best.npz ] && [ -s runs/hop/run.json ] || fail "train wrote no best.npz / run.json"
run -m mjvar.evaluate run=runs/hop episodes=2 tensorboard=false >"$away/evaluate.log" 2>&1 \
  || { tail -20 "$away/evaluate.log"; fail "mjvar.evaluate"; }
[ -s runs/hop/evaluation.json ] || fail "evaluate wrote no evaluation.json"
run -m mjvar.report sweep=runs out=report >"$away/report.log" 2>&1 || { tail -20 "$away/report.log"; fail "mjvar.report"; }
[ -s report/report.md ] || fail "report wrote no report.md"
run -m mjvar.bench task=hopper min_steps=200 dm_steps=20 out=bench.json >"$away/bench.log" 2>&1 \
  || { tail -20 "$away/bench.log"; fail "mjvar.bench"; }
[ -s bench.json ] || fail "bench wrote no bench.json"
run -m mjvar.render run=runs/hop width=64 height=48 steps=1 out=frame.mp4 >"$away/render.log" 2>&1 \
  || { tail -20 "$away/render.log"; fail "mjvar.render"; }
run -c "import imageio.v3 as iio; n = sum(1 for _ in iio.imiter('frame.mp4')); assert n >= 1, n; print('smoke_wheel: frame.mp4 has', n, 'frames')"
# a pretrained controller from the wheel, evaluated from here: the score its provenance states
run -m mjvar.evaluate controller=zoo:hopper tensorboard=false >"$away/zoo.log" 2>&1 \
  || { tail -20 "$away/zoo.log"; fail "mjvar.evaluate controller=zoo:hopper"; }
run - <<'EOF'
import json, mjvar
ev = json.load(open("zoo_hopper_evaluation/evaluation.json"))
assert round(ev["post_evaluation"]["mean"], 2) == mjvar.zoo.provenance("hopper")["score"]["posteval_mean"], ev
print("smoke_wheel: zoo:hopper scores", round(ev["post_evaluation"]["mean"], 2), "as its provenance says")
EOF
[ -z "$(ls -A "$work/cache")" ] || fail "the installed kernel was compiled at run time into $work/cache"
t2=$(date +%s)

# every other CPython here: below requires-python the wheel is refused naming it, above it runs
meta() { "$venv/bin/python" -c "import sys, zipfile; print(zipfile.ZipFile(sys.argv[1]).read('mjvar-0.1.0.dist-info/METADATA').decode())" "$wheel"; }
need=$(meta | sed -n 's/^Requires-Python: //p')
deps=$(meta | sed -n 's/^Requires-Dist: //p' | grep -v ';' | grep -v '^torch')
if [ -z "${PYTHONS+set}" ]; then
  PYTHONS=$(ls -d /root/.pyenv/versions/*/bin/python3 /usr/bin/python3.[0-9]* 2>/dev/null | grep -v -- -config || true)
fi
tested=""
main=$("$PYTHON" -c 'import os, sys; print(os.path.realpath(sys.executable))')
for py in $PYTHONS; do
  ver=$("$py" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null) || continue
  [ "$("$py" -c 'import os, sys; print(os.path.realpath(sys.executable))')" != "$main" ] || continue   # done above
  pv=$work/py$ver-$(echo "$py" | md5sum | cut -c1-6)
  "$py" -m venv "$pv" >/dev/null 2>&1 || { echo "smoke_wheel: Python $ver ($py): cannot make a venv, skipped"; continue; }
  if ! "$py" -c "import sys; sys.exit(sys.version_info[:2] < tuple(map(int, '${need#>=}'.split('.'))))"; then
    if "$pv/bin/pip" install -q --no-deps "$wheel" >"$pv.log" 2>&1; then fail "Python $ver installed a wheel that needs $need"; fi
    # pip >= 9 reads Requires-Python; an older pip (Python 3.6, 3.7) knows no manylinux_2_N tag
    why=$(grep -i -m1 -E "requires a different python|requires.python|is not a supported wheel on this platform" "$pv.log" | sed 's/^ERROR: //')
    [ -n "$why" ] || { tail -5 "$pv.log"; fail "Python $ver: refused, but not for its version or platform"; }
    echo "smoke_wheel: Python $ver ($py): refused ($why)"; tested="$tested $ver:refused"; continue
  fi
  "$pv/bin/pip" install -q --no-deps "$wheel" >"$pv.log" 2>&1 || { tail -20 "$pv.log"; fail "Python $ver ($py): pip install"; }
  # shellcheck disable=SC2086
  if ! (IFS=$'\n'; "$pv/bin/pip" install -q $deps) >>"$pv.log" 2>&1; then
    # the wheel itself is accepted; a dependency may have no build for this Python (dm-control's labmaze on 3.13)
    what=$(grep -h -o -E "Failed building wheel for [^ ]+|No matching distribution found for [^ ]+" "$pv.log" | head -1)
    [ -n "$what" ] || { tail -20 "$pv.log"; fail "Python $ver ($py): installing the dependencies"; }
    echo "smoke_wheel: Python $ver ($py): the wheel installs, its dependencies do not ($what): not run"
    tested="$tested $ver:dependency-missing"; continue
  fi
  mkdir -p "$pv.away"
  (cd "$pv.away" && env -u PYTHONPATH PATH="$pv/bin" MJVAR_CACHE="$work/cache" MUJOCO_GL=egl "$pv/bin/python" - <<'EOF'
import json, pathlib, subprocess, sys
import mjvar, mjvar.kernel.native as native
from mjvar.tasks import ROBOTS, load
site = pathlib.Path(mjvar.__file__).parent
assert "site-packages" in str(site) and native.library_path() == site / "kernel" / "_lib.so", native.library_path()
for name in ROBOTS:
    env = load(name, seed=0)
    env.step(env.action_spec().generate_value())
for args in (["mjvar.evaluate", "controller=zoo:hopper", "tensorboard=false", "episodes=2"],
             ["mjvar.render", "controller=zoo:hopper", "steps=2", "width=64", "height=48"]):
    subprocess.run([sys.executable, "-m", *args], check=True, capture_output=True)
ev = json.load(open("zoo_hopper_evaluation/evaluation.json"))
assert pathlib.Path("zoo_hopper_hopper_seed0.mp4").stat().st_size > 0
print(f"smoke_wheel: Python {sys.version.split()[0]} ({sys.executable}): tasks, kernel, zoo:hopper "
      f"({ev['post_evaluation']['mean']:.2f} over 2 episodes) and a rendered clip ok, without PyTorch")
EOF
  ) || fail "Python $ver ($py): the installed wheel does not run"
  tested="$tested $ver:ran"
done
[ -z "$(ls -A "$work/cache")" ] || fail "an installed kernel was compiled at run time into $work/cache"
t3=$(date +%s)
echo "smoke_wheel: ok (build + install $((t1 - t0)) s, smoke runs $((t2 - t1)) s, other Pythons$tested: $((t3 - t2)) s) in $work"
