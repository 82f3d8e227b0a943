"""A fleet of gearboxes on one machine: N simulated streams and their diagnosis.

Issue 12, target 5. Starts, per gearbox i, one ``sim_node`` (65,536 Hz, real time, its own
fault) in the namespace ``/gearbox_i``, and the diagnosis in one of the two layouts of the
issue (``--layout``), as separate processes over real DDS:

* ``processes`` (the default): one ``diag_node`` process per gearbox, in its namespace
  (``config/diag.yaml``);
* ``one-node``: ONE ``diag_node`` process whose ``streams`` lists the N namespaces, with
  ``--workers`` diagnosis threads (``config/diag.yaml`` otherwise). It publishes one status
  per gearbox under the same name (``gearbox_i/diag_node: gear diagnosis``), so the rest
  of the bench is the same. ``--diag-processes K`` shares the gearboxes out over K such
  processes (gearbox i to process i mod K), the layout in between.

It listens on ``/diagnostics`` for ``--duration`` seconds (a subscription deep enough that
no update is lost between two spins) and prints, per gearbox:

* the CPU time of its diagnosis and simulator processes over the run as a fraction of one
  core (``/proc/<pid>/stat``, user + system), and their resident memory at the end and peak
  (``VmRSS``, ``VmHWM``). In the ``one-node`` layout the diagnosis process is shared: its
  CPU, RSS and peak are divided by N (stated above the table, with the whole process's and
  its CPU by thread: the executor thread that receives, Fast DDS's, the workers);
* windows cut and skipped during the measured time (differences of the node's own
  ``windows`` and ``skipped_windows`` counters of that gearbox between its first and last
  update) and the largest ``processing_time_s`` it reported;
* when windows were skipped (10-s bins of the measured time, the gearboxes whose
  ``skipped_windows`` rose in each), to tell a stalled process or machine from one
  stream's load;
* the verdict: the share of its diagnosis updates that name the simulated fault (shaft,
  frequency within 5 %, single/double tooth and H; no fault for a healthy gearbox), and the
  last one.

The first ``--settle`` seconds (start-up: imports, numba cache loads, the first cold window)
are not counted in the CPU figures. The machine's load average is printed beside the
numbers: other processes on the cores slow every gearbox down.

Run through ``tools/ros_env.sh`` (DDS kept on this machine, a ROS domain of its own)::

    bash tools/ros_env.sh .venv/bin/python bench/bench_fleet.py --gearboxes 8 --duration 600
    bash tools/ros_env.sh .venv/bin/python bench/bench_fleet.py --gearboxes 8 --duration 600 \
        --layout one-node --workers 2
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
    diag_share: int = 1  # gearboxes the diag process serves (its CPU and RSS divided by it)

    @property
    def namespace(self) -> str:
        return f'gearbox_{self.index}'


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process so far."""
    return cpu_seconds_of(Path(f'/proc/{pid}/stat'))


def thread_cpu_seconds(pid: int) -> dict[str, float]:
    """CPU seconds of a process so far by kind of thread: the main thread (``executor``:
    rclpy's spin, i.e. frame reception and window cutting), Fast DDS's (``dds``, named
    ``dds.*``) and the rest (``workers``: the diagnosis threads; numba's and OpenBLAS's
    pools stay idle with one thread each)."""
    out = {'executor': 0.0, 'dds': 0.0, 'workers': 0.0}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            comm = (task / 'comm').read_text().strip()
            seconds = cpu_seconds_of(task / 'stat')
        except OSError:
            continue  # the thread ended meanwhile
        kind = ('executor' if task.name == str(pid) else
                'dds' if comm.startswith('dds.') else 'workers')
        out[kind] += seconds
    return out


def cpu_seconds_of(stat: Path) -> float:
    """User + system CPU seconds from a ``/proc/.../stat`` file."""
    fields = stat.read_text().rsplit(')', 1)[1].split()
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
    parser.add_argument('--layout', choices=('processes', 'one-node'), default='processes',
                        help='one diag_node process per gearbox, or one for all (streams)')
    parser.add_argument('--workers', type=int, default=1,
                        help='diagnosis threads of the one diag_node (--layout one-node)')
    parser.add_argument('--diag-processes', type=int, default=1,
                        help='--layout one-node: share the gearboxes over this many diag_node '
                             'processes')
    args = parser.parse_args(argv)
    if args.layout == 'processes' and (args.workers != 1 or args.diag_processes != 1):
        parser.error('--workers and --diag-processes are parameters of the one-node layout')
    if not 1 <= args.diag_processes <= args.gearboxes:
        parser.error(f'--diag-processes={args.diag_processes} must be 1..--gearboxes')

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from gear_msgs_py.contract import DIAGNOSTICS_TOPIC

    boxes = [Gearbox(i + 1, SCENARIOS[i % len(SCENARIOS)]) for i in range(args.gearboxes)]
    # diag_node names its status '<namespace>/<node name>: gear diagnosis' (the node name is
    # diag_node_<k> when several one-node processes share the gearboxes out)
    by_name = {b.namespace: b for b in boxes}
    rclpy.init()
    node = rclpy.create_node('fleet_monitor')
    measuring = False

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            box = by_name.get(status.name.split(':')[0].strip('/').rsplit('/', 1)[0])
            if box is None or not measuring:
                continue
            values = {kv.key: kv.value for kv in status.values}
            values['_stale'] = str(status.level == DiagnosticStatus.STALE)
            values['_t'] = time.monotonic()
            box.updates.append(values)

    # Every writer's status kept until taken (results_qos keeps one sample of the topic's one
    # instance, across all writers: updates arriving between two spins would overwrite it).
    qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diagnostics, qos)
    diag_yaml = str(REPO / 'src/gear_diag_node/config/diag.yaml')
    load0 = os.getloadavg()
    try:
        if args.layout == 'one-node':
            for k in range(args.diag_processes):
                group = boxes[k::args.diag_processes]
                streams = ', '.join(f"'/{b.namespace}'" for b in group)
                shared = _start([str(BIN / 'diag_node'), '--ros-args', '-r',
                                 f'__node:=diag_node_{k + 1}', '--params-file', diag_yaml,
                                 '-p', f'streams:=[{streams}]', '-p',
                                 f'workers:={args.workers}'])
                for box in group:
                    box.diag, box.diag_share = shared, len(group)
        for box in boxes:
            ros_args = ['--ros-args', '-r', f'__ns:=/{box.namespace}']
            if args.layout == 'processes':
                box.diag = _start([str(BIN / 'diag_node'), *ros_args, '--params-file',
                                   diag_yaml])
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
        diags = list({box.diag.pid: box.diag for box in boxes}.values())  # in gearbox order
        shared0 = [cpu_seconds(d.pid) for d in diags]
        threads0 = [thread_cpu_seconds(d.pid) for d in diags]
        stat0 = machine_cpu_ticks()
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
            cpu['diag'] /= box.diag_share
            mem['diag'] = tuple(v / box.diag_share for v in mem['diag'])
            rows.append((box, cpu, mem))
        shared = [((cpu_seconds(d.pid) - c0) / elapsed, *memory_mb(d.pid))
                  for d, c0 in zip(diags, shared0, strict=True)]
        threads = [{k: (v - t0[k]) / elapsed for k, v in thread_cpu_seconds(d.pid).items()}
                   for d, t0 in zip(diags, threads0, strict=True)]
        load1 = os.getloadavg()
        stat1 = machine_cpu_ticks()
    finally:
        for box in boxes:
            _stop(box.sim)
        for proc in {id(box.diag): box.diag for box in boxes if box.diag}.values():
            _stop(proc)
        node.destroy_node()
        rclpy.try_shutdown()

    layout = ('sim_node + diag_node processes each' if args.layout == 'processes' else
              f'a sim_node process each, {args.diag_processes} diag_node process(es) with '
              f'{len(boxes) // args.diag_processes}-{-(-len(boxes) // args.diag_processes)} '
              f'streams and {args.workers} worker(s) each')
    print(f'{len(boxes)} gearboxes ({layout}), {elapsed:.0f} s '
          f'measured after {args.settle:g} s of start-up; {os.cpu_count()} cores; load '
          f'average (1/5/15 min) {load0[0]:.2f}/{load0[1]:.2f}/{load0[2]:.2f} before, '
          f'{load1[0]:.2f}/{load1[1]:.2f}/{load1[2]:.2f} at the end')
    if args.layout == 'one-node':
        for k, ((cpu_share, rss, peak), split_k) in enumerate(zip(shared, threads,
                                                                   strict=True)):
            split = ', '.join(f'{name} {100 * v:.1f} %' for name, v in split_k.items())
            served = sum(1 for box in boxes if box.diag is diags[k])
            print(f'diag_node process {k + 1}: {served} gearboxes, {100 * cpu_share:.1f} % of a '
                  f'core ({split}; threads still running at the end), RSS {rss:.0f} MB (peak '
                  f'{peak:.0f} MB); diag CPU and diag RSS/peak below are these divided by '
                  f'{served} (per gearbox)')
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
    used = {k: (stat1[k] - stat0[k]) / TICKS / elapsed for k in stat0}
    print(f'machine over the measured time (/proc/stat, cores busy): user+system '
          f'{used["user"] + used["system"]:.2f}, idle {used["idle"]:.2f}, iowait '
          f'{used["iowait"]:.2f}, steal {used["steal"]:.2f}')
    print(skip_timeline(boxes, t0))
    return 0 if all_ok else 1


def machine_cpu_ticks() -> dict[str, int]:
    """The machine's CPU time by kind, in clock ticks (first line of /proc/stat)."""
    with open('/proc/stat') as fh:
        fields = fh.readline().split()[1:]
    names = ('user', 'nice', 'system', 'idle', 'iowait', 'irq', 'softirq', 'steal')
    ticks = dict(zip(names, (int(v) for v in fields), strict=False))
    ticks['user'] += ticks.pop('nice')
    ticks['system'] += ticks.pop('irq') + ticks.pop('softirq')
    return ticks


def skip_timeline(boxes: list[Gearbox], t0: float, bin_s: float = 10.0) -> str:
    """When windows were skipped: per ``bin_s`` of the measured time, the gearboxes whose
    ``skipped_windows`` rose in it and by how much (from consecutive status updates).

    Skips of all gearboxes of one process in the same bins point at that process (or the
    machine) stalling, not at one stream's load.
    """
    bins: dict[int, list[str]] = {}
    for box in boxes:
        prev = None
        for u in box.updates:
            if 'skipped_windows' not in u:
                continue
            count = int(u['skipped_windows'])
            if prev is not None and count > prev:
                k = int((float(u['_t']) - t0) // bin_s)
                bins.setdefault(k, []).append(f'{box.namespace.split("_")[-1]}+{count - prev}')
            prev = count
    if not bins:
        return 'skipped windows by time: none'
    rows = [f'  {k * bin_s:5.0f}-{(k + 1) * bin_s:<5.0f} s: gearbox ' + ' '.join(sorted(v))
            for k, v in sorted(bins.items())]
    return f'skipped windows by time (gearbox+count, {bin_s:g}-s bins):\n' + '\n'.join(rows)


if __name__ == '__main__':
    sys.exit(main())
