#!/usr/bin/env bash
# Make .venv (Python 3.13 + pinned deps) and make sure Mesa's EGL/GL is there.
# Idempotent: a second run with nothing to do takes well under a second.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv
STAMP="$VENV/.firmament-stamp"
want="$(cat requirements-dev.txt)"

find_python() {
    for cand in python3.13 "$(command -v pyenv >/dev/null 2>&1 && echo "$(pyenv root)/versions/3.13.0/bin/python3.13")" \
                /root/.pyenv/versions/3.13.0/bin/python3.13 /usr/bin/python3.13 /usr/local/bin/python3.13; do
        [ -n "$cand" ] || continue
        if PYENV_VERSION=3.13.0 "$cand" -c 'import sys; assert sys.version_info[:2] == (3, 13)' >/dev/null 2>&1; then
            echo "$cand"; return 0
        fi
    done
    return 1
}

ensure_mesa() {
    # bpy needs libEGL/libGL (Mesa llvmpipe on a machine without a GPU) and a few X libs.
    if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so' && ldconfig -p | grep -q 'libGL.so.1' \
       && ldconfig -p | grep -q 'libXi.so.6' && ldconfig -p | grep -q 'libxkbcommon.so.0' && ldconfig -p | grep -q 'libSM.so.6'; then
        return 0
    fi
    if ! command -v apt-get >/dev/null 2>&1; then
        echo "bootstrap: Mesa EGL/GL libraries are missing and apt-get is not available; install libegl-mesa0 libgl1-mesa-dri libgl1 libegl1 libxi6 libxkbcommon0 libsm6 libxxf86vm1 libxfixes3 libxrender1 yourself" >&2
        return 1
    fi
    echo "bootstrap: installing Mesa EGL/GL packages with apt-get" >&2
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libegl-mesa0 libgl1-mesa-dri libgl1 libegl1 \
        libxi6 libxkbcommon0 libsm6 libxxf86vm1 libxfixes3 libxrender1 libx11-6 libxext6 >/dev/null
}

ensure_mesa

if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] && [ -x "$VENV/bin/python" ]; then
    exit 0
fi
PY=$(find_python) || { echo "bootstrap: Python 3.13 not found (looked on PATH and under pyenv 3.13.0). Install Python 3.13: bpy 5.3 needs it." >&2; exit 1; }
echo "bootstrap: making $VENV with $PY" >&2
rm -rf "$VENV"
PYENV_VERSION=3.13.0 "$PY" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip install -q -r requirements-dev.txt
"$VENV/bin/python" -m pip freeze > "$VENV/freeze.txt"
printf '%s' "$want" > "$STAMP"
echo "bootstrap: ready" >&2
