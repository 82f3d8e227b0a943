"""A short soak (tools/soak.py) in CI: the 10-minute one is `make soak`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]


def test_a_short_soak_keeps_verdict_frames_time_and_memory(tmp_path, ros_env):
    out = tmp_path / 'soak'
    proc = subprocess.run([sys.executable, str(REPO / 'tools/soak.py'), '--duration', '60',
                           '--warmup', '20', '--out', str(out)], env=ros_env,
                          capture_output=True, text=True, timeout=400)
    summary = json.loads((out / 'summary.json').read_text())
    assert proc.returncode == 0, (summary['checks'], proc.stderr[-2000:])
    assert summary['verdicts'] == {'pinion double_tooth H=1': summary['windows']}
    assert (out / 'soak.png').stat().st_size > 10_000
