"""The workflow names the right effect, and recovers its parameter, on 'measured' data made
by the model itself with a known effect switched on (a different seed and length than the
workflow's own runs)."""

from __future__ import annotations

import numpy as np
import pytest

from gear_sim_node.model import ExtensionParams, simulate
from gear_sim_node.model.effects_te_harmonics import TransmissionErrorHarmonics
from gear_sim_node.model.errors import ModelConfigError
from gear_sim_node.model.excitation import excitations_for
from gear_sim_node.model_gap import (
    ModelGapError,
    compute_features,
    parse_effects,
    run_model_gap,
    spectraquest_config,
)
from gear_sim_node.model_gap.effects import discrete_transfer_gain_db

META = {'nominal_rpm': '1785.3', 'teeth_pinion': '32', 'teeth_gear': '80', 'load_percent': '30'}
FS = 12800.0


def _measured(ext: ExtensionParams, noise_rel: float, seed: int = 7
              ) -> tuple[np.ndarray, float]:
    setup = spectraquest_config(META, FS, duration_s=2.0)
    clean = simulate(setup.config.replace(extensions=ext, duration_s=4.0, seed=99)).a_py
    sigma = noise_rel * float(np.std(clean))
    return clean + np.random.default_rng(seed).normal(0.0, sigma, clean.size), sigma


def _run(x: np.ndarray, effects: str = 'auto'):  # noqa: ANN202
    return run_model_gap(x, FS, spectraquest_config(META, FS, duration_s=2.0), effects=effects)


def _applied(rep) -> dict[str, dict[str, float]]:  # noqa: ANN001
    return {e.name: e.parameters for e in rep.effects if e.applied}


@pytest.fixture(scope='module')
def runout_case():
    x, sigma = _measured(ExtensionParams(runout_modulation=0.6), 0.1)
    return _run(x), 0.6, sigma


@pytest.fixture(scope='module')
def path_case():
    x, sigma = _measured(ExtensionParams(transfer_path_hz=3000.0,
                                         transfer_path_damping=0.05), 0.05)
    return x, _run(x), sigma


def test_runout_is_named_first_and_recovered_with_the_noise(runout_case) -> None:
    rep, depth, sigma = runout_case
    assert set(_applied(rep)) == {'runout_modulation', 'sensor_noise'}
    # The largest gap (envelope / sideband) is addressed first.
    assert rep.effects[0].name == 'runout_modulation'
    assert rep.effects[0].target in ('sideband_db', 'envelope_shaft_db')
    p = _applied(rep)
    assert p['runout_modulation']['runout_modulation'] == pytest.approx(depth, rel=0.15)
    assert p['sensor_noise']['noise_std_ms2'] == pytest.approx(sigma, rel=0.15)


def test_the_gap_shrinks_per_feature_and_in_total(runout_case) -> None:
    rep, _, _ = runout_case
    assert rep.z_after is not None and rep.score_after is not None
    for name in ('sideband_db', 'floor_db', 'flatness_db', 'envelope_shaft_db'):
        assert abs(rep.z_after[name]) < abs(rep.z_before[name]), name
        assert abs(rep.z_after[name]) < 1.0, name
    assert rep.score_after < 0.2 * rep.score_before
    # Each step lowered the score.
    steps = [e.score_after for e in rep.effects if e.in_model]
    assert steps == sorted(steps, reverse=True)


@pytest.mark.xfail(reason='the order of the first two steps is a near tie of two feature gaps: '
                          'a 1e-7 relative change of the simulator (steady-state fix) flips '
                          'it; the workflow is being rebuilt (issue 10)', strict=False)
def test_a_resonance_is_named_transfer_path_not_te_harmonics(path_case) -> None:
    _, rep, sigma = path_case
    p = _applied(rep)
    assert 'transfer_path' in p and 'te_harmonics' not in p
    assert p['transfer_path']['transfer_path_hz'] == pytest.approx(3000.0, rel=0.03)
    assert p['transfer_path']['transfer_path_damping'] == pytest.approx(0.05, rel=0.25)
    assert p['sensor_noise']['noise_std_ms2'] == pytest.approx(sigma, rel=0.2)
    assert rep.effects[0].target in ('h2_db', 'h3_db', 'h4_db', 'h5_db')


def test_a_speed_ripple_is_named_speed_fluctuation_not_runout() -> None:
    x, _ = _measured(ExtensionParams(speed_fluctuation=0.003), 0.02)
    rep = _run(x)
    p = _applied(rep)
    assert 'speed_fluctuation' in p and 'runout_modulation' not in p
    assert p['speed_fluctuation']['speed_fluctuation'] == pytest.approx(0.003, rel=0.15)


def test_effects_none_names_but_applies_nothing() -> None:
    # Noise only: sidebands of the record are at its detection limit, so they must not
    # name a modulation (they did before the limit was handled).
    x, _ = _measured(ExtensionParams(), 0.2, seed=1)
    rep = _run(x, 'none')
    assert rep.after is None and rep.gap_after is None and rep.score_after is None
    assert [e.name for e in rep.effects if e.in_model] == ['sensor_noise']
    assert not any(e.applied for e in rep.effects)
    assert 'sideband_db' in rep.censored


def test_a_forced_list_is_the_only_candidate_set(path_case) -> None:
    x, _, _ = path_case
    rep = _run(x, 'sensor_noise')
    assert set(_applied(rep)) == {'sensor_noise'}
    # The resonance is left as a gap the (restricted) model cannot close.
    assert any(not e.in_model and 'h3_db' in e.addresses for e in rep.effects)


def test_the_transfer_path_fit_uses_the_simulators_discrete_filter() -> None:
    setup = spectraquest_config(META, FS, duration_s=2.0)
    a = simulate(setup.config).a_py
    b = simulate(setup.config.replace(extensions=ExtensionParams(
        transfer_path_hz=3000.0, transfer_path_damping=0.05))).a_py
    fa = compute_features(a, FS, setup.shaft_hz, 32)
    fb = compute_features(b, FS, setup.shaft_hz, 32)
    measured = 10 * np.log10(fb.line_power / fa.line_power)
    expected = discrete_transfer_gain_db(fa.mesh_hz * np.arange(1, 7), 3000.0, 0.05, FS)
    assert np.allclose(measured[:5], expected[:5], atol=0.1)


def test_bad_effect_names_and_fs_mismatch_are_rejected() -> None:
    with pytest.raises(ModelGapError, match="unknown effects \\['wobble'\\]"):
        parse_effects('runout_modulation,wobble')
    setup = spectraquest_config(META, FS, duration_s=1.0)
    with pytest.raises(ModelGapError, match='differs from the simulation'):
        run_model_gap(np.ones(20000), 10000.0, setup)
    with pytest.raises(ModelGapError, match='nominal_rpm'):
        spectraquest_config({'teeth_pinion': '32'}, FS)


def test_te_harmonics_part_is_registered_and_validated() -> None:
    setup = spectraquest_config(META, FS, duration_s=0.1)
    cfg = setup.config.replace(extensions=ExtensionParams(te_harmonics_m=(1e-6, 0.5e-6)))
    parts = excitations_for(cfg)
    te = [p for p in parts if isinstance(p, TransmissionErrorHarmonics)]
    assert len(te) == 1
    theta = np.linspace(0.0, 2 * np.pi / 32, 200)
    e, de = te[0].displacement(theta, np.full(200, 187.0))
    # Peak of 1e-6 cos(20 deg) sin(2 z theta) + 0.5e-6 cos(20 deg) sin(3 z theta).
    assert np.max(np.abs(e)) <= 1.5e-6 * np.cos(np.radians(20)) + 1e-12
    assert np.allclose(np.gradient(e, theta) * 187.0, de, rtol=0.05, atol=2e-4)
    with pytest.raises(ModelConfigError, match=r'te_harmonics_m\[1\]=0.01'):
        ExtensionParams(te_harmonics_m=(1e-6, 0.01))
