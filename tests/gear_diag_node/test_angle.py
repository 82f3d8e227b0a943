"""Shaft angle from speed, tacho pulses and the mesh-line phase (gear_diag_node.dsp.angle)."""

from __future__ import annotations

import numpy as np
import pytest

from gear_diag_node.dsp.angle import (
    angle_from_mesh_phase,
    angle_from_pulses,
    angle_from_speed,
    constant_speed_angle,
)
from gear_diag_node.dsp.errors import DiagnosisError

FS = 65536.0


def drifting_angle(n: int, f0_hz: float, drift: float) -> np.ndarray:
    """True angle (rev) of a shaft whose speed ramps from f0 to f0 (1 + drift) over n samples."""
    t = np.arange(n) / FS
    duration = n / FS
    return f0_hz * (t + 0.5 * drift * t * t / duration)


def test_constant_speed_angle_counts_revolutions_from_the_run_start():
    theta = constant_speed_angle(4, FS, 25.0, start_sample=65536)
    assert theta[0] == pytest.approx(25.0)
    assert np.allclose(np.diff(theta), 25.0 / FS)


def test_angle_from_speed_integrates_a_speed_ramp_exactly():
    n = 65536
    f = 25.0 * (1 + 0.02 * np.arange(n) / n)
    true = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]))]) / FS
    theta = angle_from_speed(f, FS)
    assert np.max(np.abs(theta - true)) < 1e-12
    assert theta[-1] == pytest.approx(25.0 * 1.01, rel=1e-4)


def test_angle_from_pulses_puts_every_pulse_on_a_whole_revolution():
    n = 4 * 65536
    true = drifting_angle(n, 25.0, 0.05)
    pulses = np.interp(np.arange(1, int(true[-1])), true, np.arange(n))
    theta = angle_from_pulses(pulses, n)
    on_pulses = np.interp(pulses, np.arange(n), theta)
    assert np.allclose(on_pulses, np.arange(pulses.size), atol=1e-9)
    # Between pulses the interpolation errs by far less than a tooth pitch (1/16 rev).
    inside = (np.arange(n) > pulses[0]) & (np.arange(n) < pulses[-1])
    assert np.max(np.abs(theta[inside] - (true[inside] - true[int(pulses[0])]))) < 1e-3


def test_angle_from_mesh_phase_follows_a_slow_drift_through_noise():
    n = 10 * 65536
    true = drifting_angle(n, 25.0, 0.01)  # 1 % over 10 s: 1.25 rev behind a constant speed
    rng = np.random.default_rng(3)
    x = (np.sin(2 * np.pi * 16 * true) + 0.5 * np.sin(2 * np.pi * 32 * true + 1.0)
         + 2.0 * rng.standard_normal(n))
    theta = angle_from_mesh_phase(x, FS, 25.0, 16)
    err = theta - (true - true[0])
    err -= np.median(err)
    assert np.max(np.abs(err[1000:-1000])) < 0.05 / 16  # a twentieth of a pitch
    # A constant speed would be off by more than a revolution at the end.
    assert abs(constant_speed_angle(n, FS, 25.0)[-1] - true[-1]) > 1.0


def test_angle_from_mesh_phase_rejects_a_record_shorter_than_eight_revolutions():
    with pytest.raises(DiagnosisError, match='at least 8 revolutions'):
        angle_from_mesh_phase(np.zeros(1000), FS, 25.0, 16)


def test_angle_from_mesh_phase_rejects_a_mesh_above_the_analysis_span():
    with pytest.raises(DiagnosisError, match='above max_frequency_hz'):
        angle_from_mesh_phase(np.zeros(65536), FS, 25.0, 16, max_frequency_hz=300.0)


def test_angle_from_mesh_phase_rejects_a_harmonic_above_nyquist():
    with pytest.raises(DiagnosisError, match='harmonic=500'):
        angle_from_mesh_phase(np.random.default_rng(0).standard_normal(65536), FS, 25.0, 16,
                              harmonic=500)


def test_angle_from_mesh_phase_rejects_too_few_teeth():
    with pytest.raises(DiagnosisError, match='teeth=2'):
        angle_from_mesh_phase(np.zeros(65536), FS, 25.0, 2)


def test_angle_from_speed_rejects_a_stopped_shaft():
    with pytest.raises(DiagnosisError, match='> 0 Hz everywhere'):
        angle_from_speed(np.array([25.0, 0.0, 25.0]), FS)


def test_angle_from_speed_rejects_a_scalar():
    with pytest.raises(DiagnosisError, match='at least 2 samples'):
        angle_from_speed(np.array([25.0]), FS)


def test_angle_from_pulses_rejects_unordered_pulses():
    with pytest.raises(DiagnosisError, match='strictly increasing'):
        angle_from_pulses(np.array([10.0, 5.0, 20.0]), 100)


def test_angle_from_pulses_needs_two_pulses():
    with pytest.raises(DiagnosisError, match='at least 2 pulses'):
        angle_from_pulses(np.array([10.0]), 100)


def test_angle_from_pulses_rejects_zero_pulses_per_revolution():
    with pytest.raises(DiagnosisError, match='pulses_per_rev=0'):
        angle_from_pulses(np.array([1.0, 2.0]), 100, pulses_per_rev=0)


def test_constant_speed_angle_rejects_a_negative_speed():
    with pytest.raises(DiagnosisError, match='shaft_hz=-1'):
        constant_speed_angle(10, FS, -1.0)
