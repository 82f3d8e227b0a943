"""Shared fixtures: a ROS domain of its own for every ROS-touching test, process helpers.

Every process that touches ROS runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (DDS never
leaves the machine) and a ROS_DOMAIN_ID that no other test (nor another pytest run on the
machine, most of the time) uses at the same time.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
# Domain ids 1..100; each pytest run starts at a pid-dependent offset and hands out a new id
# to every test that asks, so concurrent runs and tests do not discover each other.
_DOMAIN_IDS = itertools.count(os.getpid() % 50)
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + next(_DOMAIN_IDS) % 100))


def next_domain_id() -> int:
    """A ROS domain id in 1..100 not handed out before in this pytest run (mod 100)."""
    return 1 + next(_DOMAIN_IDS) % 100


@pytest.fixture
def ros_env(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """Environment for ROS processes of one test: LOCALHOST discovery and its own domain.

    The test process itself is switched to the same domain, so an in-process rclpy context
    created after this fixture talks to the test's subprocesses and to nobody else.
    """
    domain = str(next_domain_id())
    monkeypatch.setenv('ROS_DOMAIN_ID', domain)
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env = dict(os.environ)
    env['PATH'] = f'{VENV_BIN}{os.pathsep}{env.get("PATH", "")}'
    env['PYTHONUNBUFFERED'] = '1'
    return env


class ManagedProcess:
    """A subprocess that is stopped with SIGINT (then SIGKILL) when the test ends."""

    def __init__(self, args: list[str], env: dict[str, str], log: Path) -> None:
        self.args = args
        self.log_path = log
        self._log = log.open('wb')
        self.proc = subprocess.Popen(args, env=env, stdout=self._log,
                                     stderr=subprocess.STDOUT, cwd=REPO)

    def output(self) -> str:
        """Everything the process printed so far (also after :meth:`interrupt`)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def wait_for_output(self, text: str, timeout_s: float = 30.0) -> bool:
        """Wait until ``text`` appears in the output (or the process exits)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if self.proc.poll() is not None:
                return text in self.output()
            time.sleep(0.05)
        return False

    def interrupt(self, timeout_s: float = 20.0) -> int:
        """Send SIGINT, wait, and return the exit code (SIGKILL after ``timeout_s``)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def start_process(tmp_path: Path, ros_env: dict[str, str]
                  ) -> Iterator[Callable[..., ManagedProcess]]:
    """Factory: ``start_process([exe, *args])`` starts a process in the test's ROS domain."""
    procs: list[ManagedProcess] = []
    counter = itertools.count()

    def start(args: list[str], *, extra_env: dict[str, str] | None = None) -> ManagedProcess:
        env = {**ros_env, **(extra_env or {})}
        log = tmp_path / f'proc{next(counter)}_{Path(args[0]).name}.log'
        proc = ManagedProcess([str(a) for a in args], env, log)
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        proc.interrupt()


@pytest.fixture
def venv_bin() -> Path:
    """Directory of the console scripts of the environment running the tests."""
    return VENV_BIN


class RosMonitor:
    """An rclpy node of the test's own (in its ROS domain) that spins on demand.

    ``statuses`` collects the ``/diagnostics`` statuses whose name starts with
    ``status_prefix`` (e.g. ``'box7/diag_node'``), in arrival order.
    """

    def __init__(self, name: str, status_prefix: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray

        from gear_msgs_py.qos import results_qos

        self._rclpy = rclpy
        self._closed = False
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.statuses: list = []
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics',
            lambda m: self.statuses.extend(s for s in m.status
                                           if s.name.startswith(status_prefix)),
            results_qos())

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        self.executor.spin_once(timeout_sec=timeout_sec)

    def spin_until(self, pred: Callable[[], object], timeout_s: float, *,
                   step_s: float = 0.05) -> object:
        """Spin until ``pred()`` is true or ``timeout_s`` passed; return ``pred()``."""
        deadline = time.monotonic() + timeout_s
        while not pred() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=step_s)
        return pred()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros_monitor(ros_env: dict[str, str]) -> Iterator[Callable[[str, str], RosMonitor]]:
    """Factory: ``ros_monitor(node_name, status_prefix)``; closed when the test ends.

    Close it earlier with ``monitor.close()`` (idempotent) where the test must stop spinning
    before it interrupts the processes under test.
    """
    monitors: list[RosMonitor] = []

    def make(name: str, status_prefix: str) -> RosMonitor:
        monitor = RosMonitor(name, status_prefix)
        monitors.append(monitor)
        return monitor

    yield make
    for monitor in monitors:
        monitor.close()
