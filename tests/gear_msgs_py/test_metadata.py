"""gear_msgs_py.metadata: one vocabulary of keys, one formatter, typed reading, legacy names."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_msgs_py import metadata as md
from gear_msgs_py.errors import MetadataError


@pytest.mark.parametrize(('value', 'text'), [
    (0.1, '0.1'), (np.float64(0.1), '0.1'), (np.float32(0.5), '0.5'), (1500.0, '1500.0'),
    (24, '24'), (np.int64(24), '24'), (np.uint16(7), '7'), (True, 'true'),
    (np.bool_(False), 'false'),
    (float('nan'), 'nan'), (math.inf, 'inf'), (None, ''), ('a b', 'a b'), ((3, 5), '3,5'),
    ([np.int32(0), 2], '0,2'), ((), ''), (np.array([1.5, 2.0]), '1.5,2.0'),
])
def test_values_and_numpy_scalars_render_the_same_text(value, text):
    assert md.format_value(value) == text


def test_a_float_reads_back_exactly_from_its_text():
    for x in (1 / 3, 65536.0 / 2.56, 1e-7, np.float64(2) ** 0.5):
        assert float(md.format_value(x)) == float(x)


def test_an_unrenderable_value_is_refused_naming_the_key():
    with pytest.raises(MetadataError, match=r"metadata\['x'\] = \{\} has type dict"):
        md.metadata_text({'x': {}})
    with pytest.raises(MetadataError, match='has type dict'):
        md.format_value({})


@pytest.mark.parametrize(('meta', 'match'), [
    ({'teeth_pinion': 'sixteen'}, r"metadata\['teeth_pinion'\] = 'sixteen' must be an integer"),
    ({'teeth_gear': 24.5}, r"metadata\['teeth_gear'\] = 24.5 must be an integer"),
    ({'nominal_rpm': 'fast'}, r"'nominal_rpm'\] = 'fast' must be a number in rev/min"),
    ({'nominal_rpm': True}, r"'nominal_rpm'\] = True must be a number"),
    ({'spalled_teeth': 'a,b'}, r"'spalled_teeth'\] = 'a,b' must be a list of integers"),
    ({'rpm': 1500.0}, r"'rpm' is a legacy spelling, only read; write 'nominal_rpm'"),
    ({' x': 1}, 'must be a non-empty string without surrounding spaces'),
])
def test_a_value_of_the_wrong_kind_is_refused_naming_key_value_and_kind(meta, match):
    with pytest.raises(MetadataError, match=match):
        md.metadata_text(meta)


def test_known_keys_are_checked_unknown_keys_carried_as_text():
    out = md.metadata_text({'nominal_rpm': 1500, 'teeth_pinion': np.int64(16), 'h': None,
                            'spalled_teeth': (0, 2), 'operator': 'A. Smith', 'n': 3})
    assert out == {'nominal_rpm': '1500', 'teeth_pinion': '16', 'h': '', 'spalled_teeth': '0,2',
                   'operator': 'A. Smith', 'n': '3'}
    assert md.metadata_text({'rpm': 1500.0}, legacy=True) == {'rpm': '1500.0'}


def test_typed_reading_prefers_the_current_name_and_falls_back_to_legacy_spellings():
    assert md.value_of({'nominal_rpm': '1500.0'}, 'nominal_rpm') == 1500.0
    assert md.value_of({'rpm': '3000.0'}, 'nominal_rpm') == 3000.0  # gear-sim synth, old bags
    assert md.value_of({'rpm': '3000.0', 'nominal_rpm': '1500.0'}, 'nominal_rpm') == 1500.0
    assert md.value_of({'z_p': '16'}, 'teeth_pinion') == 16
    assert md.value_of({'teeth_gear': '24.0'}, 'teeth_gear') == 24
    assert md.value_of({'spalled_teeth': '0,2'}, 'spalled_teeth') == (0, 2)
    assert md.value_of({'spalled_teeth': ''}, 'spalled_teeth') is None
    assert md.value_of({}, 'h') is None


def test_unreadable_values_and_unknown_keys_are_errors_naming_the_key():
    with pytest.raises(MetadataError, match=r"metadata rpm='fast' is not a number"):
        md.value_of({'rpm': 'fast'}, 'nominal_rpm')
    with pytest.raises(MetadataError, match=r"metadata teeth_pinion='16.5' is not an integer"):
        md.value_of({'teeth_pinion': '16.5'}, 'teeth_pinion')
    with pytest.raises(MetadataError, match="'speed' is not a metadata key of the contract"):
        md.value_of({}, 'speed')


@pytest.mark.parametrize(('text', 'rpm'), [
    ('1500.0', 1500.0), ('0', None), ('-5', None), ('nan', None), ('inf', None), ('', None)])
def test_the_nominal_speed_is_a_positive_finite_number_or_none(text, rpm):
    assert md.nominal_rpm({'nominal_rpm': text}) == rpm


def test_every_key_states_its_kind_unit_and_meaning_and_legacy_names_are_unique():
    legacy = [old for k in md.KEYS.values() for old in k.legacy_names]
    assert len(legacy) == len(set(legacy)) and not set(legacy) & set(md.KEYS)
    for key in md.KEYS.values():
        assert key.kind in ('text', 'int', 'float', 'int_list') and key.meaning
        assert key.unit == '' or key.kind == 'float' or key.name == 'start_ns'
    assert md.WRITER_KEYS <= set(md.KEYS)


def test_a_status_message_round_trips_the_text():
    status = md.metadata_to_status({'nominal_rpm': np.float64(1500.0), 'h': None},
                                   hardware_id='a_py')
    assert status.name == md.METADATA_STATUS_NAME
    assert md.status_to_metadata(status) == {'nominal_rpm': '1500.0', 'h': ''}
