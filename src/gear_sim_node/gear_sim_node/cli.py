"""The ``gear-sim`` command: ``synth``, ``tvms``, ``import`` and ``recover``.

``synth`` simulates to a bag or arrays, ``tvms`` plots k_m, ``import`` (provided by
:mod:`gear_sim_node.import_cli` when installed) converts a recording into a bag.

Each subcommand is a plain function ``command(args) -> int`` tested directly; :func:`main` only
parses and exits.
"""

from __future__ import annotations

import argparse
import importlib
import json
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from gear_msgs_py.allocator import retain_freed_memory
from gear_msgs_py.cli_progress import progress_bar
from gear_msgs_py.compiled_kernels import add_build_kernels_parser

if TYPE_CHECKING:
    from gear_sim_node.model import SimConfig

__all__ = ['build_parser', 'main', 'synth_command', 'tvms_command']

# The model (scipy.linalg, numba kernels), numpy and the metadata keys are imported by the
# commands that use them, so that `gear-sim --help` and argument errors answer at once
# (bench/bench_startup.py; tests/test_startup_imports.py).


def _teeth(text: str) -> tuple[int, ...]:
    from gear_sim_node.model import ModelConfigError, parse_teeth

    try:
        return parse_teeth(text)
    except ModelConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _config(args: argparse.Namespace) -> SimConfig:
    from gear_sim_node.model import SimConfig, load_config

    overrides = {'rpm': args.rpm, 'spalled_teeth': args.spalled_teeth}
    for key in ('duration_s', 'input_torque_nm', 'load_torque_nm', 'noise_std_ms2', 'seed'):
        value = getattr(args, key, None)
        if value is not None:
            overrides[key] = value
    if 'input_torque_nm' in overrides and getattr(args, 'load_torque_nm', None) is None:
        # Steady operation: the load on the gear balances the input torque (T_L = T_M z_g/z_p).
        base = load_config(args.config) if getattr(args, 'config', None) else SimConfig()
        overrides['load_torque_nm'] = overrides['input_torque_nm'] * base.pair.gear_ratio
    if getattr(args, 'config', None):
        return load_config(args.config, **overrides)
    return SimConfig(**overrides)


def synth_command(args: argparse.Namespace) -> int:
    """Simulate and write a rosbag2 MCAP bag, ``a_py.npy`` + ``meta.json``, or ``a_py.csv``."""
    import numpy as np

    from gear_msgs_py.metadata import FS_HZ
    from gear_sim_node.model import ModelConfigError, simulate
    from gear_sim_node.model.ground_truth import metadata_for

    try:
        config = _config(args)
    except ModelConfigError as exc:
        print(f'gear-sim synth: {exc}', file=sys.stderr)
        return 2
    out = Path(args.out)
    with progress_bar('simulate', enabled=not args.quiet) as progress:
        result = simulate(config, progress=progress)
    meta = metadata_for(config)
    if args.format == 'bag':
        from gear_msgs_py.bag import write_frames_bag

        with progress_bar(f'writing {out.name}', enabled=not args.quiet) as progress:
            path = write_frames_bag(out, result.a_py.astype(np.float32), fs_hz=config.fs_hz,
                                    start_ns=int(args.start_ns), channel='a_py',
                                    frame_size=int(args.frame_size), metadata=meta,
                                    overwrite=args.overwrite, progress=progress)
    else:
        out.mkdir(parents=True, exist_ok=True)
        path = out / ('a_py.npy' if args.format == 'npy' else 'a_py.csv')
        if path.exists() and not args.overwrite:
            print(f'gear-sim synth: {path} exists (use --overwrite)', file=sys.stderr)
            return 1
        # Written beside the target and renamed into place: an interrupted run leaves no
        # half-written file under the final name.
        partial = path.with_name(f'.{path.name}.partial')
        try:
            with partial.open('wb') as fh:
                if args.format == 'npy':
                    np.save(fh, result.a_py)
                else:
                    np.savetxt(fh, np.column_stack([result.time_s, result.a_py]),
                               delimiter=',', header='time_s,a_py_m_s2', comments='',
                               fmt='%.9g')
            partial.replace(path)
        except BaseException:
            partial.unlink(missing_ok=True)
            raise
        meta[FS_HZ] = float(config.fs_hz)  # a bag states it itself, an array file does not
        (out / 'meta.json').write_text(json.dumps(meta, indent=2) + '\n', encoding='utf-8')
    if not args.quiet:
        print(f'wrote {path}', file=sys.stderr)
    return 0


def tvms_command(args: argparse.Namespace) -> int:
    """Print the mesh-stiffness summary and optionally plot k_m over one revolution."""
    from gear_sim_node.model import ModelConfigError, SimConfig, build_mesh_stiffness, load_config

    try:
        config = load_config(args.config) if args.config else SimConfig()
        stiff = build_mesh_stiffness(config.pair, args.spalled_teeth, config.spall)
    except ModelConfigError as exc:
        print(f'gear-sim tvms: {exc}', file=sys.stderr)
        return 2
    summary = stiff.summary()
    print(json.dumps({
        'spalled_teeth': list(args.spalled_teeth),
        'contact_ratio': round(summary.contact_ratio, 5),
        'mean_n_per_m': summary.mean_n_per_m, 'min_n_per_m': summary.min_n_per_m,
        'max_n_per_m': summary.max_n_per_m,
        'single_zone_mean_n_per_m': summary.single_zone_mean_n_per_m,
        'double_zone_mean_n_per_m': summary.double_zone_mean_n_per_m}, indent=2))
    if args.plot:
        import matplotlib
        import numpy as np

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        theta, k = stiff.revolution(16384)
        healthy = build_mesh_stiffness(config.pair, (), config.spall)
        _, k0 = healthy.revolution(16384)
        fig, ax = plt.subplots(figsize=(9, 3.5))
        if args.spalled_teeth:
            ax.plot(np.degrees(theta), k0 / 1e8, color='0.7', lw=1.0, label='healthy')
        label = f'spalled teeth {list(args.spalled_teeth)}' if args.spalled_teeth else 'healthy'
        ax.plot(np.degrees(theta), k / 1e8, lw=1.0, label=label)
        ax.set_xlabel('pinion angle (deg)')
        ax.set_ylabel('mesh stiffness k_m (1e8 N/m)')
        ax.set_xlim(0, 360)
        ax.set_xticks(np.arange(0, 361, 360 / 16 * 2))
        ax.grid(alpha=0.3)
        ax.legend(loc='lower right')
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        plt.close(fig)
        print(f'wrote {args.plot}', file=sys.stderr)
    return 0


def recover_command(args: argparse.Namespace) -> int:
    """``gear-sim recover PARTIAL OUT``: salvage a killed writer's partial bag."""
    from gear_msgs_py.bag.recover import recover_partial_bag
    from gear_msgs_py.errors import GearError

    try:
        out = recover_partial_bag(args.partial, args.out, overwrite=args.overwrite)
    except GearError as exc:
        print(f'gear-sim recover: error: {exc}', file=sys.stderr)
        return 1
    print(f'recovered {out}')
    return 0


def _import_cli():
    try:
        return importlib.import_module('gear_sim_node.import_cli')
    except ImportError:
        return None


def build_parser(*, with_import: bool = True) -> argparse.ArgumentParser:
    """The argument parser of ``gear-sim``."""
    parser = argparse.ArgumentParser(prog='gear-sim', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)

    synth = sub.add_parser('synth', help='simulate a_py and write a bag or arrays')
    synth.add_argument('--out', required=True, help='output bag directory or folder')
    synth.add_argument('--rpm', type=float, default=1500.0, help='pinion speed, rev/min')
    synth.add_argument('--spalled-teeth', type=_teeth, default=(),
                       help='comma-separated pinion tooth indices, e.g. 0,2')
    synth.add_argument('--duration', dest='duration_s', type=float, default=2.0,
                       help='seconds of signal')
    synth.add_argument('--torque', dest='input_torque_nm', type=float, default=None,
                       help='input torque T_M, N m (the load follows the gear ratio)')
    synth.add_argument('--noise', dest='noise_std_ms2', type=float, default=None,
                       help='sensor noise standard deviation, m/s^2')
    synth.add_argument('--seed', type=int, default=None, help='noise seed')
    synth.add_argument('--format', choices=('bag', 'npy', 'csv'), default='bag')
    synth.add_argument('--config', default=None, help='YAML model configuration')
    synth.add_argument('--frame-size', type=int, default=4096, help='samples per bag frame')
    synth.add_argument('--start-ns', type=int, default=1_700_000_000_000_000_000,
                       help='stamp of the first sample, ns')
    synth.add_argument('--overwrite', action='store_true')
    synth.add_argument('--quiet', action='store_true', help='no progress bar')
    synth.set_defaults(func=synth_command)

    tvms = sub.add_parser('tvms', help='mesh stiffness over one pinion revolution')
    tvms.add_argument('--spalled-teeth', type=_teeth, default=())
    tvms.add_argument('--plot', default=None, help='PNG to write')
    tvms.add_argument('--config', default=None, help='YAML model configuration')
    tvms.set_defaults(func=tvms_command)

    recover = sub.add_parser(
        'recover', help="salvage the frames of a bag whose writer was killed (kill -9)")
    recover.add_argument('partial', type=Path,
                         help='the .<name>.partial-<pid> directory the writer left')
    recover.add_argument('out', type=Path, help='bag directory to write')
    recover.add_argument('--overwrite', action='store_true', help='replace OUT if it exists')
    recover.set_defaults(func=recover_command)

    add_build_kernels_parser(sub, 'gear_sim_node.model.kernels:KERNELS', prog='gear-sim')

    module = _import_cli() if with_import else None
    if module is not None:
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    """Console script ``gear-sim``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, 'func', None)
    if func is None and args.command == 'import':
        module = _import_cli()
        func = module.run if module is not None else None
    if func is None:
        parser.error(f'unknown command {args.command!r}')
    retain_freed_memory()
    # SIGTERM like SIGINT: the bag writer removes its unfinished bag, nothing half-written stays.
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        code = func(args)
    except KeyboardInterrupt:
        print(f'gear-sim {args.command}: interrupted; no bag or file was left half-written',
              file=sys.stderr)
        code = 130
    sys.exit(code)


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt
