"""The ``main()`` every node of the suite shares: start, spin, and end cleanly.

* A failure to initialise ROS 2 (a bad ``--ros-args`` remapping, ``ROS_DOMAIN_ID`` out of
  range, ``ROS_SECURITY_ENABLE=true`` without a keystore, ...) or to build the node (a
  parameter of the wrong type or out of range, an unreadable bag) ends the process with one
  line on stderr naming the problem and a non-zero exit code, never a traceback.
* SIGINT and SIGTERM (rclpy's signal handlers shut the context down) end it with exit code 0,
  whatever it is doing: the node's ``close()`` is called first (to stop worker threads and
  close files before the context goes away), then ``destroy_node`` and ``try_shutdown``.
  That includes a signal that lands between ``rclpy.ok()`` and the next rcl call (the
  executor's timeout timer in ``spin_once``, a publish): rcl then raises "the given context
  is not valid", which is the signal's doing and not a failure.

Exit codes: 0 normal end or signal, 1 ROS 2 could not start, 2 bad parameter or input,
or what the node's spin function returns.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Protocol

from gear_msgs_py.allocator import retain_freed_memory

__all__ = ['EXIT_BAD_INPUT', 'EXIT_ROS_FAILED', 'run_node']

#: ROS 2 could not be initialised (context, node or middleware).
EXIT_ROS_FAILED = 1
#: A parameter or an input file is invalid.
EXIT_BAD_INPUT = 2

_PARAMETER_ERRORS = ('InvalidParameterValueException', 'InvalidParameterTypeException',
                     'ParameterUninitializedException', 'ParameterNotDeclaredException',
                     'InvalidParameterException', 'ParameterAlreadyDeclaredException')


class _Node(Protocol):
    def destroy_node(self) -> None: ...


def _one_line(exc: BaseException) -> str:
    text = ' '.join(str(exc).split())
    return text or type(exc).__name__


#: Highest ROS_DOMAIN_ID Fast DDS can map to UDP ports with the default port base.
MAX_DOMAIN_ID = 232


def _environment_problem() -> str | None:
    """What in the environment would make ROS 2 fail with a middleware traceback, if anything."""
    import os

    text = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if text:
        try:
            domain = int(text)
        except ValueError:
            return f'ROS_DOMAIN_ID={text!r} is not an integer (expected 0 .. {MAX_DOMAIN_ID})'
        if not 0 <= domain <= MAX_DOMAIN_ID:
            return f'ROS_DOMAIN_ID={domain} is outside the expected range 0 .. {MAX_DOMAIN_ID}'
    return None


def run_node(name: str, factory: Callable[[], _Node], args: list[str] | None = None, *,
             spin: Callable[[_Node], int | None] | None = None,
             input_error_code: Callable[[BaseException], int] | None = None) -> int:
    """Initialise rclpy, build the node with ``factory``, spin it, shut down; return the code.

    Parameters
    ----------
    name : str
        Executable name for the error lines (``'diag_node'``).
    factory : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments (``sys.argv`` when None).
    spin : callable, optional
        ``spin(node) -> exit code or None``; ``rclpy.spin`` by default.
    input_error_code : callable, optional
        Exit code for a bad parameter or input (the exception), :data:`EXIT_BAD_INPUT` by
        default.
    """
    retain_freed_memory()  # before the node allocates its first window (allocator.py)
    try:
        return _run(name, factory, args, spin=spin, input_error_code=input_error_code)
    except KeyboardInterrupt:
        # rclpy's handler shuts the context down *and* chains Python's, whose
        # KeyboardInterrupt may surface at any later bytecode (even in the shutdown code):
        # a signal still ends the node normally, not by re-raising SIGINT (exit -2).
        return 0


def _shut_down_meanwhile() -> bool:
    """True when the default context was shut down (by a signal) while the node ran."""
    import rclpy

    return not rclpy.ok()


def _ignore_further_signals() -> None:
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def _run(name: str, factory: Callable[[], _Node], args: list[str] | None = None, *,
         spin: Callable[[_Node], int | None] | None = None,
         input_error_code: Callable[[BaseException], int] | None = None) -> int:
    """:func:`run_node` itself (which only adds the last guard against a late signal)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from gear_msgs_py.errors import GearError

    problem = _environment_problem()
    if problem:
        print(f'{name}: error: cannot initialise ROS 2: {problem}', file=sys.stderr)
        return EXIT_ROS_FAILED
    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: BLE001 - rclpy raises RCLError and friends: one line
        print(f'{name}: error: cannot initialise ROS 2: {_one_line(exc)}', file=sys.stderr)
        return EXIT_ROS_FAILED
    node: _Node | None = None
    code = 0
    try:
        node = factory()
        result = spin(node) if spin is not None else rclpy.spin(node)
        code = int(result or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    except (GearError, OSError, ValueError, TypeError) as exc:
        print(f'{name}: error: {_one_line(exc)}', file=sys.stderr)
        code = input_error_code(exc) if input_error_code is not None else EXIT_BAD_INPUT
    except Exception as exc:  # rclpy's own exceptions have no common base class
        if type(exc).__name__ in _PARAMETER_ERRORS:
            print(f'{name}: error: {_one_line(exc)}', file=sys.stderr)
            code = input_error_code(exc) if input_error_code is not None else EXIT_BAD_INPUT
        elif node is not None and _shut_down_meanwhile():
            code = 0  # a signal shut the context down under a running rcl call
        elif node is None or type(exc).__name__ == 'RCLError':
            print(f'{name}: error: ROS 2 failed: {_one_line(exc)}', file=sys.stderr)
            code = EXIT_ROS_FAILED
        else:
            raise
    finally:
        _ignore_further_signals()  # one signal ends the node; a second must not cut shutdown
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - the context may be gone after a signal
                pass
        rclpy.try_shutdown()
    return code
