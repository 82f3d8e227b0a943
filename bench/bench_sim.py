"""Real-time factor of the gear model and its speed against scipy.integrate.solve_ivp.

Pinned to one core. Prints

* the real-time factor of the full model at 65,536 Hz (simulated seconds per wall-clock second
  and per second of CPU time of the simulating thread; best of three interleaved 2 s runs, the
  machine being shared), with the acquisition anti-alias filter on (the default) and off;
* where the time of one 2 s run goes (filter on): the integrator kernel, k_m per step, the
  excitation, the anti-alias treatment of the jumps, and the rest (glue), from cProfile's own
  time of those functions (best of three runs; the profiler adds a little to the glue);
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
from gear_sim_node.model.kernels import KERNELS


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def _pin_one_core() -> int:
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    return cpu


def real_time_factors(configs: dict[str, SimConfig], seconds: float, repeats: int = 3
                      ) -> dict[str, tuple[float, float]]:
    """Best-of-``repeats`` RTF per configuration, the runs interleaved: (by wall-clock time,
    by the CPU time of this thread, which other load on the shared machine inflates less)."""
    for cfg in configs.values():
        simulate(cfg.replace(duration_s=0.01))  # numba cache load, TVMS and table caches
    wall = dict.fromkeys(configs, math.inf)
    cpu = dict.fromkeys(configs, math.inf)
    for _ in range(repeats):
        for name, cfg in configs.items():
            t0, c0 = time.perf_counter(), time.thread_time()
            simulate(cfg.replace(duration_s=seconds))
            wall[name] = min(wall[name], time.perf_counter() - t0)
            cpu[name] = min(cpu[name], time.thread_time() - c0)
    return {name: (seconds / wall[name], seconds / cpu[name]) for name in configs}


#: Parts of a run for the breakdown: compiled function names (module file, function).
_STAGES = {'integrator kernel': ('_integrator_kernels.py', 'advance_steps'),
           'k_m per step': ('_stiffness_kernels.py', 'step_values'),
           'excitation': ('_excitation_kernels.py', 'harmonic_recurrence'),
           'anti-alias jumps': ('_antialias_kernels.py', 'add_jump_residuals')}


def stage_times(cfg: SimConfig, seconds: float, repeats: int = 3) -> dict[str, float]:
    """Own time of each part of :data:`_STAGES` in one run of ``seconds`` (s), and 'total'.

    Best of ``repeats`` profiled runs by total; 'glue' is the total less the parts.
    """
    simulate(cfg.replace(duration_s=0.01))
    module = KERNELS.module_name()
    best: dict[str, float] | None = None
    for _ in range(repeats):
        prof = cProfile.Profile()
        t0 = time.thread_time()
        prof.enable()
        simulate(cfg.replace(duration_s=seconds))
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
    rtf = real_time_factors({'on': cfg, 'off': cfg.replace(anti_alias=False)}, 2.0)
    how = 'ahead-of-time module' if KERNELS.source == 'compiled' else 'numba JIT'
    print(f'kernels: {KERNELS.source} ({how}; '
          f'GEAR_KERNELS={os.environ.get("GEAR_KERNELS", "auto")})')
    for key, label in (('on', 'on (default)'), ('off', 'off')):
        print(f'real-time factor, full model, anti-alias filter {label}: {rtf[key][0]:.1f}x '
              f'wall clock, {rtf[key][1]:.1f}x CPU time')
    parts = stage_times(cfg, 2.0)
    total = parts.pop('total')
    print(f'one 2 s run (filter on, profiled): {total * 1e3:.1f} ms of CPU; '
          + ', '.join(f'{label} {v * 1e3:.1f} ms' for label, v in parts.items())
          + f'; the kernel {parts["integrator kernel"] / (2.0 * cfg.fs_hz) * 1e9:.0f} ns per '
          f'step; 500x real time would leave {2.0 / 500 * 1e3:.0f} ms for the whole run')
    for sub in (1, 2):
        a = simulate(cfg.replace(duration_s=0.5, substeps=sub)).a_py
        b = simulate(cfg.replace(duration_s=0.5, substeps=2 * sub)).a_py
        print(f'convergence (filter on): substeps {sub} -> {2 * sub}: RMS change '
              f'{100 * _rel(a, b):.3f} %')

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
