"""Dynamics (Section 3): convergence, fault signatures, the speed trend of Table 2, streaming."""

from __future__ import annotations

import numpy as np
import pytest

from gear_sim_node.model import (
    ModelConfigError,
    SimConfig,
    Simulator,
    kurtosis,
    rms,
    simulate,
)
from gear_sim_node.model.dynamics import LinearGearModel
from gear_sim_node.model.params import GearPairParams

FS = 65536.0
T_M = 0.0025  # mesh period at 1500 rpm


def _rel_rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def test_static_mesh_force_equals_input_torque_over_base_radius() -> None:
    model = LinearGearModel.from_params(GearPairParams())
    assert model.static_force(23.5, 35.25) == pytest.approx(23.5 / model.r_bp, rel=1e-9)
    # Highest natural frequencies ~ 10-12 kHz (bearing 3.5e9 N/m on 0.676 kg).
    f = model.natural_frequencies_hz(1.7e8)
    assert 3e3 < f[0] < 6e3 and 1.0e4 < f[-1] < 1.5e4


def _full_eq11(pair: GearPairParams, k: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray]:
    """Eq. 11 in x and y (with q for the rotations), written here from the paper, not the
    package: A, B (mesh excitation force u = k e + c e' along the line of action, and F_0),
    and the output a_LOA = cos(phi) x_p'' + sin(phi) y_p'' as C s + D [u, F_0]."""
    m_red = LinearGearModel.from_params(pair)
    phi = np.radians(pair.line_of_action_angle_deg)
    cs, sn = np.cos(phi), np.sin(phi)
    mp, mg = pair.pinion.mass_kg, pair.gear.mass_kg
    kp, kg = pair.pinion.bearing.stiffness_n_per_m, pair.gear.bearing.stiffness_n_per_m
    cp, cg = pair.pinion.bearing.damping_ns_per_m, pair.gear.bearing.damping_ns_per_m
    g = np.array([cs, sn, -cs, -sn, 1.0])
    masses = np.array([mp, mp, mg, mg, m_red.m_e])
    c = float(m_red.mesh_damping(k))
    a = np.zeros((10, 10))
    a[:5, 5:] = np.eye(5)
    a[5:, :5] = -(np.diag([kp, kp, kg, kg, 0.0]) + k * np.outer(g, g)) / masses[:, None]
    a[5:, 5:] = -(np.diag([cp, cp, cg, cg, 0.0]) + c * np.outer(g, g)) / masses[:, None]
    b = np.zeros((10, 2))
    b[5:, 0] = g / masses
    b[9, 1] = 1.0 / m_red.m_e
    out = cs * a[5] + sn * a[6]
    d = np.array([cs * b[5, 0] + sn * b[6, 0], 0.0])
    return a, b, out, d


@pytest.mark.parametrize('phi_deg', [90.0, 20.0, -65.0])
def test_the_three_dof_along_the_line_of_action_have_the_response_of_the_full_eq11(
        phi_deg: float) -> None:
    # Isotropic bearings: the motion across the line of action is never driven, so the
    # integrated [u_p, u_g, q] system has the full model's transfer functions from the mesh
    # excitation force and from F_0 to a_LOA, at every k and frequency (not only at phi = 90).
    pair = GearPairParams(line_of_action_angle_deg=phi_deg)
    model = LinearGearModel.from_params(pair)
    b_g, b_f = model.input_vectors()
    for k in (0.6e8, 1.7e8, 3.1e8):
        a_full, b_full, c_full, d_full = _full_eq11(pair, k)
        a_red, c_red = model.augmented(k)
        n = a_red.shape[0] - 3
        a6 = a_red[:n, :n]
        b6 = np.column_stack([b_g, b_f])
        # Output row of the reduced model: c_red over the states, and the excitation force u
        # enters a_LOA as k e + c e' -> 1/m_p per unit u (the columns of e and e' of c_red).
        c6 = c_red[:n]
        d6 = np.array([c_red[n] / k, 0.0])
        for f_hz in (50.0, 900.0, 4.4e3, 9.3e3, 11.8e3, 30e3):
            s = 2j * np.pi * f_hz
            h_full = c_full @ np.linalg.solve(s * np.eye(10) - a_full, b_full) + d_full
            h_red = c6 @ np.linalg.solve(s * np.eye(n) - a6, b6) + d6
            # Column 0 cancels towards 0 Hz (force through to acceleration, 1/m_p, less the
            # support's reaction): its rounding is that of the 1/m_p term.
            np.testing.assert_allclose(h_red[0], h_full[0], rtol=1e-9, atol=1e-13 * d_full[0])
            np.testing.assert_allclose(h_red[1], h_full[1], rtol=1e-9)


def test_mean_deflection_matches_static_equilibrium() -> None:
    # No excitation: the mean pinion displacement along the line of action (y, Table 1's
    # 90 degrees) equals F_0 / k_b (force balance). The state is [u_p, u_g, q, ...].
    sim = Simulator(SimConfig(pair=GearPairParams(te_amplitude_m=0.0)))
    sim.step(6554)
    y_p = sim._state[0]
    assert y_p == pytest.approx(-695.1 / 3.5e9, rel=0.3)


@pytest.mark.parametrize('teeth', [(), (0, 2)])
def test_halving_the_step_changes_the_output_by_less_than_one_percent(teeth: tuple) -> None:
    cfg = SimConfig(rpm=1500.0, spalled_teeth=teeth, duration_s=0.1)
    a1 = simulate(cfg).a_py
    a2 = simulate(cfg.replace(substeps=2)).a_py
    assert _rel_rms(a1, a2) < 0.01


def _residual(teeth: tuple, rpm: float = 1500.0, duration: float = 0.16) -> np.ndarray:
    healthy = simulate(SimConfig(rpm=rpm, duration_s=duration)).a_py
    return simulate(SimConfig(rpm=rpm, spalled_teeth=teeth, duration_s=duration)).a_py - healthy


def _burst_times(x: np.ndarray, n: int, min_gap_s: float) -> list[float]:
    env = np.convolve(np.abs(x), np.ones(16) / 16, mode='same')
    times: list[float] = []
    for _ in range(n):
        i = int(np.argmax(env))
        times.append(i / FS)
        lo, hi = max(0, i - int(min_gap_s * FS)), i + int(min_gap_s * FS)
        env[lo:hi] = 0.0
    return sorted(times)


@pytest.mark.parametrize('h', [0, 1, 2])
def test_double_spall_gives_two_impulses_per_revolution_h_plus_one_mesh_periods_apart(
        h: int) -> None:
    teeth = (4, 4 + h + 1)
    res = _residual(teeth)
    rev = int(0.04 * FS)
    for r in range(3):
        seg = res[r * rev:(r + 1) * rev]
        first, second = _burst_times(seg, 2, 0.0015)
        assert second - first == pytest.approx((h + 1) * T_M, abs=0.25e-3)
    # The raw signal itself carries the two events: the spalled teeth's mesh windows differ.
    a = simulate(SimConfig(spalled_teeth=teeth, duration_s=0.08)).a_py
    assert np.max(np.abs(res[:len(a)])) > 0.15 * np.max(np.abs(a))


def test_spall_adds_pinion_rotation_sidebands_around_mesh_harmonics() -> None:
    n = int(FS)  # 1 s: 1 Hz resolution
    spec = {}
    for teeth in ((), (0, 1)):
        a = simulate(SimConfig(spalled_teeth=teeth, duration_s=1.0)).a_py
        spec[teeth] = np.abs(np.fft.rfft(a * np.hanning(n))) / n
    f = np.fft.rfftfreq(n, 1 / FS)

    def amp(s: np.ndarray, hz: float) -> float:
        i = int(round(hz))
        return float(s[i - 1:i + 2].max())

    for harmonic in (400.0, 800.0, 1200.0):
        for side in (harmonic - 25.0, harmonic + 25.0):
            assert amp(spec[(0, 1)], side) > 100 * amp(spec[()], side)
            assert amp(spec[(0, 1)], side) > 1e-3 * amp(spec[(0, 1)], harmonic)
    assert f[400] == 400.0


def test_rms_rises_and_kurtosis_falls_with_speed_as_in_table_2() -> None:
    values = [simulate(SimConfig(rpm=rpm, spalled_teeth=(0, 1), duration_s=0.5)).a_py
              for rpm in (1500.0, 3000.0, 4500.0)]
    r = [rms(v) for v in values]
    k = [kurtosis(v) for v in values]
    assert r[0] < r[1] < r[2]
    assert k[0] > k[1] > k[2]


def test_chunked_streaming_equals_one_run() -> None:
    cfg = SimConfig(spalled_teeth=(1,), duration_s=0.05, noise_std_ms2=1.0, seed=7)
    whole = simulate(cfg).a_py
    sim = Simulator(cfg)
    parts = [sim.step(n) for n in (1000, 1, 2276)]
    got = np.concatenate(parts)
    # Same samples up to the rounding of the angle accumulated per chunk.
    assert np.max(np.abs(got - whole[:3277])) < 1e-6 * np.max(np.abs(whole))


def test_noise_is_reproducible_with_a_seed() -> None:
    cfg = SimConfig(duration_s=0.01, noise_std_ms2=5.0, seed=3)
    assert np.array_equal(simulate(cfg).a_py, simulate(cfg).a_py)
    clean = simulate(cfg.replace(noise_std_ms2=0.0)).a_py
    assert np.std(simulate(cfg).a_py - clean) == pytest.approx(5.0, rel=0.1)


def test_rpm_change_ramps_without_a_jump() -> None:
    sim = Simulator(SimConfig(rpm=1500.0))
    before = sim.step(8192)
    sim.update(rpm=3000.0)
    after = sim.step(int(0.3 * FS))
    assert sim.current_rpm == pytest.approx(3000.0)
    # No step in the signal level at the change: the first ms after is like the last before.
    edge = np.abs(after[:2000]).max()
    assert edge < 1.5 * np.abs(before).max()


def test_adding_a_spall_at_run_time_switches_the_stiffness() -> None:
    sim = Simulator(SimConfig(rpm=1500.0))
    sim.step(4096)
    sim.update(spalled_teeth=(3,))
    sim.step(4096)
    assert sim.mesh_stiffness.spalled_teeth == (3,)


def test_bad_update_and_config_raise_with_the_field_name() -> None:
    sim = Simulator(SimConfig())
    with pytest.raises(ModelConfigError, match='fs_hz'):
        sim.update(fs_hz=1000.0)
    with pytest.raises(ModelConfigError, match='rpm'):
        SimConfig(rpm=-5.0)
    with pytest.raises(ModelConfigError, match='spalled_teeth entry 16'):
        SimConfig(spalled_teeth=(16,))


def test_simulate_reports_its_progress_in_samples_up_to_the_total() -> None:
    calls: list[tuple[int, int]] = []
    res = simulate(SimConfig(duration_s=0.6), progress=lambda done, total: calls.append(
        (done, total)))
    n = res.a_py.shape[0]
    assert calls[-1] == (n, n) and [c[1] for c in calls] == [n] * len(calls)
    assert [c[0] for c in calls] == sorted({c[0] for c in calls}) and len(calls) >= 2


@pytest.mark.parametrize('n', [-1, 2.5, True, 'ten'])
def test_step_refuses_a_sample_count_that_is_not_a_whole_number_naming_it(n):
    from gear_sim_node.model import ModelConfigError, SimConfig, Simulator

    sim = Simulator(SimConfig(rpm=1500.0))
    with pytest.raises(ModelConfigError, match=r'n_samples=.* must be an integer >= 0'):
        sim.step(n)


def test_a_speed_ripple_gives_the_same_stream_at_any_chunking() -> None:
    # The once-per-turn ripple is a function of the running angle, not part of it: added to
    # it at each chunk's end, it moved the angle on by the ripple there, and the stream
    # depended on the chunking (1.85 x its peak apart at 1000-sample chunks).
    from gear_sim_node.model import ExtensionParams

    cfg = SimConfig(rpm=1500.0, extensions=ExtensionParams(speed_fluctuation=0.01))
    whole = Simulator(cfg, periodic_steady_state=False).step(60000)
    sim = Simulator(cfg, periodic_steady_state=False)
    got = np.concatenate([sim.step(1000) for _ in range(60)])
    assert np.max(np.abs(got - whole)) < 1e-6 * np.max(np.abs(whole))
