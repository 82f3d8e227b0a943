"""Real-time factor of the gear model and its speed against scipy.integrate.solve_ivp.

Pinned to one core. Prints

* the real-time factor through the paths ``gear-sim synth`` (:func:`simulate`) and
  ``sim_node`` (:meth:`Simulator.step` in its 4096-sample chunks, with sensor noise) take, by
  default (the periodic steady state, its table built in every run: the cache is cleared)
  and integrating every sample (``periodic_steady_state=False``), side by side: 2 s and 60 s
  of 1500 rpm and of 1487.3 rpm (a revolution that is no whole number of samples), best of
  three interleaved runs, CPU time of the thread; and how far the default's output is from
  the integration's (relative RMS over the run);
* the real-time factor of the integration of every sample at 65,536 Hz (simulated seconds per
  wall-clock second and per second of CPU time of the simulating thread; best of three
  interleaved 2 s runs, the machine being shared), with the acquisition anti-alias filter on
  (the default) and off;
* where the time of one 2 s integration goes (filter on): the integrator kernel, k_m per step,
  the excitation, the anti-alias treatment of the jumps, and the rest (glue), from cProfile's
  own time of those functions (best of three runs; the profiler adds a little to the glue);
* convergence: the RMS change of the output when the step is halved (1 -> 2 -> 4 steps per
  sample, anti-alias filter on);
* ours against solve_ivp at matched accuracy. solve_ivp integrates the bare ODE and samples
  it, so this comparison runs both without the anti-alias filter (``anti_alias=False``): the
  same k_m(theta), excitation and matrices, from the same settled state; the reference is our
  integrator with 8 steps per sample. solve_ivp's tolerance is tightened until its error is at
  most ours; both are timed here, in one run.

    .venv/bin/python bench/bench_sim.py
"""

from __future__ import annotations

import copy
import cProfile
import math
import os
import pstats
import time

import numpy as np
from scipy.integrate import solve_ivp

from gear_sim_node.model import SimConfig, Simulator, simulate
from gear_sim_node.model import simulator as simulator_module
from gear_sim_node.model.kernels import KERNELS


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def _pin_one_core() -> int:
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    return cpu


def real_time_factors(configs: dict[str, SimConfig], seconds: float, repeats: int = 3
                      ) -> dict[str, tuple[float, float]]:
    """Best-of-``repeats`` RTF of the integration of every sample per configuration, the runs
    interleaved: (by wall-clock time, by the CPU time of this thread, which other load on the
    shared machine inflates less)."""
    for cfg in configs.values():
        # numba cache load, TVMS and table caches
        simulate(cfg.replace(duration_s=0.01), periodic_steady_state=False)
    wall = dict.fromkeys(configs, math.inf)
    cpu = dict.fromkeys(configs, math.inf)
    for _ in range(repeats):
        for name, cfg in configs.items():
            t0, c0 = time.perf_counter(), time.thread_time()
            simulate(cfg.replace(duration_s=seconds), periodic_steady_state=False)
            wall[name] = min(wall[name], time.perf_counter() - t0)
            cpu[name] = min(cpu[name], time.thread_time() - c0)
    return {name: (seconds / wall[name], seconds / cpu[name]) for name in configs}


#: Parts of a run for the breakdown: compiled function names (module file, function).
_STAGES = {'integrator kernel': ('_integrator_kernels.py', 'advance_steps'),
           'k_m per step': ('_stiffness_kernels.py', 'step_values'),
           'excitation': ('_excitation_kernels.py', 'harmonic_recurrence'),
           'anti-alias jumps': ('_antialias_kernels.py', 'add_jump_residuals')}


def path_times(cfg: SimConfig, seconds: float, repeats: int = 3) -> dict[str, float]:
    """CPU seconds of ``seconds`` of signal through the paths of synth and sim_node.

    Keys ``synth`` / ``synth, integrated`` (:func:`simulate`), ``sim_node`` / ``sim_node,
    integrated`` (:meth:`Simulator.step` in chunks of 4096 samples, as config/sim.yaml
    ships: no sensor noise) and ``sim_node + noise`` (5 m/s^2 of sensor noise), by default
    and with ``periodic_steady_state=False``; best of ``repeats`` interleaved runs, the
    periodic steady state's table built in each (its cache cleared).
    """
    chunk = 4096
    n_chunks = int(round(seconds * cfg.fs_hz)) // chunk

    def synth(periodic: bool) -> None:
        simulate(cfg.replace(duration_s=seconds), periodic_steady_state=periodic)

    def stream(config: SimConfig, periodic: bool) -> None:
        sim = Simulator(config, periodic_steady_state=periodic)
        for _ in range(n_chunks):
            sim.step(chunk)

    def sim_node(periodic: bool) -> None:
        stream(cfg, periodic)

    def sim_node_noise(periodic: bool) -> None:
        stream(cfg.replace(noise_std_ms2=5.0, seed=1), periodic)

    runs = {'synth': (synth, True), 'synth, integrated': (synth, False),
            'sim_node': (sim_node, True), 'sim_node, integrated': (sim_node, False),
            'sim_node + noise': (sim_node_noise, True)}
    simulate(cfg.replace(duration_s=0.05))  # kernels and table caches loaded
    best = dict.fromkeys(runs, math.inf)
    for _ in range(repeats):
        for name, (fn, periodic) in runs.items():
            simulator_module._orbit_cached.cache_clear()  # noqa: SLF001 - a cold table
            c0 = time.thread_time()
            fn(periodic)
            best[name] = min(best[name], time.thread_time() - c0)
    return best


def stage_times(cfg: SimConfig, seconds: float, repeats: int = 3) -> dict[str, float]:
    """Own time of each part of :data:`_STAGES` in one integration of ``seconds`` (s), and
    'total'.

    Best of ``repeats`` profiled runs by total; 'glue' is the total less the parts.
    """
    simulate(cfg.replace(duration_s=0.01), periodic_steady_state=False)
    module = KERNELS.module_name()
    best: dict[str, float] | None = None
    for _ in range(repeats):
        prof = cProfile.Profile()
        t0 = time.thread_time()
        prof.enable()
        simulate(cfg.replace(duration_s=seconds), periodic_steady_state=False)
        prof.disable()
        total = time.thread_time() - t0
        stats = pstats.Stats(prof).stats  # (file, line, name) -> (cc, nc, tottime, ...)
        # numba's functions are profiled under their source file; the compiled module's
        # (gear_msgs_py.compiled_kernels) as built-ins '<built-in method <module>.<name>>'.
        parts = {label: sum(v[2] for (f, _, name), v in stats.items()
                            if (f.endswith(file) and name == func)
                            or (f == '~' and name == f'<built-in method {module}.{func}>'))
                 for label, (file, func) in _STAGES.items()}
        parts['glue'] = total - sum(parts.values())
        parts['total'] = total
        if best is None or total < best['total']:
            best = parts
    assert best is not None
    return best


def solve_ivp_run(sim: Simulator, n: int, rtol: float) -> tuple[np.ndarray, float]:
    """a_LOA at the next ``n`` samples of ``sim`` (filter off) by DOP853; (output, seconds)."""
    if sim.lookahead_samples:
        msg = 'solve_ivp integrates the bare ODE: use a Simulator with anti_alias=False'
        raise ValueError(msg)
    model, stiff = sim._model, sim._stiffness  # noqa: SLF001
    cfg = sim.config
    omega = cfg.rpm * math.pi / 30.0
    theta0 = sim.pinion_angle_rad
    excit = sim._excitations  # noqa: SLF001
    f0 = model.static_force(cfg.input_torque_nm, cfg.load_torque_nm)
    b_g, b_f = model.input_vectors()
    a_cache: dict[float, np.ndarray] = {}

    def excitation(theta: float) -> tuple[float, float]:
        e = de = 0.0
        for part in excit:
            ei, dei = part.displacement(np.array([theta]), np.array([omega]))
            e += float(ei[0])
            de += float(dei[0])
        return e, de

    def rhs(t: float, s: np.ndarray) -> np.ndarray:
        theta = theta0 + omega * t
        k = float(stiff.evaluate(theta))
        a = a_cache.get(k)
        if a is None:
            a = model.system_matrix(k)
            if len(a_cache) < 200000:
                a_cache[k] = a
        e, de = excitation(theta)
        c = float(model.mesh_damping(k))
        return a @ s + b_g * (k * e + c * de) + b_f * f0

    t_eval = np.arange(n) / cfg.fs_hz
    s0 = sim._state.copy()  # noqa: SLF001
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), s0, method='DOP853', t_eval=t_eval, rtol=rtol,
                    atol=rtol * 1e-9)
    elapsed = time.perf_counter() - t0
    # Output equation: the model's own row of a_LOA over [state, e, e', F_0].
    out = np.empty(n)
    for i, t in enumerate(t_eval):
        theta = theta0 + omega * t
        e, de = excitation(theta)
        _, c_x = model.augmented(float(stiff.evaluate(theta)))
        out[i] = c_x @ np.concatenate([sol.y[:, i], [e, de, f0]])
    return out, elapsed


def main() -> None:
    cpu = _pin_one_core()
    cfg = SimConfig(rpm=1500.0, spalled_teeth=(0, 2))
    print(f'1500 rpm, teeth 0 and 2 spalled, 65,536 Hz, pinned to CPU {cpu}')
    simulate(cfg.replace(duration_s=0.05))  # loads the kernels
    how = 'ahead-of-time module' if KERNELS.source == 'compiled' else 'numba JIT'
    print(f'kernels: {KERNELS.source} ({how}; '
          f'GEAR_KERNELS={os.environ.get("GEAR_KERNELS", "auto")})')
    for rpm in (1500.0, 1487.3):
        at = cfg.replace(rpm=rpm)
        for seconds in (2.0, 60.0):
            t = path_times(at, seconds)
            print(f'{rpm:g} rpm, {seconds:g} s, real-time factor (CPU time): '
                  + ', '.join(f'{name} {seconds / v:.0f}x' for name, v in t.items())
                  + f'; by default / integrated: synth {t["synth, integrated"] / t["synth"]:.1f}'
                  f'x, sim_node {t["sim_node, integrated"] / t["sim_node"]:.1f}x faster')
        for teeth in ((0, 2), ()):
            run = at.replace(spalled_teeth=teeth, duration_s=2.0)
            gap = _rel(simulate(run).a_py, simulate(run, periodic_steady_state=False).a_py)
            print(f'  periodic steady state vs integration, {rpm:g} rpm, spalled teeth '
                  f'{list(teeth)}: relative RMS {gap:.1e} over 2 s')
    rtf = real_time_factors({'on': cfg, 'off': cfg.replace(anti_alias=False)}, 2.0)
    for key, label in (('on', 'on (default)'), ('off', 'off')):
        print(f'real-time factor, integration of every sample, anti-alias filter {label}: '
              f'{rtf[key][0]:.1f}x wall clock, {rtf[key][1]:.1f}x CPU time')
    parts = stage_times(cfg, 2.0)
    total = parts.pop('total')
    print(f'one 2 s integration (filter on, profiled): {total * 1e3:.1f} ms of CPU; '
          + ', '.join(f'{label} {v * 1e3:.1f} ms' for label, v in parts.items())
          + f'; the kernel {parts["integrator kernel"] / (2.0 * cfg.fs_hz) * 1e9:.0f} ns per '
          'step')
    for sub in (1, 2):
        for periodic in (True, False):
            a = simulate(cfg.replace(duration_s=0.5, substeps=sub),
                         periodic_steady_state=periodic).a_py
            b = simulate(cfg.replace(duration_s=0.5, substeps=2 * sub),
                         periodic_steady_state=periodic).a_py
            label = 'periodic steady state' if periodic else 'integration'
            print(f'convergence (filter on, {label}): substeps {sub} -> {2 * sub}: RMS '
                  f'change {100 * _rel(a, b):.3f} %')

    bare = cfg.replace(anti_alias=False)
    print('ours vs solve_ivp: both without the anti-alias filter (solve_ivp integrates the '
          'bare ODE); reference = ours, 8 steps per sample')
    n = int(0.02 * cfg.fs_hz)
    base = Simulator(bare)
    ref = Simulator(bare.replace(substeps=8)).step(n)
    copy.deepcopy(base).step(n)  # warm-up (numba specialisation for the copied arrays)
    t_ours = math.inf
    for _ in range(3):
        ours_sim = copy.deepcopy(base)
        t0 = time.perf_counter()
        ours = ours_sim.step(n)
        t_ours = min(t_ours, time.perf_counter() - t0)
    err_ours = _rel(ours, ref)
    print(f'ours (1 step/sample): {n} samples in {t_ours * 1e3:.2f} ms, error vs reference '
          f'{100 * err_ours:.3f} %')
    for rtol in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6):
        out, t_ivp = solve_ivp_run(copy.deepcopy(base), n, rtol)
        err = _rel(out, ref)
        print(f'solve_ivp DOP853 rtol={rtol:g}: {t_ivp:.2f} s, error vs reference '
              f'{100 * err:.3f} %')
        if err <= err_ours:
            print(f'solve_ivp / ours at matched accuracy: {t_ivp / t_ours:.0f}x slower')
            break
    else:
        print(f'solve_ivp did not reach our accuracy; at rtol=1e-6 it is '
              f'{t_ivp / t_ours:.0f}x slower and still less accurate')


if __name__ == '__main__':
    main()
