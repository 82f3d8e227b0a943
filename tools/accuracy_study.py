"""Accuracy of the diagnosis versus SNR: detection, false alarms and H, for the three methods.

Test matrix (per dataset): 5 gear states (healthy, single spall, double spall H = 0, 1, 2)
x 3 pinion speeds (1500, 3000, 4500 rpm) x SNR levels x noise seeds, each realisation
diagnosed by VMD-FK, FK and EMD-FK on one 1 s window at 65,536 Hz. The clean signal of each
(state, speed) is computed once; white Gaussian noise is added with
``std = rms(clean) / 10**(SNR/20)`` and a seed per realisation (the same noise for the three
methods, so they are compared on identical inputs).

Datasets:

* ``sim``: the simulator, :func:`gear_sim_node.model.simulate` (spalled pinion teeth 3 and
  3 + H + 1, paper's spall geometry and torques);
* ``synthetic``: the gear-like test signal of ``tests/gear_diag_node/gear_signals.py`` (mesh
  harmonics with 25 Hz AM, resonance impulses at 5 kHz) as a control with known physics.

Rates come with 95 % Wilson intervals. Writes ``docs/accuracy/results_<dataset>.csv``, the
figures ``docs/accuracy/*.png`` and the generated section of ``docs/accuracy.md``.

Usage: python tools/accuracy_study.py [--datasets sim,synthetic] [--seeds 3]
[--snr 30,20,10,0,-10] [--no-progress]

``--integrated [--quick]`` runs the study of the synchronous averages over many revolutions
instead (SNR x integration time, false alarms per hour; ``tools/accuracy_integrated.py``).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / 'docs'
OUT = DOCS / 'accuracy'
FS = 65536.0
METHODS = ('vmd-fk', 'fk', 'emd-fk')
STATES: dict[str, tuple[int, ...]] = {
    'healthy': (), 'single': (3,), 'H0': (3, 4), 'H1': (3, 5), 'H2': (3, 6)}
TRUE_H = {'H0': 0, 'H1': 1, 'H2': 2}
RPMS = (1500.0, 3000.0, 4500.0)
BEGIN, END = '<!-- BEGIN GENERATED: tools/accuracy_study.py -->', '<!-- END GENERATED -->'


def clean_sim(state: str, rpm: float) -> np.ndarray:
    """Noise-free simulator output of one (state, speed)."""
    from gear_sim_node.model import SimConfig, simulate

    cfg = SimConfig(rpm=rpm, spalled_teeth=STATES[state], duration_s=1.0, fs_hz=FS)
    return np.asarray(simulate(cfg).a_py, dtype=np.float64)


def clean_synthetic(state: str, rpm: float) -> np.ndarray:
    """Noise-free synthetic gear signal of one (state, speed)."""
    sys.path.insert(0, str(REPO / 'tests' / 'gear_diag_node'))
    from gear_signals import gear_signal

    return gear_signal(fs_hz=FS, rpm=rpm, spalled=STATES[state], noise_std=0.0, seed=99)


DATASETS: dict[str, Callable[[str, float], np.ndarray]] = {
    'sim': clean_sim, 'synthetic': clean_synthetic}


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion k/n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def run_dataset(name: str, snrs: Iterable[float], seeds: int, progress: bool) -> list[dict]:
    """Diagnose every realisation of one dataset with every method."""
    from tqdm import tqdm

    from gear_diag_node.dsp.config import DiagnosisConfig
    from gear_diag_node.dsp.pipeline import diagnose

    snrs = list(snrs)
    cells = [(s, r) for s in STATES for r in RPMS]
    rows: list[dict] = []
    total = len(cells) * (1 + len(snrs) * seeds * len(METHODS))
    bar = tqdm(total=total, desc=name, file=sys.stderr,
               disable=not (progress and sys.stderr.isatty()))
    with bar:
        for state, rpm in cells:
            t0 = time.perf_counter()
            clean = DATASETS[name](state, rpm)
            bar.update(1)
            sim_s = time.perf_counter() - t0
            power = float(np.std(clean))
            for snr in snrs:
                for seed in range(seeds):
                    rng = np.random.default_rng([seed, int(rpm), int(snr * 10) + 1000,
                                                 list(STATES).index(state)])
                    x = clean + rng.standard_normal(clean.size) * power / 10 ** (snr / 20)
                    for method in METHODS:
                        cfg = DiagnosisConfig(fs_hz=FS, rpm=rpm, method=method)
                        d = diagnose(x, cfg)
                        fp = rpm / 60.0
                        rows.append({
                            'dataset': name, 'state': state, 'rpm': rpm, 'snr_db': snr,
                            'seed': seed, 'method': method,
                            'fault_detected': int(d.fault_detected),
                            'faulty_shaft': d.faulty_shaft or '',
                            'fault_kind': d.fault_kind,
                            'fault_frequency_hz': d.fault_frequency_hz or math.nan,
                            'freq_ok': int(d.fault_frequency_hz is not None
                                           and abs(d.fault_frequency_hz - fp) < 0.01 * fp),
                            'h_estimate': -1 if d.h_estimate is None else d.h_estimate,
                            'h_confidence': d.h_confidence,
                            'band_center_hz': d.band_center_hz,
                            'band_width_hz': d.band_width_hz,
                            'band_kurtosis': d.band_kurtosis,
                            'processing_time_s': d.processing_time_s,
                            'clean_time_s': sim_s,
                        })
                        bar.update(1)
    return rows


def summarise(rows: list[dict]) -> dict[tuple[str, str, float], dict[str, tuple[int, int]]]:
    """(dataset, method, snr) -> metric -> (hits, trials)."""
    acc: dict[tuple[str, str, float], dict[str, list[int]]] = defaultdict(
        lambda: defaultdict(lambda: [0, 0]))
    for r in rows:
        m = acc[(r['dataset'], r['method'], r['snr_db'])]
        detected_pinion = r['fault_detected'] and r['faulty_shaft'] == 'pinion'
        if r['state'] == 'healthy':
            m['false_alarm'][0] += r['fault_detected']
            m['false_alarm'][1] += 1
            continue
        m['detection'][0] += int(detected_pinion)
        m['detection'][1] += 1
        m['frequency'][0] += int(detected_pinion and r['freq_ok'])
        m['frequency'][1] += 1
        want = 'single_tooth' if r['state'] == 'single' else 'double_tooth'
        m['kind'][0] += int(r['fault_kind'] == want)
        m['kind'][1] += 1
        if r['state'] in TRUE_H:
            m['h'][0] += int(r['fault_kind'] == 'double_tooth'
                             and r['h_estimate'] == TRUE_H[r['state']])
            m['h'][1] += 1
    return {k: {mk: (v[0], v[1]) for mk, v in d.items()} for k, d in acc.items()}


def fmt(hits_trials: tuple[int, int]) -> str:
    """Format a rate with its 95 % interval."""
    k, n = hits_trials
    lo, hi = wilson(k, n)
    return f'{k / n:.2f} [{lo:.2f}, {hi:.2f}]' if n else 'n/a'


def tables(summary: dict, datasets: list[str], snrs: list[float], seeds: int,
           rows: list[dict], elapsed_s: float) -> str:
    """Markdown tables of every metric versus SNR."""
    lines = [BEGIN, '',
             f'Generated by `python tools/accuracy_study.py` in {elapsed_s / 60:.1f} min '
             f'(one process). {seeds} noise seeds per cell, 5 states x 3 speeds; rates with '
             '95 % Wilson intervals. Faulty realisations per SNR and method: '
             f'{4 * 3 * seeds}; healthy: {3 * seeds}; double spalls (H): {3 * 3 * seeds}.', '']
    metrics = (('detection', 'detection rate (faulty, pinion named)'),
               ('false_alarm', 'false-alarm rate (healthy)'),
               ('frequency', 'fault frequency = pinion rate +-1 %'),
               ('kind', 'single/double told right'),
               ('h', 'H exact (double spalls)'))
    for ds in datasets:
        lines += [f'### Dataset `{ds}`', '']
        for key, title in metrics:
            lines += [f'**{title}**', '', '| SNR (dB) | ' + ' | '.join(METHODS) + ' |',
                      '|---:|' + '---|' * len(METHODS)]
            for snr in snrs:
                cells = [fmt(summary.get((ds, m, snr), {}).get(key, (0, 0))) for m in METHODS]
                lines.append(f'| {snr:g} | ' + ' | '.join(cells) + ' |')
            lines.append('')
        times = defaultdict(list)
        for r in rows:
            if r['dataset'] == ds:
                times[r['method']].append(r['processing_time_s'])
        lines += ['Median processing time per 1 s window (cold VMD, shared machine): '
                  + ', '.join(f'{m} {np.median(times[m]) * 1e3:.0f} ms' for m in METHODS), '']
        bands = [r['band_center_hz'] for r in rows if r['dataset'] == ds and r['method'] == 'fk']
        if bands:
            vals, counts = np.unique(np.round(bands), return_counts=True)
            top = np.argsort(counts)[::-1][:3]
            lines += ['Most frequent FK band centres (fk method): '
                      + ', '.join(f'{vals[i]:.0f} Hz ({counts[i]}x)' for i in top), '']
    lines.append(END)
    return '\n'.join(lines)


def plot(summary: dict, datasets: list[str], snrs: list[float]) -> list[Path]:
    """Write the rate-versus-SNR figures."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    OUT.mkdir(parents=True, exist_ok=True)
    written = []
    colors = {'vmd-fk': 'tab:red', 'fk': 'tab:blue', 'emd-fk': 'tab:green'}
    for key, fname, ylabel in (
            ('detection', 'detection_vs_snr.png', 'detection rate (faulty)'),
            ('false_alarm', 'false_alarm_vs_snr.png', 'false-alarm rate (healthy)'),
            ('h', 'h_accuracy_vs_snr.png', 'H exact (double spalls)')):
        fig, axes = plt.subplots(1, len(datasets), figsize=(5.2 * len(datasets), 3.6),
                                 squeeze=False)
        for ax, ds in zip(axes[0], datasets, strict=True):
            for m in METHODS:
                ks = [summary.get((ds, m, s), {}).get(key, (0, 0)) for s in snrs]
                p = [k / n if n else np.nan for k, n in ks]
                ci = np.array([wilson(k, n) for k, n in ks])
                ax.plot(snrs, p, 'o-', color=colors[m], label=m)
                ax.fill_between(snrs, ci[:, 0], ci[:, 1], color=colors[m], alpha=0.12)
            ax.set_title(f'dataset: {ds}')
            ax.set_xlabel('SNR (dB)')
            ax.set_ylabel(ylabel)
            ax.set_ylim(-0.03, 1.03)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        path = OUT / fname
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def write_markdown(generated: str) -> Path:
    """Replace the generated section of docs/accuracy.md."""
    path = DOCS / 'accuracy.md'
    text = path.read_text() if path.is_file() else '# Diagnosis accuracy\n\n' + BEGIN + '\n' + END
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        text = head + generated + tail
    else:
        text = text.rstrip() + '\n\n' + generated + '\n'
    path.write_text(text)
    return path


def main(argv: list[str] | None = None) -> int:
    """Run the study; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--datasets', default='sim,synthetic')
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--snr', default='30,20,10,0,-10', help='SNR levels, dB')
    parser.add_argument('--no-progress', action='store_true')
    parser.add_argument('--integrated', action='store_true',
                        help='the synchronous-averaging study (SNR x integration time)')
    parser.add_argument('--quick', action='store_true',
                        help='with --integrated: one speed, one seed, two SNRs, 1 and 5 s')
    args = parser.parse_args(argv)
    if args.integrated:
        sys.path.insert(0, str(REPO / 'tools'))
        import accuracy_integrated

        datasets = tuple(d for d in args.datasets.split(',') if d) if (
            args.datasets != 'sim,synthetic') else ('sim', 'synthetic', 'jitter')
        snrs = (accuracy_integrated.SNRS_DB if args.snr == '30,20,10,0,-10'
                else tuple(float(s) for s in args.snr.split(',')))
        return accuracy_integrated.main(quick=args.quick, seeds=args.seeds, datasets=datasets,
                                        snrs=snrs, progress=not args.no_progress)
    datasets = [d for d in args.datasets.split(',') if d]
    unknown = set(datasets) - set(DATASETS)
    if unknown or args.seeds < 1:
        print(f'unknown datasets {sorted(unknown)} or seeds={args.seeds} < 1', file=sys.stderr)
        return 2
    snrs = [float(s) for s in args.snr.split(',')]
    t0 = time.perf_counter()
    rows: list[dict] = []
    OUT.mkdir(parents=True, exist_ok=True)
    for ds in datasets:
        ds_rows = run_dataset(ds, snrs, args.seeds, not args.no_progress)
        with (OUT / f'results_{ds}.csv').open('w', newline='') as fh:
            w = csv.DictWriter(fh, fieldnames=list(ds_rows[0]))
            w.writeheader()
            w.writerows(ds_rows)
        rows += ds_rows
    summary = summarise(rows)
    elapsed = time.perf_counter() - t0
    generated = tables(summary, datasets, snrs, args.seeds, rows, elapsed)
    plot(summary, datasets, snrs)
    path = write_markdown(generated)
    print(generated)
    print(f'wrote {path} and {OUT}/ in {elapsed:.0f} s', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
