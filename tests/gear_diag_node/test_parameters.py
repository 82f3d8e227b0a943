import dataclasses

import pytest

from gear_diag_node.dsp.config import DiagnosisConfig
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.parameters import (
    NONE_AS_MINUS_ONE,
    config_from_parameter_file,
    config_from_parameters,
    default_config_path,
    parameter_defaults,
    read_parameter_file,
)

FS = 65536.0


def test_the_shipped_parameter_file_gives_automatic_speed_and_kurtogram_limits():
    path = default_config_path()
    assert path.is_file()
    c = config_from_parameter_file(path, fs_hz=FS)
    assert c.rpm is None and c.fk_nlevel is None and c.fk_min_bandwidth_hz is None
    assert c.fk_max_frequency_hz is None
    assert c.method == 'vmd-fk' and c.vmd_K == 7 and c.corr_threshold == 0.6
    assert [f.name for f in c.families] == ['pinion', 'gear']
    assert config_from_parameter_file(path, fs_hz=FS, rpm=900.0).rpm == 900.0


def test_every_field_that_may_be_none_has_a_minus_one_parameter():
    may_be_none = {f.name for f in dataclasses.fields(DiagnosisConfig) if f.default is None}
    assert may_be_none == set(NONE_AS_MINUS_ONE)


def test_the_parameter_defaults_read_back_as_the_library_defaults():
    defaults = parameter_defaults()
    assert 'fs_hz' not in defaults
    assert all(defaults[k] == -1 for k in NONE_AS_MINUS_ONE)
    assert isinstance(defaults['fk_nlevel'], int) and isinstance(defaults['rpm'], float)
    assert config_from_parameters(defaults, fs_hz=FS) == DiagnosisConfig(fs_hz=FS)


@pytest.mark.parametrize('value', [-1, -1.0, -0.5])
def test_any_negative_value_stands_for_automatic(value):
    c = config_from_parameters({'rpm': value, 'fk_min_bandwidth_hz': value}, fs_hz=FS)
    assert c.rpm is None and c.fk_min_bandwidth_hz is None


def test_a_flat_file_is_read_as_it_is(tmp_path):
    path = tmp_path / 'flat.yaml'
    path.write_text('rpm: 1200.0\nmethod: fk\n')
    assert read_parameter_file(path) == {'rpm': 1200.0, 'method': 'fk'}


@pytest.mark.parametrize(('text', 'match'), [
    ('just text\n', 'expected a YAML mapping'),
    ('a: [\n', 'cannot read the diagnosis configuration'),
])
def test_an_unusable_parameter_file_is_refused_naming_the_file(tmp_path, text, match):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(DiagnosisError, match=match):
        read_parameter_file(path)
