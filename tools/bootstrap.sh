#!/usr/bin/env bash
# Create the project virtualenv and install the pinned dependencies and the four
# packages (editable). Idempotent: re-running only installs what changed.
set -euo pipefail
venv=${1:-.venv}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
py=${PYTHON:-python3}
if [ ! -x "$venv/bin/python" ]; then
    echo "[bootstrap] creating $venv with $($py --version)"
    "$py" -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q)
echo "[bootstrap] installing pinned dependencies (requirements.txt, constraints.txt)"
# A registry hiccup must not fail a fresh machine's first run: up to 3 tries, the last loud.
for attempt in 1 2 3; do
    if [ "$attempt" -lt 3 ]; then
        "${pip[@]}" install -r requirements.txt -c constraints.txt && break
        echo "[bootstrap] pip install failed (attempt $attempt), retrying in 10 s" >&2
        sleep 10
    else
        "$venv/bin/python" -m pip --disable-pip-version-check install \
            -r requirements.txt -c constraints.txt
    fi
done
echo "[bootstrap] installing gear_msgs_py, gear_sim_node, gear_diag_node, gear_model_gap (editable)"
"${pip[@]}" install --no-build-isolation --no-deps \
    -e src/gear_msgs_py -e src/gear_sim_node -e src/gear_diag_node -e src/gear_model_gap
# The compiled kernels (a failed build only warns; see tools/build_kernels.sh).
bash "$here/tools/build_kernels.sh" "$venv"
# The packages' byte-code (see tools/compile_bytecode.sh).
bash "$here/tools/compile_bytecode.sh" "$venv"
echo "[bootstrap] done"
