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


def test_real_time_sim_node_wakes_once_per_chunk_also_after_a_chunk_size_change(ros_env) -> None:
    # Each executor wake-up costs a wait-set rebuild: the timer runs on the chunks' own grid
    # (one wake-up per chunk, each finding one chunk due), and a new chunk_size moves the grid.
    import rclpy
    from rclpy.parameter import Parameter

    from gear_sim_node.sim_node import SimNode

    rclpy.init()
    try:
        node = SimNode()
        counts = {'ticks': 0, 'frames': 0}
        tick, publish = node._tick, node._frames.publish

        def counting_tick() -> None:
            counts['ticks'] += 1
            tick()

        def counting_publish(msg) -> None:  # noqa: ANN001
            counts['frames'] += 1
            publish(msg)

        node._frames.publish = counting_publish
        node.destroy_timer(node._timer)
        node._tick = counting_tick  # the timer made below calls the counting wrapper
        node._timer = node._frame_timer()
        sizes = []

        def spin_for(seconds: float) -> tuple[int, int]:
            counts.update(ticks=0, frames=0)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            return counts['ticks'], counts['frames']

        for chunk in (4096, 8192):
            if chunk != node._chunk:
                assert node.set_parameters([Parameter('chunk_size', value=chunk)])[0].successful
                spin_for(1.0)  # the first publication after the change moves the grid
            ticks, frames = spin_for(3.0)
            sizes.append(node._chunk)
            expected = 3.0 * 65536 / chunk
            # Late wake-ups (a loaded machine) publish two chunks at once: fewer ticks, never
            # more; two wake-ups per chunk (the old half-chunk timer) fail here.
            assert frames >= 0.6 * expected, (chunk, ticks, frames)
            assert ticks <= 1.15 * frames + 2, (chunk, ticks, frames)
        assert sizes == [4096, 8192]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
