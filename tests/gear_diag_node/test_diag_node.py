"""diag_node in its own process, fed over real DDS by the DAQ-bridge helper API."""

import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from gear_signals import gear_signal

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _stream(pub, monitor, signal, *, frame=4096, speed=4.0):
    """Publish ``signal`` in frames at ``speed`` x real time, spinning the monitor between."""
    for start in range(0, signal.shape[0], frame):
        pub.publish(signal[start:start + frame])
        monitor.spin_once()
        time.sleep(frame / 65536.0 / speed)


def test_node_diagnoses_a_double_spall_restarts_on_gaps_survives_bad_frames_goes_stale(
        start_process, venv_bin, ros_monitor):
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import Float64

    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers
    from gear_msgs_py.codec import Frame, encode_frame
    from gear_msgs_py.qos import frames_qos, results_qos

    node_proc = start_process([
        venv_bin / 'diag_node', '--ros-args', '-r', '__ns:=/box7', '--params-file',
        REPO / 'src/gear_diag_node/config/diag.yaml', '-p', 'rpm:=1500.0',
        '-p', 'stale_timeout_s:=1.5'])
    monitor = ros_monitor('diag_node_test', 'box7/diag_node')
    node, statuses, spin_until = monitor.node, monitor.statuses, monitor.spin_until
    h_values = []
    node.create_subscription(Float64, '/box7/diagnosis/h_estimate',
                             lambda m: h_values.append(m.data), results_qos())
    pub = FramePublisher(node, fs_hz=65536.0, channel='a_py', start_ns=10**18,
                         topic='/box7/vibration/frames')
    raw_pub = node.create_publisher(LaserScan, '/box7/vibration/frames', frames_qos())

    def stream(signal, speed=4.0):  # 4x real time by default
        _stream(pub, monitor, signal, speed=speed)

    try:
        assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
        time.sleep(0.5)  # let the node's reader match this writer too (best effort)
        signal = gear_signal(duration_s=3.0, spalled=(0, 2), noise_std=0.2, seed=3)
        # real time: the node diagnoses several windows in a row (the level needs raise_after
        # = 2 consecutive faulty windows); faster than it diagnoses, it skips windows (never
        # frames): wait for the window that ends with the last frame (2 s into the stream)
        stream(signal, speed=1.0)
        last_window = str(10**18 + 2 * 10**9)
        assert spin_until(lambda: statuses and _values(statuses[-1]).get('window_stamp_ns')
                          == last_window, 60), node_proc.output()
        assert len(statuses) >= 3
        last = _values(statuses[-1])
        assert statuses[-1].level == DiagnosticStatus.ERROR, statuses[-1].message
        assert last['faulty_shaft'] == 'pinion'
        assert math.isclose(float(last['fault_frequency_hz']), 25.0, rel_tol=0.01)
        assert last['h_estimate'] == '1'
        assert h_values and h_values[-1] == 1.0
        # a malformed frame is counted and dropped; the node keeps going
        bad = encode_frame(Frame(samples=np.zeros(16, np.float32), stamp_ns=1, fs_hz=65536.0))
        bad.header.frame_id = 'a_py[g]'
        raw_pub.publish(bad)
        # a gap of 100 samples restarts the window: no window spans it
        n_before = len(statuses)
        pub.skip(100)
        stream(gear_signal(duration_s=1.5, spalled=(0, 2), noise_std=0.2, seed=4))
        # (windows of the first stream may still be in the node's queue: wait for the counters)
        assert spin_until(lambda: _values(statuses[-1]).get('window_restarts') == '1', 60), \
            node_proc.output()
        assert len(statuses) > n_before
        last = _values(statuses[-1])
        assert last['gaps'] == '1' and last['missing_samples'] == '100'
        assert last['window_restarts'] == '1' and last['bad_frames'] == '1'
        # no more frames: STALE
        assert spin_until(lambda: statuses[-1].level == DiagnosticStatus.STALE, 10)
        assert 'no frames' in statuses[-1].message
    finally:
        monitor.close()
    assert node_proc.interrupt() == 0, node_proc.output()


def test_no_frame_is_lost_while_slow_windows_are_processed(start_process, venv_bin,
                                                          ros_monitor):
    """Windows slower than the hop skip windows, never frames.

    Every window runs the paper chain with a full VMD (the default established chain has no
    VMD; ADMM, no tracking budget, a tolerance never met: 500 sweeps, several times the hop at
    4x real time, on any machine this suite runs on) while 8 s of contiguous frames arrive in 2 s:
    more frames than the reader queue holds (FRAMES_QUEUE_DEPTH = 64) come in during the
    processing, so a node that diagnoses on the receiving thread loses frames (gaps, window
    restarts). The node must receive all of them and drop whole windows instead.
    """
    from diagnostic_msgs.msg import DiagnosticStatus

    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers
    from gear_msgs_py.contract import FRAMES_QUEUE_DEPTH

    node_proc = start_process([
        venv_bin / 'diag_node', '--ros-args', '-r', '__ns:=/box9', '--params-file',
        REPO / 'src/gear_diag_node/config/diag.yaml', '-p', 'rpm:=1500.0',
        '-p', 'chain:=paper', '-p', 'vmd_solver:=admm', '-p', 'vmd_warm_max_iter:=0',
        '-p', 'vmd_warm_rel_tol:=0.0', '-p', 'vmd_tol:=1e-30', '-p', 'stale_timeout_s:=2.0'])
    monitor = ros_monitor('diag_node_load_test', 'box9/diag_node')
    statuses = monitor.statuses
    pub = FramePublisher(monitor.node, fs_hz=65536.0, channel='a_py', start_ns=10**18,
                         topic='/box9/vibration/frames')

    frame, n_frames = 4096, 128
    assert n_frames > 2 * FRAMES_QUEUE_DEPTH - 16  # far more than the queue holds
    try:
        assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
        time.sleep(0.5)
        signal = gear_signal(duration_s=n_frames * frame / 65536.0, spalled=(0, 2),
                             noise_std=0.2, seed=5)
        _stream(pub, monitor, signal, frame=frame, speed=4.0)  # 4x real time
        # when the frames stop, the STALE status carries the final counters
        assert monitor.spin_until(
            lambda: statuses and statuses[-1].level == DiagnosticStatus.STALE, 90), \
            node_proc.output()
    finally:
        monitor.close()
    log = node_proc.output()
    assert node_proc.interrupt() == 0, log
    assert 'gap frame' not in log and 'window restarted' not in log, log
    last = _values(statuses[-1])
    assert last['frames'] == str(n_frames), last
    assert last['gaps'] == '0' and last['missing_samples'] == '0', last
    assert last['window_restarts'] == '0', last
    assert int(last['windows']) == (n_frames * frame - 65536) // 16384 + 1
    # the load was real: windows were skipped, and the diagnosed ones were right
    assert int(last['skipped_windows']) > 0, last
    diagnosed = [_values(s) for s in statuses if s.level != DiagnosticStatus.STALE]
    assert diagnosed and all(v['h_estimate'] == '1' for v in diagnosed[1:])


def test_stale_timeout_runs_on_the_node_clock_under_use_sim_time(
        start_process, venv_bin, ros_monitor):
    from diagnostic_msgs.msg import DiagnosticStatus
    from rosgraph_msgs.msg import Clock

    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers

    node_proc = start_process([
        venv_bin / 'diag_node', '--ros-args', '-r', '__ns:=/box8', '-p', 'use_sim_time:=true',
        '-p', 'rpm:=1500.0', '-p', 'stale_timeout_s:=1.5'])
    monitor = ros_monitor('diag_clock_test', 'box8/diag_node')
    node, statuses = monitor.node, monitor.statuses
    clock_pub = node.create_publisher(Clock, '/clock', 10)
    pub = FramePublisher(node, fs_hz=65536.0, channel='a_py', start_ns=10**18,
                         topic='/box8/vibration/frames')

    def hold_clock(t_s: float, wall_s: float) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = int(t_s), int(round((t_s % 1) * 1e9))
        deadline = time.monotonic() + wall_s
        while time.monotonic() < deadline:
            clock_pub.publish(msg)
            monitor.spin_once(timeout_sec=0.05)

    def stale() -> bool:
        return any(s.level == DiagnosticStatus.STALE for s in statuses)

    try:
        assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
        hold_clock(100.0, 1.0)
        pub.publish(gear_signal(duration_s=0.1, seed=1)[:4096])
        hold_clock(100.0, 2.0)
        # 2 s of wall time but 0.6 s of ROS time since the frame: not stale yet.
        hold_clock(100.6, 2.0)
        assert not stale(), node_proc.output()
        hold_clock(102.0, 0.1)
        assert monitor.spin_until(lambda: (hold_clock(102.0, 0.2), stale())[1], 10), \
            node_proc.output()
    finally:
        monitor.close()
    assert node_proc.interrupt() == 0, node_proc.output()


def test_the_ranked_candidates_are_published_as_one_json_key_value():
    import json

    from gear_diag_node.diag_node import status_text as _format_value
    from gear_diag_node.dsp.config import DiagnosisConfig
    from gear_diag_node.dsp.pipeline import diagnose

    d = diagnose(gear_signal(spalled=(3, 5), noise_std=0.3, seed=2),
                 DiagnosisConfig(fs_hz=65536.0, rpm=1500.0, chain='established'))
    text = _format_value(d.to_dict()['candidates'])
    back = json.loads(text)
    assert [c['family'] for c in back] == ['pinion', 'gear']
    assert back[0]['harmonics_found'] == list(d.lines_found)
    assert _format_value([1.5, 2.0]) == '1.5,2.0'  # the contract's formatter (repr)
