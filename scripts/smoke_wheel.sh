#!/usr/bin/env bash
# The installed wheel, away from the checkout. Builds the source distribution and, from
# it, the wheel (an isolated build: pyproject's build requirements only); installs the
# wheel in a fresh virtual environment; then, from a folder outside the checkout, with no
# C compiler on PATH and an empty kernel cache, runs the tasks, a tiny training, an
# evaluation, a report, a bench and one rendered clip, and checks what each wrote.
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
[ -z "$(ls -A "$work/cache")" ] || fail "the installed kernel was compiled at run time into $work/cache"
t2=$(date +%s)
echo "smoke_wheel: ok (build + install $((t1 - t0)) s, smoke runs $((t2 - t1)) s) in $work"
