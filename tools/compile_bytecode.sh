#!/usr/bin/env bash
# The byte-code of the four packages' sources, written ahead of their first import (python -m
# compileall, as pip does for a wheel and colcon for an install). The packages are installed
# editable, and where PYTHONDONTWRITEBYTECODE is set (this project's CI machine sets it) the
# interpreter never caches what it compiles: every command would compile the ~100 modules it
# imports again at each start (bench/bench_startup.py measures both, side by side). A 0.2-s
# check while the byte-code matches the sources (timestamp .pyc, as the interpreter's own);
# an edited file is recompiled. A failure only warns: the interpreter then compiles in memory.
# Usage: bash tools/compile_bytecode.sh [VENV]  (default .venv)
venv=${1:-.venv}
here=$(cd "$(dirname "$0")/.." && pwd)
"$venv/bin/python" -m compileall -q -j 0 "$here/src" >/dev/null \
    || echo "[bytecode] warning: compileall failed; the sources are compiled at each start" >&2
exit 0
