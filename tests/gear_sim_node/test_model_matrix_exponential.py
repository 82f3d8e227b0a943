"""The simulator's matrix exponential against scipy.linalg.expm (Al-Mohy and Higham 2009)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from gear_sim_node.model import SimConfig
from gear_sim_node.model.dynamics import LinearGearModel, _augmented_matrices
from gear_sim_node.model.matrix_exponential import expm


@pytest.mark.parametrize('rpm_torque', [(1500.0, 20.0), (4500.0, 80.0)])
@pytest.mark.parametrize('step_s', [1 / 65536 / 2**10, 1 / 65536, 1e-3])
def test_the_models_exponentials_match_scipy_to_rounding(rpm_torque, step_s):
    # The model's matrices mix m, m/s and N (entries 1 .. 1e9): unbalanced, plain scaling and
    # squaring loses 7-8 digits here; balanced it is at rounding level.
    pair = SimConfig(rpm=rpm_torque[0], input_torque_nm=rpm_torque[1]).pair
    model = LinearGearModel.from_params(pair)
    aug = _augmented_matrices(model, np.linspace(0.5e8, 5e8, 64)) * step_s
    ref = scipy.linalg.expm(aug)
    scale = np.abs(ref).max(axis=(0, 1))  # per column: the units of the state
    assert np.max(np.abs(expm(aug) - ref) / scale) < 1e-13


@pytest.mark.parametrize('n', [1, 2, 6, 10])
@pytest.mark.parametrize('magnitude', [1e-8, 1e-2, 1.0, 8.0])
def test_random_matrices_match_scipy(n, magnitude):
    rng = np.random.default_rng(n * 1000 + int(magnitude * 10))
    a = rng.standard_normal((16, n, n)) * magnitude
    ref = scipy.linalg.expm(a)
    err = np.linalg.norm(expm(a) - ref, ord=1, axis=(1, 2)) / np.linalg.norm(ref, ord=1,
                                                                            axis=(1, 2))
    assert err.max() < 1e-12


def test_known_exponentials():
    np.testing.assert_allclose(expm(np.zeros((3, 3))), np.eye(3), rtol=0, atol=1e-15)
    rot = expm(np.array([[0.0, -np.pi / 2], [np.pi / 2, 0.0]]))
    np.testing.assert_allclose(rot, [[0.0, -1.0], [1.0, 0.0]], atol=1e-15)
    d = np.diag([-3.0, 0.5, 40.0])
    np.testing.assert_allclose(expm(d), np.diag(np.exp([-3.0, 0.5, 40.0])), rtol=1e-13)
    assert expm(np.ones((4, 2, 2))).shape == (4, 2, 2)


@pytest.mark.parametrize('bad', [np.ones((2, 3)), np.ones(3), np.array([[np.nan]])])
def test_bad_input_names_the_problem(bad):
    with pytest.raises(ValueError, match='square|finite'):
        expm(bad)
