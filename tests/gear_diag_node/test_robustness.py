"""The verdict does not change under perturbations that carry no fault information.

Hypothesis draws the perturbations of :mod:`perturb` (window shift by any fraction of a
revolution, noise seed, +-0.5 % speed error, +-3 dB on a structural resonance anywhere in the
analysis span, 2 % broadband change) for simulated records (the gearbox model) and for the
real MFPT bearing records; the default configuration (``config/diag.yaml``, the established
chain) must give the same, right, verdict every time.
"""

import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gear_diag_node.dsp.pipeline import diagnose
from gear_diag_node.parameters import config_from_parameter_file, default_config_path

sys.path.insert(0, str(Path(__file__).parent))
from perturb import Perturbation, perturbed_window  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
MFPT = REPO.parent / 'shared' / 'data' / 'mfpt_bearing'
MFPT_BEARING = 'n=8,d=0.235,D=1.245,angle=0'
FS_SIM = 65536.0


def perturbations(fs_hz: float) -> st.SearchStrategy[Perturbation]:
    return st.builds(
        Perturbation,
        shift_rev=st.floats(0.0, 1.0, exclude_max=True),
        seed=st.integers(0, 2**31 - 1),
        speed_error=st.floats(-0.005, 0.005),
        resonance_hz=st.floats(1000.0, fs_hz / 2.56 * 0.9),
        resonance_gain_db=st.floats(-3.0, 3.0),
        broadband_rel=st.sampled_from([0.0, 0.02]),
    )


@lru_cache(maxsize=4)
def simulated(rpm: float, teeth: tuple[int, ...]) -> np.ndarray:
    from gear_sim_node.model import SimConfig, simulate

    return np.asarray(simulate(SimConfig(rpm=rpm, spalled_teeth=teeth, duration_s=1.2,
                                         fs_hz=FS_SIM)).a_py)


def verdict(d):
    return (d.fault_detected, d.fault_family, d.fault_kind, d.h_estimate)


SIM_CASES = {
    'H=1 at 1500 rpm': (1500.0, (0, 2), (True, 'pinion', 'double_tooth', 1)),
    'one spall at 1500 rpm': (1500.0, (0,), (True, 'pinion', 'single_tooth', None)),
    'H=0 at 4500 rpm': (4500.0, (0, 1), (True, 'pinion', 'double_tooth', 0)),
    'healthy at 1500 rpm': (1500.0, (), (False, None, 'healthy', None)),
}


@pytest.mark.parametrize('case', list(SIM_CASES))
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=perturbations(FS_SIM))
def test_the_simulated_verdict_holds_under_perturbations_without_fault_information(case, p):
    rpm, teeth, truth = SIM_CASES[case]
    x = perturbed_window(simulated(rpm, teeth), FS_SIM, rpm / 60.0, 1.0, p, noise_rel=0.01)
    cfg = config_from_parameter_file(default_config_path(), fs_hz=FS_SIM,
                                     rpm=rpm * (1.0 + p.speed_error))
    d = diagnose(x, cfg)
    assert verdict(d) == truth, d.notes
    if d.fault_detected:
        assert d.fault_frequency_hz == pytest.approx(rpm / 60.0, rel=0.01)


def mfpt_records() -> list[str]:
    return sorted(p.stem for p in MFPT.glob('*.npz')) if MFPT.is_dir() else []


@pytest.mark.skipif(not MFPT.is_dir(), reason=f'MFPT records not found at {MFPT} '
                    '(shared/data beside the repository)')
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=perturbations(48828.0), record=st.sampled_from(mfpt_records() or ['none']))
def test_the_mfpt_verdict_holds_under_perturbations_without_fault_information(p, record):
    z = np.load(MFPT / f'{record}.npz')
    fs, shaft = float(z['fs_hz']), float(z['shaft_hz'])
    x = perturbed_window(z['g'], fs, shaft, 2.9, p, noise_rel=0.01)
    # The MFPT rig has no gear: its configuration has the bearing's families only.
    cfg = config_from_parameter_file(default_config_path(), fs_hz=fs,
                                     rpm=60.0 * shaft * (1.0 + p.speed_error),
                                     families=(), bearings=(MFPT_BEARING,))
    d = diagnose(x, cfg)
    family, order = ('BPFO', 3.245) if record.startswith('outer') else ('BPFI', 4.755)
    assert (d.fault_detected, d.fault_family, d.fault_kind) == (True, family, 'non_tooth'), \
        d.candidates[:2]
    assert d.fault_frequency_hz == pytest.approx(order * shaft, rel=0.02)


@pytest.mark.skipif(not MFPT.is_dir(), reason=f'MFPT records not found at {MFPT} '
                    '(shared/data beside the repository)')
@pytest.mark.parametrize('families', [
    ('--bearing',), ('BPFO=3.245', 'BPFI=4.755', 'BSF=2.5546', 'FTF=0.40562')],
    ids=['geometry', 'orders'])
def test_every_mfpt_record_is_right_with_the_default_chain(families):
    """Issue 14 target: 14 of 14, family right, fundamental within 2 % of the order."""
    wrong = []
    for record in mfpt_records():
        z = np.load(MFPT / f'{record}.npz')
        fs, shaft = float(z['fs_hz']), float(z['shaft_hz'])
        extra = ({'bearings': (MFPT_BEARING,)} if families == ('--bearing',) else
                 {'families': ('pinion=1@pinion', 'gear=1@gear', *families)})
        cfg = config_from_parameter_file(default_config_path(), fs_hz=fs, rpm=60.0 * shaft,
                                         **extra)
        d = diagnose(z['g'], cfg)
        family, order = ('BPFO', 3.245) if record.startswith('outer') else ('BPFI', 4.755)
        if (d.fault_family != family or d.fault_kind != 'non_tooth'
                or abs(d.fault_frequency_hz / (order * shaft) - 1.0) > 0.02):
            wrong.append((record, d.fault_family, d.fault_frequency_hz))
    assert len(mfpt_records()) == 14
    assert not wrong


@pytest.mark.skipif(not MFPT.is_dir(), reason=f'MFPT records not found at {MFPT} '
                    '(shared/data beside the repository)')
def test_every_1s_window_of_every_mfpt_record_is_right():
    """docs/real_data.md: 1-s windows every 0.5 s (70), as a streaming node would see them."""
    wrong = []
    n_windows = 0
    for record in mfpt_records():
        z = np.load(MFPT / f'{record}.npz')
        fs, shaft = float(z['fs_hz']), float(z['shaft_hz'])
        cfg = config_from_parameter_file(default_config_path(), fs_hz=fs, rpm=60.0 * shaft,
                                         bearings=(MFPT_BEARING,))
        family, order = ('BPFO', 3.245) if record.startswith('outer') else ('BPFI', 4.755)
        n = int(fs)
        for start in range(0, z['g'].shape[0] - n + 1, n // 2):
            d = diagnose(z['g'][start:start + n], cfg)
            n_windows += 1
            if (d.fault_family != family
                    or abs(d.fault_frequency_hz / (order * shaft) - 1.0) > 0.02):
                wrong.append((record, start / fs, d.fault_family))
    assert n_windows == 70
    assert not wrong
