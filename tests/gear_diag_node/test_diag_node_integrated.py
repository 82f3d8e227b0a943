"""diag_node's synchronous averages over DDS: 30 s of a simulated double spall at -10 dB."""

import math
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _stream(monitor, pub, signal):
    frame = 4096
    for start in range(0, signal.size, frame):  # real time, as a DAQ would
        pub.publish(signal[start:start + frame])
        monitor.spin_once()
        time.sleep(frame / 65536.0)


def test_node_sees_h_in_30_s_at_minus_10_db_through_the_integrated_topics(
        start_process, venv_bin, ros_monitor, tmp_path):
    # With the shipped integration_level ('baseline') and a healthy baseline of the same
    # machine (the model without spalls, other noise): the node loads it, tests against it
    # and still sees H (classify_window's tests show the level such a result raises).
    from diagnostic_msgs.msg import DiagnosticStatus
    from std_msgs.msg import Float64

    from gear_diag_node.dsp.tsa import record_baseline
    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers
    from gear_msgs_py.contract import RESULT_TOPICS
    from gear_msgs_py.qos import results_qos
    from gear_sim_node.model import SimConfig, simulate

    clean = simulate(SimConfig(rpm=1500.0, spalled_teeth=(3, 5), duration_s=30.0)).a_py
    rng = np.random.default_rng(2024)
    signal = clean + rng.standard_normal(clean.size) * np.std(clean) / 10 ** 0.5  # -10 dB
    healthy = simulate(SimConfig(rpm=1500.0, spalled_teeth=(), duration_s=10.0)).a_py
    healthy = healthy + rng.standard_normal(healthy.size) * np.std(healthy) / 10  # 20 dB
    baseline = record_baseline(healthy, 65536.0, 25.0).save(tmp_path / 'healthy.npz')

    node_proc = start_process([
        venv_bin / 'diag_node', '--ros-args', '-r', '__ns:=/box9', '--params-file',
        REPO / 'src/gear_diag_node/config/diag.yaml', '-p', 'rpm:=1500.0',
        '-p', 'stale_timeout_s:=30.0', '-p', f'integration_baseline:={baseline}'])
    monitor = ros_monitor('diag_node_integrated_test', 'box9/diag_node')
    node, statuses, spin_until = monitor.node, monitor.statuses, monitor.spin_until
    seen: dict[str, list[float]] = {}
    for key in ('integrated_h_estimate', 'integrated_revolutions',
                'integrated_fault_detected', 'integrated_fm4'):
        topic = '/box9/' + RESULT_TOPICS[key][0]
        seen[key] = []
        node.create_subscription(Float64, topic, lambda m, k=key: seen[k].append(m.data),
                                 results_qos())
    pub = FramePublisher(node, fs_hz=65536.0, channel='a_py', start_ns=10**18,
                         topic='/box9/vibration/frames')
    try:
        assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
        time.sleep(0.5)
        _stream(monitor, pub, signal)
        last_window = str(10**18 + 29 * 10**9)
        assert spin_until(lambda: statuses and _values(statuses[-1]).get('window_stamp_ns')
                          == last_window, 90), node_proc.output()
        last = _values(statuses[-1])
        # Most of the 30 s (750 revolutions) are in the averages, even if windows were skipped.
        assert int(last['integrated_revolutions']) > 500, last
        assert last['integrated_fault_detected'] == 'true', last
        assert last['integrated_kind'] == 'double' and last['integrated_h_estimate'] == '1'
        assert last['integrated_faulty_shaft'] == 'pinion'
        assert statuses[-1].level == DiagnosticStatus.ERROR, statuses[-1].message
        assert 'integrated over' in statuses[-1].message
        assert 0.0 <= float(last['integrated_baseline_shift_rev']) < 1.0, last
        assert spin_until(lambda: seen['integrated_h_estimate']
                          and seen['integrated_h_estimate'][-1] == 1.0, 10)
        assert seen['integrated_fault_detected'][-1] == 1.0
        assert seen['integrated_revolutions'][-1] > 500
        assert math.isfinite(seen['integrated_fm4'][-1])
        # The revolutions grew window by window: the average ran across windows.
        revs = seen['integrated_revolutions']
        assert revs[0] < 100 < revs[-1]
    finally:
        monitor.close()
    assert node_proc.interrupt() == 0, node_proc.output()


def test_node_tests_against_its_baseline_file_and_reports_an_unusable_one(
        start_process, venv_bin, ros_monitor, tmp_path):
    from gear_diag_node.dsp.tsa import record_baseline
    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers
    from gear_sim_node.model import SimConfig, simulate

    clean = simulate(SimConfig(rpm=1500.0, spalled_teeth=(), duration_s=16.0)).a_py
    rng = np.random.default_rng(7)
    noisy = clean + rng.standard_normal(clean.size) * np.std(clean) / 10  # 20 dB
    # The baseline: the first 10 s; the node then sees the last 6 s (another start angle).
    baseline = record_baseline(noisy[:10 * 65536], 65536.0, 25.0).save(tmp_path / 'box.npz')
    later = noisy[10 * 65536:]
    for name, path in (('good', baseline), ('missing', tmp_path / 'other.npz')):
        node_proc = start_process([
            venv_bin / 'diag_node', '--ros-args', '-r', f'__ns:=/base_{name}',
            '--params-file', REPO / 'src/gear_diag_node/config/diag.yaml',
            '-p', 'rpm:=1500.0', '-p', 'stale_timeout_s:=30.0',
            '-p', f'integration_baseline:={path}'])
        monitor = ros_monitor(f'diag_node_baseline_{name}', f'base_{name}/diag_node')
        pub = FramePublisher(monitor.node, fs_hz=65536.0, channel='a_py', start_ns=10**18,
                             topic=f'/base_{name}/vibration/frames')
        try:
            assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
            time.sleep(0.5)
            _stream(monitor, pub, later)
            last_window = str(10**18 + 5 * 10**9)
            statuses = monitor.statuses
            assert monitor.spin_until(
                lambda s=statuses, w=last_window: s and _values(s[-1]).get(
                    'window_stamp_ns') == w, 60), node_proc.output()
            last = _values(monitor.statuses[-1])
            assert int(last['windows']) >= 15, last  # the windows go on either way
            if name == 'good':
                assert last['failed_integrations'] == '0', last
                assert last['integrated_fault_detected'] == 'false', last
                assert 0.0 <= float(last['integrated_baseline_shift_rev']) < 1.0, last
            else:
                # Logged and counted; no integrated result without the baseline it was given.
                assert int(last['failed_integrations']) >= 15, last
                assert int(last['integrated_revolutions']) == 0, last
                assert 'other.npz' in node_proc.output()
        finally:
            monitor.close()
        assert node_proc.interrupt() == 0, node_proc.output()
