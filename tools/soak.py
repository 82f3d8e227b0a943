"""Soak test: ``sim_node`` -> ``diag_node`` over DDS for minutes, to see what drifts.

Starts both nodes as separate processes (DDS on this machine, a ROS domain of their own),
listens to ``/diagnostics`` for ``--duration`` seconds (default 10 minutes), samples the
resident memory of both processes, and checks what a monitoring box must hold for days:

* the verdict (fault or not, faulty shaft, H) is the same in every window after the first;
* no frame is lost (gaps and missing samples 0; the start-up restarts no window either);
* the time per window is stable (p95 over the last half within 1.5x of the first half);
* the memory is flat: RSS of each process grows by at most ``--rss-growth`` (5 %) from the
  end of the warm-up (``--warmup``, default 60 s: numba caches, the first cold VMD) to the end.

Writes ``summary.json`` and ``soak.png`` (time per window, RSS, verdict over time) to
``--out`` and exits 0 only if every check holds. ``make soak`` runs the 10-minute version;
the test suite runs a short one.

Usage::

    bash tools/ros_env.sh .venv/bin/python tools/soak.py [--duration 600] [--out soak/]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


@dataclass
class Sample:
    """One diagnosed window as ``/diagnostics`` reported it."""

    t_s: float
    level: int
    verdict: str
    processing_time_s: float
    counters: dict[str, int]


@dataclass
class SoakResult:
    """What the soak measured and which checks held."""

    duration_s: float
    windows: int
    verdicts: dict[str, int]
    first_verdict: str
    processing_p50_s: float
    processing_p95_first_half_s: float
    processing_p95_second_half_s: float
    rss_mb: dict[str, dict[str, float]]
    counters: dict[str, int]
    checks: dict[str, bool] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Every check holds."""
        return bool(self.checks) and all(self.checks.values())


def _rss_mb(pid: int) -> float:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


def _verdict(values: dict[str, str]) -> str:
    if values.get('fault_detected') not in ('true', '1', 'True'):
        return 'healthy'
    h = values.get('h_estimate') or '-'
    return f"{values.get('faulty_shaft')} {values.get('fault_kind')} H={h}"


def run_soak(duration_s: float, *, warmup_s: float, rss_growth: float, spalled_teeth: str,
             rpm: float, log_dir: Path, progress: bool = True) -> tuple[SoakResult, list[Sample],
                                                            dict[str, list[tuple[float, float]]]]:
    """Run the two nodes for ``duration_s`` and collect windows and RSS samples."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from gear_msgs_py.qos import results_qos

    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: dict[str, subprocess.Popen] = {}
    logs = {}
    for name, args in (
            ('diag_node', [str(BIN / 'diag_node'), '--ros-args', '-r', '__ns:=/soak']),
            ('sim_node', [str(BIN / 'sim_node'), '--ros-args', '-r', '__ns:=/soak',
                          '-p', f'spalled_teeth:={spalled_teeth}', '-p', f'rpm:={rpm}'])):
        logs[name] = (log_dir / f'{name}.log').open('wb')
        procs[name] = subprocess.Popen(args, env=env, stdout=logs[name],
                                       stderr=subprocess.STDOUT)

    samples: list[Sample] = []
    rss: dict[str, list[tuple[float, float]]] = {name: [] for name in procs}
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('soak_monitor', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    t_start: list[float] = []

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if not status.name.startswith('soak/diag_node'):
                continue
            values = {kv.key: kv.value for kv in status.values}
            if 'window_stamp_ns' not in values:
                continue  # a STALE status, not a window
            if not t_start:
                t_start.append(time.monotonic())
            counters = {k: int(values[k]) for k in (
                'frames', 'windows', 'gaps', 'missing_samples', 'duplicates', 'reordered',
                'window_restarts', 'bad_frames', 'failed_windows', 'skipped_windows')
                if k in values}
            samples.append(Sample(
                t_s=time.monotonic() - t_start[0], level=int.from_bytes(status.level, 'little')
                if isinstance(status.level, bytes) else int(status.level),
                verdict=_verdict(values),
                processing_time_s=float(values.get('processing_time_s', 'nan')),
                counters=counters))

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, results_qos())
    next_rss = 0.0
    last_report = 0.0
    try:
        wait_until = time.monotonic() + 120.0
        while not t_start and time.monotonic() < wait_until:
            executor.spin_once(timeout_sec=0.1)
            for name, proc in procs.items():
                if proc.poll() is not None:
                    msg = f'{name} exited with {proc.returncode} before the first window'
                    raise RuntimeError(msg)
        if not t_start:
            msg = 'no diagnosed window within 120 s'
            raise RuntimeError(msg)
        while time.monotonic() - t_start[0] < duration_s:
            executor.spin_once(timeout_sec=0.1)
            now = time.monotonic() - t_start[0]
            if now >= next_rss:
                next_rss = now + 2.0
                for name, proc in procs.items():
                    rss[name].append((now, _rss_mb(proc.pid)))
            if progress and now - last_report >= 30.0:
                last_report = now
                last = samples[-1] if samples else None
                print(f'[soak] {now:6.0f} s / {duration_s:.0f} s: {len(samples)} windows, '
                      f'{last.verdict if last else "-"}, '
                      f'{1e3 * last.processing_time_s if last else float("nan"):.1f} ms, RSS '
                      + ', '.join(f'{n} {v[-1][1]:.0f} MB' for n, v in rss.items() if v),
                      file=sys.stderr, flush=True)
            for name, proc in procs.items():
                if proc.poll() is not None:
                    msg = f'{name} exited with {proc.returncode} during the soak'
                    raise RuntimeError(msg)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        codes = {}
        for name in ('sim_node', 'diag_node'):
            proc = procs[name]
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                codes[name] = proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                codes[name] = proc.wait()
            logs[name].close()
    return (_evaluate(samples, rss, duration_s, warmup_s, rss_growth, codes, log_dir), samples,
            rss)


def _evaluate(samples: list[Sample], rss: dict[str, list[tuple[float, float]]],
              duration_s: float, warmup_s: float, rss_growth: float, codes: dict[str, int],
              log_dir: Path) -> SoakResult:
    verdicts: dict[str, int] = {}
    for s in samples:
        verdicts[s.verdict] = verdicts.get(s.verdict, 0) + 1
    times = np.array([s.processing_time_s for s in samples])
    half = len(samples) // 2
    p95_a = float(np.percentile(times[:half], 95)) if half else float('nan')
    p95_b = float(np.percentile(times[half:], 95)) if half else float('nan')
    rss_summary: dict[str, dict[str, float]] = {}
    growth_ok = True
    for name, series in rss.items():
        arr = np.array(series) if series else np.empty((0, 2))
        after = arr[arr[:, 0] >= warmup_s] if arr.size else arr
        if after.shape[0] < 2:
            growth_ok = False
            rss_summary[name] = {'after_warmup_mb': float('nan'), 'end_mb': float('nan'),
                                 'growth': float('nan')}
            continue
        # Median of the first and last 10 % of the samples after the warm-up: robust to the
        # allocator's short swings.
        k = max(1, after.shape[0] // 10)
        first = float(np.median(after[:k, 1]))
        last = float(np.median(after[-k:, 1]))
        rss_summary[name] = {'after_warmup_mb': first, 'end_mb': last,
                             'growth': last / first - 1.0, 'max_mb': float(after[:, 1].max())}
    last = samples[-1].counters if samples else {}
    result = SoakResult(
        duration_s=duration_s, windows=len(samples), verdicts=verdicts,
        first_verdict=samples[0].verdict if samples else '',
        processing_p50_s=float(np.median(times)) if times.size else float('nan'),
        processing_p95_first_half_s=p95_a, processing_p95_second_half_s=p95_b,
        rss_mb=rss_summary, counters=dict(last))
    steady = [s.verdict for s in samples[1:]]
    result.checks = {
        'windows_diagnosed': len(samples) >= 3,
        'verdict_constant_after_first_window': bool(steady) and len(set(steady)) == 1,
        'no_lost_frames': last.get('gaps', 1) == 0 and last.get('missing_samples', 1) == 0
        and last.get('duplicates', 1) == 0 and last.get('reordered', 1) == 0,
        'no_window_restarts': last.get('window_restarts', 1) == 0,
        'no_failed_windows': last.get('failed_windows', 1) == 0,
        'time_per_window_stable': bool(half) and p95_b <= 1.5 * p95_a + 0.005,
        'rss_flat': growth_ok and all(v['growth'] <= rss_growth for v in rss_summary.values()),
        'clean_exit': all(code == 0 for code in codes.values()),
    }
    for name in codes:
        text = (log_dir / f'{name}.log').read_text(errors='replace')
        result.checks[f'{name}_no_traceback'] = 'Traceback' not in text
    return result


def plot(samples: list[Sample], rss: dict[str, list[tuple[float, float]]], path: Path) -> None:
    """Time per window, RSS and verdict over time, one panel each."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    t = np.array([s.t_s for s in samples])
    axes[0].plot(t, [1e3 * s.processing_time_s for s in samples], '.', ms=2)
    axes[0].set_ylabel('time per window, ms')
    for name, series in rss.items():
        if series:
            arr = np.array(series)
            axes[1].plot(arr[:, 0], arr[:, 1], label=name)
    axes[1].set_ylabel('RSS, MB')
    axes[1].legend()
    names = sorted({s.verdict for s in samples})
    axes[2].plot(t, [names.index(s.verdict) for s in samples], '.', ms=3)
    axes[2].set_yticks(range(len(names)), names)
    axes[2].set_ylabel('verdict')
    axes[2].set_xlabel('time since the first window, s')
    fig.suptitle('sim_node -> diag_node soak over DDS')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Command line; returns 0 when every check holds."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=600.0, help='seconds (default 600)')
    parser.add_argument('--warmup', type=float, default=60.0,
                        help='seconds before RSS growth is measured (default 60)')
    parser.add_argument('--rss-growth', type=float, default=0.05,
                        help='allowed RSS growth after the warm-up (default 0.05 = 5 %%)')
    parser.add_argument('--spalled-teeth', default='[0,2]')
    parser.add_argument('--rpm', type=float, default=1500.0)
    parser.add_argument('--out', type=Path, default=REPO / 'soak')
    args = parser.parse_args(argv)
    if args.duration <= args.warmup:
        parser.error(f'--duration={args.duration} must exceed --warmup={args.warmup}')
    result, samples, rss = run_soak(args.duration, warmup_s=args.warmup,
                                    rss_growth=args.rss_growth,
                                    spalled_teeth=args.spalled_teeth, rpm=args.rpm,
                                    log_dir=args.out)
    summary = {**asdict(result), 'ok': result.ok}
    (args.out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    plot(samples, rss, args.out / 'soak.png')
    print(json.dumps(summary, indent=2))
    print(f'[soak] {"PASS" if result.ok else "FAIL"}: {args.out / "summary.json"}, '
          f'{args.out / "soak.png"}')
    return 0 if result.ok else 1


if __name__ == '__main__':
    sys.exit(main())
