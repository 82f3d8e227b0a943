"""replay_node as a separate process: frames arrive contiguous and complete, errors exit."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from gear_msgs_py.bag import read_frames_bag, write_frames_bag
from gear_msgs_py.codec import Continuity, ContinuityChecker, decode_frame

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'src' / 'gear_sim_node' / 'config' / 'replay.yaml'
FS = 65536.0
START = 1_704_067_200_000_000_000


@pytest.fixture
def small_bag(tmp_path: Path) -> Path:
    x = np.random.default_rng(1).normal(0, 1, 16 * 4096).astype(np.float32)
    return write_frames_bag(tmp_path / 'small', x, fs_hz=FS, start_ns=START, channel='a_py',
                            frame_size=4096, metadata={'nominal_rpm': 1500.0,
                                                       'teeth_pinion': 16})


class Listener:
    """In-process subscriber in the test's ROS domain."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import Float64

        from gear_msgs_py.contract import FRAMES_TOPIC, METADATA_TOPIC, TACHO_TOPIC
        from gear_msgs_py.qos import frames_qos, metadata_qos, tacho_qos

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('replay_listener', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.frames, self.meta, self.tacho, self.clock = [], [], [], []
        self.node.create_subscription(LaserScan, FRAMES_TOPIC,
                                      lambda m: self.frames.append(decode_frame(m)),
                                      frames_qos())
        self.node.create_subscription(DiagnosticStatus, METADATA_TOPIC, self.meta.append,
                                      metadata_qos())
        self.node.create_subscription(Float64, TACHO_TOPIC, lambda m: self.tacho.append(m.data),
                                      tacho_qos())
        self.node.create_subscription(
            Clock, '/clock', lambda m: self.clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
            10)

    def spin_until(self, done, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def listener(ros_env):
    lis = Listener()
    yield lis
    lis.close()


def _contiguous(frames) -> list[Continuity]:
    checker = ContinuityChecker()
    return [checker.check(f) for f in frames]


def test_replay_publishes_every_frame_contiguous_restamped_with_metadata_and_tacho(
        small_bag, listener, start_process, venv_bin):
    bag = read_frames_bag(small_bag)
    before = time.time_ns()
    proc = start_process([venv_bin / 'replay_node', '--ros-args', '-p',
                          f'bag_path:={small_bag}', '-p', 'rate:=4.0', '-p',
                          'wait_for_subscribers:=1', '-p', 'linger_s:=3.0', '-p',
                          'publish_clock:=true'])
    assert listener.spin_until(lambda: len(listener.frames) >= 16 and listener.meta, 30.0), \
        proc.output()
    listener.spin_until(lambda: False, 0.3)  # nothing more may arrive
    assert len(listener.frames) == 16
    assert _contiguous(listener.frames) == [Continuity.FIRST] + [Continuity.CONTIGUOUS] * 15
    assert np.array_equal(np.concatenate([f.samples for f in listener.frames]), bag.samples)
    assert before - 5e9 < listener.frames[0].stamp_ns < time.time_ns()  # re-stamped to now
    values = {kv.key: kv.value for kv in listener.meta[-1].values}
    assert values['nominal_rpm'] == '1500.0' and values['replay_of'] == str(small_bag)
    assert listener.tacho and set(listener.tacho) == {1500.0}
    # /clock ends where the last frame ends (its end stamp, not its start)
    assert listener.clock[-1] == listener.frames[-1].stamp_ns + round(4096 * 1e9 / FS)
    assert proc.wait_for_output('replay finished: 16 frames published', 10.0)
    assert proc.proc.wait(timeout=15) == 0


def test_a_bag_made_by_gear_sim_synth_replays_with_its_tachometer(
        tmp_path, listener, start_process, venv_bin):
    from gear_sim_node.cli import build_parser

    out = tmp_path / 'synth'
    args = build_parser().parse_args(['synth', '--out', str(out), '--rpm', '3000',
                                      '--duration', '0.25', '--quiet'])
    assert args.func(args) == 0
    # Real time, not as fast as possible: wait_for_subscribers counts the frames topic, and
    # the tachometer topic's match can come a few ms later (once, under load, the four
    # frames of a fast replay were out before it: no tacho reading arrived).
    proc = start_process([venv_bin / 'replay_node', '--ros-args', '-p', f'bag_path:={out}',
                          '-p', 'wait_for_subscribers:=1', '-p', 'linger_s:=3.0'])
    n_frames = len(read_frames_bag(out).frames)
    assert listener.spin_until(lambda: len(listener.frames) >= n_frames and listener.tacho,
                               30.0), proc.output()
    assert set(listener.tacho) == {3000.0}
    assert proc.proc.wait(timeout=15) == 0


def test_loop_with_original_stamps_and_offset_stays_contiguous_across_the_seam(
        small_bag, listener, start_process, venv_bin):
    bag = read_frames_bag(small_bag)
    proc = start_process([venv_bin / 'replay_node', '--ros-args', '--params-file', CONFIG,
                          '-p', f'bag_path:={small_bag}', '-p', 'rate:=8.0', '-p', 'loop:=true',
                          '-p', 'restamp:=false', '-p', 'start_offset_s:=0.5', '-p',
                          'publish_clock:=true', '-p', 'wait_for_subscribers:=1'])
    # 8 frames per loop from 0.5 s on; take 20 frames = 2.5 loops.
    assert listener.spin_until(lambda: len(listener.frames) >= 20 and len(listener.clock) >= 20,
                              30.0), proc.output()
    frames = listener.frames[:20]
    assert _contiguous(frames) == [Continuity.FIRST] + [Continuity.CONTIGUOUS] * 19
    assert frames[0].stamp_ns == bag.frames[8].stamp_ns  # original stamp at the offset
    looped = np.tile(bag.samples[8 * 4096:], 3)[: 20 * 4096]
    assert np.array_equal(np.concatenate([f.samples for f in frames]), looped)
    assert listener.clock == sorted(listener.clock)
    # /clock is the end stamp of the last frame published, one frame period per tick. The
    # node waits for the frames topic's subscribers only, so under load the listener's
    # /clock reader matches some ticks later (CI, 2026-12-24: the first tick seen was frame
    # 1's end, then frame 4's). When it matched is discovery timing, not the node's
    # behaviour: the frames are contiguous, so their ends are frame 0's end plus whole
    # periods; every tick seen is one of them, and the ticks follow one period apart.
    period = round(4096 * 1e9 / FS)
    first_end = frames[0].stamp_ns + period
    lag = listener.clock[0] - first_end
    assert lag >= 0 and lag % period == 0, (listener.clock[:3], first_end)
    assert set(np.diff(listener.clock[:16]).tolist()) == {period}


def test_bad_bag_path_and_bad_parameter_exit_non_zero_with_a_clear_message(
        tmp_path, ros_env, venv_bin, small_bag):
    exe = str(venv_bin / 'replay_node')
    missing = subprocess.run([exe, '--ros-args', '-p', f'bag_path:={tmp_path / "nope"}'],
                             env=ros_env, capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2
    assert f'bag {tmp_path / "nope"} does not exist' in missing.stderr
    bad = subprocess.run([exe, '--ros-args', '-p', f'bag_path:={small_bag}', '-p', 'rate:=0.0'],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 3 and 'Parameter rate out of range' in bad.stderr
    empty = subprocess.run([exe], env=ros_env, capture_output=True, text=True, timeout=60)
    assert empty.returncode == 3 and 'parameter bag_path is required' in empty.stderr
