"""A fleet of gearboxes on one machine: N simulated streams, each with its diagnosis.

Issue 12, target 5. Starts, per gearbox i, one ``sim_node`` (65,536 Hz, real time, its own
fault) and one ``diag_node`` (``config/diag.yaml``) in the namespace ``/gearbox_i``, as
separate processes over real DDS, i.e. the option "one ``diag_node`` process per
gearbox". (The other option of the issue, one node diagnosing several frame topics, is not
implemented.) It listens on ``/diagnostics`` for ``--duration`` seconds and prints, per
gearbox:

* the CPU time of its diagnosis and simulator processes over the run as a fraction of one
  core (``/proc/<pid>/stat``, user + system), and their resident memory at the end and peak
  (``VmRSS``, ``VmHWM``);
* windows cut and skipped during the measured time (differences of the node's own
  ``windows`` and ``skipped_windows`` counters between its first and last update) and the
  largest ``processing_time_s`` it reported;
* the verdict: the share of its diagnosis updates that name the simulated fault (shaft,
  frequency within 5 %, single/double tooth and H; no fault for a healthy gearbox), and the
  last one.

The first ``--settle`` seconds (start-up: imports, numba cache loads, the first cold window)
are not counted in the CPU figures. The machine's load average is printed beside the
numbers: other processes on the cores slow every gearbox down.

Run through ``tools/ros_env.sh`` (DDS kept on this machine, a ROS domain of its own)::

    bash tools/ros_env.sh .venv/bin/python bench/bench_fleet.py --gearboxes 8 --duration 600
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TICKS = os.sysconf('SC_CLK_TCK')


@dataclass(frozen=True)
class Scenario:
    """A simulated gearbox: pinion speed and spalled pinion teeth (the catalog's cases)."""

    rpm: float
    teeth: tuple[int, ...]

    @property
    def expected_h(self) -> int | None:
        if len(self.teeth) != 2:
            return None
        gap = abs(self.teeth[0] - self.teeth[1]) % 16
        return min(gap, 16 - gap) - 1

    def describe(self) -> str:
        if not self.teeth:
            return f'healthy {self.rpm:g} rpm'
        if len(self.teeth) == 1:
            return f'single spall {self.rpm:g} rpm'
        return f'H = {self.expected_h} {self.rpm:g} rpm'

    def matches(self, values: dict[str, str]) -> bool:
        """Whether a diagnosis update names this gearbox's fault."""
        detected = values.get('fault_detected') in ('True', 'true', '1', '1.0')
        if not self.teeth:
            return not detected
        try:
            freq = float(values.get('fault_frequency_hz', 'nan'))
        except ValueError:
            return False
        shaft = self.rpm / 60.0
        if not (detected and values.get('faulty_shaft') == 'pinion' and math.isfinite(freq)
                and abs(freq - shaft) < 0.05 * shaft):
            return False
        if len(self.teeth) == 1:
            return values.get('fault_kind') == 'single_tooth'
        return values.get('h_estimate') == str(self.expected_h)


SCENARIOS = (Scenario(1500.0, (0, 2)), Scenario(1500.0, ()), Scenario(1500.0, (3,)),
             Scenario(1500.0, (0, 1)), Scenario(1500.0, (0, 3)), Scenario(3000.0, (0, 1)),
             Scenario(4500.0, (0, 1)), Scenario(1500.0, (5, 7)))


@dataclass
class Gearbox:
    """The processes of one gearbox and what its diagnosis reported."""

    index: int
    scenario: Scenario
    sim: subprocess.Popen | None = None
    diag: subprocess.Popen | None = None
    updates: list[dict[str, str]] = field(default_factory=list)
    cpu0: dict[str, float] = field(default_factory=dict)

    @property
    def namespace(self) -> str:
        return f'gearbox_{self.index}'


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process so far."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def memory_mb(pid: int) -> tuple[float, float]:
    """(VmRSS, VmHWM) of a process, MB."""
    values = {}
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        key, _, rest = line.partition(':')
        if key in ('VmRSS', 'VmHWM'):
            values[key] = int(rest.split()[0]) / 1024.0
    return values.get('VmRSS', math.nan), values.get('VmHWM', math.nan)


def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(args, cwd=REPO, env={**os.environ, 'PYTHONUNBUFFERED': '1'},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stop(proc: subprocess.Popen | None) -> None:
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def main(argv: list[str] | None = None) -> int:
    """Run the fleet; print the table; 0 when every gearbox ended with the right verdict."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--gearboxes', type=int, default=8)
    parser.add_argument('--duration', type=float, default=600.0,
                        help='seconds measured after --settle')
    parser.add_argument('--settle', type=float, default=15.0,
                        help='seconds of start-up not counted')
    args = parser.parse_args(argv)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from gear_msgs_py.contract import DIAGNOSTICS_TOPIC
    from gear_msgs_py.qos import results_qos

    boxes = [Gearbox(i + 1, SCENARIOS[i % len(SCENARIOS)]) for i in range(args.gearboxes)]
    # diag_node names its status '<namespace>/diag_node: gear diagnosis'
    by_name = {f'{b.namespace}/diag_node': b for b in boxes}
    rclpy.init()
    node = rclpy.create_node('fleet_monitor')
    measuring = False

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            box = by_name.get(status.name.split(':')[0].strip('/'))
            if box is None or not measuring:
                continue
            values = {kv.key: kv.value for kv in status.values}
            values['_stale'] = str(status.level == DiagnosticStatus.STALE)
            box.updates.append(values)

    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diagnostics, results_qos())
    load0 = os.getloadavg()
    try:
        for box in boxes:
            ros_args = ['--ros-args', '-r', f'__ns:=/{box.namespace}']
            box.diag = _start([str(BIN / 'diag_node'), *ros_args, '--params-file',
                               str(REPO / 'src/gear_diag_node/config/diag.yaml')])
            teeth = ','.join(str(t) for t in box.scenario.teeth)
            box.sim = _start([str(BIN / 'sim_node'), *ros_args, '--params-file',
                              str(REPO / 'src/gear_sim_node/config/sim.yaml'),
                              '-p', f'rpm:={box.scenario.rpm}',
                              '-p', f"spalled_teeth:='{teeth}'"])
        end = time.monotonic() + args.settle
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        for box in boxes:
            box.cpu0 = {'diag': cpu_seconds(box.diag.pid), 'sim': cpu_seconds(box.sim.pid)}
        measuring = True
        t0 = time.monotonic()
        end = t0 + args.duration
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
            if any(p.poll() is not None for b in boxes for p in (b.sim, b.diag)):
                print('a node exited early', file=sys.stderr)
                break
        elapsed = time.monotonic() - t0
        rows = []
        for box in boxes:
            cpu = {k: (cpu_seconds(p.pid) - box.cpu0[k]) / elapsed
                   for k, p in (('diag', box.diag), ('sim', box.sim))}
            mem = {k: memory_mb(p.pid) for k, p in (('diag', box.diag), ('sim', box.sim))}
            rows.append((box, cpu, mem))
        load1 = os.getloadavg()
    finally:
        for box in boxes:
            _stop(box.sim)
        for box in boxes:
            _stop(box.diag)
        node.destroy_node()
        rclpy.try_shutdown()

    print(f'{len(boxes)} gearboxes (sim_node + diag_node processes each), {elapsed:.0f} s '
          f'measured after {args.settle:g} s of start-up; {os.cpu_count()} cores; load '
          f'average (1/5/15 min) {load0[0]:.2f}/{load0[1]:.2f}/{load0[2]:.2f} before, '
          f'{load1[0]:.2f}/{load1[1]:.2f}/{load1[2]:.2f} at the end')
    print(f'{"gearbox":10s} {"fault":20s} {"diag CPU":>8s} {"sim CPU":>8s} '
          f'{"diag RSS/peak MB":>17s} {"sim RSS MB":>10s} {"windows":>7s} {"skipped":>7s} '
          f'{"max proc s":>10s} {"right":>7s} last')
    all_ok, tot_cpu, tot_rss = True, 0.0, 0.0
    for box, cpu, mem in rows:
        live = [u for u in box.updates if u['_stale'] != 'True']
        right = sum(box.scenario.matches(u) for u in live)
        last_ok = bool(live) and box.scenario.matches(live[-1])
        all_ok &= last_ok
        final = box.updates[-1] if box.updates else {}
        first = box.updates[0] if box.updates else {}
        counts = {k: (str(int(final[k]) - int(first[k])) if k in final and k in first else '-')
                  for k in ('windows', 'skipped_windows')}
        times = [float(u['processing_time_s']) for u in live if u.get('processing_time_s')]
        tot_cpu += cpu['diag'] + cpu['sim']
        tot_rss += mem['diag'][0] + mem['sim'][0]
        print(f'{box.namespace:10s} {box.scenario.describe():20s} {100 * cpu["diag"]:7.1f}% '
              f'{100 * cpu["sim"]:7.1f}% {mem["diag"][0]:8.0f}/{mem["diag"][1]:<8.0f} '
              f'{mem["sim"][0]:10.0f} {counts["windows"]:>7s} {counts["skipped_windows"]:>7s} '
              f'{max(times) if times else math.nan:10.3f} {right:>3d}/{len(live):<3d} '
              f'{"right" if last_ok else "WRONG"}')
    print(f'per gearbox: {100 * tot_cpu / len(rows):.1f} % of a core, '
          f'{tot_rss / len(rows):.0f} MB resident (diagnosis + simulator); fleet: '
          f'{tot_cpu:.2f} cores of {os.cpu_count()}')
    return 0 if all_ok else 1


if __name__ == '__main__':
    sys.exit(main())
