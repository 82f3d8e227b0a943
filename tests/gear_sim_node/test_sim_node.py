"""sim_node as a separate process: frames, stamps, a live parameter change, SIGINT."""

from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.ros


def test_sim_node_streams_contiguous_frames_and_takes_parameter_changes(
        start_process, venv_bin) -> None:
    import rclpy
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import Float64

    from gear_msgs_py.codec import Continuity, ContinuityChecker, decode_frame
    from gear_msgs_py.contract import FRAMES_TOPIC, TACHO_TOPIC
    from gear_msgs_py.qos import frames_qos, tacho_qos

    proc = start_process([venv_bin / 'sim_node', '--ros-args', '-p', 'chunk_size:=4096',
                          '-p', 'spalled_teeth:=0,2'])
    rclpy.init()
    node = rclpy.create_node('test_sim_node_client')
    frames = []
    rpms = []
    node.create_subscription(LaserScan, FRAMES_TOPIC, frames.append, frames_qos())
    node.create_subscription(Float64, TACHO_TOPIC, lambda m: rpms.append(m.data), tacho_qos())
    client = node.create_client(SetParameters, '/sim_node/set_parameters')
    try:
        deadline = time.monotonic() + 60
        while len(frames) < 12 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert len(frames) >= 12, proc.output()
        checker = ContinuityChecker()
        decoded = [decode_frame(m, expected_fs_hz=65536.0) for m in frames]
        results = [checker.check(f) for f in decoded]
        assert all(r in (Continuity.FIRST, Continuity.CONTIGUOUS) for r in results)
        assert all(len(f.samples) == 4096 for f in decoded)
        # Real time: 12 frames of 62.5 ms need ~0.75 s of wall clock, stamps ~ as well.
        span_s = (decoded[-1].stamp_ns - decoded[0].stamp_ns) * 1e-9
        assert span_s == pytest.approx((len(decoded) - 1) * 4096 / 65536.0, abs=1e-6)

        assert client.wait_for_service(timeout_sec=20)
        req = SetParameters.Request()
        req.parameters = [Parameter(name='rpm', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=3000.0))]
        fut = client.call_async(req)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=20)
        assert fut.result().results[0].successful
        bad = SetParameters.Request()
        bad.parameters = [Parameter(name='spalled_teeth', value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value='0,99'))]
        fut = client.call_async(bad)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=20)
        assert not fut.result().results[0].successful

        n0 = len(frames)
        deadline = time.monotonic() + 30
        while (not rpms or rpms[-1] < 2999.0) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert rpms and rpms[-1] == pytest.approx(3000.0)
        # Frames stayed contiguous through the change.
        for m in frames[n0:]:
            assert checker.check(decode_frame(m)) == Continuity.CONTIGUOUS
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    assert proc.interrupt() == 0, proc.output()
