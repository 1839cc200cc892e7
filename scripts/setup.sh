#!/usr/bin/env bash
# Sets up what is missing on a fresh Debian machine: Mesa's EGL/OSMesa (off-screen
# rendering without a GPU), ffmpeg, a C compiler (for the evaluation kernel), Xvfb (a
# virtual X display: the test of `python -m mjvar.view`'s screenshot), a virtual
# environment with the CPU build of PyTorch, mjvar with its extras (the editable install
# compiles the kernel in place), and a check that the kernel loads. Safe to run again:
# each step is skipped when already done.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}

debs="libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6 ffmpeg gcc libc6-dev xvfb"
missing=""
for p in $debs; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
  echo "setup: installing Debian packages:$missing"
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
stamp="$VENV/.mjvar-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ setup.py -nt "$stamp" ]; then
  echo "setup: installing Python packages into $VENV"
  "$VENV/bin/pip" install -q --upgrade pip
  # the CPU wheel first: a plain `torch` requirement would pull a multi-GB CUDA build
  "$VENV/bin/pip" install -q torch==2.13.0
  "$VENV/bin/pip" install -q -e ".[ray,launchers,test,gym,docs]"
  touch "$stamp"
fi
# the kernel `pip install -e .` built in place (mjvar/kernel/_lib*.so), or, after an edit
# of mjvar/kernel/kernel.c, its on-demand build in $MJVAR_CACHE (~/.cache/mjvar): load it now
"$VENV/bin/python" -c "from mjvar.kernel import native as _native; _native.lib()"
