"""TSA parts and gear metrics (gear_diag_node.dsp.gear_metrics) against their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.gear_metrics import (
    average_parts,
    energy_ratio,
    fm0,
    fm4,
    gear_metrics,
    m6a,
    m8a,
    na4,
    residual_sum_of_squares,
)

Z = 16
P = Z * 256


def angle() -> np.ndarray:
    return np.arange(P) / P


def test_a_pure_mesh_tone_is_all_regular_and_fm0_is_two():
    tsa = 3.0 * np.cos(2 * np.pi * Z * angle() + 0.4)
    parts = average_parts(tsa, Z)
    assert np.max(np.abs(parts.regular - tsa)) < 1e-12
    assert np.max(np.abs(parts.difference)) < 1e-12
    assert parts.mesh_amplitudes[0] == pytest.approx(3.0)
    assert fm0(parts) == pytest.approx(2.0, rel=1e-3)  # peak-to-peak 6 over amplitude 3


def test_sidebands_stay_in_the_residual_and_leave_the_difference():
    th = angle()
    side = 0.2 * np.cos(2 * np.pi * (Z + 1) * th)
    other = 0.1 * np.cos(2 * np.pi * (Z + 5) * th)
    parts = average_parts(np.cos(2 * np.pi * Z * th) + side + other + 0.3 * np.cos(
        2 * np.pi * th), Z)
    assert np.allclose(parts.residual, side + other, atol=1e-12)
    assert np.allclose(parts.difference, other, atol=1e-12)


def test_gaussian_difference_has_the_gaussian_moments():
    rng = np.random.default_rng(0)
    parts = average_parts(rng.standard_normal(Z * 4096), Z)
    assert fm4(parts) == pytest.approx(3.0, abs=0.1)
    assert m6a(parts) == pytest.approx(15.0, rel=0.1)
    assert m8a(parts) == pytest.approx(105.0, rel=0.25)


def test_one_impulse_per_revolution_raises_fm4_and_m6a_far_above_gaussian():
    rng = np.random.default_rng(1)
    tsa = np.cos(2 * np.pi * Z * angle()) + 0.05 * rng.standard_normal(P)
    tsa[1000:1010] += 2.0
    parts = average_parts(tsa, Z)
    assert fm4(parts) > 20.0
    assert m6a(parts) > 20.0 * 15.0


def test_metrics_do_not_change_with_the_gain():
    rng = np.random.default_rng(2)
    tsa = np.cos(2 * np.pi * Z * angle()) + 0.1 * rng.standard_normal(P)
    tsa[500:520] += 1.0
    a = gear_metrics(average_parts(tsa, Z))
    b = gear_metrics(average_parts(1000.0 * tsa, Z))
    for name in ('fm0', 'fm4', 'na4', 'm6a', 'm8a', 'energy_ratio'):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9)


def test_energy_ratio_is_the_rms_ratio_of_difference_and_regular():
    th = angle()
    tsa = 2.0 * np.cos(2 * np.pi * Z * th) + 0.5 * np.cos(2 * np.pi * (Z + 4) * th)
    assert energy_ratio(average_parts(tsa, Z)) == pytest.approx(0.25, rel=1e-9)


def test_na4_without_an_ensemble_is_the_kurtosis_of_the_residual():
    rng = np.random.default_rng(3)
    parts = average_parts(rng.standard_normal(P), Z)
    r = parts.residual - parts.residual.mean()
    assert na4(parts) == pytest.approx(np.mean(r**4) / np.mean(r**2) ** 2, rel=1e-12)


def test_na4_grows_when_the_residual_outgrows_the_run_ensemble():
    rng = np.random.default_rng(4)
    early = [residual_sum_of_squares(average_parts(rng.standard_normal(P), Z))
             for _ in range(5)]
    same = average_parts(rng.standard_normal(P), Z)
    grown = average_parts(3.0 * rng.standard_normal(P), Z)
    assert na4(same, early) == pytest.approx(3.0, abs=0.3)
    # Kurtosis normalises the growth away; NA4 keeps it: 3 * 9^2 / ((5 + 9) / 6)^2 = 45.
    assert fm4(grown) == pytest.approx(3.0, abs=0.3)
    assert na4(grown, early) > 20.0


def test_average_parts_rejects_too_few_points_per_tooth():
    with pytest.raises(DiagnosisError, match='at least 4 points per tooth'):
        average_parts(np.zeros(40), 16)


def test_average_parts_rejects_non_finite_values():
    tsa = np.zeros(P)
    tsa[3] = np.nan
    with pytest.raises(DiagnosisError, match='finite'):
        average_parts(tsa, Z)


def test_average_parts_rejects_shaft_orders_reaching_the_first_sideband():
    with pytest.raises(DiagnosisError, match='shaft_orders=15'):
        average_parts(np.zeros(P), Z, shaft_orders=15)


def test_na4_rejects_a_negative_ensemble_term():
    with pytest.raises(DiagnosisError, match='ensemble_sums_of_squares'):
        na4(average_parts(np.random.default_rng(0).standard_normal(P), Z), [-1.0])
