"""gear_msgs_py.allocator: the processes keep freed memory instead of faulting it in again."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc only')

# One window's envelope step (spectra of 65,536 samples, analytic signal, envelope spectrum),
# repeated as a stream repeats it; prints whether the setting was applied and the minor page
# faults per repetition once warm.
_CHILD = textwrap.dedent('''
    import resource
    import numpy as np
    from gear_msgs_py.allocator import retain_freed_memory
    applied = retain_freed_memory()
    from gear_diag_node.dsp.envelope import bandpass_analytic, envelope_spectrum
    x = np.random.default_rng(0).standard_normal(65536)
    def window():
        bp = bandpass_analytic(x, 65536.0, 5000.0, 7000.0)
        envelope_spectrum(bp.envelope, 65536.0)
    for _ in range(5):
        window()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(40):
        window()
    faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 40
    print(applied, faults)
''')


def _child_env(**env: str) -> dict[str, str]:
    clean = {k: v for k, v in os.environ.items()
             if k not in ('GEAR_MALLOC_TUNING', 'MALLOC_MMAP_THRESHOLD_',
                          'MALLOC_TRIM_THRESHOLD_', 'GLIBC_TUNABLES')}
    return {**clean, **env}


def _faults_per_window(**env: str) -> tuple[bool, float]:
    out = subprocess.run([sys.executable, '-c', _CHILD], env=_child_env(**env), check=True,
                         capture_output=True, text=True, timeout=120).stdout.split()
    return out[0] == 'True', float(out[1])


def test_the_setting_removes_the_page_faults_of_a_windows_temporaries():
    # glibc's defaults hand the 0.5-1 MB arrays of every window back to the kernel and fault
    # them in again (hundreds of faults per window, microseconds each on a VM).
    tuned_applied, tuned = _faults_per_window()
    default_applied, default = _faults_per_window(GEAR_MALLOC_TUNING='0')
    assert tuned_applied and not default_applied
    assert default >= 100, f'defaults fault {default} pages per window: the test sees nothing'
    assert tuned <= 2.0, f'{tuned} page faults per window with the setting'


def _applied(**env: str) -> bool:
    # In a child process: the setting would otherwise stay on in the test process, and array
    # alignment (hence the last bit of some numpy sums) depends on the allocator.
    code = 'from gear_msgs_py.allocator import retain_freed_memory as r; print(r())'
    out = subprocess.run([sys.executable, '-c', code], env=_child_env(**env), check=True,
                         capture_output=True, text=True, timeout=60).stdout.strip()
    return out == 'True'


@pytest.mark.parametrize('env', [
    {'GEAR_MALLOC_TUNING': '0'},
    {'MALLOC_MMAP_THRESHOLD_': '65536'},
    {'MALLOC_TRIM_THRESHOLD_': '0'},
    {'GLIBC_TUNABLES': 'glibc.malloc.trim_threshold=0'},
])
def test_a_users_own_allocator_choice_is_kept(env):
    assert _applied(**env) is False


def test_unrelated_tunables_do_not_stop_it():
    assert _applied(GLIBC_TUNABLES='glibc.cpu.hwcap_mask=0') is True
    assert _applied() is True


def test_every_process_of_the_suite_applies_it():
    # The nodes (through run_node) and the three command-line tools call it at start.
    import inspect

    from gear_diag_node import cli as diag_cli
    from gear_model_gap import cli as gap_cli
    from gear_msgs_py import node_runner
    from gear_sim_node import cli as sim_cli

    for module, func in ((node_runner, node_runner.run_node), (diag_cli, diag_cli.main),
                         (sim_cli, sim_cli.main), (gap_cli, gap_cli.main)):
        assert 'retain_freed_memory()' in inspect.getsource(func), module.__name__
