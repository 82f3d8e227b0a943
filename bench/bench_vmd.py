"""Benchmark: native VMD vs vmdpy 0.2, side by side in one run, on the same signals.

Issue 12 target: N = 65,536 samples, K = 7, alpha = 2000, cold start, at least 1000x faster than
vmdpy with the same result (per-mode correlation >= 0.999999). Both native solvers are timed:
``solver='admm'`` (the references' sweeps) and ``solver='anderson'`` (their fixed point by
accelerated centre frequencies). vmdpy needs 20-80 s and 8 GB there, so by default the reference
runs at N = 16,384 (and the native code at both sizes); ``--full`` also runs vmdpy at
N = 65,536. ``--runs R`` repeats the whole side-by-side measurement R times and prints the spread
of the ratios (the machine is shared: single runs are noisy).

The signal is a synthetic gear-like vibration at fs = 65,536 Hz (the paper's rate): a 400 Hz mesh
tone with two harmonics, 25 Hz sidebands, two bursts per pinion revolution (double-teeth spalling,
H = 0, 2.5 ms apart) ringing at 3 kHz and 21 kHz, and white noise.

Usage::

    .venv/bin/python bench/bench_vmd.py            # ratio at N = 16,384 (about 5 s of vmdpy)
    .venv/bin/python bench/bench_vmd.py --full     # plus vmdpy at N = 65,536 (about 80 s, 8 GB)
    .venv/bin/python bench/bench_vmd.py --full --runs 3 --no-sliding
"""

from __future__ import annotations

import argparse
import os
import sys

# Equal resources: the native code is single-threaded, vmdpy's numpy would spread its FFTs
# and 8 GB of copies over every core. The affinity is set before numpy starts its BLAS
# threads, so they inherit it (--all-cores lifts it).
if '--all-cores' not in sys.argv and hasattr(os, 'sched_setaffinity'):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
import time
import tracemalloc

import numpy as np

from gear_diag_node.dsp.vmd import VMDResult, vmd

FS_HZ = 65536.0
K = 7
ALPHA = 2000.0


def gear_like_signal(n_samples: int, *, seed: int = 0) -> np.ndarray:
    """Synthetic pinion acceleration (m/s^2), fs = 65,536 Hz."""
    rng = np.random.default_rng(seed)
    t_s = np.arange(n_samples) / FS_HZ
    shaft_hz, mesh_hz = 25.0, 400.0
    am = 1.0 + 0.3 * np.cos(2 * np.pi * shaft_hz * t_s)
    x = am * (
        np.cos(2 * np.pi * mesh_hz * t_s)
        + 0.4 * np.cos(2 * np.pi * 2 * mesh_hz * t_s + 0.5)
        + 0.2 * np.cos(2 * np.pi * 3 * mesh_hz * t_s + 1.0)
    )
    bursts = np.zeros(n_samples)
    for t0 in np.arange(0.003, t_s[-1], 1.0 / shaft_hz):
        for lag in (0.0, 1.0 / mesh_hz):  # two spalled adjacent teeth: (H + 1) t_m apart
            start = int(round((t0 + lag) * FS_HZ))
            if start >= n_samples:
                continue
            dt = t_s[start:] - t_s[start]
            bursts[start:] += np.exp(-800.0 * dt) * (
                1.5 * np.sin(2 * np.pi * 3000.0 * dt) + 1.0 * np.sin(2 * np.pi * 21000.0 * dt)
            )
    return x + bursts + 0.3 * rng.standard_normal(n_samples)


def timed(fn, repeats: int) -> tuple[float, float, VMDResult]:
    """Best wall-clock and best CPU time (all threads of this process) over ``repeats`` calls.

    CPU time is the fairer measure on this shared 2-core machine: other processes stretch the
    wall clock of whichever side happens to run while they are busy, not its CPU seconds.
    """
    best_wall = best_cpu = np.inf
    res = None
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        res = fn()
        best_wall = min(best_wall, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best_wall, best_cpu, res


def agreement(ours: VMDResult, ref: VMDResult) -> tuple[float, float]:
    corr = min(float(np.corrcoef(ours.modes[k], ref.modes[k])[0, 1]) for k in range(ours.K))
    rel = float(np.max(np.abs(ours.center_freqs - ref.center_freqs) / np.abs(ref.center_freqs)))
    return corr, rel


def check_fixed_points() -> int:
    """solver='anderson' against the sweeps run until u_diff is at rounding level."""
    print("solver='anderson' vs 6000 ADMM sweeps (tol 1e-28): max |d omega| (cycles/sample), "
          'max |d mode| / max |mode|')
    bad = 0
    for n in (16384, 65536):
        for seed in range(5):
            x = gear_like_signal(n, seed=seed)
            for init in (0, 1, 2):
                kw = {'K': K, 'alpha': ALPHA, 'init': init, 'seed': 1 if init == 2 else None}
                fp = vmd(x, tol=1e-28, max_iter=6000, **kw)
                fast = vmd(x, solver='anderson', **kw)
                dw = float(np.abs(fast.center_freqs - fp.center_freqs).max())
                err = float(np.abs(fast.modes - fp.modes).max() / np.abs(fp.modes).max())
                ok = dw <= 1e-9 and err <= 1e-7
                bad += not ok
                print(f'N {n:6d} seed {seed} init {init}: sweeps to rounding {fp.n_iter:5d} '
                      f'(u_diff {fp.u_diff:.1e}); anderson {fast.n_iter} sweeps + '
                      f'{fast.n_map_evals:3d} map evaluations: d omega {dw:.1e}, '
                      f'd mode {err:.1e} {"same" if ok else "DIFFERENT"}', flush=True)
    print(f'{bad} different')
    return int(bad > 0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--full', action='store_true', help='also run vmdpy at N = 65,536')
    parser.add_argument('--repeats', type=int, default=5, help='native repeats (best is kept)')
    parser.add_argument('--runs', type=int, default=1,
                        help='side-by-side measurements (vmdpy runs once in each)')
    parser.add_argument('--fixed-points', action='store_true',
                        help="only check that solver='anderson' lands on the fixed point of the "
                             'sweeps (run to rounding level) for several signals and inits')
    parser.add_argument('--no-sliding', action='store_true',
                        help='skip the memory and sliding-window parts')
    parser.add_argument('--all-cores', action='store_true',
                        help='let vmdpy use every core (numpy/BLAS threads); default: the whole '
                             'process, both implementations, on one core')
    args = parser.parse_args(argv)
    print(f'CPUs used: {sorted(os.sched_getaffinity(0))}' if hasattr(os, 'sched_getaffinity')
          else 'CPUs used: all')

    if args.fixed_points:
        return check_fixed_points()
    t0 = time.perf_counter()
    vmd(gear_like_signal(1024), K=2)
    vmd(gear_like_signal(1024), K=2, solver='anderson')
    print(f'first call (kernel module load, or numba compile or cache load): '
          f'{time.perf_counter() - t0:.2f} s')

    sizes = [16384, 65536]
    ref_sizes = {16384} | ({65536} if args.full else set())
    print(f'K = {K}, alpha = {ALPHA:g}, tau = 0, init = 1, tol = 1e-7, cold start')
    print('times: best of the native repeats, wall-clock s (CPU s); ratios = vmdpy / native, '
          'by CPU time; agreement with vmdpy: min per-mode correlation, max |dF/F|')
    ratios: dict[tuple[int, str], list[float]] = {}
    corrs: dict[tuple[int, str], list[float]] = {}
    for run_i in range(args.runs):
        if args.runs > 1:
            print(f'-- run {run_i + 1} of {args.runs} (load average {os.getloadavg()[0]:.2f})')
        print(f'{"N":>6} {"solver":>8} {"native":>15} {"sweeps":>6} {"evals":>5} '
              f'{"vmdpy":>15} {"sweeps":>6} {"ratio":>13} {"min corr":>10} {"max dF/F":>9}')
        for n in sizes:
            x = gear_like_signal(n)
            nat = {}
            for solver in ('admm', 'anderson'):
                nat[solver] = timed(lambda x=x, solver=solver: vmd(x, K=K, alpha=ALPHA,
                                                                   solver=solver), args.repeats)
            ref = None
            if n in ref_sizes:
                if n >= 65536:
                    print(f'running vmdpy at N = {n} (20-80 s, 8 GB) ...', file=sys.stderr)
                ref = timed(lambda x=x: vmd(x, K=K, alpha=ALPHA, backend='vmdpy'), 1)
            for solver, (t_nat, c_nat, res) in nat.items():
                line = (f'{n:6d} {solver:>8} {t_nat:6.4f} ({c_nat:6.4f}) {res.n_iter:6d} '
                        f'{res.n_map_evals:5d} ')
                if ref is not None:
                    t_ref, c_ref, rres = ref
                    corr, rel = agreement(res, rres)
                    ratios.setdefault((n, solver), []).append(c_ref / c_nat)
                    corrs.setdefault((n, solver), []).append(corr)
                    # vmdpy computes rres.n_iter + 1 sweeps and returns the iterate before.
                    cap = ' ' if rres.converged else '*'
                    line += (f'{t_ref:6.2f} ({c_ref:6.2f}) {rres.n_iter + 1:5d}{cap} '
                             f'{t_ref / t_nat:5.0f}x ({c_ref / c_nat:5.0f}x) '
                             f'{corr:10.7f} {rel:9.1e}')
                else:
                    line += f'{"-":>15} {"-":>6}'
                print(line, flush=True)
    print('* vmdpy stopped at its sweep cap, not converged: its answer is not a fixed point, and '
          "solver='anderson' returns the fixed point of the same sweeps")
    if not args.full:
        print('(vmdpy at N = 65536 skipped; pass --full.)')
    if ratios:
        print('ratio vmdpy / native by CPU time over the runs: min / median / max')
        for (n, solver), r in sorted(ratios.items()):
            print(f'{n:6d} {solver:>8} {min(r):7.0f}x {float(np.median(r)):7.0f}x '
                  f'{max(r):7.0f}x  ({len(r)} run(s))')
        key = (65536, 'anderson')
        if key in ratios:
            ok = min(ratios[key]) >= 1000.0 and min(corrs[key]) >= 0.999999
            print(f"issue 12 target (N = 65536, solver='anderson', >= 1000x by CPU time in every "
                  f'run, per-mode corr >= 0.999999): {"met" if ok else "MISSED"} (min ratio '
                  f'{min(ratios[key]):.0f}x, min corr {min(corrs[key]):.7f})')
    if args.no_sliding:
        return 0

    n = 65536
    x = gear_like_signal(n)
    peaks = {}
    for solver, kw in (('admm', {'max_iter': 5}), ('anderson', {'solver': 'anderson'})):
        tracemalloc.start()
        vmd(x, K=K, alpha=ALPHA, **kw)
        _, peaks[solver] = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    hist = 500 * 2 * n * K * 16
    print(f'memory at N = {n}: native peak ' + ', '.join(
        f'{s} {p / 1e6:.1f} MB ({p / (K * n * 16):.2f} K N complex128)' for s, p in peaks.items())
        + f'; vmdpy mode history alone {hist / 1e9:.1f} GB')

    # Sliding windows (hop = N/4) on a continuous record: cold start vs warm start.
    hop = n // 4
    rec = gear_like_signal(n + 4 * hop, seed=1)
    prev = vmd(rec[:n], K=K, alpha=ALPHA)
    cold_it, warm_it, cold_t, warm_t, corrs = [], [], 0.0, 0.0, []
    for w in range(1, 5):
        win = rec[w * hop : w * hop + n]
        t0 = time.perf_counter()
        cold = vmd(win, K=K, alpha=ALPHA)
        cold_t += time.perf_counter() - t0
        t0 = time.perf_counter()
        warm = vmd(win, K=K, alpha=ALPHA, warm_start=prev.warm_start(hop))
        warm_t += time.perf_counter() - t0
        cold_it.append(cold.n_iter)
        warm_it.append(warm.n_iter)
        pairs = zip(warm.modes, cold.modes, strict=True)
        corrs.append(min(np.corrcoef(a, b)[0, 1] for a, b in pairs))
        prev = warm
    print(f'sliding windows N = {n}, hop = {hop}: cold sweeps {cold_it} ({cold_t:.2f} s), '
          f'warm sweeps {warm_it} ({warm_t:.2f} s); min corr warm vs cold per window '
          f'{np.round(corrs, 4).tolist()}')  # fmt: skip
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
