"""What an integrated detection does to the node's level, and its healthy negative control."""

from __future__ import annotations

import math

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


def test_the_baseline_level_is_an_error_only_for_a_result_tested_against_a_baseline():
    # The shipped setting: without a healthy reference a real gearbox's own pattern is
    # flagged (docs/accuracy.md, "Measured records"), so such a result is published only.
    against = {**QUIET, 'integrated_fault_detected': True, 'integrated_baseline_shift_rev': 0.3}
    alone = {**against, 'integrated_baseline_shift_rev': float('nan')}
    assert classify_window(against, integration_level='baseline') is Level.ERROR
    assert classify_window(alone, integration_level='baseline') is Level.OK
    assert classify_window({**QUIET, 'integrated_fault_detected': True},
                           integration_level='baseline') is Level.OK
    assert classify_window({**against, 'integrated_fault_detected': False},
                           integration_level='baseline') is Level.OK


def test_a_window_spall_is_an_error_whatever_the_integration_level():
    values = {**QUIET, 'fault_detected': True, 'fault_kind': 'double_tooth',
              'integrated_fault_detected': False}
    assert classify_window(values, integration_level='off') is Level.ERROR


def test_an_unknown_integration_level_is_refused_naming_it():
    with pytest.raises(StreamError, match=r"integration_level='loud' must be one of"):
        classify_window(QUIET, integration_level='loud')


@pytest.mark.slow
@pytest.mark.parametrize('rpm', [900.0, 1500.0, 3000.0, 4500.0])
def test_the_healthy_model_raises_no_integrated_alarm_for_two_minutes(rpm):
    # The model's own healthy output is the negative control of the integrated detector,
    # noise-free and at 30 dB, over 2 min (a deterministic residual would grow with the
    # revolutions averaged: before the angle binner's edge guard the gear shaft was flagged
    # after 40 s at 1500 rpm; before the tooth test, a numerical comb of the simulator at
    # 900 rpm after 30 s). The default level raises nothing without a baseline, for what
    # real wheels add (docs/accuracy.md).
    from gear_diag_node.dsp.tsa import integrate_record
    from gear_diag_node.parameters import default_config_path, read_parameter_file
    from gear_sim_node.model import SimConfig, simulate

    clean = simulate(SimConfig(rpm=rpm, spalled_teeth=(), duration_s=120.0)).a_py
    noisy = clean + np.random.default_rng(int(rpm)).standard_normal(clean.size) * (
        np.std(clean) / 10 ** (30.0 / 20.0))
    for x in (clean, noisy):
        for seconds in (30, 120):
            r = integrate_record(x[:seconds * 65536], 65536.0, rpm / 60.0)
            assert not r.fault_detected, (rpm, seconds, r.best.shaft, r.best.detection.score)
            assert r.best.detection.score < 1.0
    level = read_parameter_file(default_config_path())['integration_level']
    assert level == 'baseline'
    assert classify_window({**QUIET, 'integrated_fault_detected': True,
                            'integrated_baseline_shift_rev': math.nan},
                           integration_level=level) is Level.OK
    assert classify_window({**QUIET, 'integrated_fault_detected': False},
                           integration_level=level) is Level.OK
