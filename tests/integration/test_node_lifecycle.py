"""Nodes that run for days: restarts, clean shutdown, ROS start-up failures, hostile input.

Every node runs in its own process over real Fast DDS (the test's own domain, LOCALHOST).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
BAG = REPO / 'bags/simulated/sim_double_h1_1500rpm'


def _values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _signal_and_wait(proc, sig: int, timeout_s: float = 30.0) -> int:
    proc.proc.send_signal(sig)
    return proc.proc.wait(timeout=timeout_s)


@pytest.mark.slow
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_every_node_ends_with_exit_code_0_and_no_traceback_while_working(
        sig, start_process, venv_bin, ros_monitor):
    from diagnostic_msgs.msg import DiagnosticStatus

    # Converged (cold) VMD on every window keeps the diagnosis thread busy most of the time,
    # so the signal lands while a window is being processed.
    diag = start_process([venv_bin / 'diag_node', '--ros-args', '-p', 'vmd_warm_max_iter:=0',
                          '-p', 'rpm:=1500.0'])
    sim = start_process([venv_bin / 'sim_node', '--ros-args', '-p', 'spalled_teeth:=[0,2]'])
    replay = start_process([venv_bin / 'replay_node', '--ros-args', '-r', '__ns:=/other',
                            '-p', f'bag_path:={BAG}', '-p', 'loop:=true'])
    monitor = ros_monitor('lifecycle_monitor', 'diag_node')
    try:
        assert monitor.spin_until(lambda: len(monitor.statuses) >= 3
                                  and monitor.statuses[-1].level != DiagnosticStatus.STALE,
                                  90), diag.output()
    finally:
        monitor.close()
    for proc in (diag, sim, replay):
        assert proc.proc.poll() is None, proc.output()
        code = _signal_and_wait(proc, sig)
        out = proc.output()
        assert code == 0, out
        assert 'Traceback' not in out and 'RCLError' not in out, out


@pytest.mark.slow
def test_diag_node_goes_stale_when_sim_node_is_killed_and_is_right_two_windows_after_restart(
        start_process, venv_bin, ros_monitor):
    from diagnostic_msgs.msg import DiagnosticStatus

    diag = start_process([venv_bin / 'diag_node', '--ros-args', '-p', 'stale_timeout_s:=1.5'])
    sim_args = [venv_bin / 'sim_node', '--ros-args', '-p', 'spalled_teeth:=[0,2]']
    sim = start_process(sim_args)
    monitor = ros_monitor('restart_monitor', 'diag_node')
    statuses = monitor.statuses

    def right(status) -> bool:
        v = _values(status)
        return (status.level == DiagnosticStatus.ERROR and v.get('faulty_shaft') == 'pinion'
                and v.get('h_estimate') == '1')

    try:
        assert monitor.spin_until(lambda: statuses and right(statuses[-1]), 90), diag.output()
        sim.proc.kill()  # kill -9 mid-stream
        sim.proc.wait()
        assert monitor.spin_until(lambda: statuses[-1].level == DiagnosticStatus.STALE, 20), \
            diag.output()
        n_stale = len(statuses)
        # A new simulator: new stamps (a new start time), the same topic.
        sim2 = start_process(sim_args)
        assert monitor.spin_until(lambda: any(right(s) for s in statuses[n_stale:]), 90), \
            sim2.output() + diag.output()
        # Statuses of diagnosed windows carry their stamp (the STALE one does not): the
        # verdict is back at the second diagnosed window (raise_after = 2), and the window
        # before it stays STALE rather than giving an all-clear on one window.
        diagnosed = [s for s in statuses[n_stale:] if 'window_stamp_ns' in _values(s)]
        first_right = next(i for i, s in enumerate(diagnosed) if right(s))
        assert first_right <= 1, [(s.level, s.message) for s in diagnosed[:4]]
        assert all(s.level != DiagnosticStatus.OK for s in statuses[n_stale:])
    finally:
        monitor.close()
    assert diag.interrupt() == 0, diag.output()


@pytest.mark.slow
def test_a_restarted_diag_node_rereads_the_latched_metadata_and_resumes(
        start_process, venv_bin, ros_monitor):
    from diagnostic_msgs.msg import DiagnosticStatus

    sim = start_process([venv_bin / 'sim_node', '--ros-args', '-p', 'spalled_teeth:=[0,2]'])
    # Wrong tooth counts as parameters: only the simulator's latched metadata (16/24 teeth,
    # mesh 400 Hz at 1500 rpm) gives the right mesh frequency.
    diag_args = [venv_bin / 'diag_node', '--ros-args', '-p', 'teeth_pinion:=20',
                 '-p', 'teeth_gear:=30']
    diag = start_process(diag_args)
    monitor = ros_monitor('metadata_monitor', 'diag_node')
    statuses = monitor.statuses

    def resumed(since: int) -> bool:
        return any(s.level == DiagnosticStatus.ERROR
                   and math.isclose(float(_values(s).get('mesh_hz', 'nan')), 400.0, rel_tol=1e-3)
                   for s in statuses[since:])

    try:
        assert monitor.spin_until(lambda: resumed(0), 90), diag.output()
        diag.proc.kill()
        diag.proc.wait()
        n_before = len(statuses)
        diag2 = start_process(diag_args)  # started after the metadata was published
        assert monitor.spin_until(lambda: resumed(n_before), 90), diag2.output()
    finally:
        monitor.close()
    assert diag2.interrupt() == 0, diag2.output()
    assert sim.interrupt() == 0, sim.output()


def test_nodes_started_without_a_params_file_hold_the_values_of_their_shipped_yaml():
    import rclpy

    from gear_diag_node.diag_node import DiagNode, shipped_parameters
    from gear_msgs_py.node_config import load_ros_parameters, package_config_path
    from gear_sim_node.sim_node import SimNode

    cases = [(SimNode, 'gear_sim_node', 'sim.yaml',
              load_ros_parameters(package_config_path('gear_sim_node', 'sim.yaml'))),
             (DiagNode, 'gear_diag_node', 'diag.yaml', shipped_parameters())]
    for node_class, package, filename, shipped in cases:
        params_file = str(package_config_path(package, filename))
        seen = []
        for args in ([], ['--ros-args', '--params-file', params_file]):
            context = rclpy.Context()
            rclpy.init(args=args, context=context)
            node = node_class(context=context)
            try:
                values = {}
                for name in shipped:
                    assert node.has_parameter(name), (node_class.__name__, name)
                    got = node.get_parameter(name).value
                    values[name] = list(got) if not isinstance(got, str | bool | int | float) \
                        else got
                seen.append(values)
            finally:
                node.destroy_node()
                rclpy.try_shutdown(context=context)
        without, with_file = seen
        assert without == with_file, node_class.__name__
        for name, value in shipped.items():
            if name == 'spalled_teeth' and value == []:
                value = ''
            assert without[name] == value, (node_class.__name__, name)


@pytest.mark.parametrize('env, args, expected', [
    ({'ROS_DOMAIN_ID': '500'}, [], 'ROS_DOMAIN_ID=500'),
    ({'ROS_DOMAIN_ID': 'abc'}, [], 'ROS_DOMAIN_ID'),
    ({'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce',
      'ROS_SECURITY_KEYSTORE': '/nonexistent/keystore'}, [], 'SECURITY'),
    ({}, ['--ros-args', '-r', '::=bad'], 'remap'),
    ({}, ['--ros-args', '-p', 'rpm:=fast'], 'rpm'),
], ids=['domain-range', 'domain-text', 'security', 'remap', 'parameter-type'])
@pytest.mark.parametrize('exe', ['diag_node', 'sim_node', 'replay_node'])
def test_a_failure_to_start_ros_is_one_line_and_a_non_zero_exit(exe, env, args, expected,
                                                               ros_env, venv_bin):
    if exe == 'replay_node' and args and 'rpm' in args[-1]:
        args = ['--ros-args', '-p', 'rate:=fast']
        expected = 'rate'
    run_env = {**ros_env, **env}
    proc = subprocess.run([str(venv_bin / exe), *args], env=run_env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode != 0
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and 'error' in ln.lower()
             and ln.startswith(f'{exe}:')]
    assert len(lines) == 1, proc.stderr
    assert expected.lower() in lines[0].lower(), lines[0]
    assert 'Traceback' not in proc.stderr + proc.stdout


@pytest.mark.slow
def test_hostile_frames_are_counted_by_kind_and_logged_once_per_kind(start_process, venv_bin,
                                                                     ros_monitor):
    from sensor_msgs.msg import LaserScan

    from gear_msgs_py.bridge import wait_for_subscribers
    from gear_msgs_py.codec import FRAME_ERROR_KINDS, Frame, encode_frame
    from gear_msgs_py.contract import FRAMES_TOPIC
    from gear_msgs_py.qos import frames_qos

    diag = start_process([venv_bin / 'diag_node', '--ros-args', '-p', 'log_throttle_s:=60.0'])
    monitor = ros_monitor('hostile_monitor', 'diag_node')
    pub = monitor.node.create_publisher(LaserScan, FRAMES_TOPIC, frames_qos())
    rng = np.random.default_rng(0)

    def good(n: int = 256) -> LaserScan:
        return encode_frame(Frame(samples=rng.normal(size=n).astype(np.float32),
                                  stamp_ns=int(rng.integers(1, 10**18)), fs_hz=65536.0))

    def hostile(k: int) -> tuple[str, LaserScan]:
        msg = good()
        which = k % 6
        if which == 0:
            arr = np.frombuffer(bytes(msg.ranges), dtype=np.float32).copy()
            arr[3] = np.nan
            msg.ranges = arr.tolist()
            return 'non_finite', msg
        if which == 1:
            msg.header.frame_id = 'a_py[g]'
            return 'unit', msg
        if which == 2:
            msg.time_increment = -1.0
            return 'sample_rate', msg
        if which == 3:
            msg.scan_time = 1.0
            return 'scan_time', msg
        if which == 4:
            msg.range_min, msg.range_max = -1.0, 1.0
            arr = np.frombuffer(bytes(msg.ranges), dtype=np.float32).copy()
            arr[0] = 1e6
            msg.ranges = arr.tolist()
            return 'over_range', msg
        msg.header.frame_id = 'no unit at all'
        return 'frame_id', msg

    sent: dict[str, int] = {}
    try:
        assert wait_for_subscribers(pub, 1, timeout_s=30), diag.output()
        time.sleep(0.5)
        for k in range(600):
            kind, msg = hostile(k)
            assert kind in FRAME_ERROR_KINDS
            sent[kind] = sent.get(kind, 0) + 1
            pub.publish(msg)
            if k % 20 == 0:
                monitor.spin_once()
                time.sleep(0.02)
        # Then a burst of contiguous good frames so the node publishes its counters.
        from gear_msgs_py.codec import FrameStamper

        stamper = FrameStamper(65536.0, 10**18, 'a_py')
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end and not monitor.statuses:
            pub.publish(encode_frame(stamper.frame(rng.normal(size=4096).astype(np.float32))))
            monitor.spin_once(timeout_sec=0.06)
        assert monitor.statuses, diag.output()
        v = _values(monitor.statuses[-1])
    finally:
        monitor.close()
    total = sum(int(v.get(f'bad_frames_{k}', '0')) for k in FRAME_ERROR_KINDS)
    assert total == int(v['bad_frames']) > 0
    # Best-effort QoS may drop some, but every kind arrived and was counted under its name.
    for kind in sent:
        assert int(v.get(f'bad_frames_{kind}', '0')) > 0, (kind, v)
    assert diag.interrupt() == 0
    out = diag.output()
    warn_lines = [ln for ln in out.splitlines() if 'dropped a malformed frame' in ln]
    assert len(warn_lines) == len(sent), out  # one line per kind within log_throttle_s
    assert 'Traceback' not in out
    assert os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST'
