"""The healthy baseline of the synchronous averages: alignment, file, and what it changes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.tsa import IntegrationConfig, integrate_record, record_baseline
from gear_diag_node.dsp.tsa_baseline import align_shift, load, rotate

sys.path.insert(0, str(Path(__file__).parent))
from gear_signals import gear_signal  # noqa: E402

FS = 65536.0
SHAFT_HZ = 25.0


def wheel_record(snr_db: float, noise_seed: int, duration_s: float, *, offset: int = 0,
                 spalled: tuple[int, ...] = (), variation: float = 0.05,
                 rpm: float = 1500.0) -> np.ndarray:
    """The same wheels (their tooth-to-tooth pattern fixed), another noise and start angle."""
    clean = gear_signal(fs_hz=FS, rpm=rpm, spalled=spalled, noise_std=0.0, seed=7,
                        duration_s=duration_s + offset / FS, tooth_variation=variation)[offset:]
    rng = np.random.default_rng([noise_seed, 2])
    return clean + rng.standard_normal(clean.size) * np.std(clean) / 10 ** (snr_db / 20)


@pytest.fixture(scope='module')
def baseline():
    return record_baseline(wheel_record(30.0, 100, 60.0), FS, SHAFT_HZ)


@pytest.mark.parametrize('bins', [64, 256, 2048])
def test_alignment_recovers_any_fractional_rotation(bins):
    rng = np.random.default_rng(bins)
    k = np.arange(bins)
    ref = sum(np.cos(2 * np.pi * m * k / bins + rng.uniform(0, 2 * np.pi)) / m
              for m in range(1, bins // 4))
    for shift in rng.uniform(0, bins, 6):
        found = align_shift(rotate(ref, shift) + 1e-3 * rng.standard_normal(bins), ref)
        assert abs((found - shift + bins / 2) % bins - bins / 2) < 0.01, (shift, found)
    assert np.allclose(rotate(ref, 3.0), np.roll(ref, 3), atol=1e-12)


def test_a_wheels_own_pattern_cancels_against_its_baseline_and_a_new_spall_does_not(baseline):
    # 5 % tooth-to-tooth variation at 30 dB over 60 s: the detectors alone call this healthy
    # wheel faulty (score 3.0 at the first offset; ~2e3 before the raw TSA was anti-aliased,
    # when this record's content above the bins' Nyquist order folded into it). Against a
    # baseline of the same wheels (other noise, other start angle: offsets are fractions of
    # a bin) nothing is flagged; a double spall that appears later is found, with H.
    alone = integrate_record(wheel_record(30.0, 0, 60.0, offset=1000), FS, SHAFT_HZ)
    assert alone.fault_detected and alone.best.detection.score > 2
    for seed, offset in enumerate((1000, 1977, 2954, 40000)):
        healthy = integrate_record(wheel_record(30.0, seed, 60.0, offset=offset), FS,
                                   SHAFT_HZ, baseline=baseline)
        assert not healthy.fault_detected, (offset, healthy.best.detection.score)
        assert healthy.best.detection.score < 0.8
        turn = (-offset * SHAFT_HZ / FS) % 1.0
        found = healthy.pinion.baseline_shift_rev
        assert abs((found - turn + 0.5) % 1.0 - 0.5) < 1e-3, (found, turn)
        spalled = integrate_record(wheel_record(-10.0, seed, 30.0, offset=offset,
                                                spalled=(3, 5)), FS, SHAFT_HZ,
                                   baseline=baseline)
        assert spalled.faulty_shaft == 'pinion' and spalled.h_estimate == 1, offset


def test_a_gain_change_of_the_sensor_does_not_look_like_a_fault(baseline):
    x = 1.7 * wheel_record(30.0, 5, 30.0, offset=777)
    assert not integrate_record(x, FS, SHAFT_HZ, baseline=baseline).fault_detected


def test_a_baseline_of_another_machine_or_speed_is_refused_naming_what_differs(baseline):
    x = wheel_record(30.0, 1, 5.0)
    with pytest.raises(DiagnosisError, match='shaft_hz'):
        integrate_record(x, FS, SHAFT_HZ * 1.2, baseline=baseline)
    with pytest.raises(DiagnosisError, match='teeth'):
        integrate_record(x, FS, SHAFT_HZ, baseline=baseline,
                         config=IntegrationConfig(teeth_pinion=17))
    with pytest.raises(DiagnosisError, match='angle_source'):
        integrate_record(x, FS, SHAFT_HZ, baseline=baseline,
                         config=IntegrationConfig(angle_source='mesh_phase'))
    # Within 5 % of the baseline's speed it is used.
    assert integrate_record(x, FS, SHAFT_HZ * 1.03, baseline=baseline).pinion \
        .baseline_shift_rev is not None


def test_the_file_round_trips_and_a_bad_file_is_named(baseline, tmp_path):
    path = baseline.save(tmp_path / 'wheel')
    assert path.name == 'wheel.npz'
    again = load(path)
    assert again.angle_source == baseline.angle_source == 'speed'
    assert np.array_equal(again.pinion.raw_mean, baseline.pinion.raw_mean)
    assert np.array_equal(again.gear.envelope_mean, baseline.gear.envelope_mean)
    assert (again.teeth_pinion, again.teeth_gear, again.fs_hz) == (16, 24, FS)
    with pytest.raises(DiagnosisError, match='no such file'):
        load(tmp_path / 'missing.npz')
    (tmp_path / 'text.npz').write_text('not a baseline')
    with pytest.raises(DiagnosisError, match='not an .npz baseline'):
        load(tmp_path / 'text.npz')
    with np.load(path) as data:
        fields = dict(data)
    for change, match in ((dict(format=np.array(2)), 'format 2'),
                          (dict(pinion_raw_mean=np.array([np.nan] * 4)), 'pinion_raw_mean'),
                          (dict(angle_source=np.array('tacho')), 'angle_source')):
        broken = tmp_path / 'broken.npz'
        np.savez(broken, **{**fields, **change})
        with pytest.raises(DiagnosisError, match=match):
            load(broken)
    del fields['gear_envelope_mean']
    np.savez(tmp_path / 'short.npz', **fields)
    with pytest.raises(DiagnosisError, match="'gear_envelope_mean' is missing"):
        load(tmp_path / 'short.npz')


def test_a_baseline_needs_whole_revolutions_of_both_shafts():
    with pytest.raises(DiagnosisError, match='2 revolutions of both shafts'):
        record_baseline(wheel_record(30.0, 0, 0.1), FS, SHAFT_HZ)


def test_gear_diag_analyze_saves_a_baseline_and_tests_a_later_recording_against_it(tmp_path):
    import io

    from gear_diag_node.cli import analyze, build_parser

    healthy, later = tmp_path / 'healthy.npy', tmp_path / 'later.npy'
    np.save(healthy, wheel_record(30.0, 11, 20.0).astype(np.float32))
    np.save(later, wheel_record(30.0, 12, 20.0, offset=1234).astype(np.float32))
    base = tmp_path / 'base.npz'
    common = ['--fs', str(FS), '--rpm', '1500', '--json']
    out = io.StringIO()
    assert analyze(build_parser().parse_args(
        ['analyze', str(healthy), *common, '--save-baseline', str(base)]), stdout=out) == 0
    assert json.loads(out.getvalue())['integrated']['baseline_saved'] == str(base)
    out = io.StringIO()
    assert analyze(build_parser().parse_args(
        ['analyze', str(later), *common, '--baseline', str(base)]), stdout=out) == 0
    integrated = json.loads(out.getvalue())['integrated']
    assert integrated['baseline'] == str(base)
    assert integrated['fault_detected'] is False
    assert 0.0 <= integrated['baseline_shift_rev'] < 1.0
    err = io.StringIO()
    assert analyze(build_parser().parse_args(
        ['analyze', str(later), *common, '--baseline', str(base), '--window-only']),
        stdout=io.StringIO(), stderr=err) == 2
    assert '--baseline' in err.getvalue()
    err = io.StringIO()
    assert analyze(build_parser().parse_args(
        ['analyze', str(later), *common, '--baseline', str(tmp_path / 'none.npz')]),
        stdout=io.StringIO(), stderr=err) == 2
    assert 'none.npz: no such file' in err.getvalue()


def test_the_nodes_baseline_file_is_read_once_and_again_when_it_changes(baseline, tmp_path):
    import os

    from gear_diag_node.streaming import BaselineFiles

    files = BaselineFiles()
    assert files.get('') is None
    path = str(baseline.save(tmp_path / 'b.npz'))
    first = files.get(path)
    assert files.get(path) is first
    st = os.stat(path)
    os.utime(path, (st.st_atime, st.st_mtime + 10))
    assert files.get(path) is not first
    with pytest.raises(DiagnosisError, match='integration_baseline'):
        files.get(str(tmp_path / 'gone.npz'))


def test_alignment_follows_the_tooth_pattern_not_the_mesh_harmonics():
    # Between two records the mesh harmonics' phase moves a little with the load; the
    # detectors test the tooth-to-tooth pattern, so that is what must line up.
    from gear_diag_node.dsp.tsa import _regular_orders

    z, p = 16, 16 * 64
    k = np.arange(p)
    rng = np.random.default_rng(3)
    pattern = sum(0.02 * np.cos(2 * np.pi * m * k / p + rng.uniform(0, 2 * np.pi))
                  for m in range(3, 200) if m % z not in (0, 1, z - 1))

    def mesh(phase):
        return sum(np.cos(2 * np.pi * h * z * k / p + h * phase) / h for h in (1, 2, 3))

    reference = mesh(0.0) + pattern
    current = rotate(mesh(0.15) + pattern, 100.4)  # the mesh moved 0.15 rad, then a turn
    tested = ~_regular_orders(p, z, 2)
    assert abs(align_shift(current, reference, orders=tested) - 100.4) < 0.01
    assert abs(align_shift(current, reference) - 100.4) > 0.05  # pulled by the mesh


def test_a_mesh_phase_angle_leaves_the_record_ends_out_and_matches_its_own_halves():
    # The mesh-phase angle is bent over the first and last revolutions of a record (the
    # band-pass rings into the zero padding, 0.1 pitch at the first sample of a measured
    # record): they are left out of the averages. On this synthetic record the halves match
    # with or without them; the revolution count shows they are gone.
    cfg = IntegrationConfig(angle_source='mesh_phase')
    x = wheel_record(30.0, 21, 40.0, variation=0.05)
    half = x.size // 2
    base = record_baseline(x[:half], FS, SHAFT_HZ, config=cfg)
    r = integrate_record(x[half:], FS, SHAFT_HZ, config=cfg, baseline=base)
    assert not r.fault_detected, r.best.detection.score
    whole = integrate_record(x, FS, SHAFT_HZ, config=cfg)
    assert whole.revolutions <= int(40.0 * SHAFT_HZ) - 6  # 3 revolutions off each end


def test_content_above_the_raw_bins_nyquist_order_does_not_break_the_cancellation():
    # A 12.8 kHz record of a 32-tooth pinion at 1785 rpm (SpectraQuest-like: 13.4 samples per
    # pitch, so the raw TSA has 8 bins per pitch and its Nyquist order is 3.8 kHz) ringing a
    # 4.8 kHz mode, wheels with 5 % tooth-to-tooth variation, mesh-phase angle. Content above
    # the bins' Nyquist order folded into the raw TSA in a way set by the fraction of a bin
    # at which each run starts, so the same healthy wheels scored 0.8-2.1 against their own
    # baseline (flagged at one of these offsets). The raw TSA's anti-alias low-pass
    # (tsa.raw_lowpass_gain) leaves 0.2-0.3.
    fs, zp, zg, rpm = 12800.0, 32, 80, 1785.0
    cfg = IntegrationConfig(teeth_pinion=zp, teeth_gear=zg, angle_source='mesh_phase')

    def record(seed: int, offset: int) -> np.ndarray:
        clean = gear_signal(fs_hz=fs, rpm=rpm, teeth_pinion=zp, teeth_gear=zg, noise_std=0.0,
                            seed=7, duration_s=30.0 + offset / fs, tooth_variation=0.05,
                            resonance_hz=4800.0)[offset:]
        rng = np.random.default_rng([seed, 3])
        return clean + rng.standard_normal(clean.size) * np.std(clean) / 10 ** 1.5

    reference = record_baseline(record(100, 0), fs, rpm / 60.0, config=cfg)
    for seed, offset in enumerate((3, 500, 1237, 4001)):
        r = integrate_record(record(seed, offset), fs, rpm / 60.0, config=cfg,
                             baseline=reference)
        assert not r.fault_detected and r.best.detection.score < 0.6, (
            offset, r.best.detection.method, r.best.detection.score)
