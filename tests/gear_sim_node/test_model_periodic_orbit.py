"""The periodic steady state (model/periodic_orbit.py) against the integration of every sample.

The simulator reads a constant operating point's output from one tabulated revolution
(``periodic_steady_state``, the default); these tests hold it to what integrating every sample
gives, at speeds whose revolution is and is not a whole number of samples, with spalls and
the model's extensions, at any chunking, and across run-time changes, where the integrator
takes over and hands back.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_sim_node.model import ExtensionParams, SimConfig, Simulator, simulate
from gear_sim_node.model.periodic_orbit import PeriodicOrbit, tabulate_orbit
from gear_sim_node.model.simulator import ORBIT_SETTLE_S, RAMP_S

FS = 65536


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


def _both(cfg: SimConfig, n: int) -> tuple[np.ndarray, np.ndarray]:
    steady = Simulator(cfg)
    assert steady.periodic_steady_state is False  # decided at the first step
    a = steady.step(n)
    assert steady.periodic_steady_state
    return a, Simulator(cfg, periodic_steady_state=False).step(n)


# Measured (2026-12-24): 1.1-1.8e-4 with spalls (the integrator's own dependence on where
# the pits' edges fall between samples), 9e-6 healthy.
@pytest.mark.parametrize(('rpm', 'teeth', 'extensions', 'bound'), [
    (1500.0, (0, 2), {}, 3e-4),
    (1487.3, (0, 2), {}, 3e-4),
    (900.0, (), {}, 3e-5),
    (4321.0, (3,), {}, 3e-4),
    (1487.3, (0, 2), {'speed_fluctuation': 0.01}, 3e-4),
    (2000.0, (0, 1), {'te_harmonics_m': (2e-6, 1e-6), 'runout_modulation': 0.2,
                      'eccentricity_m': 5e-6}, 3e-4),
])
def test_the_periodic_steady_state_is_the_integration(rpm, teeth, extensions, bound):
    cfg = SimConfig(rpm=rpm, spalled_teeth=teeth, extensions=ExtensionParams(**extensions))
    a, b = _both(cfg, 2 * FS)
    assert _rel(a, b) < bound
    # Not only on average: every revolution, every spall's impulse.
    per_rev = int(60.0 / rpm * FS)
    worst = max(_rel(a[i:i + per_rev], b[i:i + per_rev]) for i in range(0, 2 * FS - per_rev,
                                                                         per_rev))
    assert worst < 2 * bound


def test_a_healthy_pair_gets_no_once_per_turn_content_from_the_table():
    # The table spans one revolution; an error that repeats with it would put lines at the
    # pinion's orders, the spall's signature. Healthy: the shaft sidebands of the mesh
    # harmonics stay 1000x below those of a spalled pair (the integration: > 1e6x).
    spectra = {}
    for teeth in ((), (0, 1)):
        a = simulate(SimConfig(spalled_teeth=teeth, duration_s=1.0)).a_py
        spectra[teeth] = np.abs(np.fft.rfft(a * np.hanning(FS))) / FS
    for line in (375, 425, 775, 825, 1175, 1225):
        assert spectra[(0, 1)][line] > 1000 * spectra[()][line]


def test_every_chunking_gives_the_same_samples_and_noise_stays_seeded():
    cfg = SimConfig(rpm=1487.3, spalled_teeth=(0, 2), noise_std_ms2=2.0, seed=5)
    whole = Simulator(cfg).step(3 * FS)
    sim = Simulator(cfg)
    rng = np.random.default_rng(1)
    parts, done = [], 0
    while done < 3 * FS:
        n = min(int(rng.integers(1, 20000)), 3 * FS - done)
        parts.append(sim.step(n))
        done += n
    # Up to the rounding of the running angle, which each chunk restarts (1e-13 of a pitch at
    # this speed, whose revolution is no whole number of samples).
    scale = np.max(np.abs(whole))
    assert np.max(np.abs(np.concatenate(parts) - whole)) <= 1e-9 * scale
    # The same config by the one-shot path (gear-sim synth) is the same stream.
    assert np.max(np.abs(simulate(cfg.replace(duration_s=3.0)).a_py - whole)) <= 1e-9 * scale


def test_a_change_goes_through_the_integrator_and_settles_back():
    cfg = SimConfig(rpm=1500.0, spalled_teeth=(0, 2))
    steady, integrated = Simulator(cfg), Simulator(cfg, periodic_steady_state=False)
    out: dict[str, list[np.ndarray]] = {'steady': [], 'integrated': []}

    def run(n: int) -> None:
        out['steady'].append(steady.step(n))
        out['integrated'].append(integrated.step(n))

    run(FS // 2)
    assert steady.periodic_steady_state
    for sim in (steady, integrated):
        sim.update(rpm=2400.0, spalled_teeth=(0, 3))
    assert not steady.periodic_steady_state
    run(int((RAMP_S + 0.005) * FS))  # inside the ramp and the settling after it
    assert not steady.periodic_steady_state
    run(int(ORBIT_SETTLE_S * FS) + 100)
    run(FS // 2)
    assert steady.periodic_steady_state
    a, b = (np.concatenate(out[k]) for k in ('steady', 'integrated'))
    assert _rel(a, b) < 3e-4
    # No step at the hand-overs: sample to sample, the two streams stay as close as in steady
    # operation.
    scale = np.sqrt(np.mean(b ** 2))
    assert np.max(np.abs(a - b)) < 0.02 * scale
    assert steady.current_rpm == integrated.current_rpm == 2400.0


def test_a_noise_change_keeps_the_table():
    sim = Simulator(SimConfig(rpm=1500.0))
    sim.step(1000)
    sim.update(noise_std_ms2=3.0)
    assert sim.periodic_steady_state
    assert np.std(sim.step(FS) - Simulator(SimConfig(rpm=1500.0)).step(1000 + FS)[1000:]) \
        == pytest.approx(3.0, rel=0.02)


def test_the_start_transient_is_integrated_when_settle_s_asks_to_see_it():
    cfg = SimConfig(rpm=1500.0, spalled_teeth=(0, 2), settle_s=0.0)
    sim = Simulator(cfg)
    first = sim.step(int(ORBIT_SETTLE_S * FS))
    assert not sim.periodic_steady_state
    assert np.array_equal(first, Simulator(cfg, periodic_steady_state=False)
                          .step(first.shape[0]))
    sim.step(10)
    assert sim.periodic_steady_state


def test_without_the_anti_alias_filter_every_sample_is_integrated():
    # The bare samples a(nT) jump at every contact change: no smooth revolution to tabulate.
    cfg = SimConfig(anti_alias=False)
    sim = Simulator(cfg)
    a = sim.step(FS // 4)
    assert not sim.periodic_steady_state
    assert np.array_equal(a, Simulator(cfg, periodic_steady_state=False).step(FS // 4))


def test_the_step_with_state_angle_and_stiffness_follow_the_integrator():
    cfg = SimConfig(rpm=1487.3, spalled_teeth=(0, 2))
    a, th, k = Simulator(cfg).step_with_state(FS)
    b, th_i, k_i = Simulator(cfg, periodic_steady_state=False).step_with_state(FS)
    assert np.max(np.abs(np.angle(np.exp(1j * (th - th_i))))) < 1e-9
    assert np.max(np.abs(k - k_i) / k_i) < 1e-9


def test_table_inputs_are_checked():
    with pytest.raises(ValueError, match='period_samples'):
        tabulate_orbit(2.0 ** 18, 16, 1e-3, lambda angle, n: np.zeros(n))
    orbit = tabulate_orbit(100.5, 16, 2 * math.pi / 100.5, lambda angle, n: np.zeros(n))
    assert isinstance(orbit, PeriodicOrbit)
    with pytest.raises(ValueError, match='per_sample'):
        orbit.samples(0.0, 0.5, 10)
    with pytest.raises(ValueError, match='turns'):
        orbit.samples(-1.0, 16 / 100.5, 10)
    assert np.array_equal(orbit.samples(3.0, 16 / 100.5, 10), np.zeros(10))


def test_a_healthy_pair_is_tabulated_over_one_pitch_and_stays_mesh_periodic():
    # Every tooth alike, nothing once per turn: the output repeats with the mesh, as the
    # integration of every sample gives it (at 1500 rpm every 4096 samples = 25 pitches).
    from gear_sim_node.model import simulator as simulator_module

    cfg = SimConfig(rpm=1500.0)
    a = Simulator(cfg).step(3 * 4096)
    key = cfg.replace(duration_s=1.0, seed=None)
    assert simulator_module._orbit_cached(key).period_pitches == 1  # noqa: SLF001
    assert np.array_equal(a[:4096], a[4096:8192])
    spalled = simulator_module._orbit_cached(key.replace(spalled_teeth=(0,)))  # noqa: SLF001
    assert spalled.period_pitches == 16
    rippled = key.replace(extensions=ExtensionParams(speed_fluctuation=0.01))
    assert simulator_module._orbit_cached(rippled).period_pitches == 16  # noqa: SLF001
