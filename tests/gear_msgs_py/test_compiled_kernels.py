"""Kernels compiled ahead of time (gear_msgs_py.compiled_kernels) against numba's JIT.

The compiled modules are built once per machine (``make venv`` does it; the fixture here
builds what is missing, about a minute), then every check runs in fresh processes so that
``GEAR_KERNELS`` decides where the kernels come from.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from gear_msgs_py.compiled_kernels import (
    CompiledKernelError,
    Export,
    KernelSet,
    load_kernel_set,
)

SETS = {'gear_sim': 'gear_sim_node.model.kernels:KERNELS',
        'gear_diag': 'gear_diag_node.dsp.kernels:KERNELS'}


def _fresh(kernel_set: KernelSet) -> KernelSet:
    """A new set with the same kernels (it resolves again, under the current environment)."""
    return KernelSet(kernel_set.name, kernel_set.package, kernel_set.package_dir,
                     kernel_set.exports, slp_vectorize=kernel_set.slp_vectorize,
                     depends=kernel_set.depends)


@pytest.fixture(scope='module')
def built() -> None:
    for spec in SETS.values():
        load_kernel_set(spec).build(spec, quiet=True)


_SIM_AND_DIAGNOSE = r'''
import json, sys
import numpy as np
from gear_sim_node.model import SimConfig, simulate
from gear_diag_node.dsp.config import DiagnosisConfig
from gear_diag_node.dsp.pipeline import diagnose
from gear_sim_node.model.kernels import KERNELS as SIM
from gear_diag_node.dsp.kernels import KERNELS as DIAG
out = {}
a = simulate(SimConfig(rpm=3000.0, spalled_teeth=(1, 3), duration_s=1.0, seed=4)).a_py
np.save(sys.argv[1], a)
for chain, solver in (('established', 'anderson'), ('paper', 'anderson'), ('paper', 'admm')):
    cfg = DiagnosisConfig(fs_hz=65536.0, rpm=3000.0, teeth_pinion=16, teeth_gear=24,
                          chain=chain, vmd_solver=solver)
    d = diagnose(a, cfg).to_dict()
    d.pop('processing_time_s', None)
    out[chain + '/' + solver] = d
out['sources'] = [SIM.source, DIAG.source]
print(json.dumps(out, default=lambda v: v.tolist() if hasattr(v, 'tolist') else str(v)))
'''


def _run(code: str, *args: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', code, *args], capture_output=True, text=True,
                          env={**os.environ, **env}, check=False)


def test_compiled_kernels_give_numbas_numbers(built, tmp_path):
    results = {}
    for mode in ('compiled', 'jit'):
        proc = _run(_SIM_AND_DIAGNOSE, str(tmp_path / f'{mode}.npy'), GEAR_KERNELS=mode)
        assert proc.returncode == 0, proc.stderr[-2000:]
        results[mode] = json.loads(proc.stdout.splitlines()[-1])
    assert results['compiled'].pop('sources') == ['compiled', 'compiled']
    assert results['jit'].pop('sources') == ['jit', 'jit']
    a_compiled = np.load(tmp_path / 'compiled.npy')
    a_jit = np.load(tmp_path / 'jit.npy')
    # The same numba functions and options, for the same CPU: the same simulation.
    np.testing.assert_allclose(a_compiled, a_jit, rtol=1e-12, atol=1e-12 * np.abs(a_jit).max())
    # The diagnoses: every decision and count the same, every number to rounding. The JIT and
    # the ahead-of-time code generator may vectorise a fastmath sum differently, and the
    # kurtogram runs in float32: in a fresh clone the band kurtosis differed by 2e-9 and the
    # IMF correlations by 1e-14, relative.
    for chain, compiled in results['compiled'].items():
        _assert_same(compiled, results['jit'][chain], chain)


def _assert_same(a, b, where: str) -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for key in a:
            _assert_same(a[key], b[key], f'{where}.{key}')
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f'{where}[{i}]')
    elif isinstance(a, float) and not isinstance(a, bool):
        assert b == pytest.approx(a, rel=1e-6, abs=1e-12, nan_ok=True), where
    else:
        assert a == b, where


def test_the_compiled_kernels_release_the_gil(built):
    # While a compiled VMD kernel runs in one thread, Python code keeps running in another:
    # diag_node's worker threads diagnose streams side by side (the kernels' nogil=True).
    kernels = load_kernel_set(SETS['gear_diag'])
    if kernels.source is None:
        kernels.admm_sweeps  # noqa: B018 - resolve
    if kernels.source != 'compiled':
        pytest.skip('GEAR_KERNELS=jit in this process')
    m, k = 32768, 5
    rng = np.random.default_rng(0)
    f = np.abs(rng.standard_normal(m))
    args = (f, f.copy(), np.zeros((k, m)), np.zeros(m), np.zeros(m),
            np.linspace(0.05, 0.4, k), 2000.0, 0.0, False, -1.0, 3000, 1.0 / (2 * m))
    started, done = threading.Event(), threading.Event()

    def run() -> None:
        started.set()
        kernels.admm_sweeps(*args)
        done.set()

    worker = threading.Thread(target=run)
    worker.start()
    started.wait()
    count = 0
    while not done.is_set():
        count += 1
    worker.join()
    # Held, the GIL would let this loop run only between two switch intervals at the edges.
    assert count > 100_000, count


def test_the_key_follows_the_sources_and_signatures(tmp_path):
    src = tmp_path / '_k.py'
    src.write_text('def f(x):\n    return x\n')
    a = KernelSet('t', 'pkg', tmp_path, {'f': Export('_k:f', 'f8(f8)')})
    key = a.key()
    assert key == KernelSet('t', 'pkg', tmp_path, {'f': Export('_k:f', 'f8(f8)')}).key()
    assert key != KernelSet('t', 'pkg', tmp_path, {'f': Export('_k:f', 'f4(f4)')}).key()
    assert key != KernelSet('t', 'pkg', tmp_path, {'f': Export('_k:f', 'f8(f8)')},
                            slp_vectorize=True).key()
    src.write_text('def f(x):\n    return 2 * x\n')
    assert a.key() != key
    assert a.module_name().endswith(a.key())


def test_without_a_compiled_module_the_kernels_are_numbas(monkeypatch, tmp_path):
    monkeypatch.setenv('GEAR_KERNEL_DIR', str(tmp_path))
    monkeypatch.setenv('GEAR_KERNELS', 'auto')
    kernels = _fresh(load_kernel_set(SETS['gear_sim']))
    assert not kernels.is_built()
    x = np.linspace(0.0, 1.0, 257)
    e, de = np.empty_like(x), np.empty_like(x)
    kernels.harmonic_recurrence(x, np.full_like(x, 3.0), 2.0, 0.1, 1e-6, e, de)
    assert kernels.source == 'jit'
    np.testing.assert_allclose(e, 1e-6 * np.sin(2.0 * x + 0.1), rtol=0, atol=1e-20)

    monkeypatch.setenv('GEAR_KERNELS', 'compiled')
    with pytest.raises(CompiledKernelError, match='build-kernels'):
        _fresh(load_kernel_set(SETS['gear_sim'])).harmonic_recurrence  # noqa: B018
    monkeypatch.setenv('GEAR_KERNELS', 'fast')
    with pytest.raises(CompiledKernelError, match="GEAR_KERNELS='fast'.*auto, jit, compiled"):
        _fresh(load_kernel_set(SETS['gear_sim'])).harmonic_recurrence  # noqa: B018
    with pytest.raises(AttributeError):
        _fresh(load_kernel_set(SETS['gear_sim'])).no_such_kernel  # noqa: B018


_COMMAND_MODULES = r'''
import sys
from {module} import main
try:
    main({argv!r})
except SystemExit as exc:
    assert not exc.code, exc.code
heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite', 'scipy'))
print('HEAVY', heavy)
'''


def test_the_commands_start_without_numba_or_scipy_once_built(built, tmp_path):
    out = tmp_path / 'one.npy'
    synth = _run(_COMMAND_MODULES.format(module='gear_sim_node.cli', argv=[
        'synth', '--duration', '1', '--format', 'npy', '--out', str(out), '--quiet']))
    assert synth.returncode == 0, synth.stderr[-2000:]
    assert synth.stdout.splitlines()[-1] == 'HEAVY []'
    npy = next(Path(out).glob('*.npy'))
    analyze = _run(_COMMAND_MODULES.format(module='gear_diag_node.cli', argv=[
        'analyze', str(npy), '--fs', '65536', '--rpm', '1500', '--json']))
    assert analyze.returncode == 0, analyze.stderr[-2000:]
    assert analyze.stdout.splitlines()[-1] == 'HEAVY []'
