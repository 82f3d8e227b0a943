"""``gear-diag``: diagnose a recording from the command line.

``gear-diag analyze INPUT [--fs HZ] [--rpm RPM] [--teeth-pinion 16] [--teeth-gear 24]
[--family NAME=ORDER[@SHAFT] ...] [--bearing n=N,d=D1,D=D2,angle=DEG ...]
[--chain established|paper] [--method vmd-fk|fk|emd-fk] [--json] [--plot DIR]``

INPUT is a rosbag2 MCAP bag (directory or ``.mcap``), ``.npy``, ``.csv`` or ``.wav``. For bags,
the sample rate, speed and tooth counts come from the bag unless given. The whole recording
is diagnosed as one window (the paper's 1 s records); ``--start``/``--duration`` cut it.
A recording longer than ``window_s`` (config/diag.yaml) also gets the whole-record
synchronous averages (:func:`gear_diag_node.dsp.tsa.integrate_record`: ``integrated`` in
the JSON, integration time, revolutions, H, tooth positions, gear metrics);
``--window-only`` leaves them out. Exit codes: 0 done, 2 bad input or arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from gear_diag_node.dsp.errors import DiagnosisError, MissingSampleRateError
from gear_msgs_py.allocator import retain_freed_memory
from gear_msgs_py.compiled_kernels import add_build_kernels_parser

__all__ = ['analyze', 'build_parser', 'main']


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of ``gear-diag``."""
    parser = argparse.ArgumentParser(prog='gear-diag', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    a = sub.add_parser('analyze', help='diagnose one recording (VMD -> FK -> envelope)')
    a.add_argument('input', help='rosbag2 bag (dir or .mcap), .npy, .csv or .wav')
    a.add_argument('--fs', type=float, default=None, help='sample rate, Hz (npy/csv)')
    a.add_argument('--rpm', type=float, default=None,
                   help='pinion speed, rev/min (default: bag metadata, else estimated '
                        'from the mesh frequency)')
    a.add_argument('--teeth-pinion', type=int, default=None, help='pinion teeth (16)')
    a.add_argument('--teeth-gear', type=int, default=None, help='gear teeth (24)')
    a.add_argument('--family', action='append', default=[], metavar='NAME=ORDER[@SHAFT]',
                   help='extra envelope family at ORDER x shaft rate (shaft: pinion or gear), '
                        'e.g. BPFO=3.57; repeatable')
    a.add_argument('--bearing', action='append', default=[],
                   metavar='n=N,d=DIA,D=PITCH,angle=DEG[,shaft=pinion|gear]',
                   help='bearing geometry: adds its BPFO, BPFI, BSF and FTF families '
                        '(d and D in the same unit, contact angle in degrees); repeatable')
    a.add_argument('--chain', choices=('established', 'paper'), default=None,
                   help='established bearing/gear chain (prewhitening, squared envelope '
                        'spectrum, candidates with sidebands) or the paper\'s Section 5 '
                        '(--method); default config/diag.yaml (established)')
    a.add_argument('--method', choices=('vmd-fk', 'fk', 'emd-fk'), default=None,
                   help='decomposition before the Fast Kurtogram in the paper chain '
                        '(default vmd-fk; given alone, selects --chain paper)')
    a.add_argument('--config', default=None, help='diagnosis YAML (default config/diag.yaml)')
    a.add_argument('--column', default=None, help='column/channel of a multi-column file')
    a.add_argument('--start', type=float, default=0.0, help='skip this many seconds')
    a.add_argument('--duration', type=float, default=None, help='analyse this many seconds')
    a.add_argument('--window-only', action='store_true',
                   help='only the single-window chain (no synchronous averages over the '
                        'whole record)')
    a.add_argument('--baseline', default=None, metavar='FILE.npz',
                   help='synchronous averages of the same machine when healthy (from '
                        '--save-baseline): the integrated result tests what changed since')
    a.add_argument('--save-baseline', default=None, metavar='FILE.npz',
                   help='this recording is healthy: save its synchronous averages as a '
                        'baseline for later recordings of the same machine, speed and load')
    a.add_argument('--json', action='store_true', help='print one JSON object')
    a.add_argument('--plot', default=None, metavar='DIR', help='write PNG figures into DIR')
    add_build_kernels_parser(sub, 'gear_diag_node.dsp.kernels:KERNELS', prog='gear-diag')
    return parser


def _text_report(d: object) -> str:
    from gear_diag_node.dsp.result import Diagnosis

    assert isinstance(d, Diagnosis)
    lines = [
        f'method           {d.method}',
        f'speed            pinion {d.shaft_hz:.3f} Hz ({d.shaft_hz * 60:.1f} rpm, '
        f'{d.speed_source}), gear {d.gear_hz:.3f} Hz, mesh {d.mesh_hz:.2f} Hz',
        f'statistics       RMS {d.rms:.4g} m/s^2, kurtosis {d.kurtosis:.3f}, '
        f'S_a {d.sa:.3f}, crest factor {d.crest_factor:.2f}',
        f'FK band          {d.band_center_hz:.0f} Hz +- {d.band_width_hz / 2:.0f} Hz '
        f'(level {d.fk_level:.1f}), spectral kurtosis {d.band_kurtosis:.2f} '
        f'(z = {d.band_kurtosis_z:.1f})',
    ]
    if d.band_kurtosis != d.band_kurtosis:  # NaN: no kurtogram band, the whole span
        lines[-1] = (f'band             0-{d.band_width_hz:.0f} Hz, the analysis span of the '
                     'prewhitened residual')
    if d.selected_imfs:
        lines.append('IMFs summed      ' + ', '.join(f'IMF{i + 1}' for i in d.selected_imfs))
    if d.fault_detected:
        lines.append(f'FAULT            {d.fault_kind} on the {d.faulty_shaft} '
                     f'({d.fault_family} family, {d.fault_frequency_hz:.3f} Hz, '
                     f'lines {list(d.lines_found)})')
        if d.h_estimate is not None:
            lines.append(f'H                {d.h_estimate} healthy teeth between the spalls '
                         f'(spacing {d.impulse_interval_s * 1e3:.2f} ms, '
                         f'confidence {d.h_confidence:.2f})')
    else:
        lines.append('no fault detected')
    for i, c in enumerate(d.candidates[:3]):
        label = 'candidates       ' if i == 0 else '                 '
        lines.append(f"{label}{c['family']}: {c['fundamental_hz']:.3f} Hz, harmonics "
                     f"{c['harmonics_found']}, sidebands {c['sidebands_found']}, "
                     f"score {c['score']:.2f}{'' if c['eligible'] else ' (not eligible)'}")
    lines += [f'note             {n}' for n in d.notes]
    lines.append(f'time             {d.processing_time_s:.3f} s')
    return '\n'.join(lines)


def _integrated_report(values: dict[str, object]) -> str:
    def num(key: str, fmt: str) -> str:
        v = values.get(key)
        return format(v, fmt) if isinstance(v, int | float) else '?'

    shift = values.get('baseline_shift_rev')
    against = isinstance(shift, int | float) and math.isfinite(shift)
    lines = [f"integrated       {num('integration_s', '.1f')} s, "
             f"{values.get('revolutions')} pinion revolutions averaged"
             + (f", against the baseline (turned by {shift:.4f} rev)" if against else '')]
    if values.get('fault_detected'):
        h = values.get('h_estimate')
        found = (f"{values.get('kind')} spall on the {values.get('faulty_shaft')}"
                 + (f', H = {h}' if h is not None else '')
                 + f" (tooth positions {values.get('tooth_positions')} pitches from the "
                   f"record start; {values.get('method')} average, band "
                   f"{values.get('band_hz')} Hz, score {num('score', '.2f')})")
        if against:
            lines.append(f'INTEGRATED FAULT {found}')
        else:
            # As diag_node's default integration_level 'baseline': without a healthy
            # reference a real wheel's own pattern is flagged too (docs/accuracy.md).
            lines.append(f'integrated       impulses like a {found}; no baseline, so not a '
                         'verdict: a healthy gearbox is flagged too without one '
                         '(record it with --save-baseline)')
    else:
        lines.append(f"integrated       no spall impulse (score {num('score', '.2f')} < 1)")
    lines.append(f"gear metrics     FM0 {num('fm0', '.3f')}, FM4 {num('fm4', '.2f')}, "
                 f"NA4 {num('na4', '.2f')}, M6A {num('m6a', '.1f')}, M8A {num('m8a', '.1f')}, "
                 f"energy ratio {num('energy_ratio', '.3f')}")
    return '\n'.join(lines)


def analyze(args: argparse.Namespace, *, stdout: TextIO | None = None,
            stderr: TextIO | None = None) -> int:
    """Run ``gear-diag analyze`` with parsed arguments; return the exit code.

    Returns
    -------
    int
        0 on success, 2 when the input or an argument is unusable (message on stderr).

    """
    import numpy as np

    from gear_diag_node.dsp.config import DiagnosisConfig
    from gear_diag_node.dsp.io import load_signal
    from gear_diag_node.dsp.pipeline import diagnose
    from gear_diag_node.parameters import (
        config_from_parameter_file,
        default_config_path,
        read_parameter_file,
    )

    out = stdout if stdout is not None else sys.stdout
    err = stderr if stderr is not None else sys.stderr
    try:
        loaded = load_signal(args.input, fs_hz=args.fs, column=args.column)
        fs = args.fs if args.fs is not None else loaded.fs_hz
        overrides: dict[str, object] = {'fs_hz': fs}
        chain = args.chain
        if chain is None and args.method is not None:
            chain = 'paper'  # --method selects a decomposition of the paper's chain
        for key, value in (('rpm', args.rpm), ('teeth_pinion', args.teeth_pinion),
                           ('teeth_gear', args.teeth_gear), ('method', args.method),
                           ('chain', chain)):
            if value is not None:
                overrides[key] = value
            elif key in loaded.settings:
                overrides[key] = loaded.settings[key]
        path = Path(args.config) if args.config is not None else default_config_path()
        base = (config_from_parameter_file(path, **overrides)
                if args.config is not None or path.is_file()
                else DiagnosisConfig.from_mapping(overrides))
        if args.family:
            base = base.replace(families=(*base.families, *args.family))
        if args.bearing:
            base = base.replace(bearings=(*base.bearings, *args.bearing))
        x = loaded.samples
        i0 = int(round(args.start * base.fs_hz))
        i1 = x.shape[0] if args.duration is None else i0 + int(round(args.duration * base.fs_hz))
        if args.start < 0 or i0 >= x.shape[0] or (args.duration is not None
                                                   and args.duration <= 0):
            msg = (f'--start {args.start} s / --duration {args.duration} s select nothing '
                   f'of a {x.shape[0] / base.fs_hz:.3f} s recording')
            raise DiagnosisError(msg)
        x = np.asarray(x[i0:i1])
        result = diagnose(x, base)
        integrated = None
        window_s = float(read_parameter_file(path).get('window_s', 1.0)) if path.is_file() else 1.0
        wanted = args.baseline is not None or args.save_baseline is not None
        if wanted and (args.window_only or x.shape[0] <= window_s * base.fs_hz):
            msg = (f'--baseline / --save-baseline need the synchronous averages: a recording '
                   f'longer than one window ({window_s:g} s) and no --window-only')
            raise DiagnosisError(msg)
        if not args.window_only and x.shape[0] > window_s * base.fs_hz:
            integrated = _integrate(x, base, result.shaft_hz, baseline=args.baseline,
                                    save_baseline=args.save_baseline)
    except MissingSampleRateError as exc:
        print(f'gear-diag analyze: error: {exc}; give it with --fs HZ', file=err)
        return 2
    except (DiagnosisError, ValueError, OSError) as exc:
        print(f'gear-diag analyze: error: {exc}', file=err)
        return 2
    if args.plot:
        from gear_diag_node.dsp.plots import write_plots

        write_plots(result, args.plot, signal=x, corr_threshold=base.corr_threshold)
    if args.json:
        values = result.to_dict()
        if integrated is not None:
            values['integrated'] = integrated
        print(json.dumps(values, indent=None), file=out)
    else:
        print(_text_report(result), file=out)
        if integrated is not None:
            print(_integrated_report(integrated), file=out)
    return 0


def _integrate(x: object, config: object, estimated_shaft_hz: float, *,
               baseline: str | None = None, save_baseline: str | None = None
               ) -> dict[str, object]:
    """Whole-record synchronous averages with the chain's speed (given, or estimated).

    With ``baseline`` (a ``.npz`` path) against that healthy reference; with
    ``save_baseline`` the averages are also written there as one.
    """
    from gear_diag_node.dsp import tsa_baseline
    from gear_diag_node.dsp.config import DiagnosisConfig
    from gear_diag_node.dsp.tsa import IntegrationConfig, feed_record

    assert isinstance(config, DiagnosisConfig)
    # A given speed (tacho, metadata, --rpm) counts the angle exactly; an estimated one is
    # followed by the mesh phase, which also tracks a drift.
    given = config.rpm is not None
    settings = IntegrationConfig(teeth_pinion=config.teeth_pinion,
                                 teeth_gear=config.teeth_gear,
                                 angle_source='speed' if given else 'mesh_phase')
    shaft_hz = config.rpm / 60.0 if config.rpm is not None else estimated_shaft_hz
    reference = tsa_baseline.load(baseline) if baseline is not None else None
    integrator = feed_record(x, config.fs_hz, shaft_hz, config=settings, baseline=reference)
    result = integrator.result()
    values = result.to_dict()
    values['angle_source'] = settings.angle_source
    values['baseline'] = baseline
    if save_baseline is not None:
        values['baseline_saved'] = str(integrator.baseline().save(save_baseline))
    return values


def main(argv: Sequence[str] | None = None) -> None:
    """Console entry point: parse ``argv`` and exit with :func:`analyze`'s code."""
    args = build_parser().parse_args(argv)
    retain_freed_memory()
    if args.command == 'build-kernels':
        sys.exit(args.func(args))
    sys.exit(analyze(args))


if __name__ == '__main__':
    main()
