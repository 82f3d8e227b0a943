"""What an integrated detection does to the node's level, and why it raises none by default."""

from __future__ import annotations

import numpy as np
import pytest

from gear_diag_node.dsp.errors import StreamError
from gear_diag_node.streaming import Level, classify_window

QUIET = {'fault_detected': False, 'fault_kind': 'healthy', 'kurtosis': 3.0}


@pytest.mark.parametrize('setting, expected', [('off', Level.OK), ('warn', Level.WARN),
                                               ('error', Level.ERROR)])
def test_an_integrated_detection_raises_the_configured_level(setting, expected):
    values = {**QUIET, 'integrated_fault_detected': True}
    assert classify_window(values, integration_level=setting) is expected
    assert classify_window({**QUIET, 'integrated_fault_detected': False},
                           integration_level=setting) is Level.OK


def test_a_window_spall_is_an_error_whatever_the_integration_level():
    values = {**QUIET, 'fault_detected': True, 'fault_kind': 'double_tooth',
              'integrated_fault_detected': False}
    assert classify_window(values, integration_level='off') is Level.ERROR


def test_an_unknown_integration_level_is_refused_naming_it():
    with pytest.raises(StreamError, match=r"integration_level='loud' must be one of"):
        classify_window(QUIET, integration_level='loud')


@pytest.mark.slow
def test_the_integrated_detector_flags_a_healthy_gear_after_40_s_so_it_raises_no_level():
    # Measured limit behind the default integration_level: off (config/diag.yaml): a
    # deterministic gear-synchronous residual of the healthy, noise-free model grows above
    # the detector's noise-based threshold with integration time. When this test fails
    # because the detector no longer does so, revisit the default and the README.
    from gear_diag_node.dsp.tsa import integrate_record
    from gear_diag_node.parameters import default_config_path, read_parameter_file
    from gear_sim_node.model import SimConfig, simulate

    x = simulate(SimConfig(rpm=1500.0, spalled_teeth=(), duration_s=40.0)).a_py
    short = integrate_record(x[:10 * 65536], 65536.0, 25.0)
    long = integrate_record(x, 65536.0, 25.0)
    assert not short.fault_detected
    assert long.fault_detected and long.faulty_shaft == 'gear'
    assert read_parameter_file(default_config_path())['integration_level'] == 'off'
    values = {**QUIET, 'integrated_fault_detected': bool(long.fault_detected)}
    assert classify_window(values, integration_level='off') is Level.OK
    assert np.isfinite(x).all()
