"""Synchronous averaging over many revolutions and the impulse pair (gear_diag_node.dsp.tsa).

The signals are made here, independently of the library: mesh harmonics modulated once per
revolution (eccentricity), a pinion speed that may drift, resonance ring-downs at the spalled
teeth whose timing may jitter from one revolution to the next, white noise at a given SNR.
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.tsa import (
    EVALUATION_STEPS,
    AngleAverage,
    AngleBinner,
    IntegrationConfig,
    SynchronousIntegrator,
    detect_impulse_pair,
    integrate_record,
    raw_points_per_rev,
    smooth_modulation,
    tooth_outlier_scores,
)

FS = 65536.0
Z = 16
Z_GEAR = 24


def gear_record(*, duration_s: float, rpm: float = 1500.0, spalled: tuple[int, ...] = (),
                snr_db: float = -10.0, seed: int = 0, drift: float = 0.0,
                jitter_s: float = 0.0, gain: float = 1.0, resonance_hz: float = 6000.0,
                zeta: float = 0.03, phase_teeth: float = 0.3,
                tooth_variation: float = 0.0) -> np.ndarray:
    """Pinion acceleration, m/s^2; the speed ramps by ``drift`` (relative) over the record.

    ``tooth_variation``: relative standard deviation of a per-tooth gain of the mesh
    vibration on both wheels (every real wheel differs from tooth to tooth), linear between
    tooth centres.
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * FS))
    t = np.arange(n) / FS
    f0 = rpm / 60.0
    theta = f0 * (t + 0.5 * drift * t * t / duration_s)
    gain_teeth = np.ones(n)
    if tooth_variation:
        for teeth, turns in ((Z, theta), (Z_GEAR, theta * Z / Z_GEAR)):
            g = 1.0 + tooth_variation * rng.standard_normal(teeth)
            gain_teeth *= np.interp((turns * teeth) % teeth, np.arange(teeth + 1),
                                    np.append(g, g[0]))
    x = np.zeros(n)
    for k, a in enumerate((1.0, 0.4, 0.25), start=1):
        x += a * (1 + 0.2 * np.cos(2 * np.pi * theta + 0.7)) * np.sin(
            2 * np.pi * k * Z * theta + 0.3 * k)
    x *= gain_teeth
    wn = 2 * np.pi * resonance_hz
    ir_t = np.arange(int(8 / (zeta * wn) * FS)) / FS
    ir = np.exp(-zeta * wn * ir_t) * np.sin(wn * np.sqrt(1 - zeta**2) * ir_t)
    revs = int(theta[-1]) + 1
    for tooth in spalled:
        at = np.arange(revs) + (tooth + phase_teeth) / Z
        t_hit = np.interp(at, theta, t, right=np.inf) + jitter_s * rng.standard_normal(revs)
        for th in t_hit[np.isfinite(t_hit)]:
            i = int(round(th * FS))
            if 0 <= i < n:
                seg = min(ir.size, n - i)
                x[i:i + seg] += 3.0 * rng.uniform(0.8, 1.2) * ir[:seg]
    clean_rms = float(np.std(x))
    x += rng.standard_normal(n) * clean_rms / 10 ** (snr_db / 20)
    return gain * x


def analyse(x: np.ndarray, rpm: float = 1500.0, **cfg: object):
    return integrate_record(x, FS, rpm / 60.0, config=IntegrationConfig(**cfg))


@pytest.mark.parametrize(('spalled', 'h'), [((3, 4), 0), ((3, 5), 1), ((3, 6), 2)])
def test_h_is_exact_at_minus_10_db_with_30_s_of_jittering_impulses(spalled, h):
    # 0.2 ms of jitter is more than a period of the 6 kHz ringing: no raw TSA keeps it.
    x = gear_record(duration_s=30.0, spalled=spalled, jitter_s=2e-4, seed=h)
    r = analyse(x)
    assert r.fault_detected and r.faulty_shaft == 'pinion'
    assert r.kind == 'double' and r.h_estimate == h
    assert r.best.detection.method == 'envelope'
    assert r.revolutions >= 700
    spacing = r.tooth_positions[1] - r.tooth_positions[0]
    assert spacing == pytest.approx(h + 1, abs=0.25)


@pytest.mark.parametrize(('rpm', 'spalled', 'h', 'phase'), [
    (3000.0, (3, 4), 0, 0.3), (3000.0, (5, 7), 1, 0.55), (3000.0, (9, 12), 2, 0.1),
    (4500.0, (3, 4), 0, 0.45), (4500.0, (11, 13), 1, 0.3), (4500.0, (3, 6), 2, 0.7)])
def test_h_is_exact_with_jittering_impulses_where_the_jitter_is_a_quarter_pitch(
        rpm, spalled, h, phase):
    # At 4500 rpm 0.2 ms is a quarter of a pitch (0.83 ms) and the ring-downs of two spalls
    # overlap: the pair's low orders are large, and removing orders 1..3 of the envelope
    # ratio by least squares sank both impulses under the tooth test (docs/accuracy.md).
    x = gear_record(duration_s=30.0, rpm=rpm, spalled=spalled, jitter_s=2e-4,
                    seed=int(rpm) + h, phase_teeth=phase)
    r = analyse(x, rpm=rpm)
    assert r.fault_detected and r.faulty_shaft == 'pinion', r.best.detection.score
    assert r.kind == 'double' and r.h_estimate == h, (r.kind, r.h_estimate)
    assert r.best.detection.method == 'envelope'
    assert sorted(round(t - phase) % Z for t in r.tooth_positions) == sorted(spalled)


def _angle_bins(p: int) -> np.ndarray:
    return 2 * np.pi * (np.arange(p) + 0.5) / p


def _least_squares_orders(ratios: np.ndarray, orders: int) -> np.ndarray:
    """Orders 1 .. orders of each row by least squares (the others set to zero)."""
    spec = np.fft.rfft(ratios, axis=1)
    spec[:, orders + 1:] = 0.0
    spec[:, 0] = 0.0
    return np.fft.irfft(spec, ratios.shape[1], axis=1)


def test_the_smooth_modulation_is_fitted_around_impulses_not_through_them():
    p = 16 * Z
    theta = _angle_bins(p)
    am = 0.15 * np.cos(theta + 0.7) + 0.05 * np.sin(3 * theta)
    pitch = np.arange(p) / 16.0
    # Two squared-envelope ring-downs (time constant 0.4 pitch: 0.33 ms at 4500 rpm) three
    # pitches apart: much of their energy is in the low orders.
    pair = sum(2.0 * np.exp(-np.mod(pitch - start, Z) / 0.4) for start in (3.2, 6.2))
    rng = np.random.default_rng(5)
    ratios = np.stack([1.0 + am + pair + 0.02 * rng.standard_normal(p) for _ in range(4)])
    fitted = smooth_modulation(ratios, 3)
    assert np.abs(fitted - am).max() < 0.04
    # A least-squares removal (the orders set to zero) takes the impulses' orders with it.
    assert np.abs(_least_squares_orders(ratios, 3) - am).max() > 0.15
    # What is left: the impulses at their height, the other teeth near 1.
    left = ratios - fitted
    assert left.reshape(4, Z, 16)[:, [3, 6]].max(axis=2).min() > 2.6
    healthy = np.delete(left.reshape(4, Z, 16), [3, 4, 6, 7], axis=1)
    assert np.abs(healthy - 1.0).max() < 0.1


def test_under_noise_alone_the_smooth_modulation_is_the_least_squares_one():
    p = 16 * Z
    rng = np.random.default_rng(8)
    theta = _angle_bins(p)
    am = 0.1 * np.cos(2 * theta + 0.3)
    ratios = 1.0 + am + 0.05 * rng.standard_normal((200, p))
    least_squares = _least_squares_orders(ratios, 3)
    robust = smooth_modulation(ratios, 3)
    # Each fitted order's noise is 0.05 sqrt(2 / p) = 4.4e-3; the biweight (95 % efficient)
    # differs from least squares by a fraction of that.
    assert np.sqrt(np.mean((robust - least_squares) ** 2)) < 2e-3
    assert np.abs(robust.mean(axis=0) - am).max() < 2e-3
    with pytest.raises(DiagnosisError, match='orders'):
        smooth_modulation(ratios, 0)


def test_the_raw_average_washes_out_jittering_impulses_that_the_envelope_average_keeps():
    x = gear_record(duration_s=30.0, spalled=(3, 5), jitter_s=2e-4, seed=11)
    pinion = analyse(x).pinion
    assert pinion.envelope.detected and pinion.envelope.score > 2.0
    assert not pinion.coherent.detected
    # Without the jitter the same impulses add up in the raw average too.
    locked = analyse(gear_record(duration_s=30.0, spalled=(3, 5), seed=11)).pinion
    assert locked.coherent.detected and locked.coherent.score > pinion.envelope.score


def test_healthy_gears_with_eccentricity_and_drift_raise_no_alarm():
    for seed, snr in ((0, -10.0), (1, 0.0), (2, 30.0)):
        x = gear_record(duration_s=30.0, snr_db=snr, seed=seed, drift=0.005)
        r = analyse(x, angle_source='mesh_phase')
        assert not r.fault_detected, (seed, snr, r.best.detection.score)
        assert r.best.detection.score < 1.0


def test_a_single_spall_gives_one_impulse_per_revolution():
    r = analyse(gear_record(duration_s=10.0, spalled=(7,), snr_db=-5.0, jitter_s=1e-4))
    assert r.kind == 'single' and r.faulty_shaft == 'pinion'
    assert r.tooth_positions[0] == pytest.approx(7.3, abs=0.5)


def test_mesh_phase_angle_keeps_the_average_sharp_under_a_speed_drift():
    x = gear_record(duration_s=20.0, spalled=(3, 5), snr_db=-5.0, drift=0.01, jitter_s=5e-5,
                    seed=4)
    tracked = analyse(x, angle_source='mesh_phase')
    assert tracked.kind == 'double' and tracked.h_estimate == 1
    # A constant speed is 1.7 revolutions off at the end: the impulses smear over the turn.
    smeared = analyse(x, angle_source='speed')
    assert smeared.best.detection.score < 0.5 * tracked.best.detection.score
    assert not (smeared.kind == 'double' and smeared.h_estimate == 1)


def test_the_verdict_does_not_change_with_gain_seed_or_spall_position():
    results = []
    for spalled, gain, seed in (((3, 5), 1.0, 0), ((3, 5), 1000.0, 0), ((3, 5), 1.0, 7),
                                ((9, 11), 1.0, 3)):
        r = analyse(gear_record(duration_s=10.0, spalled=spalled, snr_db=-5.0, gain=gain,
                                seed=seed, jitter_s=1e-4))
        results.append(r)
        assert r.kind == 'double' and r.h_estimate == 1
    # Tooth positions follow the spalls (from the angle reference, sample 0 here).
    assert results[0].tooth_positions[0] == pytest.approx(3.3, abs=0.4)
    assert results[3].tooth_positions[0] == pytest.approx(9.3, abs=0.4)
    assert results[1].tooth_positions == pytest.approx(results[0].tooth_positions, abs=1e-9)


def test_phase_locked_impulses_are_found_coherently_far_below_the_envelope_limit():
    x = gear_record(duration_s=30.0, spalled=(3, 5), snr_db=-20.0, seed=5)
    r = analyse(x)
    assert r.kind == 'double' and r.h_estimate == 1
    assert r.best.detection.method == 'coherent'


def test_the_simulator_at_minus_10_db_gives_h_with_30_s():
    from gear_sim_node.model import SimConfig, simulate

    for spalled, h in (((), None), ((3, 5), 1)):
        clean = simulate(SimConfig(rpm=1500.0, spalled_teeth=spalled, duration_s=30.0)).a_py
        rng = np.random.default_rng(21)
        x = clean + rng.standard_normal(clean.size) * np.std(clean) / 10 ** 0.5
        r = integrate_record(x, FS, 25.0)
        if h is None:
            assert not r.fault_detected, r.best.detection.score
        else:
            assert r.kind == 'double' and r.h_estimate == h and r.faulty_shaft == 'pinion'


def test_streaming_windows_reach_the_offline_result():
    x = gear_record(duration_s=8.0, spalled=(3, 6), snr_db=-5.0, jitter_s=1e-4, seed=9)
    offline = analyse(x)
    integ = SynchronousIntegrator(FS)
    win, hop = 65536, 16384
    result = None
    for start in range(0, x.size - win + 1, hop):
        result = integ.update(x[start:start + win], 25.0, start_sample=start)
    assert result is not None
    assert result.kind == offline.kind == 'double'
    assert result.h_estimate == offline.h_estimate == 2
    assert abs(result.revolutions - offline.revolutions) <= 2
    assert result.integration_s == pytest.approx(offline.integration_s, abs=0.11)
    # Overlapping windows average every sample once: about one window's worth per hop.
    assert result.integration_s < 8.0


def test_a_stream_evaluates_in_steps_and_each_result_is_the_one_of_the_averages_it_started_on():
    # evaluate=None (a stream) spreads one detection over EVALUATION_STEPS windows, so that no
    # window pays for all of it (bench/bench_diag_window.py); the result must still be exactly
    # the one-shot result of the averages at the window the evaluation started on.
    x = gear_record(duration_s=7.0, spalled=(3, 6), snr_db=-5.0, jitter_s=1e-4, seed=4)
    win, hop = 65536, 16384
    cfg = IntegrationConfig(evaluate_every_s=0.5)
    stepped, one_shot = SynchronousIntegrator(FS, cfg), SynchronousIntegrator(FS, cfg)
    streamed, expected = [], []
    for start in range(0, x.size - win + 1, hop):
        streamed.append(stepped.update(x[start:start + win], 25.0, start_sample=start,
                                       evaluate=None))
        expected.append(one_shot.update(x[start:start + win], 25.0, start_sample=start))
    new = [i for i in range(1, len(streamed)) if streamed[i] is not streamed[i - 1]]
    # The first result at once; then one every EVALUATION_STEPS windows (each starts when the
    # previous is done, evaluate_every_s being shorter than that).
    assert new == list(range(2 + EVALUATION_STEPS - 1, len(streamed), EVALUATION_STEPS))
    for i in [0, *new]:
        got, want = streamed[i], expected[max(0, i - (EVALUATION_STEPS - 1))]
        assert (got.revolutions, got.integration_s, got.fault_detected, got.kind,
                got.h_estimate, got.tooth_positions) == (
                    want.revolutions, want.integration_s, want.fault_detected, want.kind,
                    want.h_estimate, want.tooth_positions)
        for a, b in ((got.pinion, want.pinion), (got.gear, want.gear)):
            assert a.detection.score == b.detection.score
            np.testing.assert_array_equal(a.tsa, b.tsa)
            np.testing.assert_array_equal(a.envelope.ratio, b.envelope.ratio)
            assert a.metrics == b.metrics
    assert streamed[-1].h_estimate == 2


def test_a_stream_asked_to_evaluate_every_window_gets_every_windows_result_at_once():
    x = gear_record(duration_s=3.0, spalled=(3, 6), snr_db=0.0, seed=5)
    win, hop = 65536, 16384
    cfg = IntegrationConfig(evaluate_every_s=0.0)
    stream, one_shot = SynchronousIntegrator(FS, cfg), SynchronousIntegrator(FS, cfg)
    for start in range(0, x.size - win + 1, hop):
        got = stream.update(x[start:start + win], 25.0, start_sample=start, evaluate=None)
        want = one_shot.update(x[start:start + win], 25.0, start_sample=start)
        assert got.revolutions == want.revolutions
        assert got.pinion.detection.score == want.pinion.detection.score


def test_the_integration_restarts_on_a_gap_a_new_run_or_a_speed_change():
    x = gear_record(duration_s=4.0, snr_db=10.0)
    win, hop = 65536, 16384
    integ = SynchronousIntegrator(FS)
    for start in (0, hop, 2 * hop):
        r = integ.update(x[start:start + win], 25.0, start_sample=start)
    before = r.revolutions
    assert before > 20
    r = integ.update(x[3 * hop:3 * hop + win], 25.0 * 1.005, start_sample=3 * hop)
    assert r.revolutions > before  # within speed_tolerance (1 %): continues
    r = integ.update(x[4 * hop:4 * hop + win], 25.0 * 1.05, start_sample=4 * hop)
    assert r.revolutions < before and integ.restarts == 1
    r = integ.update(x[5 * hop:5 * hop + win], 25.0 * 1.05, start_sample=9 * hop)
    assert integ.restarts == 1  # skipped windows: the speed angle counts on
    r = integ.update(x[6 * hop:6 * hop + win], 25.0 * 1.05, start_sample=10 * hop, run=1)
    assert integ.restarts == 2  # a new stream run
    assert r.revolutions < before
    tracked = SynchronousIntegrator(FS, IntegrationConfig(angle_source='mesh_phase'))
    tracked.update(x[:win], 25.0)
    tracked.update(x[hop:hop + win], 25.0, start_sample=hop)
    tracked.update(x[5 * hop:5 * hop + win], 25.0, start_sample=5 * hop)
    assert tracked.restarts == 1  # skipped windows: the mesh phase is lost


def test_angle_binner_gives_the_same_average_in_one_block_or_in_pieces():
    rng = np.random.default_rng(0)
    n = 100_000
    theta = np.arange(n) * (25.0 / FS) + 0.37
    v = rng.standard_normal(n)
    whole = AngleBinner(256)
    whole.add(v, theta)
    pieces = AngleBinner(256)
    for a, b in ((0, 3333), (3333, 50_000), (50_000, n)):
        pieces.add(v[a:b], theta[a:b])
    assert pieces.revolutions == whole.revolutions == int(theta[-1]) - 1  # first is partial
    assert np.allclose(pieces.average().mean, whole.average().mean)
    assert np.allclose(pieces.average().rev_variance, whole.average().rev_variance)


def _bincount_revolutions(v: np.ndarray, a: np.ndarray, p: int) -> np.ndarray:
    """Bin means of the whole revolutions of (channels, n) ``v`` at angles ``a``, with numpy
    alone: every revolution's first and last sample kept, the partial ones dropped."""
    from gear_diag_node.dsp.tsa import BIN_EDGE_OFFSET

    shifted = a + BIN_EDGE_OFFSET / p
    rev = np.floor(shifted).astype(np.int64)
    cut = int(np.searchsorted(rev, rev[-1]))
    rev, shifted, v = rev[:cut], shifted[:cut], v[:, :cut]
    n_rev, size = int(rev[-1] - rev[0]) + 1, (int(rev[-1] - rev[0]) + 1) * p
    key = (rev - rev[0]) * p + np.minimum(((shifted - rev) * p).astype(np.int64), p - 1)
    count = np.bincount(key, minlength=size).reshape(n_rev, p)
    sums = np.stack([np.bincount(key, weights=row, minlength=size) for row in v])
    sums = sums.reshape(-1, n_rev, p)
    full = np.all(count > 0, axis=1)
    return sums[:, full] / count[full]


@pytest.mark.parametrize(('channels', 'p', 'samples_per_rev', 'start'), [
    (1, 256, 1000.3, 0.37), (3, 64, 311.7, 5.0), (1, 2048, 2621.44, 0.0), (4, 16, 40.0, -2.5)])
def test_angle_binner_sums_every_bin_bitwise_as_numpys_bincount(channels, p, samples_per_rev,
                                                                start):
    # The compiled binning loop does numpy's operations in numpy's order, channel by channel:
    # the same bin means to the last bit, whatever the pieces, an angle on an exact sample
    # lattice (40 samples per revolution of 16 bins) or a negative start angle.
    rng = np.random.default_rng(channels * p)
    n = 30_000
    a = start + np.cumsum(rng.uniform(0.5, 1.5, n)) / samples_per_rev
    if samples_per_rev == 40.0:
        a = start + np.arange(n) / samples_per_rev
    v = rng.standard_normal((channels, n))
    reference = _bincount_revolutions(v, a, p)
    cuts = [0, 1, 777, 777, 12_345, n]
    for c in range(channels):  # add() returns the first channel's revolutions: each in turn
        order = np.roll(np.arange(channels), -c)
        binner = AngleBinner(p, channels=channels)
        rows = [binner.add(v[order, lo:hi] if channels > 1 else v[0, lo:hi], a[lo:hi])
                for lo, hi in itertools.pairwise(cuts)]
        assert binner.revolutions == reference.shape[1]
        np.testing.assert_array_equal(np.concatenate(rows), reference[c])


@pytest.mark.parametrize('rpm', [1500.0, 3000.0])
def test_a_mesh_periodic_signal_on_an_exact_sample_lattice_leaves_no_other_order(rpm):
    # At these speeds the gear angle of every 32nd sample is exactly a bin edge (a simulated
    # record: fs / shaft rate is a simple fraction). Those samples must all go to one side of
    # their edge; if the last bit of the rounding of n f / fs decides, they fall either way
    # in a fixed pattern that leaves lines at non-mesh orders which do not average away
    # (measured without the guard: 6.4e-5 and 1.3e-4 of the mesh line, at any length).
    from gear_diag_node.dsp.angle import constant_speed_angle

    n = 40 * int(FS)
    pinion = constant_speed_angle(n, FS, rpm / 60.0)
    gear = pinion * (Z / Z_GEAR)
    x = sum(a * np.sin(2 * np.pi * k * Z * pinion + 0.3 * k)
            for k, a in enumerate((1.0, 0.4, 0.25), start=1))
    p = raw_points_per_rev(FS, rpm / 60.0 * Z, Z_GEAR)
    lines = []
    for seconds in (10, 40):
        binner = AngleBinner(p)
        m = seconds * int(FS)
        for i in range(0, m, 65536):  # frame by frame, as the node feeds it
            binner.add(x[i:i + 65536][:m - i], gear[i:i + 65536][:m - i])
        spec = np.abs(np.fft.rfft(binner.average().mean)) / p
        orders = np.arange(spec.size)
        lines.append(spec[orders % Z_GEAR != 0].max() / spec[Z_GEAR])
    # What is left shrinks with the revolutions (the sample pattern of an unfinished
    # lattice cycle) and stays far below the lines a bad rounding leaves.
    assert lines[1] < 0.5 * lines[0]
    assert lines[1] < 2.5e-5


def test_the_tooth_outlier_test_keeps_its_level_on_gaussian_teeth_and_finds_spalls():
    rng = np.random.default_rng(3)
    for z in (16, 24):
        healthy = rng.standard_normal((4000, 8 * z))
        rate = float((tooth_outlier_scores(healthy, z).max(axis=1) > 1.0).mean())
        # Level 1e-3 for Gaussian tooth values; a tooth's value is a maximum over its pitch,
        # whose longer upper tail raises the rate (measured 0.7 % for 16 teeth, 1.1 % for 24).
        assert rate < 0.02, (z, rate)
        # Two spalled teeth, 10 and 8 noise standard deviations up in one bin of their pitch
        # (the sample standard deviation of 16 or 24 teeth is itself uncertain: Student's
        # quantile at 1 - 1e-3 / z is 5-6 standard deviations).
        spalled = healthy.copy()
        spalled[:, 3 * 8 + 4] += 10.0
        spalled[:, 5 * 8 + 2] += 8.0
        scores = tooth_outlier_scores(spalled, z)
        assert (scores[:, 3] > 1.0).mean() > 0.99 and (scores[:, 5] > 1.0).mean() > 0.99
        others = np.delete(scores, [3, 5], axis=1)
        assert (others.max(axis=1) > 1.0).mean() < 0.02


def test_tooth_to_tooth_variation_stays_under_the_envelope_floor_and_a_spall_is_still_found():
    # Every real wheel differs from tooth to tooth; over a long average this deterministic
    # pattern outgrows the noise. The envelope detector's clutter floor (neighbour-tooth
    # differences) keeps it near its threshold: without the floor these records score up
    # to 27.5. The coherent detector has no such floor and does flag such wheels
    # (docs/accuracy.md, "Tooth-to-tooth variation": why integration_level is off by
    # default). A double spall on the same wheels must still give H.
    envelope_scores = []
    for seed in range(6):
        for variation in (0.01, 0.05):
            healthy = analyse(gear_record(duration_s=60.0, snr_db=30.0, seed=seed,
                                          tooth_variation=variation))
            envelope_scores += [healthy.pinion.envelope.score, healthy.gear.envelope.score]
        spalled = analyse(gear_record(duration_s=30.0, snr_db=-10.0, seed=seed,
                                      tooth_variation=0.01, spalled=(3, 5)))
        assert spalled.faulty_shaft == 'pinion' and spalled.h_estimate == 1, seed
    # Measured: largest 2.0 (one record; 27.5 without the floor), 3 of 24 above 1.
    assert max(envelope_scores) < 3.0, envelope_scores
    assert sum(score > 1.0 for score in envelope_scores) <= 3, envelope_scores


@pytest.mark.parametrize(('fs', 'zp', 'zg', 'rpm', 'resonance'), [
    (65536.0, 16, 24, 1500.0, 5000.0),   # the paper's pair: 3 pinion faults per gear turn
    (12800.0, 32, 80, 1785.0, 3000.0),   # SpectraQuest-like: 13 samples per pitch, 5 per turn
])
@pytest.mark.parametrize('snr_db', [10.0, -5.0])
def test_the_faulty_shaft_is_the_one_whose_period_the_other_average_repeats(
        fs, zp, zg, rpm, resonance, snr_db):
    # Where the tooth counts share factors, a pinion fault lands on the same gear angles
    # every few pinion turns, so both averages show it (and a gear fault likewise); the
    # larger score alone named the wrong shaft (H = 15 on the gear for a 32/80 pinion pair).
    # At 12.8 kHz the 16 envelope bins per pitch were more than the samples per pitch: no
    # revolution ever filled them, so none was averaged.
    sys.path.insert(0, str(Path(__file__).parent))
    from gear_signals import gear_signal

    cfg = IntegrationConfig(teeth_pinion=zp, teeth_gear=zg)
    rng = np.random.default_rng(int(snr_db) + zp)
    for fault, shaft, h in ((dict(spalled=(3, 5)), 'pinion', 1),
                            (dict(spalled=(3,), gear_fault_teeth=zg), 'gear', None)):
        clean = gear_signal(fs_hz=fs, rpm=rpm, teeth_pinion=zp, teeth_gear=zg, noise_std=0.0,
                            seed=1, duration_s=20.0, resonance_hz=resonance, damping=0.05,
                            **fault)
        x = clean + rng.standard_normal(clean.size) * np.std(clean) / 10 ** (snr_db / 20)
        r = integrate_record(x, fs, rpm / 60.0, config=cfg)
        assert r.revolutions > 0.9 * 20.0 * rpm / 60.0
        assert r.fault_detected and r.faulty_shaft == shaft, (shaft, r.faulty_shaft)
        # H when the two impulses are resolved; at -5 dB in the 12.8 kHz record the band that
        # scores best merges them into one ridge over teeth 3-6, and its largest other
        # maximum (tooth 8, no outlier) gave H = 2: a single impulse is the honest answer
        # there, a wrong H never is.
        resolved = snr_db > 0 or fs > 50e3
        assert r.h_estimate == h if resolved or h is None else r.h_estimate in (h, None), (
            shaft, r.kind, r.h_estimate)
    healthy = gear_signal(fs_hz=fs, rpm=rpm, teeth_pinion=zp, teeth_gear=zg, noise_std=0.0,
                          seed=1, duration_s=20.0)
    healthy = healthy + rng.standard_normal(healthy.size) * np.std(healthy) / 10 ** (snr_db / 20)
    assert not integrate_record(healthy, fs, rpm / 60.0, config=cfg).fault_detected


def test_envelope_detection_keeps_its_false_alarm_rate_on_noise():
    rng = np.random.default_rng(5)
    alarms = 0
    trials = 300
    for _ in range(trials):
        n = 40
        per_rev = rng.exponential(1.0, size=(n, Z * 16))
        avg = AngleAverage(mean=per_rev.mean(axis=0), rev_variance=per_rev.var(axis=0, ddof=1),
                           revolutions=n)
        alarms += detect_impulse_pair(avg, Z, independent_bins=128, false_alarm=0.1).detected
    assert alarms / trials <= 0.15


def test_envelope_detection_finds_an_impulse_of_five_standard_errors_per_bin_cluster():
    rng = np.random.default_rng(6)
    n = 400
    per_rev = rng.exponential(1.0, size=(n, Z * 16))
    per_rev[:, 100:103] += 0.6  # 0.6 / sqrt(1 / 400) = 12 standard errors
    avg = AngleAverage(mean=per_rev.mean(axis=0), rev_variance=per_rev.var(axis=0, ddof=1),
                       revolutions=n)
    det = detect_impulse_pair(avg, Z, independent_bins=128, false_alarm=1e-6)
    assert det.detected and det.kind == 'single'
    assert det.peak_angles_rev[0] == pytest.approx(101.5 / 256, abs=2 / 256)


def test_integration_config_rejects_an_impossible_false_alarm_rate():
    with pytest.raises(DiagnosisError, match='false_alarm=0.7'):
        IntegrationConfig(false_alarm=0.7)


def test_integration_config_rejects_an_unknown_angle_source():
    with pytest.raises(DiagnosisError, match="angle_source='tacho'"):
        IntegrationConfig(angle_source='tacho')  # type: ignore[arg-type]


def test_integration_config_rejects_a_tooth_count_out_of_range():
    with pytest.raises(DiagnosisError, match='teeth_gear=2'):
        IntegrationConfig(teeth_gear=2)


def test_update_rejects_a_non_finite_window():
    x = np.zeros(65536)
    x[5] = np.inf
    with pytest.raises(DiagnosisError, match='finite'):
        SynchronousIntegrator(FS).update(x, 25.0)


def test_update_rejects_a_stopped_shaft():
    with pytest.raises(DiagnosisError, match='shaft_hz=0'):
        SynchronousIntegrator(FS).update(np.zeros(65536), 0.0)


def test_update_rejects_an_angle_of_the_wrong_length():
    with pytest.raises(DiagnosisError, match='angle_rev has shape'):
        SynchronousIntegrator(FS).update(np.zeros(65536), 25.0, angle_rev=np.zeros(10))


def test_detection_rejects_bins_that_are_not_whole_teeth():
    avg = AngleAverage(mean=np.ones(100), rev_variance=np.ones(100), revolutions=10)
    with pytest.raises(DiagnosisError, match='multiple of teeth=16'):
        detect_impulse_pair(avg, 16, independent_bins=50)


def test_angle_binner_rejects_a_single_bin():
    with pytest.raises(DiagnosisError, match='n_bins=1'):
        AngleBinner(1)


def test_integrator_rejects_a_bad_sample_rate():
    with pytest.raises(DiagnosisError, match='fs_hz=-1'):
        SynchronousIntegrator(-1.0)


def test_an_order_above_the_raw_bins_nyquist_order_does_not_fold_into_the_raw_tsa():
    # A raw-TSA bin is the mean of the samples whose angle falls in it: without a low-pass
    # first, a line at order m above P / 2 shows up at order P - m (here 0.38 of its
    # amplitude). 12.8 kHz, 32 teeth at 1785 rpm: P = 256 bins, order 199 = 5.9 kHz.
    from gear_diag_node.dsp.tsa import feed_record, raw_points_per_rev

    fs, zp, rpm = 12800.0, 32, 1785.0
    f = rpm / 60.0
    p = raw_points_per_rev(fs, zp * f, zp)
    m = p // 2 + 2 * zp + 7
    t = np.arange(int(20 * fs)) / fs
    x = np.cos(2 * np.pi * m * f * t + 0.3) + np.cos(2 * np.pi * zp * f * t)
    integration = feed_record(x, fs, f, config=IntegrationConfig(teeth_pinion=zp, teeth_gear=80))
    tsa = integration.result().pinion.tsa
    amplitude = np.abs(np.fft.rfft(tsa)) * 2 / p
    assert p == 256 and amplitude[p - m] < 1e-3, amplitude[p - m]
    # The mesh line below it stays as the bin average leaves it (about sinc(32 / 256)).
    assert amplitude[zp] == pytest.approx(np.sinc(zp / p), rel=1e-2)


def test_a_single_impulse_between_the_teeth_of_the_other_detectors_pair_is_that_pair():
    # One detector's band merges two impulses into one ridge that the other resolves: the
    # pair is the finer description of the same event, also across the wheel's zero.
    from gear_diag_node.dsp.tsa import EnvelopeDetection, _the_resolved_view

    def det(kind: str, teeth: tuple[float, ...], score: float) -> EnvelopeDetection:
        return EnvelopeDetection(
            detected=score > 1, kind=kind, h_estimate=1 if kind == 'double' else None,
            h_raw=None, peak_angles_rev=tuple(t / 16 for t in teeth), tooth_positions=teeth,
            excess=(1.0, 1.0), threshold=1.0, score=score, false_alarm=1e-6, revolutions=100,
            ratio=np.zeros(4), teeth=16)

    band_a, band_b = (0.0, 1.0), (1.0, 2.0)
    pair = (det('double', (15.2, 1.1), 5.0), band_b)
    for single_at, resolved in ((0.1, True), (15.0, True), (1.4, True), (3.0, False),
                                (8.0, False)):
        stronger = (det('single', (single_at,), 50.0), band_a)
        chosen = _the_resolved_view(stronger, pair)
        assert (chosen is pair) is resolved, single_at
    # A pair below its threshold, or a single beside another single, changes nothing.
    weak_pair = (det('double', (15.2, 1.1), 0.5), band_b)
    stronger = (det('single', (0.1,), 50.0), band_a)
    assert _the_resolved_view(stronger, weak_pair) is stronger
    assert _the_resolved_view(stronger, (det('single', (0.3,), 5.0), band_b)) is stronger
    # Nor an adjacent pair (H = 0): a single spall's ring-down raises the next tooth too.
    adjacent = det('double', (0.0, 1.0), 5.0)
    adjacent = (dataclasses.replace(adjacent, h_estimate=0), band_b)
    assert _the_resolved_view((det('single', (0.1,), 50.0), band_a), adjacent)[0].kind == 'single'
