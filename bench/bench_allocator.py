"""Live per-window time of diag_node with the nodes' allocator setting and with glibc's defaults.

:mod:`gear_msgs_py.allocator` (``mallopt``: mmap threshold 32 MiB, trim threshold 256 MiB)
keeps the memory a window frees for the next window instead of handing it back to the
kernel and faulting it in again. This bench measures what that does where it matters, in the
running nodes: ``tools/soak.py`` (``sim_node`` -> ``diag_node`` over DDS, H = 1 at 1500 rpm)
is run alternately with the setting (``GEAR_MALLOC_TUNING=1``, the default) and without
(``GEAR_MALLOC_TUNING=0``), ``--runs`` times each, arms interleaved so that a drift of the
machine hits both. Printed per run and as medians: ``processing_time_s`` p50 and p95 (first
and second half) as ``diag_node`` reports it on ``/diagnostics``, windows, skipped windows,
the RSS of both processes at the end; then the ratios setting / defaults.

In-process (``bench/bench_diag_window.py``, one thread, nothing else running) the two arms
time alike; the difference shows in the node, whose executor thread receives frames while
its worker diagnoses and a simulator runs beside it.

    bash tools/ros_env.sh .venv/bin/python bench/bench_allocator.py [--runs 2] [--duration 60]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ARMS = {'setting': '1', 'defaults': '0'}


def soak(arm: str, duration_s: float, warmup_s: float, out: Path) -> dict:
    """One ``tools/soak.py`` run with the arm's ``GEAR_MALLOC_TUNING``; its summary."""
    env = {**os.environ, 'GEAR_MALLOC_TUNING': ARMS[arm]}
    cmd = [sys.executable, str(REPO / 'tools' / 'soak.py'), '--duration', str(duration_s),
           '--warmup', str(warmup_s), '--out', str(out)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    summary = out / 'summary.json'
    if not summary.exists():
        msg = f'soak ({arm}) wrote no summary:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}'
        raise SystemExit(msg)
    return json.loads(summary.read_text())


def row(arm: str, s: dict) -> dict[str, float]:
    rss = s['rss_mb']
    return {'p50_ms': s['processing_p50_s'] * 1e3,
            'p95_first_ms': s['processing_p95_first_half_s'] * 1e3,
            'p95_second_ms': s['processing_p95_second_half_s'] * 1e3,
            'windows': s['windows'], 'skipped': s['counters'].get('skipped_windows', 0),
            'diag_rss_mb': rss['diag_node']['end_mb'], 'sim_rss_mb': rss['sim_node']['end_mb'],
            'ok': s['ok']}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=2, help='runs per arm (default 2)')
    parser.add_argument('--duration', type=float, default=60.0, help='s per run (default 60)')
    parser.add_argument('--warmup', type=float, default=15.0,
                        help='s left out at the start of each run (default 15)')
    args = parser.parse_args()
    print(f'load average at start: {os.getloadavg()[0]:.2f}; {args.runs} runs per arm of '
          f'{args.duration:g} s (after {args.warmup:g} s warm-up), arms interleaved', flush=True)
    rows: dict[str, list[dict[str, float]]] = {arm: [] for arm in ARMS}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            order = list(ARMS) if i % 2 == 0 else list(ARMS)[::-1]
            for arm in order:
                r = row(arm, soak(arm, args.duration, args.warmup, Path(tmp) / f'{arm}{i}'))
                rows[arm].append(r)
                print(f'{arm:9s} run {i + 1}: p50 {r["p50_ms"]:5.1f} ms, p95 '
                      f'{r["p95_first_ms"]:5.1f} / {r["p95_second_ms"]:5.1f} ms (halves), '
                      f'{r["windows"]} windows, {r["skipped"]} skipped, RSS diag '
                      f'{r["diag_rss_mb"]:.0f} MB, sim {r["sim_rss_mb"]:.0f} MB, soak checks '
                      f'{"pass" if r["ok"] else "FAIL"}', flush=True)
    med = {arm: {k: statistics.median(r[k] for r in rs) for k in rs[0] if k != 'ok'}
           for arm, rs in rows.items()}
    for arm, m in med.items():
        print(f'median {arm:9s}: p50 {m["p50_ms"]:5.1f} ms, p95 {m["p95_first_ms"]:5.1f} / '
              f'{m["p95_second_ms"]:5.1f} ms, RSS diag {m["diag_rss_mb"]:.0f} MB, sim '
              f'{m["sim_rss_mb"]:.0f} MB')
    a, b = med['setting'], med['defaults']
    print(f'setting / defaults: p50 {a["p50_ms"] / b["p50_ms"]:.2f}, p95 '
          f'{a["p95_first_ms"] / b["p95_first_ms"]:.2f} / '
          f'{a["p95_second_ms"] / b["p95_second_ms"]:.2f}, RSS diag '
          f'{a["diag_rss_mb"] / b["diag_rss_mb"]:.3f}, sim '
          f'{a["sim_rss_mb"] / b["sim_rss_mb"]:.3f}')


if __name__ == '__main__':
    main()
