#!/usr/bin/env bash
# The simulator's and the diagnosis' kernels, compiled ahead of time for this CPU into the
# user's cache (gear_msgs_py.compiled_kernels; ~1 min once, a 0.3-s check per set while they
# match their sources, a rebuild after a kernel edit): the commands and nodes then start
# without importing numba. A failed build is not fatal: the kernels then run through numba's
# JIT, slower to start only. Usage: bash tools/build_kernels.sh [VENV]  (default .venv)
venv=${1:-.venv}
for cli in gear-sim gear-diag; do
    "$venv/bin/$cli" build-kernels || echo "[kernels] warning: $cli build-kernels failed;" \
        "its kernels will run through numba (correct, 0.5-0.7 s slower start-up)" >&2
done
exit 0
