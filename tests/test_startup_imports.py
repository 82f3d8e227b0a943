"""What each command imports before it works (issue 12, target 4: start-up).

Each check runs a fresh interpreter, so modules a previous test imported do not hide an
eager import. The timing itself is measured by bench/bench_startup.py, not here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

HEAVY = ('scipy.signal', 'scipy.stats', 'matplotlib', 'rosbags', 'mcap', 'numba')


def _loaded_after(code: str) -> set[str]:
    probe = f'{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))'
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         check=True).stdout
    return set(json.loads(out.splitlines()[-1]))


@pytest.mark.parametrize(('code', 'absent'), [
    # --help and argument errors: the parsers need none of the numerical stack
    ('from gear_sim_node.cli import build_parser; build_parser()', HEAVY + ('scipy', 'numpy')),
    ('from gear_diag_node.cli import build_parser; build_parser()', HEAVY + ('scipy', 'numpy')),
    # the diagnosis chain and the simulator do not need scipy.signal, nor what it drags in
    ('import gear_diag_node.dsp.pipeline', ('scipy.signal', 'scipy.stats', 'matplotlib',
                                            'rosbags', 'mcap')),
    ('import gear_sim_node.model', ('scipy.signal', 'scipy.stats', 'matplotlib', 'rosbags',
                                    'mcap')),
])
def test_a_command_imports_only_what_it_uses(code, absent):
    loaded = _loaded_after(code)
    assert not loaded & set(absent), sorted(loaded & set(absent))


def test_the_packages_default_to_one_blas_thread_and_keep_the_users_choice():
    probe = ('import os, gear_sim_node, numpy\n'
             'print(os.environ["OPENBLAS_NUM_THREADS"], os.environ["OMP_NUM_THREADS"])')
    env_default = subprocess.run([sys.executable, '-c', probe], capture_output=True,
                                 text=True, check=True,
                                 env={k: v for k, v in os.environ.items()
                                      if k not in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS',
                                                   'MKL_NUM_THREADS')}).stdout.split()
    assert env_default == ['1', '1']
    user = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                          check=True, env={**os.environ,
                                           'OPENBLAS_NUM_THREADS': '2',
                                           'OMP_NUM_THREADS': '3'}).stdout.split()
    assert user == ['2', '3']


def test_limiting_blas_threads_says_when_numpy_was_loaded_first(monkeypatch):
    import numpy  # noqa: F401 - loaded before, as in this test process

    from gear_msgs_py.blas_threads import BLAS_THREAD_VARIABLES, limit_blas_threads

    for name in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    assert limit_blas_threads() is False
    assert all(os.environ[name] == '1' for name in BLAS_THREAD_VARIABLES)
