"""Start-up of the command-line tools, measured as whole processes (issue 12, target 4).

Runs each command as a fresh process several times, the commands interleaved (A B C A B C
...) so that a change in the machine's load hits all of them alike, and prints per command
the median wall-clock time (start of the process to its exit: interpreter start, imports,
numba cache loads, the work, the output file) and the median CPU time of the child
(user + system, ``resource.getrusage(RUSAGE_CHILDREN)``, which other load inflates less),
beside the targets:

* ``gear-sim synth --duration 1`` (default format: a bag) <= 0.6 s;
* ``gear-diag analyze`` of a 1-s file (the bag just written, and the same second as .npy)
  <= 0.8 s;
* ``gear-sim --help`` and ``gear-diag --help``: instant.

Beside them, the floors, measured the same way: the interpreter with numpy imported (no
command goes below it), the same plus scipy.fft, and the same plus numba calling one trivial
``@njit(cache=True)`` function whose compiled code is already in numba's cache (importing
numba and building its CPU target context happen once per process, whatever the kernel).
The commands' kernels (the simulator's integrator, the kurtogram, the VMD) are compiled ahead
of time into modules loaded without numba (:mod:`gear_msgs_py.compiled_kernels`; built by
``make venv``); the synth and analyze runs are repeated with ``GEAR_KERNELS=jit``, the numba
path that a process takes where those modules are not built, side by side.

The same two commands run once more from a copy of the four packages' sources without their
byte-code, with ``PYTHONDONTWRITEBYTECODE=1``: a process that compiles every module of the
suite it imports at each start, which is what the editable install does where that variable
is set and ``tools/compile_bytecode.sh`` (``make venv``, ``make test``) has not written the
byte-code ahead; side by side, with the ratio.

``--blas-threads N`` adds the same synth run with ``OPENBLAS_NUM_THREADS=N`` (the processes
default to one BLAS thread, :mod:`gear_msgs_py.blas_threads`), side by side in the same run.
The load average of the machine is printed with the results: on a shared machine the wall
times are only comparable with each other, not with a quiet machine.

    .venv/bin/python bench/bench_startup.py [--runs 7] [--blas-threads 2]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from gear_msgs_py.blas_threads import BLAS_THREAD_VARIABLES

BIN = Path(sys.executable).parent


@dataclass(frozen=True)
class Case:
    """One command line, its environment additions and its target (s, wall; None: none)."""

    name: str
    argv: tuple[str, ...]
    target_s: float | None
    env: tuple[tuple[str, str], ...] = ()


def run_once(case: Case) -> tuple[float, float]:
    """(wall s, CPU s) of one whole process; raises if it fails."""
    env = {**os.environ, **dict(case.env)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(case.argv, env=env, capture_output=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        msg = f'{case.name}: exit {proc.returncode}: {proc.stderr.decode()[-500:]}'
        raise RuntimeError(msg)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


#: A module with one trivial kernel compiled into numba's on-disk cache (the numba floor).
_FLOOR_KERNEL = '''import numba


@numba.njit(cache=True)
def plus_one(x):
    return x + 1.0
'''


def floor_cases(tmp: Path) -> list[Case]:
    """Processes that do nothing but what every numerical command must: the floors."""
    (tmp / 'floor_kernel.py').write_text(_FLOOR_KERNEL)
    python = sys.executable
    call = f'import sys; sys.path.insert(0, {str(tmp)!r}); import floor_kernel; ' \
           'floor_kernel.plus_one(1.0)'
    one_thread = tuple((name, '1') for name in BLAS_THREAD_VARIABLES)  # as the commands run
    return [
        Case('floor: python + import numpy', (python, '-c', 'import numpy'), None, one_thread),
        Case('floor: + import scipy.fft', (python, '-c', 'import numpy, scipy.fft'),
             None, one_thread),
        Case('floor: + numba, one cached @njit call', (python, '-c', call), None, one_thread),
    ]


#: The suite's packages, whose sources the commands import.
PACKAGES = ('gear_msgs_py', 'gear_sim_node', 'gear_diag_node', 'gear_model_gap')


def package_dirs() -> list[Path]:
    """The installed packages' own folders (``src/<pkg>/<pkg>`` for the editable install)."""
    import importlib.util

    dirs = []
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.origin is not None:
            dirs.append(Path(spec.origin).resolve().parent)
    return dirs


def source_copy_without_bytecode(tmp: Path) -> str:
    """Copy the packages' project folders (sources, config) without byte-code; PYTHONPATH.

    The copies come first on ``sys.path``, ahead of the editable install's finders, so a
    process with this PYTHONPATH imports the same code from files that have no ``.pyc``.
    """
    import shutil

    paths = []
    for package in package_dirs():
        dest = tmp / 'no_bytecode' / package.name
        shutil.copytree(package.parent, dest, ignore=shutil.ignore_patterns(
            '__pycache__', '*.pyc', 'build', '*.egg-info'))
        paths.append(str(dest))
    return os.pathsep.join(paths)


def stale_bytecode() -> tuple[int, int]:
    """(modules of the packages whose byte-code is missing or older than the source, all)."""
    import importlib.util

    stale = total = 0
    for package in package_dirs():
        for source in package.rglob('*.py'):
            total += 1
            cached = Path(importlib.util.cache_from_source(str(source)))
            if not cached.is_file() or cached.stat().st_mtime < source.stat().st_mtime:
                stale += 1
    return stale, total


def cases(tmp: Path, blas_threads: int | None) -> list[Case]:
    """The commands measured; the synth runs write the files the analyze runs read."""
    sim, diag = str(BIN / 'gear-sim'), str(BIN / 'gear-diag')
    synth = (sim, 'synth', '--rpm', '1500', '--spalled-teeth', '0,2', '--duration', '1',
             '--overwrite', '--quiet')
    no_bytecode = (('PYTHONPATH', source_copy_without_bytecode(tmp)),
                   ('PYTHONDONTWRITEBYTECODE', '1'))
    out = [
        Case('gear-sim synth --duration 1 (bag)', (*synth, '--out', str(tmp / 'h1')), 0.6),
        Case('gear-sim synth --duration 1 --format npy',
             (*synth, '--format', 'npy', '--out', str(tmp / 'h1_npy')), 0.6),
        Case('gear-diag analyze <1-s bag> --json', (diag, 'analyze', str(tmp / 'h1'), '--json'),
             0.8),
        Case('gear-diag analyze <1-s .npy> --json',
             (diag, 'analyze', str(tmp / 'h1_npy' / 'a_py.npy'), '--fs', '65536', '--rpm',
              '1500', '--json'), 0.8),
        # The same two commands with the kernels through numba's JIT (GEAR_KERNELS=jit): what
        # the ahead-of-time modules (gear-sim / gear-diag build-kernels) save, side by side.
        Case('gear-sim synth --duration 1 (bag), numba JIT',
             (*synth, '--out', str(tmp / 'h1_jit')), None, (('GEAR_KERNELS', 'jit'),)),
        Case('gear-diag analyze <1-s bag> --json, numba JIT',
             (diag, 'analyze', str(tmp / 'h1'), '--json'), None, (('GEAR_KERNELS', 'jit'),)),
        # Every module of the suite compiled at each start (no byte-code written ahead).
        Case('gear-sim synth --duration 1 (bag), sources compiled',
             (*synth, '--out', str(tmp / 'h1_src')), None, no_bytecode),
        Case('gear-diag analyze <1-s bag> --json, sources compiled',
             (diag, 'analyze', str(tmp / 'h1'), '--json'), None, no_bytecode),
        Case('gear-sim --help', (sim, '--help'), None),
        Case('gear-diag --help', (diag, '--help'), None),
        *floor_cases(tmp),
    ]
    if blas_threads is not None:
        out.insert(1, Case(f'gear-sim synth --duration 1 (bag), OPENBLAS_NUM_THREADS='
                           f'{blas_threads}', (*synth, '--out', str(tmp / 'h1_blas')), 0.6,
                           (('OPENBLAS_NUM_THREADS', str(blas_threads)),)))
    return out


def main(argv: list[str] | None = None) -> int:
    """Measure and print the table; 0 when every run succeeded."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=7, help='timed runs per command')
    parser.add_argument('--blas-threads', type=int, default=None,
                        help='also run synth with this many OpenBLAS threads')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='bench_startup_') as tmp_dir:
        tmp = Path(tmp_dir)
        from gear_diag_node.dsp.kernels import KERNELS as DIAG
        from gear_sim_node.model.kernels import KERNELS as SIM

        for kernel_set in (SIM, DIAG):
            print(f'{kernel_set.name} kernels: '
                  f'{"compiled" if kernel_set.is_built() else "NOT BUILT (numba JIT)"}')
        stale, total = stale_bytecode()
        print(f'byte-code of the packages: {total - stale} of {total} modules up to date'
              + ('' if not stale else ' (run tools/compile_bytecode.sh or make bytecode)'))
        todo = cases(tmp, args.blas_threads)
        for case in todo:  # warm-up: files for the analyze runs, numba caches, page cache
            run_once(case)
        walls: dict[str, list[float]] = {c.name: [] for c in todo}
        cpus: dict[str, list[float]] = {c.name: [] for c in todo}
        load_before = os.getloadavg()
        for _ in range(args.runs):
            for case in todo:
                wall, cpu = run_once(case)
                walls[case.name].append(wall)
                cpus[case.name].append(cpu)
        load_after = os.getloadavg()
    print(f'{args.runs} runs per command, interleaved; {os.cpu_count()} cores; load average '
          f'(1 min) {load_before[0]:.2f} before, {load_after[0]:.2f} after')
    print(f'{"command":58s} {"wall median":>11s} {"min-max":>13s} {"CPU median":>10s} '
          f'{"target":>7s}  verdict (wall)')
    for case in todo:
        w, c = walls[case.name], cpus[case.name]
        med = statistics.median(w)
        target = f'{case.target_s:.2f} s' if case.target_s is not None else '-'
        verdict = '' if case.target_s is None else ('met' if med <= case.target_s else
                                                     'NOT met')
        print(f'{case.name:58s} {med:9.3f} s {min(w):6.3f}-{max(w):6.3f} '
              f'{statistics.median(c):8.3f} s {target:>7s}  {verdict}')
    for name in ('gear-sim synth --duration 1 (bag)', 'gear-diag analyze <1-s bag> --json'):
        aot = statistics.median(walls[name])
        for arm, label in ((f'{name}, numba JIT', 'compiled kernels / numba JIT'),
                           (f'{name}, sources compiled',
                            'byte-code written ahead / sources compiled at start')):
            other = statistics.median(walls[arm])
            print(f'{name}: {label} = {aot:.3f} / {other:.3f} s = {aot / other:.2f} '
                  '(wall medians, same runs)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
