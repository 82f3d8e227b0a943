"""run_node: a signal that shuts the context down under a running rcl call is a clean end."""

from __future__ import annotations

import pytest

from gear_msgs_py.node_runner import EXIT_ROS_FAILED, run_node


def _plain_node():  # noqa: ANN202 - an rclpy Node
    from rclpy.node import Node

    return Node('node_runner_test')


def _shut_down_then_create_a_timer(node) -> int:  # noqa: ANN001
    """What SIGTERM between ``rclpy.ok()`` and ``spin_once`` does: rcl sees a dead context."""
    import rclpy

    rclpy.shutdown()  # rclpy's signal handler does exactly this
    node.create_timer(0.1, lambda: None)  # spin_once's timeout timer; raises RCLError
    return 7  # not reached


def _raise_rcl_error_with_a_live_context(node) -> int:  # noqa: ANN001
    from rclpy._rclpy_pybind11 import RCLError

    raise RCLError('middleware refused')


def test_an_rcl_error_after_a_signal_shut_the_context_down_is_exit_code_0(ros_env, capsys):
    code = run_node('runner_test', _plain_node, [], spin=_shut_down_then_create_a_timer)
    assert code == 0
    assert 'error' not in capsys.readouterr().err


def test_an_rcl_error_with_a_live_context_is_still_a_ros_failure(ros_env, capsys):
    code = run_node('runner_test', _plain_node, [], spin=_raise_rcl_error_with_a_live_context)
    assert code == EXIT_ROS_FAILED
    assert 'runner_test: error: ROS 2 failed: middleware refused' in capsys.readouterr().err


@pytest.mark.parametrize('spin', [_shut_down_then_create_a_timer,
                                  _raise_rcl_error_with_a_live_context])
def test_the_default_context_is_shut_down_afterwards(ros_env, spin):
    import rclpy

    run_node('runner_test', _plain_node, [], spin=spin)
    assert not rclpy.ok()
