"""One diag_node process diagnosing several streams (``streams``), fed over real DDS."""

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from gear_signals import gear_signal

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
FRAME = 4096
FS = 65536.0


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _of(statuses, stream):
    """The statuses of one stream, by the name the node gives it."""
    return [s for s in statuses if s.name == f'{stream}/diag_node: gear diagnosis']


def _last(statuses, stream):
    mine = _of(statuses, stream)
    return _values(mine[-1]) if mine else {}


def _stream_together(monitor, feeds, *, speed=1.0):
    """Publish several signals frame by frame, interleaved, at ``speed`` x real time.

    ``feeds``: ``(FramePublisher, signal)`` pairs, or ``(FramePublisher, signal, offset_s)``
    to start that signal ``offset_s`` of signal time after the others.
    """
    feeds = [(f[0], f[1], round(f[2] * FS) if len(f) > 2 else 0) for f in feeds]
    n = max(offset + signal.shape[0] for _, signal, offset in feeds)
    for start in range(0, n, FRAME):
        for pub, signal, offset in feeds:
            if 0 <= start - offset < signal.shape[0]:
                pub.publish(signal[start - offset:start - offset + FRAME])
        monitor.spin_once()
        time.sleep(FRAME / FS / speed)


def _all_statuses(monitor):
    """Every /diagnostics status, in arrival order, none lost between two spins.

    The monitor's own subscription keeps one sample (``results_qos``, depth 1, the history
    of the topic's one instance across all writers): two streams publishing between two
    spins would overwrite each other's status there. This one keeps 1000.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    statuses = []
    qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    monitor.node.create_subscription(DiagnosticArray, '/diagnostics',
                                     lambda m: statuses.extend(m.status), qos)
    return statuses


def _start_node(start_process, venv_bin, *extra):
    return start_process([
        venv_bin / 'diag_node', '--ros-args', '-r', '__ns:=/fleet', '--params-file',
        REPO / 'src/gear_diag_node/config/diag.yaml', '-p', 'rpm:=1500.0',
        '-p', "streams:=['/a', '/b']", *extra])


def test_one_node_diagnoses_two_streams_each_on_its_own_topics_status_and_counters(
        start_process, venv_bin, ros_monitor):
    """A healthy stream and a double spall (H = 1): each verdict on its own topics and
    status; a gap and a bad frame in one stream do not touch the other's counters, and one
    stream that stops goes STALE while the other keeps its level."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import Float64

    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers
    from gear_msgs_py.codec import Frame, encode_frame
    from gear_msgs_py.qos import frames_qos, results_qos

    node_proc = _start_node(start_process, venv_bin, '-p', 'stale_timeout_s:=1.5')
    monitor = ros_monitor('diag_streams_test', '(collected below)')
    node, statuses, spin_until = monitor.node, _all_statuses(monitor), monitor.spin_until
    seen: dict[str, list[float]] = {}
    for topic in ('/a/diagnosis/fault_detected', '/a/diagnosis/h_estimate',
                  '/b/diagnosis/fault_detected', '/b/diagnosis/h_estimate'):
        seen[topic] = []
        node.create_subscription(Float64, topic, lambda m, t=topic: seen[t].append(m.data),
                                 results_qos())
    start = {'a': 10**18, 'b': 2 * 10**18}
    pubs = {name: FramePublisher(node, fs_hz=FS, channel='a_py', start_ns=start[name],
                                 topic=f'/{name}/vibration/frames') for name in start}
    raw_pub = node.create_publisher(LaserScan, '/a/vibration/frames', frames_qos())
    healthy = gear_signal(duration_s=3.0, noise_std=0.2, seed=3)
    spalled = gear_signal(duration_s=3.0, spalled=(0, 2), noise_std=0.2, seed=3)

    def reached(stream, stamp_ns):
        return _last(statuses, stream).get('window_stamp_ns') == str(stamp_ns)

    try:
        for pub in pubs.values():
            assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
        time.sleep(0.5)  # let the node's readers match these writers too (best effort)
        _stream_together(monitor, [(pubs['a'], healthy), (pubs['b'], spalled)])
        assert spin_until(lambda: reached('a', start['a'] + 2 * 10**9)
                          and reached('b', start['b'] + 2 * 10**9), 60), node_proc.output()
        a, b = _of(statuses, 'a')[-1], _of(statuses, 'b')[-1]
        assert a.hardware_id == 'a' and b.hardware_id == 'b'
        assert a.level == DiagnosticStatus.OK, a.message
        assert _values(a)['fault_detected'] == 'false', a.message
        assert b.level == DiagnosticStatus.ERROR, b.message
        vb = _values(b)
        assert vb['faulty_shaft'] == 'pinion' and vb['h_estimate'] == '1', b.message
        assert math.isclose(float(vb['fault_frequency_hz']), 25.0, rel_tol=0.01)
        assert spin_until(lambda: seen['/b/diagnosis/h_estimate']
                          and seen['/a/diagnosis/fault_detected'], 10)
        assert seen['/b/diagnosis/h_estimate'][-1] == 1.0
        assert seen['/b/diagnosis/fault_detected'][-1] == 1.0
        assert all(v == 0.0 for v in seen['/a/diagnosis/fault_detected'])
        assert all(math.isnan(v) for v in seen['/a/diagnosis/h_estimate'])

        # a malformed frame into stream a, a gap of 100 samples into stream b
        bad = encode_frame(Frame(samples=np.zeros(16, np.float32), stamp_ns=1, fs_hz=FS))
        bad.header.frame_id = 'a_py[g]'
        raw_pub.publish(bad)
        pubs['b'].skip(100)
        more_a = gear_signal(duration_s=1.5, noise_std=0.2, seed=4)
        more_b = gear_signal(duration_s=1.5, spalled=(0, 2), noise_std=0.2, seed=4)
        _stream_together(monitor, [(pubs['a'], more_a), (pubs['b'], more_b)])
        assert spin_until(lambda: reached('a', start['a'] + 35 * 10**8)
                          and _last(statuses, 'b').get('window_restarts') == '1', 60), \
            node_proc.output()
        va, vb = _last(statuses, 'a'), _last(statuses, 'b')
        assert va['bad_frames'] == '1' and vb['bad_frames'] == '0', (va, vb)
        assert vb['gaps'] == '1' and vb['missing_samples'] == '100', vb
        # stream a ran on: 4.5 s contiguous, 15 windows, not restarted by b's gap
        assert va['gaps'] == '0' and va['window_restarts'] == '0', va
        assert va['windows'] == '15' and va['frames'] == '72', va

        # stream a stops, b goes on: a goes STALE, b keeps its own level
        _stream_together(monitor, [(pubs['b'], gear_signal(duration_s=2.5, spalled=(0, 2),
                                                           noise_std=0.2, seed=5))])
        assert spin_until(lambda: _of(statuses, 'a')[-1].level == DiagnosticStatus.STALE,
                          10), node_proc.output()
        first_stale = next(i for i, s in enumerate(statuses) if s.name.startswith('a/')
                           and s.level == DiagnosticStatus.STALE)
        after = [s for s in statuses[first_stale:] if s.name.startswith('b/')]
        assert after and all(s.level == DiagnosticStatus.ERROR for s in after), \
            [s.level for s in after]
    finally:
        monitor.close()
    assert node_proc.interrupt() == 0, node_proc.output()


def test_two_workers_diagnose_each_streams_windows_one_at_a_time_and_in_order(
        start_process, venv_bin, ros_monitor):
    """Frames at 8x real time: windows queue up faster than they are diagnosed.

    Stream a runs alone for its first 2.5 s, so both workers are free while its windows
    wait: a node that gave them two windows of one stream at once would publish some out of
    order (and warm-start one from a window not yet done). Then b joins. A stream's windows
    must come out in order, and every window is either diagnosed once or counted as skipped.
    """
    from diagnostic_msgs.msg import DiagnosticStatus

    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers

    node_proc = _start_node(start_process, venv_bin, '-p', 'workers:=2',
                            '-p', 'stale_timeout_s:=5.0')  # the backlog drains first
    monitor = ros_monitor('diag_workers_test', '(collected below)')
    statuses = _all_statuses(monitor)
    start = {'a': 10**18, 'b': 15 * 10**17}
    pubs = {name: FramePublisher(monitor.node, fs_hz=FS, channel='a_py', start_ns=start[name],
                                 topic=f'/{name}/vibration/frames') for name in start}
    signals = {'a': gear_signal(duration_s=4.0, spalled=(0, 2), noise_std=0.2, seed=6),
               'b': gear_signal(duration_s=2.0, spalled=(3,), noise_std=0.2, seed=7)}
    offsets = {'a': 0.0, 'b': 2.5}
    try:
        for pub in pubs.values():
            assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
        time.sleep(0.5)
        _stream_together(monitor, [(pubs[n], signals[n], offsets[n]) for n in pubs],
                         speed=8.0)
        # when the frames stop, the STALE status of each stream carries its final counters
        assert monitor.spin_until(
            lambda: all(_of(statuses, n) and _of(statuses, n)[-1].level
                        == DiagnosticStatus.STALE for n in pubs), 90), node_proc.output()
    finally:
        monitor.close()
    log = node_proc.output()
    assert node_proc.interrupt() == 0, log
    assert '2 worker(s)' in log, log
    for name in pubs:
        mine = _of(statuses, name)
        diagnosed = [int(_values(s)['window_stamp_ns']) for s in mine
                     if s.level != DiagnosticStatus.STALE]
        assert diagnosed == sorted(set(diagnosed)), (name, diagnosed)  # in order, once each
        assert all((t - start[name]) % 250_000_000 == 0 for t in diagnosed)  # hop 0.25 s
        final = _values(mine[-1])
        n_windows = (signals[name].shape[0] - 65536) // 16384 + 1
        assert final['windows'] == str(n_windows) and final['window_restarts'] == '0', final
        assert len(diagnosed) + int(final['skipped_windows']) == n_windows, (name, final)
        assert final['failed_windows'] == '0', final
    # the verdicts were right on both streams (the first window of each is cold)
    a = [_values(s) for s in _of(statuses, 'a') if s.level != DiagnosticStatus.STALE]
    b = [_values(s) for s in _of(statuses, 'b') if s.level != DiagnosticStatus.STALE]
    assert all(v['h_estimate'] == '1' for v in a[1:]), a
    assert all(v['fault_kind'] == 'single_tooth' for v in b[1:]), b


@pytest.mark.parametrize('value, expected', [
    ("['/gearbox_1', 'gearbox 2']", "streams[1]='gearbox 2' is not a namespace: expected an "
                                    "absolute ROS namespace such as '/gearbox_0'"),
    ("['/gearbox_1', '/gearbox_1/']", "streams[1]='/gearbox_1/' is not a namespace"),
    ("['/a', '/b', '/a']", "streams[2]='/a' is listed twice"),
], ids=['not-a-namespace', 'trailing-slash', 'duplicate'])
def test_a_bad_streams_entry_stops_the_node_with_one_line_naming_it(value, expected, ros_env,
                                                                    venv_bin):
    proc = subprocess.run([str(venv_bin / 'diag_node'), '--ros-args', '-p',
                           f'streams:={value}'], env=ros_env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith('diag_node: error:')]
    assert len(lines) == 1, proc.stderr
    assert expected in lines[0], lines[0]
    assert 'Traceback' not in proc.stderr + proc.stdout


def _call_trigger(monitor, name):
    from std_srvs.srv import Trigger

    client = monitor.node.create_client(Trigger, name)
    assert monitor.spin_until(lambda: client.service_is_ready(), 30), name
    future = client.call_async(Trigger.Request())
    assert monitor.spin_until(future.done, 30), name
    return future.result()


def test_a_fleet_is_commissioned_from_the_running_node_one_baseline_per_gearbox(
        start_process, venv_bin, ros_monitor, tmp_path):
    """~/save_integration_baseline: refused before any averages; after 6 s of healthy signal
    it writes /a's and /b's averages to their own files and points integration_baseline at
    them; then a new double spall on /a is an integrated detection against /a's own baseline
    while /b, still healthy, is tested against its own and stays quiet."""
    from diagnostic_msgs.msg import DiagnosticStatus

    from gear_diag_node.streaming import BaselineFiles
    from gear_msgs_py.bridge import FramePublisher, wait_for_subscribers
    from gear_sim_node.model import SimConfig, simulate

    def sim(teeth, seconds, seed):
        x = simulate(SimConfig(rpm=1500.0, spalled_teeth=teeth, duration_s=seconds)).a_py
        rng = np.random.default_rng(seed)
        return (x + rng.standard_normal(x.size) * np.std(x) / 10).astype(np.float32)  # 20 dB

    template = str(tmp_path / 'site' / '{stream}.npz')
    node_proc = _start_node(start_process, venv_bin, '-p', 'stale_timeout_s:=30.0',
                            '-p', f'integration_baseline_save_path:={template}')
    monitor = ros_monitor('diag_commissioning_test', '(collected below)')
    statuses = _all_statuses(monitor)
    start = {'a': 10**18, 'b': 2 * 10**18}
    pubs = {name: FramePublisher(monitor.node, fs_hz=FS, channel='a_py', start_ns=start[name],
                                 topic=f'/{name}/vibration/frames') for name in start}

    def reached(stream, stamp_ns):
        return _last(statuses, stream).get('window_stamp_ns') == str(stamp_ns)

    service = '/fleet/diag_node/save_integration_baseline'
    try:
        refused = _call_trigger(monitor, service)
        assert not refused.success and 'nothing written' in refused.message, refused.message
        assert 'no synchronous averages yet' in refused.message, refused.message
        for pub in pubs.values():
            assert wait_for_subscribers(pub.publisher, 1, timeout_s=30), node_proc.output()
        time.sleep(0.5)
        _stream_together(monitor, [(pubs['a'], sim((), 6.0, 1)), (pubs['b'], sim((), 6.0, 2))])
        assert monitor.spin_until(lambda: reached('a', start['a'] + 5 * 10**9)
                                  and reached('b', start['b'] + 5 * 10**9), 60), \
            node_proc.output()
        saved = _call_trigger(monitor, service)
        assert saved.success, saved.message
        files = {name: tmp_path / 'site' / f'{name}.npz' for name in start}
        for name, path in files.items():
            assert f'/{name}: {path}' in saved.message, saved.message
            assert BaselineFiles().get(str(path)).pinion.raw_revolutions > 100
        assert 'integration_baseline set' in saved.message, saved.message

        _stream_together(monitor, [(pubs['a'], sim((0, 2), 10.0, 3)),
                                   (pubs['b'], sim((), 10.0, 4))])
        assert monitor.spin_until(lambda: reached('a', start['a'] + 15 * 10**9)
                                  and reached('b', start['b'] + 15 * 10**9), 60), \
            node_proc.output()
        a, b = _of(statuses, 'a')[-1], _of(statuses, 'b')[-1]
        va, vb = _values(a), _values(b)
        # Both tested against their own file (a shift was found), each restarted on it.
        assert math.isfinite(float(va['integrated_baseline_shift_rev'])), va
        assert math.isfinite(float(vb['integrated_baseline_shift_rev'])), vb
        assert va['integrated_fault_detected'] == 'true', va
        assert va['integrated_kind'] == 'double' and va['integrated_h_estimate'] == '1', va
        assert a.level == DiagnosticStatus.ERROR, a.message
        assert vb['integrated_fault_detected'] == 'false', vb
        assert vb['failed_integrations'] == '0' and va['failed_integrations'] == '0'
        assert b.level == DiagnosticStatus.OK, b.message
    finally:
        monitor.close()
    assert node_proc.interrupt() == 0, node_proc.output()
    assert 'save_integration_baseline: /a:' in node_proc.output()


def test_a_save_path_that_cannot_name_each_gearbox_stops_the_node_naming_it(ros_env, venv_bin):
    proc = subprocess.run([str(venv_bin / 'diag_node'), '--ros-args', '-p',
                           "streams:=['/a', '/b']", '-p',
                           'integration_baseline_save_path:=/tmp/one.npz'],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith('diag_node: error:')]
    assert len(lines) == 1 and 'must hold {stream}' in lines[0], proc.stderr
