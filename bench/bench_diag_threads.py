"""Do two diagnosis threads help? The GIL question behind diag_node's ``workers``.

A ``diag_node`` with ``streams`` diagnoses the windows of several gearboxes on ``workers``
threads of one process. Two threads only run at once while both are outside the GIL: in the
numba kernels (VMD, kurtogram: ``nogil=True``) and in numpy's and scipy's C loops that
release it (FFTs, large ufuncs); the Python around them (the chain's orchestration, the
family search, the integration's bookkeeping) runs one thread at a time.

This bench diagnoses ``--streams`` simulated gearboxes (1500 rpm, a different fault each,
sensor noise), window after window as ``diag_node`` runs each stream (``config/diag.yaml``:
the streaming diagnosis with the warm start carried from the stream's previous window, then
the synchronous averages), in two arms, interleaved ``--runs`` times:

* one thread: every stream's windows in turn, oldest first (``workers: 1``);
* two threads: the streams split between them (``workers: 2`` when every stream has a
  window waiting, i.e. a node that is behind);
* one process per stream (forked, started together): what the machine gives two streams
  without a shared GIL, the reference that tells the GIL from the cores (two virtual cores
  that share a physical one, or other load, slow this arm as well).

It prints per arm the wall time per window, the CPU time per window, and the speed-ups over
one thread (wall) with the share of the work that ran in parallel that each implies
(Amdahl: p = 2 (1 - 1/S)). Threads near 1x while processes reach ~2x: the GIL holds the
work; both near 1x: the cores do. It needs two free cores to say anything: the load average
before and after is printed, and other processes on the cores shrink the speed-up.

Usage: python bench/bench_diag_threads.py [--streams 2] [--windows 12] [--runs 3]
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy is imported after gear_diag_node (one BLAS thread, as the nodes)
    import numpy as np

FS = 65536.0
WINDOW_S = 1.0
HOP_S = 0.25
FAULTS = ((0, 2), (3,), (0, 1), (), (5, 7), (0, 3))


class StreamRun:
    """One stream's windows, diagnosed in order as diag_node's ``_Stream.process`` does."""

    def __init__(self, signal: np.ndarray, n_windows: int) -> None:
        from bench_diag_window import node_integration_config  # the bench beside this one

        from gear_diag_node.parameters import config_from_parameter_file, default_config_path
        from gear_diag_node.streaming import WindowIntegration

        self.config = config_from_parameter_file(default_config_path(), fs_hz=FS, rpm=1500.0)
        self.integration_config = node_integration_config()
        self.signal = signal
        self.n_windows = n_windows
        self.integration = WindowIntegration()
        self.state = None
        self.next = 0
        self.verdicts: list[tuple] = []

    def step(self) -> None:
        """Diagnose the stream's next window."""
        from gear_diag_node.dsp.pipeline import diagnose
        from gear_diag_node.streaming import Window

        win, hop = int(WINDOW_S * FS), int(HOP_S * FS)
        w = self.next
        seg = self.signal[w * hop:w * hop + win]
        warm = self.state.shifted(hop) if self.state is not None else None
        d = diagnose(seg, self.config, warm_start=warm)
        self.state = d.vmd_warm_start
        window = Window(samples=seg, stamp_ns=0, fs_hz=FS, index=w, start_sample=w * hop)
        self.integration.update(window, 1500.0 / 60.0, self.integration_config)
        self.verdicts.append((d.fault_detected, d.fault_kind, d.h_estimate))
        self.next += 1


def run_arm(signals: list[np.ndarray], n_windows: int, threads: int) -> tuple[float, float]:
    """(wall s, process CPU s) to diagnose every window after each stream's cold first one."""
    streams = [StreamRun(x, n_windows + 1) for x in signals]
    for s in streams:  # the cold first window of every stream, not timed (as everywhere)
        s.step()

    def serve(mine: list[StreamRun]) -> None:
        for _ in range(n_windows):
            for s in mine:
                s.step()

    groups = [streams[i::threads] for i in range(threads)]
    c0, t0 = time.process_time(), time.perf_counter()
    workers = [threading.Thread(target=serve, args=(g,)) for g in groups]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    return time.perf_counter() - t0, time.process_time() - c0


def _child(signal: np.ndarray, n_windows: int, barrier, out) -> None:
    stream = StreamRun(signal, n_windows + 1)
    stream.step()
    barrier.wait()
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(n_windows):
        stream.step()
    out.put((t0, time.perf_counter(), time.process_time() - c0))


def run_processes(signals: list[np.ndarray], n_windows: int) -> tuple[float, float]:
    """(wall s, CPU s of all) with one process per stream: the GIL-free reference."""
    import multiprocessing

    ctx = multiprocessing.get_context('fork')
    barrier, out = ctx.Barrier(len(signals)), ctx.Queue()
    procs = [ctx.Process(target=_child, args=(x, n_windows, barrier, out)) for x in signals]
    for p in procs:
        p.start()
    rows = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return (max(r[1] for r in rows) - min(r[0] for r in rows), sum(r[2] for r in rows))


def main() -> None:
    """Run the arms interleaved and print the times, the speed-up and the parallel share."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--streams', type=int, default=2)
    parser.add_argument('--windows', type=int, default=12, help='timed windows per stream')
    parser.add_argument('--runs', type=int, default=3)
    args = parser.parse_args()

    import gear_diag_node  # noqa: F401 - one BLAS thread per process, as in the nodes
    from gear_diag_node.dsp import fft
    from gear_msgs_py.allocator import retain_freed_memory

    fft.use_scipy()  # as diag_node does at start-up
    retain_freed_memory()  # the nodes' allocator setting (gear_msgs_py.allocator)
    duration = WINDOW_S + HOP_S * (args.windows + 1)
    from bench_diag_window import simulated  # the bench beside this one (imports numpy)

    signals = [simulated(FAULTS[i % len(FAULTS)], duration, 1500.0, 5.0, seed=7 + i)
               for i in range(args.streams)]
    run_arm(signals, 1, 1)  # warm the numba caches and imports
    load0 = os.getloadavg()
    n = args.streams * args.windows
    arms = {'1 thread': lambda: run_arm(signals, args.windows, 1),
            '2 threads': lambda: run_arm(signals, args.windows, 2),
            f'{args.streams} processes': lambda: run_processes(signals, args.windows)}
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in arms}
    for r in range(args.runs):
        for name in (list(arms) if r % 2 == 0 else list(arms)[::-1]):
            results[name].append(arms[name]())
    load1 = os.getloadavg()
    print(f'{args.streams} streams x {args.windows} windows (1 s, hop 0.25 s, diag.yaml), '
          f'{args.runs} interleaved runs, {os.cpu_count()} cores; load average '
          f'{load0[0]:.2f} before, {load1[0]:.2f} after')
    for name, rows in results.items():
        walls = ', '.join(f'{1e3 * w / n:.1f}' for w, _ in rows)
        cpus = ', '.join(f'{1e3 * c / n:.1f}' for _, c in rows)
        print(f'{name:12s}: wall per window {walls} ms; CPU per window {cpus} ms')
    one = results['1 thread']
    for name in list(arms)[1:]:
        speedups = [a[0] / b[0] for a, b in zip(one, results[name], strict=True)]
        shares = [2 * (1 - 1 / s) for s in speedups]
        print(f'speed-up of {name} over 1 thread (wall): '
              + ', '.join(f'{s:.2f}x' for s in speedups)
              + '; implied share of the work in parallel (Amdahl): '
              + ', '.join(f'{100 * p:.0f} %' for p in shares))


if __name__ == '__main__':
    main()
