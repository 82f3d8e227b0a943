"""Replay a frames bag as if it were a live sensor: ``ros2 run gear_sim_node replay_node``.

Publishes the frames of a bag written by :mod:`gear_msgs_py.bag` on
:data:`~gear_msgs_py.contract.FRAMES_TOPIC` (relative, so ``__ns`` applies), the bag's
metadata latched on :data:`~gear_msgs_py.contract.METADATA_TOPIC`, and, when the metadata has
a nominal pinion speed (:func:`gear_msgs_py.metadata.nominal_rpm`: ``nominal_rpm``, or ``rpm``
in bags of older ``gear-sim synth``), that speed on :data:`~gear_msgs_py.contract.TACHO_TOPIC`
with every frame.

Pacing and stamps
-----------------
Frame k is published once its last sample has been "acquired": at
``t0 + (end_k - start) / rate`` of the monotonic wall clock (``rate`` 1 = real time, ``fast`` =
as fast as the executor goes; with best-effort QoS a slow subscriber then loses frames and sees
a gap). Stamps always follow the sample index, never a clock (:class:`FrameStamper` rule):

* ``restamp: true`` (default): sample 0 of the replay is stamped with the ROS time at start;
* ``restamp: false``: the bag's original stamps.

With ``loop: true`` the replay runs over ``[start_offset_s, end)`` again and again, and the
sample index keeps counting across the seam: stamps stay contiguous, so the diagnosis sees no
false gap (the signal itself has a phase jump at each seam, once per loop; a window that spans
it is analysed like any other). In ``restamp: false`` mode, loop n is stamped as the original
shifted by n times the looped duration, exactly.

With ``publish_clock: true`` the node publishes ``/clock`` (the end stamp of the last frame
published), for nodes run with ``use_sim_time``.

Exits with a non-zero code at startup when the bag cannot be read or a parameter is invalid;
when the bag ends (without ``loop``) it exits 0 after ``linger_s``.
"""

from __future__ import annotations

import math
import sys
import time
from fractions import Fraction

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from gear_msgs_py.bag import RecordedSignal, read_frames_bag
from gear_msgs_py.bridge import MATCH_SETTLE_S
from gear_msgs_py.codec import Frame, encode_frame
from gear_msgs_py.contract import FRAMES_TOPIC, METADATA_TOPIC, TACHO_TOPIC
from gear_msgs_py.errors import GearError
from gear_msgs_py.metadata import metadata_to_status, nominal_rpm
from gear_msgs_py.node_runner import run_node
from gear_msgs_py.qos import frames_qos, metadata_qos, tacho_qos
from gear_sim_node.errors import ReplayError

__all__ = ['ReplayNode', 'main']

EXIT_BAD_BAG = 2
EXIT_BAD_PARAMETER = 3


def _float_param(lo: float, hi: float, text: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])


class ReplayNode(Node):
    """Publish a bag's frames, metadata, tacho and optionally /clock (see the module doc)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('replay_node', **kwargs)
        self.declare_parameter('bag_path', '', ParameterDescriptor(
            description='rosbag2 MCAP frames bag (directory) to replay; required'))
        self.declare_parameter('rate', 1.0, _float_param(
            0.01, 1000.0, 'playback speed, 1.0 = real time, 2.0 = twice as fast'))
        self.declare_parameter('fast', False, ParameterDescriptor(
            description='publish as fast as possible, ignoring rate'))
        self.declare_parameter('loop', False, ParameterDescriptor(
            description='start again at start_offset_s when the bag ends'))
        self.declare_parameter('start_offset_s', 0.0, _float_param(
            0.0, 1.0e7, 'skip the frames that start before this time into the bag, s'))
        self.declare_parameter('restamp', True, ParameterDescriptor(
            description='stamp from the ROS time at start (true) or keep the bag stamps'))
        self.declare_parameter('publish_clock', False, ParameterDescriptor(
            description='publish /clock (rosgraph_msgs/Clock) for use_sim_time nodes'))
        self.declare_parameter('wait_for_subscribers', 0, ParameterDescriptor(
            description='wait until this many subscribers match the frames topic (then 0.3 s '
                        'more, gear_msgs_py.bridge.MATCH_SETTLE_S, for their side of the match)',
            integer_range=[IntegerRange(from_value=0, to_value=100, step=1)]))
        self.declare_parameter('wait_timeout_s', 30.0, _float_param(
            0.0, 3600.0, 'give up waiting for subscribers after this long and start anyway'))
        self.declare_parameter('linger_s', 1.0, _float_param(
            0.0, 60.0, 'stay alive this long after the last frame (latched metadata)'))

        p = {name: self.get_parameter(name).value for name in (
            'bag_path', 'rate', 'fast', 'loop', 'start_offset_s', 'restamp', 'publish_clock',
            'wait_for_subscribers', 'wait_timeout_s', 'linger_s')}
        if not p['bag_path']:
            msg = 'parameter bag_path is required (a bag directory written by gear_msgs_py.bag)'
            raise ReplayError(msg)
        self.signal: RecordedSignal = read_frames_bag(p['bag_path'])
        self.rate = float(p['rate'])
        self.fast = bool(p['fast'])
        self.loop = bool(p['loop'])
        self.restamp = bool(p['restamp'])
        self.wait_for = int(p['wait_for_subscribers'])
        self.wait_timeout_s = float(p['wait_timeout_s'])
        self.linger_s = float(p['linger_s'])

        sig = self.signal
        offset_samples = math.ceil(float(p['start_offset_s']) * sig.fs_hz - 1e-9)
        starts = [0]
        for f in sig.frames[:-1]:
            starts.append(starts[-1] + f.n_samples)
        self._first = next((k for k, s in enumerate(starts) if s >= offset_samples), None)
        if self._first is None:
            msg = (f'start_offset_s={p["start_offset_s"]} is beyond the last frame start of '
                   f'{sig.path} ({starts[-1] / sig.fs_hz:.3f} s)')
            raise ReplayError(msg)
        self._starts = starts
        self._loop_samples = sig.n_samples - starts[self._first]
        self._fs = Fraction(sig.fs_hz)

        self.frames_pub = self.create_publisher(type(encode_frame(sig.frames[0])),
                                                FRAMES_TOPIC, frames_qos())
        self.meta_pub = self.create_publisher(type(metadata_to_status({})), METADATA_TOPIC,
                                              metadata_qos())
        self.rpm = nominal_rpm(sig.metadata)
        self.tacho_pub = (self.create_publisher(Float64, TACHO_TOPIC, tacho_qos())
                          if self.rpm is not None else None)
        self.clock_pub = (self.create_publisher(Clock, '/clock', 10)
                          if p['publish_clock'] else None)

        meta = dict(sig.metadata)
        meta['replay_of'] = str(sig.path)
        meta['replay_stamps'] = 'restamped from start time' if self.restamp else 'original'
        meta['replay_loop'] = 'contiguous stamps across loops' if self.loop else 'no'
        self.meta_pub.publish(metadata_to_status(
            meta, hardware_id=sig.channel, message=f'replay of {sig.path.name}', legacy=True))

        self.published = 0
        self._index = self._first  # next frame of the bag to publish
        self._global = 0  # running sample index of the replay
        self._origin_ns: int | None = None
        self._t0: float | None = None
        self._wait_started = time.monotonic()
        self._matched_at: float | None = None  # when wait_for subscribers first matched
        self.finished = False
        self._finish_time: float | None = None
        period = 0.0 if self.fast else min(0.01, sig.frames[0].n_samples / sig.fs_hz
                                           / self.rate / 4)
        self.timer = self.create_timer(period, self._tick)
        self.get_logger().info(
            f'replaying {sig.path} ({sig.n_samples} samples, {sig.duration_s:.3f} s at '
            f'{sig.fs_hz:g} Hz, {len(sig.frames)} frames) from frame {self._first}, '
            f'{"as fast as possible" if self.fast else f"x{self.rate:g}"}, '
            f'loop={self.loop}, restamp={self.restamp}')

    # --------------------------------------------------------------------------------------

    def _stamp(self, global_index: int) -> int:
        assert self._origin_ns is not None
        if self.restamp:
            return self._origin_ns + round(Fraction(global_index * 1_000_000_000) / self._fs)
        first = self._starts[self._first]
        return self.signal.start_ns + round(
            Fraction((first + global_index) * 1_000_000_000) / self._fs)

    def _tick(self) -> None:
        now = time.monotonic()
        if self.finished:
            if self._finish_time is not None and now - self._finish_time >= self.linger_s:
                self._finish_time = None
                raise SystemExit(0)
            return
        if self._t0 is None:
            matched = self.frames_pub.get_subscription_count()
            waiting = now - self._wait_started < self.wait_timeout_s
            if matched < self.wait_for:
                self._matched_at = None
                if waiting:
                    return
            elif self.wait_for > 0 and waiting:
                # The subscribers' side of the match can lag ours (MATCH_SETTLE_S).
                if self._matched_at is None:
                    self._matched_at = now
                if now - self._matched_at < MATCH_SETTLE_S:
                    return
            if matched < self.wait_for:
                self.get_logger().warning(
                    f'only {matched} of {self.wait_for} subscribers after '
                    f'{self.wait_timeout_s} s; starting anyway')
            self._t0 = now
            self._origin_ns = self.get_clock().now().nanoseconds
        budget = 1 if self.fast else 10_000
        while budget > 0 and not self.finished:
            frame = self.signal.frames[self._index]
            end_s = (self._global + frame.n_samples) / self.signal.fs_hz
            if not self.fast and now < self._t0 + end_s / self.rate:
                return
            self._publish(frame)
            budget -= 1

    def _publish(self, frame: Frame) -> None:
        stamp = self._stamp(self._global)
        out = Frame(samples=frame.samples, stamp_ns=stamp, fs_hz=frame.fs_hz,
                    channel=frame.channel, full_scale_ms2=frame.full_scale_ms2)
        self.frames_pub.publish(encode_frame(out))
        self.published += 1
        self._global += frame.n_samples
        if self.tacho_pub is not None:
            self.tacho_pub.publish(Float64(data=float(self.rpm)))
        if self.clock_pub is not None:
            end_ns = self._stamp(self._global)
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(end_ns, 1_000_000_000)
            self.clock_pub.publish(msg)
        self._index += 1
        if self._index == len(self.signal.frames):
            if self.loop:
                self._index = self._first
            else:
                self.finished = True
                self._finish_time = time.monotonic()
                self.get_logger().info(f'replay finished: {self.published} frames published')


def _exit_code(exc: BaseException) -> int:
    if isinstance(exc, GearError | OSError) and not isinstance(exc, ReplayError):
        return EXIT_BAD_BAG
    return EXIT_BAD_PARAMETER


def main(args: list[str] | None = None) -> int:
    """Console script ``replay_node``: spin until the bag ends (or forever with loop).

    The bag is read whole at start (and its file closed); SIGINT / SIGTERM end the replay
    with exit code 0 (:func:`gear_msgs_py.node_runner.run_node`).
    """
    return run_node('replay_node', ReplayNode, args, input_error_code=_exit_code)


if __name__ == '__main__':
    sys.exit(main())
