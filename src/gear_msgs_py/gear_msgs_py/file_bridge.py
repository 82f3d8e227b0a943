"""Example DAQ bridge: stream a CSV/WAV/npy/MAT file as contract frames at real time.

``gear-file-bridge FILE --fs 65536 [--column 0] [--unit g] [--frame-size 4096] [--speed 1]
[--loop] [--rpm 1500]``. Pacing follows the sample index against a monotonic start time, so
the stream does not drift however long it runs. A real bridge replaces the file with its DAQ
driver and keeps the :class:`~gear_msgs_py.bridge.FramePublisher` part.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from gear_msgs_py import metadata as keys
from gear_msgs_py.contract import DEFAULT_CHANNEL
from gear_msgs_py.errors import GearError
from gear_msgs_py.recording import Recording, load_recording


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of the file bridge."""
    parser = argparse.ArgumentParser(prog='gear-file-bridge', description=__doc__.split('\n')[0])
    parser.add_argument('file', help='recording: .csv, .txt, .wav, .npy or .mat')
    parser.add_argument('--fs', type=float, default=None, help='sample rate in Hz (not WAV)')
    parser.add_argument('--column', default=None, help='column / channel / MAT variable')
    parser.add_argument('--unit', default='m/s^2', help="unit in the file: m/s^2, g, mm/s^2")
    parser.add_argument('--channel', default=DEFAULT_CHANNEL, help='channel name of the frames')
    parser.add_argument('--frame-size', type=int, default=4096, help='samples per frame')
    parser.add_argument('--speed', type=float, default=1.0,
                        help='playback speed factor (1 = real time, 0 = as fast as possible)')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--rpm', type=float, default=None, help='nominal pinion speed, rev/min')
    parser.add_argument('--wait-subscribers', type=int, default=0,
                        help='wait for this many frame subscribers before streaming')
    return parser


def bridge_metadata(rec: Recording, *, nominal_rpm: float | None,
                    unit: str) -> dict[str, object]:
    """Metadata the bridge publishes besides rate, channel and unit, in the contract's keys.

    Parameters
    ----------
    rec : Recording
        The file being streamed.
    nominal_rpm : float or None
        Nominal pinion speed, rev/min (``--rpm``); ``None``: unknown.
    unit : str
        Unit of the samples in the file (``--unit``).
    """
    return {keys.SOURCE: 'measured', 'source_file': str(rec.source),
            'source_column': rec.column, 'source_unit': unit, keys.NOMINAL_RPM: nominal_rpm}


def stream(args: argparse.Namespace) -> int:
    """Publish the file; returns a process exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers

    try:
        rec = load_recording(args.file, fs_hz=args.fs, column=args.column, unit=args.unit)
    except GearError as exc:
        print(f'gear-file-bridge: {exc}', file=sys.stderr)
        return 2
    if not 1 <= args.frame_size <= 1 << 20 or args.speed < 0:
        print(f'gear-file-bridge: --frame-size={args.frame_size} must be in 1..1048576 and '
              f'--speed={args.speed} >= 0', file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node('file_bridge')
    metadata = bridge_metadata(rec, nominal_rpm=args.rpm, unit=args.unit)
    try:
        pub = FramePublisher(node, fs_hz=rec.fs_hz, channel=args.channel, metadata=metadata)
        if args.wait_subscribers:
            wait_for_subscribers(pub.publisher, args.wait_subscribers)
        t0 = time.monotonic()
        n = rec.samples.shape[0]
        while rclpy.ok():
            for start in range(0, n, args.frame_size):
                pub.publish(rec.samples[start:start + args.frame_size])
                if args.speed > 0:
                    due = t0 + pub.sample_index / rec.fs_hz / args.speed
                    time.sleep(max(0.0, due - time.monotonic()))
            if not args.loop:
                break
        node.get_logger().info(f'published {pub.sample_index} samples from {rec.source}')
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: Sequence[str] | None = None) -> None:
    """Console script ``gear-file-bridge``."""
    sys.exit(stream(build_parser().parse_args(argv)))
