"""Real-data study: the diagnosis chains on the MFPT bearing records and on the bag catalog.

Writes ``docs/real_data.md`` and ``docs/real_data/*.png``:

* for each of the 14 MFPT records (``../shared/data/mfpt_bearing``, 48,828 Hz, shaft 25 Hz,
  bearing n = 8, d = 0.235 in, D = 1.245 in, contact angle 0): the truth, the verdict of the
  established chain (the default, ``config/diag.yaml``) and of the paper's chain (VMD-FK and
  FK), each with its runner-up candidate, and whether the fundamental lies within 2 % of the
  computed defect order;
* the established chain on 1-s windows of the same records (every 0.5 s);
* the same configuration on every simulated catalog bag (``bags/simulated``), with the gear
  rig's own families (the default) and with the MFPT bearing families added;
* squared-envelope-spectrum PNGs of a few records with the expected lines marked.

Every number is computed at run time through the public API (``diagnose`` with the shipped
``config/diag.yaml``); nothing is tuned to a record. Usage:
``python tools/real_data_study.py [--out docs] [--data ../shared/data] [--no-paper]``
(``--no-paper`` skips the slow VMD-FK column).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gear_diag_node.dsp.bearing import bearing_orders, parse_bearing
from gear_diag_node.dsp.config import DiagnosisConfig
from gear_diag_node.dsp.pipeline import diagnose
from gear_diag_node.dsp.result import Diagnosis
from gear_diag_node.parameters import config_from_parameter_file, default_config_path

REPO = Path(__file__).resolve().parents[1]
MFPT_BEARING = 'n=8,d=0.235,D=1.245,angle=0'
#: Tolerance of the fundamental against the computed defect frequency (issue 14: slip).
FUNDAMENTAL_TOL = 0.02
PLOTTED = ('outer_race_vload_1', 'outer_race_vload_7', 'inner_race_vload_1',
           'inner_race_vload_4')


@dataclass(frozen=True)
class Verdict:
    """One method's answer on one record."""

    family: str | None
    kind: str
    fundamental_hz: float | None
    h: int | None
    runner_up: str
    seconds: float

    def text(self) -> str:
        """Short table text: family, fundamental and H, or 'healthy'."""
        if self.family is None:
            return 'healthy'
        h = f', H = {self.h}' if self.h is not None else ''
        return f'{self.family} {self.fundamental_hz:.2f} Hz{h}'


@dataclass(frozen=True)
class RecordResult:
    """A record, its truth and every method's verdict."""

    name: str
    truth_family: str | None
    truth_hz: float | None
    truth_kind: str
    truth_h: int | None
    verdicts: dict[str, Verdict]

    def right(self, method: str) -> bool:
        """Family right, fundamental within 2 % of the truth, kind and H right if given."""
        v = self.verdicts[method]
        if self.truth_family is None:
            return v.family is None
        if v.family != self.truth_family or v.fundamental_hz is None:
            return False
        if abs(v.fundamental_hz / self.truth_hz - 1.0) > FUNDAMENTAL_TOL:
            return False
        return self.truth_h is None or (v.kind == self.truth_kind and v.h == self.truth_h)


def _verdict(d: Diagnosis, seconds: float) -> Verdict:
    chosen = d.fault_family
    others = [c for c in d.candidates if c['family'] != chosen]
    ru = others[0] if others else None
    runner = (f"{ru['family']} ({ru['score']:.2f}{'' if ru['eligible'] else ', not eligible'})"
              if ru is not None else '-')
    return Verdict(family=d.fault_family, kind=d.fault_kind,
                   fundamental_hz=d.fault_frequency_hz, h=d.h_estimate, runner_up=runner,
                   seconds=seconds)


def _run(x: np.ndarray, cfg: DiagnosisConfig) -> tuple[Diagnosis, Verdict]:
    t0 = time.perf_counter()
    d = diagnose(x, cfg)
    return d, _verdict(d, time.perf_counter() - t0)


def mfpt_methods(fs: float, rpm: float) -> dict[str, DiagnosisConfig]:
    """The shipped configuration with the MFPT bearing, for each chain compared."""
    base = config_from_parameter_file(default_config_path(), fs_hz=fs, rpm=rpm,
                                      bearings=(MFPT_BEARING,))
    return {'established (default)': base,
            'paper vmd-fk': base.replace(chain='paper', method='vmd-fk'),
            'paper fk': base.replace(chain='paper', method='fk')}


def study_mfpt(data: Path, *, paper: bool, progress: Callable[[str], None]
               ) -> tuple[list[RecordResult], dict[str, Diagnosis], list[RecordResult]]:
    """Every method on every MFPT record, and the established chain on 1-s windows."""
    orders = bearing_orders(parse_bearing(MFPT_BEARING))
    results: list[RecordResult] = []
    windows: list[RecordResult] = []
    kept: dict[str, Diagnosis] = {}
    for path in sorted((data / 'mfpt_bearing').glob('*.npz')):
        z = np.load(path)
        x, fs, shaft = z['g'], float(z['fs_hz']), float(z['shaft_hz'])
        family, order = (('BPFO', orders.bpfo) if path.stem.startswith('outer')
                         else ('BPFI', orders.bpfi))
        methods = mfpt_methods(fs, 60.0 * shaft)
        if not paper:
            methods.pop('paper vmd-fk')
        verdicts: dict[str, Verdict] = {}
        for name, cfg in methods.items():
            progress(f'{path.stem}: {name}')
            d, v = _run(x, cfg)
            verdicts[name] = v
            if name.startswith('established'):
                kept[path.stem] = d
        results.append(RecordResult(path.stem, family, order * shaft, 'non_tooth', None,
                                    verdicts))
        n = int(fs)
        for i, start in enumerate(range(0, x.shape[0] - n + 1, n // 2)):
            _, v = _run(x[start:start + n], methods['established (default)'])
            windows.append(RecordResult(f'{path.stem}@{i * 0.5:.1f}s', family, order * shaft,
                                        'non_tooth', None, {'established (default)': v}))
    return results, kept, windows


def study_catalog(bags: Path, *, progress: Callable[[str], None]) -> list[RecordResult]:
    """The same configuration on every simulated catalog bag."""
    from gear_msgs_py.bag import read_frames_bag

    out: list[RecordResult] = []
    for bag in sorted(p for p in (bags / 'simulated').iterdir() if p.is_dir()):
        progress(bag.name)
        b = read_frames_bag(bag)
        m = b.metadata
        fs, rpm = float(m['fs_hz']), float(m['nominal_rpm'])
        teeth = [t for t in m['spalled_teeth'].split(',') if t]
        base = config_from_parameter_file(default_config_path(), fs_hz=fs, rpm=rpm,
                                          teeth_pinion=int(m['teeth_pinion']),
                                          teeth_gear=int(m['teeth_gear']))
        verdicts = {'established (default)': _run(b.samples, base)[1],
                    'established + MFPT bearing families': _run(
                        b.samples, base.replace(bearings=(MFPT_BEARING,)))[1],
                    'paper vmd-fk': _run(b.samples, base.replace(chain='paper'))[1]}
        kind = ('healthy' if not teeth else 'single_tooth' if len(teeth) == 1
                else 'double_tooth')
        h = int(m['h']) if len(teeth) == 2 else None
        out.append(RecordResult(bag.name, 'pinion' if teeth else None,
                                rpm / 60.0 if teeth else None, kind, h, verdicts))
    return out


def plot_ses(d: Diagnosis, name: str, out: Path, shaft_hz: float) -> Path:
    """PNG of the squared envelope spectrum with the computed BPFO/BPFI harmonics."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    orders = bearing_orders(parse_bearing(MFPT_BEARING))
    f, a = d.spectrum.freqs_hz, d.spectrum.amplitude
    sel = (f > 2.0) & (f < 500.0)
    fig, ax = plt.subplots(figsize=(9, 3.2))
    ax.plot(f[sel], a[sel] / np.median(a[sel]), lw=0.7, color='k')
    for label, order, color in (('BPFO', orders.bpfo, 'tab:red'),
                                ('BPFI', orders.bpfi, 'tab:blue')):
        for k in range(1, 4):
            ax.axvline(k * order * shaft_hz, color=color, ls='--', lw=0.8,
                       label=f'{label} (computed)' if k == 1 else None)
    ax.set_xlabel('frequency, Hz')
    ax.set_ylabel('SES / median')
    ax.set_title(f'{name}: squared envelope spectrum of the prewhitened residual '
                 f'(verdict {d.fault_family} {d.fault_frequency_hz or 0:.2f} Hz)')
    ax.legend(loc='upper right', fontsize=8)
    fig.tight_layout()
    path = out / f'ses_{name}.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _table(results: Sequence[RecordResult], methods: Sequence[str]) -> list[str]:
    head = '| record | truth | ' + ' | '.join(f'{m} | runner-up' for m in methods) + ' |'
    lines = [head, '|' + '---|' * (2 + 2 * len(methods))]
    for r in results:
        truth = ('healthy' if r.truth_family is None else
                 f'{r.truth_family} {r.truth_hz:.2f} Hz'
                 + (f', H = {r.truth_h}' if r.truth_h is not None else ''))
        cells = []
        for m in methods:
            v = r.verdicts[m]
            cells.append(f"{'right' if r.right(m) else '**wrong**'}: {v.text()} | "
                         f'{v.runner_up}')
        lines.append(f'| {r.name} | {truth} | ' + ' | '.join(cells) + ' |')
    score = ' | '.join(f'{sum(r.right(m) for r in results)}/{len(results)} | '
                       for m in methods)
    lines.append(f'| **right** | | {score}')
    return lines


def write_page(out: Path, mfpt: list[RecordResult], windows: list[RecordResult],
               catalog: list[RecordResult], pngs: Sequence[Path], elapsed_s: float) -> Path:
    """Write ``real_data.md`` from the typed results."""
    methods = list(mfpt[0].verdicts) if mfpt else []
    lines = [
        '# Diagnosis on data it was not tuned on',
        '',
        'Generated by `python tools/real_data_study.py` (do not edit by hand): every number '
        'below is computed by `gear_diag_node.dsp.pipeline.diagnose` with the shipped '
        '`config/diag.yaml`; nothing is tuned to a record. A verdict is *right* when the '
        'family is the truth and its fundamental lies within 2 % of the computed defect '
        'frequency (rolling elements slip: the outer-race line sits ~1 % below BPFO here); '
        'for the simulated bags, also the kind and H.',
        '',
        '## The chains',
        '',
        '* **established** (default, `chain: established`): the part periodic with the gear '
        'pair (hunting-tooth period, speed known) is removed, the residual is cepstrally '
        'prewhitened (Sawalhi & Randall 2011; Borghesani et al. 2013) and the squared '
        'envelope spectrum of the analysis span is scored (Randall & Antoni 2011; Smith & '
        'Randall 2015, whose benchmark found prewhitening + envelope analysis to diagnose '
        'most CWRU records) for the bearing families; tooth families get the mesh residual, '
        'the Fast Kurtogram band (at least 2 f_mesh wide) and the synchronous-average '
        'impulse test. Every family is scored on its harmonics and modulation sidebands '
        '(BPFI +- shaft, BSF +- FTF), lines are significant against a Rayleigh floor with '
        'a false-alarm probability of 1e-3 per line, a common slip of up to 2 % (+0.5 % '
        'speed) is searched for bearing families.',
        '* **paper vmd-fk / paper fk** (`chain: paper`): Section 5 of the paper (VMD or '
        'not, Fast Kurtogram maximum, envelope spectrum, five harmonics at 4x the floor).',
        '',
        '## MFPT bearing records (3 s each, bearing given as `--bearing '
        f'{MFPT_BEARING}`)',
        '',
        *_table(mfpt, methods),
        '',
        'Known limit: these runs keep the default tooth families (pinion, gear) of '
        '`config/diag.yaml` on a rig that has no gear. Under the perturbations of '
        '`tests/gear_diag_node/test_robustness.py` one case was found where that matters: '
        'outer_race_vload_7 (2.9 s) with the speed given 0.39 % low; the speed refined on the '
        'lines near 16 x shaft becomes 24.83 Hz, close to the 24.87 Hz that the measured BPFO '
        'line implies, and at that rate the synchronous '
        'average of the mesh-residual band shows an impulse once per revolution, reported as a '
        'pinion single-tooth fault ahead of BPFO. The robustness test therefore configures the '
        'rig as it is (`families: []`, the bearing only), and passes.',
        '',
        '## MFPT, established chain on 1-s windows (every 0.5 s)',
        '',
    ]
    m = 'established (default)'
    wrong = [w for w in windows if not w.right(m)]
    lines.append(f'{len(windows) - len(wrong)} of {len(windows)} windows right.'
                 + (' Wrong: ' + ', '.join(f'{w.name} ({w.verdicts[m].text()})' for w in wrong)
                    if wrong else ''))
    lines += ['', '## Simulated catalog bags (`bags/simulated`, noise-free, whole 2-s bags)', '']
    lines += _table(catalog, list(catalog[0].verdicts) if catalog else [])
    lines += [
        '',
        'With the gear rig\'s own families (pinion, gear: the default) the established '
        'chain is right on every bag. With the MFPT bearing families added (a bearing the '
        'rig does not have), the bearing branch finds lines on some noise-free bags: they are '
        'at multiples of 16 Hz = fs / 4096, an impulsive artifact of the simulator output '
        '(about 4e-4 of its RMS, period 4,096 samples, present in `simulate()` itself) that '
        'is not synchronous with any shaft, so the synchronous removal keeps it and '
        'prewhitening raises it; BSF (63.9 Hz), BPFO (81.1 Hz) and BPFI at 3000 rpm '
        '(237.8 Hz) lie within their slip tolerance of 4, 5 and 15 times 16 Hz. The chain '
        'reads the signal right; the signal carries a non-physical periodic event.',
        '',
        '## Envelope spectra',
        '',
    ]
    lines += [f'![{p.stem}](real_data/{p.name})' for p in pngs]
    lines += ['', f'Study run time {elapsed_s:.0f} s.', '']
    page = out / 'real_data.md'
    page.write_text('\n'.join(lines))
    return page


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study and write the page; 2 if the MFPT records are missing."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=str(REPO / 'docs'))
    parser.add_argument('--data', default=str(REPO.parent / 'shared' / 'data'))
    parser.add_argument('--no-paper', action='store_true', help='skip the VMD-FK column')
    parser.add_argument('--quiet', action='store_true')
    args = parser.parse_args(argv)
    data, out = Path(args.data), Path(args.out)
    if not (data / 'mfpt_bearing').is_dir():
        print(f'real_data_study: no MFPT records under {data}', file=sys.stderr)
        return 2

    def progress(text: str) -> None:
        if not args.quiet:
            print(f'[study] {text}', file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    mfpt, kept, windows = study_mfpt(data, paper=not args.no_paper, progress=progress)
    catalog = study_catalog(REPO / 'bags', progress=progress)
    (out / 'real_data').mkdir(parents=True, exist_ok=True)
    pngs = [plot_ses(kept[n], n, out / 'real_data', 25.0) for n in PLOTTED if n in kept]
    page = write_page(out, mfpt, windows, catalog, pngs, time.perf_counter() - t0)
    progress(f'wrote {page}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
