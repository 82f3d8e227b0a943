"""``gear-model-gap``: which physical effect does the model lack to explain a measurement.

``gear-model-gap [INPUT | --measured INPUT] [--model CONFIG.yaml] [--fs HZ --rpm RPM
--teeth-pinion Z --teeth-gear Z] [--out DIR] [--json]``. INPUT is a rosbag2 bag or a
``.npy/.csv/.wav/.mat`` file (these need ``--fs``, ``--rpm`` and the tooth counts unless
the file says them). :func:`command` is the plain function (tested directly); :func:`main`
only parses and exits.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from gear_diag_node.dsp.errors import MissingSampleRateError
from gear_msgs_py.allocator import retain_freed_memory
from gear_msgs_py.errors import GearError

__all__ = ['build_parser', 'command', 'main']


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser."""
    p = argparse.ArgumentParser(prog='gear-model-gap', description=__doc__.split('\n\n')[0])
    p.add_argument('input', nargs='?', help='measured record (bag or file)')
    p.add_argument('--measured', help='measured record (same as the positional INPUT)')
    p.add_argument('--model', help='SimConfig YAML of the rig (default: Table 1 of the paper)')
    p.add_argument('--fs', type=float, help='sample rate, Hz (files without one)')
    p.add_argument('--rpm', type=float, help='pinion speed, rev/min')
    p.add_argument('--teeth-pinion', type=int, help='pinion teeth')
    p.add_argument('--teeth-gear', type=int, help='gear teeth')
    p.add_argument('--torque', type=float, help='input torque, N m')
    p.add_argument('--spalled-teeth', help="pinion teeth with a known spall, e.g. '0,2'")
    p.add_argument('--column', help='column / channel of a multi-column file')
    p.add_argument('--effects', help='comma list of effect ids to consider (default: all)')
    p.add_argument('--model-duration', type=float, default=None,
                   help='simulated seconds (default: the record length, at most 4)')
    p.add_argument('--out', help='write report.md, report.json and PNGs into this directory')
    p.add_argument('--json', action='store_true', help='print the report object as JSON')
    p.add_argument('--quiet', action='store_true', help='no progress messages')
    return p


def _settings(args: argparse.Namespace):
    from gear_diag_node.dsp.io import load_signal

    path = args.measured or args.input
    if not path:
        msg = 'no measured record: give INPUT or --measured INPUT'
        raise ValueError(msg)
    column = args.column
    if column is not None and column.isdigit():
        column = int(column)
    sig = load_signal(path, fs_hz=args.fs, column=column)
    settings = dict(sig.settings)
    rpm = args.rpm if args.rpm is not None else settings.get('rpm')
    zp = args.teeth_pinion if args.teeth_pinion is not None else settings.get('teeth_pinion')
    zg = args.teeth_gear if args.teeth_gear is not None else settings.get('teeth_gear')
    if rpm is None:
        msg = f'{path}: the pinion speed is unknown; give it with --rpm RPM'
        raise ValueError(msg)
    if sig.kind != 'bag' and args.model is None and (zp is None or zg is None):
        msg = (f'{path}: tooth counts unknown; give --teeth-pinion and --teeth-gear (or a '
               '--model YAML)')
        raise ValueError(msg)
    spalled = args.spalled_teeth
    if spalled is None:
        spalled = sig.metadata.get('spalled_teeth')
    return sig, float(rpm), zp, zg, spalled


def command(args: argparse.Namespace) -> int:
    """Run the workflow; 0 on success, 2 on bad input (message on stderr)."""
    from gear_model_gap.report import write_report
    from gear_model_gap.rig import rig_model
    from gear_model_gap.workflow import run_model_gap
    from gear_sim_node.model import ModelConfigError, parse_teeth

    try:
        sig, rpm, zp, zg, spalled = _settings(args)
        rig = rig_model(fs_hz=float(sig.fs_hz), rpm=rpm, teeth_pinion=zp, teeth_gear=zg,
                        torque_nm=args.torque, model_yaml=args.model, metadata=sig.metadata)
        if spalled is not None and str(spalled).strip():
            teeth = parse_teeth(str(spalled), teeth=rig.config.pair.pinion.teeth)
            rig = type(rig)(config=rig.config.replace(spalled_teeth=teeth),
                            sources=(*rig.sources, f'spalled teeth {list(teeth)}: input'))
        effects = None
        if args.effects:
            effects = [e.strip() for e in args.effects.split(',') if e.strip()]
        say = None if (args.quiet or args.json) else (
            lambda msg: print(f'gear-model-gap: {msg}', file=sys.stderr))
        result = run_model_gap(sig.samples, float(sig.fs_hz), rig,
                               model_duration_s=args.model_duration, effects=effects,
                               progress=say)
    except MissingSampleRateError as exc:
        print(f'gear-model-gap: {exc}; give it with --fs HZ', file=sys.stderr)
        return 2
    except (GearError, ModelConfigError, ValueError, OSError) as exc:
        print(f'gear-model-gap: {exc}', file=sys.stderr)
        return 2
    if args.out:
        path = write_report(result, args.out, title=Path(str(sig.source)).name)
        if not args.json:
            print(f'report: {path}')
    if args.json:
        print(json.dumps(result.to_dict(), indent=1))
        return 0
    print(f'gap {result.gap_text()}')
    for i, s in enumerate(result.steps, 1):
        vals = ', '.join(f'{k}={v:.4g}+-{s.uncertainty.get(k, float("nan")):.2g}'
                         for k, v in s.params.items())
        name = s.effect + (f' ({s.variant})' if s.variant else '')
        print(f'  {i}. {name}: {vals}; gap {s.gap_before:.2f} -> {s.gap_after:.2f}, '
              f'BIC -{s.score:.1f}')
    for u in result.unexplained[:8]:
        print(f'  unexplained: {u["where"]} (z {float(u["z"]):+.1f})')
    print(result.verdict)
    return 0


def main(argv: Sequence[str] | None = None) -> None:
    """Console entry point."""
    args = build_parser().parse_args(argv)
    retain_freed_memory()
    raise SystemExit(command(args))
