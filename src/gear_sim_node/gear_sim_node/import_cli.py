r"""``gear-sim import``: turn a user's recording into a contract bag with its metadata.

Reads one channel of a CSV, WAV, npy or MAT file (:func:`gear_msgs_py.recording.load_recording`),
converts it to m/s^2 (g x 9.80665), and writes a rosbag2 MCAP bag of contiguous frames
(:func:`gear_msgs_py.bag.write_frames_bag`) whose metadata records where the data came from
and what the user stated about it. The input file is only read; an existing output is
refused unless ``--overwrite``.

Example::

    gear-sim import run1.csv bags/run1 --fs 25600 --column acc_y --unit g \\
        --teeth-pinion 16 --teeth-gear 24 --rpm 1500 --sensor-location "pinion bearing, y"
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
from pathlib import Path

from gear_msgs_py.cli_progress import progress_bar
from gear_msgs_py.contract import DEFAULT_CHANNEL, G_MS2
from gear_msgs_py.errors import GearError

__all__ = ['add_parser', 'main', 'run']

DEFAULT_FRAME_SIZE = 4096
UNITS = ('m/s^2', 'g', 'mm/s^2')


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f'{text!r} must be a positive finite number')
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'{text!r} must be >= 1')
    return value


def _key_value(text: str) -> tuple[str, str]:
    key, sep, value = text.partition('=')
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f'{text!r} is not KEY=VALUE')
    return key.strip(), value


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``import`` subcommand to a ``gear-sim`` argument parser and return it."""
    p = subparsers.add_parser(
        'import', help='convert a recording (CSV, WAV, npy, MAT) into a contract bag',
        description=__doc__.split('\n\n')[0] + ' The input file is never modified.',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('input', type=Path, help='recording: .csv/.txt, .wav, .npy or .mat')
    p.add_argument('output', type=Path, help='bag directory to create')
    p.add_argument('--fs', type=_positive_float, metavar='HZ',
                   help='sample rate in Hz (required except for WAV, which stores it)')
    p.add_argument('--column', help='CSV column name or index, npy/WAV channel, MAT variable')
    p.add_argument('--unit', choices=UNITS, default='m/s^2',
                   help=f'unit of the stored values; g is converted with {G_MS2} m/s^2')
    p.add_argument('--channel', default=DEFAULT_CHANNEL,
                   help=f'channel name in the bag (default {DEFAULT_CHANNEL})')
    p.add_argument('--frame-size', type=_positive_int, default=DEFAULT_FRAME_SIZE,
                   metavar='N', help=f'samples per frame (default {DEFAULT_FRAME_SIZE})')
    p.add_argument('--start-ns', type=int, metavar='NS',
                   help='acquisition time of sample 0, ns since the epoch (default: the '
                        "file's modification time, recorded as an assumption)")
    p.add_argument('--teeth-pinion', type=_positive_int, metavar='Z')
    p.add_argument('--teeth-gear', type=_positive_int, metavar='Z')
    p.add_argument('--rpm', type=_positive_float, help='nominal pinion speed, rev/min')
    p.add_argument('--sensor-location', default='', help='where the sensor was, in words')
    p.add_argument('--full-scale', type=_positive_float, metavar='M/S2',
                   help='full-scale range of the sensor in m/s^2 (default unknown)')
    p.add_argument('--meta', type=_key_value, action='append', default=[],
                   metavar='KEY=VALUE', help='extra metadata (repeatable)')
    p.add_argument('--overwrite', action='store_true', help='replace an existing output bag')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``gear-sim import``; returns the exit code (0 ok, 1 bad input or output)."""
    # numpy, the bag writer and the readers only when a file is imported, not for --help
    from gear_msgs_py import metadata as keys
    from gear_msgs_py.bag import write_frames_bag
    from gear_msgs_py.recording import load_recording

    try:
        source = args.input.resolve()
        if args.output.resolve() == source:
            msg = f'output {args.output} is the input file; choose another path'
            raise GearError(msg)
        rec = load_recording(args.input, fs_hz=args.fs, column=args.column, unit=args.unit)
        digest = hashlib.sha256(args.input.read_bytes()).hexdigest()
        assumptions = []
        if args.start_ns is None:
            start_ns = args.input.stat().st_mtime_ns
            assumptions.append('start time = modification time of the input file')
        else:
            start_ns = args.start_ns
        extra = dict(args.meta)
        reserved = sorted(set(extra) & keys.WRITER_KEYS)
        if reserved:
            msg = f'--meta keys {reserved} are set from the data itself; remove them'
            raise GearError(msg)
        meta: dict[str, object] = {
            keys.SOURCE: 'measured',
            'source_file': args.input.name,
            'source_column': rec.column,
            'source_sha256': digest,
            'source_unit': args.unit,
            'unit_conversion': (f'x {G_MS2} (g to m/s^2)' if args.unit == 'g' else
                                'x 0.001 (mm/s^2 to m/s^2)' if args.unit == 'mm/s^2' else
                                'none'),
            'fs_basis': 'given by the user' if args.fs is not None else 'WAV header',
            'sensor_location': args.sensor_location,
            keys.TEETH_PINION: args.teeth_pinion,
            keys.TEETH_GEAR: args.teeth_gear,
            keys.NOMINAL_RPM: args.rpm,
            'imported_by': 'gear-sim import',
            'assumptions': '; '.join(assumptions),
            **extra,
        }
        full_scale = args.full_scale if args.full_scale is not None else math.inf
        with progress_bar(f'writing {args.output.name}', enabled=not args.no_progress) as bar:
            path = write_frames_bag(args.output, rec.samples, fs_hz=rec.fs_hz, start_ns=start_ns,
                                    channel=args.channel, frame_size=args.frame_size,
                                    metadata=meta, overwrite=args.overwrite,
                                    progress=bar, full_scale_ms2=full_scale,
                                    summary=f'imported {args.input.name} [{rec.column}]')
    except (GearError, OSError) as exc:
        print(f'gear-sim import: error: {exc}', file=sys.stderr)
        return 1
    n = rec.samples.shape[0]
    print(f'{path}: {n} samples, {n / rec.fs_hz:.3f} s at {rec.fs_hz:g} Hz, channel '
          f'{args.channel}')
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``import`` alone: ``python -m gear_sim_node.import_cli INPUT OUTPUT ...``."""
    parser = argparse.ArgumentParser(prog='gear-sim')
    sub = parser.add_subparsers(dest='command', required=True)
    add_parser(sub)
    args = parser.parse_args(['import', *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == '__main__':
    sys.exit(main())
