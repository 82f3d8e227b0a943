"""Compiled kernels work when the packages are installed read-only (and HOME is too)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SRC = REPO / 'src'


def _can_mount() -> bool:
    if shutil.which('unshare') is None or os.geteuid() != 0:
        return False
    probe = subprocess.run(['unshare', '-m', 'sh', '-c', f'mount --bind {SRC} {SRC} && '
                            f'mount -o remount,ro,bind {SRC} {SRC}'], capture_output=True)
    return probe.returncode == 0


@pytest.mark.slow
@pytest.mark.skipif(not _can_mount(), reason='needs root and mount namespaces (unshare -m)')
def test_the_simulator_and_the_vmd_run_from_a_read_only_install_with_a_read_only_home(
        tmp_path):
    home = tmp_path / 'home'
    home.mkdir()
    script = textwrap.dedent('''
        import os
        from gear_sim_node.model import SimConfig, simulate
        from gear_diag_node.dsp.vmd import vmd
        import numpy as np
        x = simulate(SimConfig(duration_s=0.05)).a_py
        vmd(x[:2048], K=3)
        print('cache:', os.environ.get('NUMBA_CACHE_DIR', '<in tree>'))
    ''')
    # In a private mount namespace: the sources (an editable install: the installed tree)
    # and HOME read-only, as for a service user of a system-wide colcon install.
    shell = (f'mount --bind {SRC} {SRC} && mount -o remount,ro,bind {SRC} {SRC} && '
             f'mount --bind {home} {home} && mount -o remount,ro,bind {home} {home} && '
             f'exec {sys.executable} -c "$SCRIPT"')
    env = {k: v for k, v in os.environ.items() if k not in ('NUMBA_CACHE_DIR', 'XDG_CACHE_HOME')}
    env.update(HOME=str(home), SCRIPT=script, TMPDIR=str(tmp_path))
    proc = subprocess.run(['unshare', '-m', 'sh', '-c', shell], env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f'cache: {tmp_path}' in proc.stdout, proc.stdout


def test_numbas_default_is_kept_where_the_sources_are_writable(monkeypatch, tmp_path):
    from gear_msgs_py.numba_cache import ensure_numba_cache

    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    (tmp_path / 'pkg' / 'sub').mkdir(parents=True)
    assert ensure_numba_cache(tmp_path / 'pkg') is None
    assert 'NUMBA_CACHE_DIR' not in os.environ


def test_an_explicit_numba_cache_dir_is_respected(monkeypatch, tmp_path):
    from gear_msgs_py.numba_cache import ensure_numba_cache

    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path / 'mine'))
    assert ensure_numba_cache(Path('/nonexistent/pkg')) is None
    assert os.environ['NUMBA_CACHE_DIR'] == str(tmp_path / 'mine')
