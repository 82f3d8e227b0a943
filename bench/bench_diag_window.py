"""Per-window processing time of the streaming diagnosis at 65,536 Hz, window 1 s, hop 0.25 s.

Two parts, each measured side by side in one run on one core (os.sched_setaffinity):

1. The simulator's output (``gear_sim_node.model.simulate``, pinion spalled on teeth 0 and 2,
   H = 1, white sensor noise), diagnosed window after window with the node's own streaming
   configuration (``config/diag.yaml``: tracking VMD warm-started from the previous window's
   centre frequencies, modes at the fixed point of the mode update, ``vmd_warm_max_iter``
   sweeps, relative stop ``vmd_warm_rel_tol``; the warm state is carried exactly as
   ``diag_node`` carries it), side by side with a warm start from the shifted modes and
   with the converged offline configuration (``gear-diag analyze``: every window cold,
   ``vmd_tol``/``vmd_max_iter``). Prints the time
   distribution (p5/p50/p95/max), the headroom hop/time (>= 2 is the target: the node keeps
   up with half the core to spare) and how often the streaming result agrees with the
   converged one (fault decision, kind, family, fault frequency within 0.05 Hz, H), also on
   healthy, single-spall and H = 0 / 2 simulations with ``--agreement``.
2. A synthetic double-spall signal (mesh harmonics with shaft-rate AM, resonance impulses
   (H + 1) t_m apart, noise): the same two configurations, VMD-FK cold at the paper's
   tol = 1e-6, and FK alone.

Per-stage breakdown: every window's time is split into the stages of the chain (mesh residual,
VMD, IMF selection, Fast Kurtogram, envelope (band-pass, Hilbert, envelope spectrum), families
and H, the statistics), measured by wrapping those library functions wherever the diagnosis
imports them (the same code path, one timer per call); "other" is the rest of ``diagnose``.
Printed as p50 / p95 per window, wall and thread CPU time.

3. The cost of the synchronous averages across windows that diag_node adds to each window
   (:class:`gear_diag_node.streaming.WindowIntegration`, node settings), on the same
   simulated windows, beside the streaming diagnosis of part 1: wall and thread CPU time per
   window, target <= 5 ms (``--integration-windows``, default 40; with
   ``--integration-only`` parts 1 and 2 are skipped and the ratio to them is not printed).
   Then the node's schedule (the detection spread over four windows) interleaved with the
   whole detection in the window where it is due, and their ratios.

4. The whole window as diag_node runs it: the streaming diagnosis and then the integration
   on each window of the same simulation as part 3 (``--integration-windows`` of them), each
   part and their sum per window, against issue 12's target of p95 <= 25 ms for the whole
   default chain on one core: the shipped
   configuration (``chain: established``), then the paper's chain. With ``--paced`` the
   shipped chain runs twice more on the same windows, started every ``hop_s`` as the node
   receives them: once waiting between windows in ``time.sleep`` (the core idles, as in
   the node, whose worker blocks until the next window is due) and once spinning (the core
   stays busy). The three distributions side by side separate the cost of the work from the
   cost of resuming after an idle core (cold caches and TLB, the virtual CPU given back to
   the host), which is what ``diag_node``'s live ``processing_time_s`` includes.

The first window of every run is left out of the distributions (it pays imports, JIT caches
and, for streaming, the cold start that every run and every gap begins with; its time is
printed apart).

Every part runs with the nodes' allocator setting (:mod:`gear_msgs_py.allocator`) unless
``GEAR_MALLOC_TUNING=0``; ``bench/bench_allocator.py`` compares the two.

Usage: python bench/bench_diag_window.py [--windows 12] [--rpm 1500] [--noise 0.5]
       [--agreement] [--integration-windows 40] [--integration-only] [--node-windows-only]
       [--paced]
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

FS = 65536.0
WINDOW_S = 1.0
HOP_S = 0.25


def synthetic(duration_s: float, rpm: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(FS * duration_s)
    t = np.arange(n) / FS
    fp = rpm / 60.0
    fm = 16 * fp
    x = sum(a * (1 + 0.2 * np.cos(2 * np.pi * fp * t)) * np.sin(2 * np.pi * k * fm * t)
            for k, a in enumerate((1.0, 0.5, 0.3, 0.15), start=1))
    tt = np.arange(int(FS * 0.005)) / FS
    ir = np.exp(-0.04 * 2 * np.pi * 5000 * tt) * np.sin(2 * np.pi * 5000 * tt)
    t_m = 1.0 / fm
    for rev in range(int(duration_s * fp) + 1):
        for tooth in (3, 5):  # H = 1
            i = int((rev / fp + (tooth + 0.3) * t_m) * FS)
            seg = min(ir.size, n - i)
            if seg > 0:
                x[i:i + seg] += 3.0 * ir[:seg]
    return x + 0.3 * rng.standard_normal(n)


def simulated(spalled: tuple[int, ...], duration_s: float, rpm: float, noise: float,
              seed: int = 7) -> np.ndarray:
    from gear_sim_node.model import SimConfig, simulate

    cfg = SimConfig(spalled_teeth=spalled, duration_s=duration_s, noise_std_ms2=noise,
                    rpm=rpm, seed=seed)
    return np.asarray(simulate(cfg).a_py, dtype=np.float64)


#: Stage -> (module, function) of the library functions it consists of.
STAGES: dict[str, tuple[tuple[str, str], ...]] = {
    'residual': (('gear_diag_node.dsp.residual', 'mesh_residual'),),
    'VMD': (('gear_diag_node.dsp.vmd', 'vmd'),),
    'selection': (('gear_diag_node.dsp.selection', 'select_imfs'),
                  ('gear_diag_node.dsp.selection', 'select_vmd_imfs')),
    'kurtogram': (('gear_diag_node.dsp.kurtogram', 'fast_kurtogram'),),
    'envelope': (('gear_diag_node.dsp.envelope', 'bandpass_analytic'),
                 ('gear_diag_node.dsp.envelope', 'envelope_spectrum')),
    'families/H': (('gear_diag_node.dsp.families', 'match_families'),
                   ('gear_diag_node.dsp.impulses', 'estimate_h')),
    'stats': (('gear_diag_node.dsp.stats', 'signal_stats'),
              ('gear_diag_node.dsp.stats', 'time_synchronous_average')),
}


@dataclass
class StageClock:
    """Wall and thread-CPU seconds per stage, accumulated over one window."""

    wall: dict[str, float] = field(default_factory=dict)
    cpu: dict[str, float] = field(default_factory=dict)
    depth: int = 0  # a stage called from inside another is counted in the outer one only

    def reset(self) -> None:
        self.wall = dict.fromkeys(STAGES, 0.0)
        self.cpu = dict.fromkeys(STAGES, 0.0)


@contextlib.contextmanager
def stage_timers(clock: StageClock) -> Iterator[None]:
    """Wrap the stage functions in every loaded ``gear_diag_node`` module that imported them."""
    patched: list[tuple[object, str, Callable]] = []

    def wrap(stage: str, fn: Callable) -> Callable:
        def timed_call(*args, **kwargs):
            if clock.depth:
                return fn(*args, **kwargs)
            clock.depth += 1
            c0, t0 = time.thread_time(), time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                clock.wall[stage] += time.perf_counter() - t0
                clock.cpu[stage] += time.thread_time() - c0
                clock.depth -= 1
        return timed_call

    importlib.import_module('gear_diag_node.dsp.pipeline')
    for stage, funcs in STAGES.items():
        for module_name, name in funcs:
            original = getattr(importlib.import_module(module_name), name)
            wrapper = wrap(stage, original)
            for mod in list(sys.modules.values()):
                if (getattr(mod, '__name__', '').startswith('gear_diag_node')
                        and getattr(mod, name, None) is original):
                    patched.append((mod, name, original))
                    setattr(mod, name, wrapper)
    try:
        yield
    finally:
        for mod, name, original in patched:
            setattr(mod, name, original)


@dataclass
class Run:
    label: str
    times: np.ndarray  # wall time, s, windows 1.. (the first left out)
    cpu: np.ndarray  # CPU time of the thread, s (what other processes on the core inflate less)
    first_s: float
    iters: list[int]
    verdicts: list[tuple]
    stage_wall: dict[str, np.ndarray] = field(default_factory=dict)  # s per window, 1..
    stage_cpu: dict[str, np.ndarray] = field(default_factory=dict)


def verdict(d) -> tuple:
    """What the diagnosis concludes: decision, kind, family, fault frequency, H."""
    f = d.fault_frequency_hz
    return (d.fault_detected, d.fault_kind, d.fault_family,
            None if f is None else float(f), d.h_estimate)


def same(a: tuple, b: tuple) -> bool:
    """Same decision, kind, family and H; fault frequencies within 0.05 Hz."""
    if a[:3] != b[:3] or a[4] != b[4]:
        return False
    if a[3] is None or b[3] is None:
        return a[3] is b[3]
    return abs(a[3] - b[3]) <= 0.05


def run(label: str, x: np.ndarray, n_windows: int, cfg, *, streaming: bool) -> Run:
    """Diagnose consecutive windows; ``streaming``: carry the VMD state as diag_node does."""
    from gear_diag_node.dsp.pipeline import diagnose

    win, hop = int(WINDOW_S * FS), int(HOP_S * FS)
    times, cpu, iters, verdicts = [], [], [], []
    stage_wall: dict[str, list[float]] = {k: [] for k in STAGES}
    stage_cpu: dict[str, list[float]] = {k: [] for k in STAGES}
    clock = StageClock()
    state = None
    with stage_timers(clock):
        for w in range(n_windows):
            seg = x[w * hop:w * hop + win]
            clock.reset()
            c0 = time.thread_time()
            t0 = time.perf_counter()
            warm = state.shifted(hop) if streaming and state is not None else None
            keep_modes = streaming and cfg.vmd_warm_modes == 'shifted'
            d = diagnose(seg, cfg, warm_start=warm, next_hop_samples=0 if keep_modes else None)
            times.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
            for k in STAGES:
                stage_wall[k].append(clock.wall[k])
                stage_cpu[k].append(clock.cpu[k])
            state = d.vmd_warm_start
            iters.append(d.vmd_n_iter or 0)
            verdicts.append(verdict(d))
    wall_t, cpu_t = np.array(times), np.array(cpu)
    sw = {k: np.array(v[1:]) for k, v in stage_wall.items()}
    sc = {k: np.array(v[1:]) for k, v in stage_cpu.items()}
    sw['other'] = wall_t[1:] - sum(sw.values())
    sc['other'] = cpu_t[1:] - sum(sc.values())
    return Run(label, wall_t[1:], cpu_t[1:], times[0], iters, verdicts, sw, sc)


def show_stages(r: Run) -> None:
    """Per-stage p50 / p95 per window (ms), wall and thread CPU."""
    parts = []
    for k in r.stage_wall:
        w, c = r.stage_wall[k], r.stage_cpu[k]
        parts.append(f'{k} {np.percentile(w, 50) * 1e3:.1f}/{np.percentile(w, 95) * 1e3:.1f}'
                     f' ({np.percentile(c, 50) * 1e3:.1f}/{np.percentile(c, 95) * 1e3:.1f})')
    print(f'   stages of {r.label!r}, ms p50/p95 wall (cpu): ' + ', '.join(parts), flush=True)


def show(r: Run, reference: Run | None = None, truth: tuple | None = None) -> None:
    t = r.times
    p5, p50, p95 = (np.percentile(t, q) for q in (5, 50, 95))
    text = (f'{r.label:22s} n={t.size:3d}  p5 {p5 * 1e3:6.1f}  p50 {p50 * 1e3:6.1f}  '
            f'p95 {p95 * 1e3:6.1f}  max {t.max() * 1e3:6.1f} ms  '
            f'headroom hop/p50 {HOP_S / p50:5.2f} hop/p95 {HOP_S / p95:5.2f}  '
            f'cpu p50 {np.percentile(r.cpu, 50) * 1e3:6.1f} p95 '
            f'{np.percentile(r.cpu, 95) * 1e3:6.1f} ms  '
            f'first {r.first_s * 1e3:6.0f} ms  VMD sweeps median {int(np.median(r.iters[1:]))} '
            f'max {max(r.iters[1:])}')
    if truth is not None:
        ok = sum(v[0] == truth[0] and v[1] == truth[1] and v[4] == truth[2]
                 for v in r.verdicts)
        text += f'  correct {ok}/{len(r.verdicts)}'
    if reference is not None:
        agree = sum(same(a, b) for a, b in zip(r.verdicts, reference.verdicts, strict=True))
        text += f'  agrees with converged {agree}/{len(r.verdicts)}'
    print(text, flush=True)


def node_integration_config():
    """The integration settings of ``config/diag.yaml`` (what diag_node runs with)."""
    from gear_diag_node.dsp.tsa import IntegrationConfig
    from gear_diag_node.parameters import default_config_path, read_parameter_file

    p = read_parameter_file(default_config_path())
    return IntegrationConfig(angle_source=p['integration_angle_source'],
                             false_alarm=p['integration_false_alarm'],
                             speed_tolerance=p['integration_speed_tolerance'],
                             evaluate_every_s=p['integration_evaluate_s'])


def integration_costs(x: np.ndarray, n_windows: int, rpm: float,
                      schedules: tuple[str, ...] = ('node', 'one shot')) -> list[Run]:
    """Time the synchronous averages on consecutive windows as diag_node feeds them.

    Schedules: ``'node'`` (WindowIntegration, the detection spread over EVALUATION_STEPS
    windows) and ``'one shot'`` (the whole detection in the window where it is due, the
    schedule before the steps, through the same public ``update``). Several are run on the
    same windows interleaved (each window goes to all, in alternating order), so drifts of
    the machine hit them alike; their states then share the caches, which slows both.
    """
    from gear_diag_node.dsp.tsa import SynchronousIntegrator
    from gear_diag_node.streaming import Window, WindowIntegration

    cfg = node_integration_config()
    win, hop = int(WINDOW_S * FS), int(HOP_S * FS)
    node = WindowIntegration()
    one_shot = SynchronousIntegrator(FS, cfg)
    due_every = max(1, int(round(cfg.evaluate_every_s / HOP_S)))
    last = None

    def node_update(w: int, window: Window) -> object:
        return node.update(window, rpm / 60.0, cfg)

    def one_shot_update(w: int, window: Window) -> object:
        nonlocal last
        fresh = one_shot.update(window.samples, rpm / 60.0, start_sample=window.start_sample,
                                evaluate=w % due_every == 0)
        last = fresh if fresh is not None else last
        return last

    timed: dict[str, tuple[list, list, list]] = {name: ([], [], []) for name in schedules}
    updates = {'node': node_update, 'one shot': one_shot_update}
    for w in range(n_windows):
        window = Window(samples=x[w * hop:w * hop + win], stamp_ns=0, fs_hz=FS, index=w,
                        start_sample=w * hop)
        for name in (schedules if w % 2 else schedules[::-1]):
            times, cpu, verdicts = timed[name]
            c0 = time.thread_time()
            t0 = time.perf_counter()
            r = updates[name](w, window)
            times.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
            verdicts.append((r.fault_detected, r.kind, None, None, r.h_estimate))
    return [Run(f'integration, {name}', np.array(t[1:]), np.array(c[1:]), t[0],
                [0] * n_windows, v) for name, (t, c, v) in timed.items()]


#: Issue 12, target 2: the whole window as diag_node runs it, p95 on one core.
WINDOW_TARGET_S = 0.025


def node_windows(x: np.ndarray, n_windows: int, cfg, rpm: float, pace: str | None = None
                 ) -> tuple[Run, Run, Run]:
    """Diagnose and integrate consecutive windows as diag_node does, timing each part.

    Per window: the streaming diagnosis (VMD state carried as ``diag_node._warm_state``
    carries it) and then the node's integration (:class:`~gear_diag_node.streaming.
    WindowIntegration`, the detection spread over its steps), both with the node's
    settings (``config/diag.yaml``), in a worker thread as in the node (whose allocations
    go to a malloc arena of their own, see :mod:`gear_msgs_py.allocator`). Returns the runs
    of the diagnosis, the integration and their sum per window (the first window left out,
    as everywhere here).

    ``pace``: None runs the windows back to back; ``'sleep'`` or ``'spin'`` starts window w
    at w * hop_s (as the node receives them) and waits for that instant by sleeping (the
    core idles) or by spinning (it stays busy).
    """
    import threading

    out: list[tuple[Run, Run, Run]] = []
    worker = threading.Thread(
        target=lambda: out.append(_node_windows(x, n_windows, cfg, rpm, pace)))
    worker.start()
    worker.join()
    return out[0]


def _wait_until(deadline: float, pace: str) -> None:
    """Return at ``deadline`` (perf_counter s): asleep (``'sleep'``) or busy (``'spin'``)."""
    if pace == 'sleep':
        time.sleep(max(0.0, deadline - time.perf_counter()))
        return
    while time.perf_counter() < deadline:
        pass


def _node_windows(x: np.ndarray, n_windows: int, cfg, rpm: float, pace: str | None = None
                  ) -> tuple[Run, Run, Run]:
    from gear_diag_node.dsp.pipeline import diagnose
    from gear_diag_node.streaming import Window, WindowIntegration

    icfg = node_integration_config()
    win, hop = int(WINDOW_S * FS), int(HOP_S * FS)
    integration = WindowIntegration()
    state = None
    parts: dict[str, tuple[list, list]] = {k: ([], []) for k in ('diagnosis', 'integration')}
    verdicts = []
    start = time.perf_counter()
    for w in range(n_windows):
        if pace is not None:
            _wait_until(start + w * HOP_S, pace)
        seg = x[w * hop:w * hop + win]
        c0, t0 = time.thread_time(), time.perf_counter()
        d = diagnose(seg, cfg, warm_start=state.shifted(hop) if state is not None else None)
        c1, t1 = time.thread_time(), time.perf_counter()
        window = Window(samples=seg, stamp_ns=0, fs_hz=FS, index=w, start_sample=w * hop)
        r = integration.update(window, rpm / 60.0, icfg)
        c2, t2 = time.thread_time(), time.perf_counter()
        state = d.vmd_warm_start
        parts['diagnosis'][0].append(t1 - t0)
        parts['diagnosis'][1].append(c1 - c0)
        parts['integration'][0].append(t2 - t1)
        parts['integration'][1].append(c2 - c1)
        verdicts.append((d.fault_detected, d.fault_kind, r.fault_detected, r.h_estimate))
    runs = [Run(f'window: {k}', np.array(t[1:]), np.array(c[1:]), t[0], [0] * n_windows,
                verdicts) for k, (t, c) in parts.items()]
    total = Run('window: total', runs[0].times + runs[1].times, runs[0].cpu + runs[1].cpu,
                runs[0].first_s + runs[1].first_s, [0] * n_windows, verdicts)
    return runs[0], runs[1], total


def show_node_windows(x: np.ndarray, n_windows: int, rpm: float, paced: bool = False) -> None:
    """Print p50 / p95 / max of each part and of the whole window against the 25-ms target.

    For the node's default configuration (``config/diag.yaml`` as shipped: its ``chain``),
    which is what the target is about, then for the paper's chain; with ``paced``, then the
    shipped chain paced at ``hop_s`` with the core idle, and busy, between windows.
    """
    from gear_diag_node.parameters import config_from_parameter_file, default_config_path

    shipped = config_from_parameter_file(default_config_path(), fs_hz=FS, rpm=rpm)
    runs = [(shipped, f'default chain ({shipped.chain}), back to back', None)]
    if shipped.chain != 'paper':
        runs.append((shipped.replace(chain='paper'), 'chain: paper, back to back', None))
    if paced:
        runs += [(shipped, f'default chain, a window every {HOP_S:g} s, idle between '
                  f'(time.sleep: as the node)', 'sleep'),
                 (shipped, f'default chain, a window every {HOP_S:g} s, busy between (spin)',
                  'spin')]
    for cfg, label, pace in runs:
        print(f'   {label}:')
        _show_node_windows(x, n_windows, cfg, rpm, pace)


def _show_node_windows(x: np.ndarray, n_windows: int, cfg, rpm: float,
                       pace: str | None = None) -> None:
    for r in node_windows(x, n_windows, cfg, rpm, pace):
        c95 = np.percentile(r.cpu, 95)
        text = (f'{r.label:22s} n={r.times.size:3d}  p50 {np.percentile(r.times, 50) * 1e3:6.1f}'
                f'  p95 {np.percentile(r.times, 95) * 1e3:6.1f}  max {r.times.max() * 1e3:6.1f} '
                f'ms  cpu p50 {np.percentile(r.cpu, 50) * 1e3:6.1f} p95 {c95 * 1e3:6.1f} max '
                f'{r.cpu.max() * 1e3:6.1f} ms')
        if r.label.endswith('total'):
            wall95 = np.percentile(r.times, 95)
            text += (f'; target p95 <= {WINDOW_TARGET_S * 1e3:.0f} ms: wall '
                     f'{"met" if wall95 <= WINDOW_TARGET_S else "MISSED"}, thread CPU '
                     f'{"met" if c95 <= WINDOW_TARGET_S else "MISSED"}; last verdict '
                     f'{r.verdicts[-1]}')
        print(text, flush=True)


def show_integration_pair(x: np.ndarray, n_windows: int, rpm: float,
                          stream: Run | None) -> None:
    """The node's schedule alone (the target), then beside the one-shot one (the ratio)."""
    show_integration(integration_costs(x, n_windows, rpm, ('node',))[0], stream)
    node, whole = integration_costs(x, n_windows, rpm)
    print('   interleaved with the one-shot schedule (shared caches: both slower):')
    show_integration(node, None)
    show_integration(whole, None)
    print(f'   node / one shot: thread CPU mean {np.mean(node.cpu) / np.mean(whole.cpu):.2f}, '
          f'p95 {np.percentile(node.cpu, 95) / np.percentile(whole.cpu, 95):.2f}, max '
          f'{np.max(node.cpu) / np.max(whole.cpu):.2f}', flush=True)


def show_integration(r: Run, stream: Run | None) -> None:
    p50, p95 = np.percentile(r.times, 50), np.percentile(r.times, 95)
    c50, c95 = np.percentile(r.cpu, 50), np.percentile(r.cpu, 95)
    c_mean, c_max = float(np.mean(r.cpu)), float(np.max(r.cpu))
    last = r.verdicts[-1]
    # The detection is re-run once per integration_evaluate_s, spread over EVALUATION_STEPS
    # windows (one detector of one shaft per window, tsa.SynchronousIntegrator.update): every
    # window pays the averaging and at most one step, so p95 and max are such windows.
    def met(value: float) -> str:
        return 'met' if value <= 5e-3 else 'MISSED'

    text = (f'{r.label:22s} n={r.times.size:3d}  p50 {p50 * 1e3:6.1f}  p95 {p95 * 1e3:6.1f} ms'
            f'  cpu p50 {c50 * 1e3:6.1f} p95 {c95 * 1e3:6.1f} max {c_max * 1e3:6.1f} mean '
            f'{c_mean * 1e3:6.1f} ms  first {r.first_s * 1e3:6.0f} ms; target <= 5 ms per '
            f'window: thread CPU mean {met(c_mean)}, p50 {met(c50)}, p95 '
            f'{met(c95)}, max {met(c_max)}; after {len(r.verdicts)} windows: '
            f'detected {last[0]}, {last[1]}, H {last[4]}')
    if stream is not None:
        text += (f'; integration / streaming diagnosis p50: wall '
                 f'{p50 / np.percentile(stream.times, 50):.3f}, cpu '
                 f'{c50 / np.percentile(stream.cpu, 50):.3f}')
    print(text, flush=True)


TRUTH = {(): (False, 'healthy', None), (0,): (True, 'single_tooth', None),
         (0, 1): (True, 'double_tooth', 0), (0, 2): (True, 'double_tooth', 1),
         (0, 3): (True, 'double_tooth', 2)}


def main() -> None:
    from gear_diag_node.dsp import fft

    fft.use_scipy()  # as diag_node does at start-up
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--windows', type=int, default=12)
    parser.add_argument('--rpm', type=float, default=1500.0)
    parser.add_argument('--noise', type=float, default=0.5,
                        help='simulated sensor noise std, m/s^2 (the signal rms is ~155)')
    parser.add_argument('--agreement', action='store_true',
                        help='also healthy, single and H = 0, 2 simulations (agreement only)')
    parser.add_argument('--integration-windows', type=int, default=40,
                        help='windows for the integration cost (part 3)')
    parser.add_argument('--integration-only', action='store_true',
                        help='only part 3 (no VMD runs)')
    parser.add_argument('--node-windows-only', action='store_true',
                        help='only part 4 (the whole window as diag_node runs it)')
    parser.add_argument('--paced', action='store_true',
                        help='part 4 also paced at hop_s, the core idle / busy between windows')
    args = parser.parse_args()
    # The nodes' allocator setting (gear_msgs_py.allocator; GEAR_MALLOC_TUNING=0 keeps glibc's
    # defaults, as bench/bench_allocator.py does for its other arm).
    from gear_msgs_py.allocator import retain_freed_memory

    tuned = retain_freed_memory()
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass
    from gear_diag_node.parameters import config_from_parameter_file, default_config_path

    # This bench measures the tracking VMD of the paper's chain (`chain: paper`).
    node_cfg = config_from_parameter_file(default_config_path(), fs_hz=FS, rpm=args.rpm,
                                          chain='paper')
    offline_cfg = node_cfg  # the same file; offline never warm-starts, so it stays converged
    n = args.windows
    duration = WINDOW_S + HOP_S * (n - 1) + 0.01
    print(f'fs {FS:.0f} Hz, window {WINDOW_S} s ({int(WINDOW_S * FS)} samples), hop {HOP_S} s, '
          f'{n} windows, pinion {args.rpm:g} rpm, one core '
          f'(cpu {sorted(os.sched_getaffinity(0))})')
    print(f'streaming (diag.yaml): warm start ({node_cfg.vmd_warm_modes} modes), '
          f'<= {node_cfg.vmd_warm_max_iter} sweeps, '
          f'stop at u_diff <= {node_cfg.vmd_warm_rel_tol:g} N rms^2; converged: cold, '
          f'<= {offline_cfg.vmd_max_iter} sweeps, u_diff <= {offline_cfg.vmd_tol:g} (m/s^2)^2')

    print('load average (1, 5, 15 min) at start: {:.2f} {:.2f} {:.2f} (2 cores: above ~1 the '
          'wall times include other processes)'.format(*os.getloadavg()))
    allocator = 'the nodes (retain_freed_memory)' if tuned else 'glibc defaults'
    print(f'allocator: {allocator}')
    n_int = max(2, args.integration_windows)
    x_int = simulated((0, 2), WINDOW_S + HOP_S * (n_int - 1) + 0.01, args.rpm, args.noise)
    if args.integration_only:
        print(f'-- synchronous averages across windows, simulator H = 1, noise {args.noise:g}')
        show_integration_pair(x_int, n_int, args.rpm, None)
        return
    if args.node_windows_only:
        print(f'-- the whole window as diag_node runs it, simulator H = 1, {n_int} windows')
        show_node_windows(x_int, n_int, args.rpm, args.paced)
        return
    print(f'-- simulator (gear_sim_node.model.simulate), noise {args.noise:g} m/s^2')
    cases = [(0, 2)] + ([(), (0,), (0, 1), (0, 3)] if args.agreement else [])
    stream_h1: Run | None = None
    agree_total = [0, 0]
    for spalled in cases:
        x = simulated(spalled, duration, args.rpm, args.noise)
        name = f'spalled {list(spalled)}'
        ref = run(f'converged {name}', x, n, offline_cfg, streaming=False)
        stream = run(f'streaming {name}', x, n, node_cfg, streaming=True)
        show(ref, truth=TRUTH[spalled])
        show(stream, ref, truth=TRUTH[spalled])
        if spalled == (0, 2):
            show_stages(ref)
            show_stages(stream)
            stream_h1 = stream
            shifted = node_cfg.replace(vmd_warm_modes='shifted', vmd_warm_max_iter=40,
                                       vmd_warm_rel_tol=2e-6)
            show(run('warm shifted modes 40', x, n, shifted, streaming=True), ref,
                 truth=TRUTH[spalled])
        agree_total[0] += sum(same(a, b)
                              for a, b in zip(stream.verdicts, ref.verdicts, strict=True))
        agree_total[1] += len(ref.verdicts)
        if spalled == (0, 2):
            wall, cpu = np.percentile(stream.times, 95), np.percentile(stream.cpu, 95)
            print(f'   p95 ratio converged/streaming '
                  f'{np.percentile(ref.times, 95) / wall:5.2f}; target p95 <= '
                  f'{HOP_S / 2 * 1e3:.0f} ms (2x headroom): wall {wall * 1e3:.0f} ms '
                  f'{"met" if wall <= HOP_S / 2 else "MISSED"}, thread CPU {cpu * 1e3:.0f} ms '
                  f'{"met" if cpu <= HOP_S / 2 else "MISSED"} (load average '
                  f'{os.getloadavg()[0]:.2f})')
    print(f'   streaming agrees with converged in {agree_total[0]}/{agree_total[1]} windows')
    print(f'-- synchronous averages across windows (diag_node), same simulation, {n_int} windows')
    show_integration_pair(x_int, n_int, args.rpm, stream_h1)
    print(f'-- the whole window as diag_node runs it (streaming diagnosis, then the '
          f'integration), same simulation, {n_int} windows')
    show_node_windows(x_int, n_int, args.rpm, args.paced)

    print('-- synthetic double spall (H = 1)')
    x = synthetic(duration, args.rpm)
    truth = TRUTH[(0, 2)]
    ref = run('converged', x, n, offline_cfg, streaming=False)
    show(ref, truth=truth)
    show(run('streaming', x, n, node_cfg, streaming=True), ref, truth=truth)
    show(run('cold tol 1e-6', x, n, offline_cfg.replace(vmd_tol=1e-6), streaming=False), ref,
         truth=truth)
    show(run('fk', x, n, offline_cfg.replace(method='fk'), streaming=False), truth=truth)
    print('load average at end: {:.2f} {:.2f} {:.2f}'.format(*os.getloadavg()))


if __name__ == '__main__':
    main()
