"""The measurement metadata: every key (name, type, unit, meaning), its text form, its transport.

A measurement is described by a flat key/value mapping. The same mapping travels in bags
(MCAP metadata record, ``custom_data`` of ``metadata.yaml`` and the latched
:data:`~gear_msgs_py.contract.METADATA_TOPIC` message) and live (the simulator, the bridges
and the replay node publish it latched as ``diagnostic_msgs/DiagnosticStatus``). Values are
strings on the wire.

This module is the one place that

* names every key the suite writes or reads (:data:`KEYS`; writers may add their own keys,
  e.g. ``gear-sim import --meta KEY=VALUE``, which are carried as text);
* turns values into text (:func:`format_value`: the only formatter, also used for the
  diagnosis key/values) and validates a mapping before it is written
  (:func:`metadata_text`);
* reads typed values back (:func:`value_of`), including the legacy spellings of a few keys,
  listed in :attr:`MetadataKey.legacy_names`: bags written by ``gear-sim synth`` before the
  keys were unified carry the pinion speed as ``rpm`` instead of ``nominal_rpm``.

An empty value means "unknown" or "not applicable" (e.g. ``h`` of a healthy gear).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from gear_msgs_py.errors import MetadataError

if TYPE_CHECKING:
    from diagnostic_msgs.msg import DiagnosticStatus

__all__ = [
    'CHANNEL', 'FS_HZ', 'H', 'KEYS', 'METADATA_STATUS_NAME', 'NOMINAL_RPM', 'SOURCE',
    'SPALLED_TEETH', 'START_NS', 'TEETH_GEAR', 'TEETH_PINION', 'UNIT_KEY', 'WRITER_KEYS',
    'MetadataKey', 'format_value', 'metadata_text', 'metadata_to_status', 'nominal_rpm',
    'parse_value', 'status_to_metadata', 'value_of',
]

#: ``DiagnosticStatus.name`` of a metadata message.
METADATA_STATUS_NAME = 'gear_monitoring/measurement'

Kind = Literal['text', 'int', 'float', 'int_list']


@dataclass(frozen=True)
class MetadataKey:
    """One metadata key of the contract.

    Attributes
    ----------
    name : str
        The key as written.
    kind : {'text', 'int', 'float', 'int_list'}
        Type of the value (``int_list``: comma-separated integers, e.g. ``'0,2'``).
    unit : str
        SI unit of a number (``''``: dimensionless, a count or text).
    meaning : str
        What the value says.
    legacy_names : tuple of str
        Older spellings still read (never written), in order of preference.
    """

    name: str
    kind: Kind
    unit: str
    meaning: str
    legacy_names: tuple[str, ...] = ()


_KEYS: tuple[MetadataKey, ...] = (
    # Set by the bag writer (gear_msgs_py.bag) from its arguments; live publishers set the
    # first four too.
    MetadataKey('fs_hz', 'float', 'Hz', 'sample rate of the frames'),
    MetadataKey('channel', 'text', '', 'channel name of the frames (header.frame_id)'),
    MetadataKey('unit', 'text', '', "unit of the samples, 'm/s^2'"),
    MetadataKey('start_ns', 'int', 'ns', 'acquisition time of the first sample since the epoch'),
    MetadataKey('format', 'text', '', 'bag format identifier, gear_monitoring.frames/1'),
    MetadataKey('n_samples', 'int', '', 'samples in the bag'),
    MetadataKey('frame_size', 'int', '', 'samples per frame (the last may be shorter)'),
    MetadataKey('n_frames', 'int', '', 'frames in the bag'),
    MetadataKey('duration_s', 'float', 's', 'n_samples / fs_hz'),
    MetadataKey('full_scale_ms2', 'float', 'm/s^2',
                'full-scale range of the sensor (inf: unknown)'),
    MetadataKey('samples_sha256', 'text', '', 'SHA-256 of the float32 little-endian samples'),
    # The machine and its operating point.
    MetadataKey('nominal_rpm', 'float', 'rev/min', 'nominal pinion speed (the replay publishes it '
                'as the tachometer)', legacy_names=('rpm', 'pinion_rpm', 'speed_rpm')),
    MetadataKey('teeth_pinion', 'int', '', 'pinion tooth count z_p',
                legacy_names=('pinion_teeth', 'z_pinion', 'z_p')),
    MetadataKey('teeth_gear', 'int', '', 'gear tooth count z_g',
                legacy_names=('gear_teeth', 'z_gear', 'z_g')),
    MetadataKey('input_torque_nm', 'float', 'N m', 'input torque T_M on the pinion'),
    MetadataKey('load_torque_nm', 'float', 'N m', 'load torque T_L on the gear'),
    MetadataKey('load', 'text', '', 'load as documented by the source'),
    MetadataKey('load_percent', 'float', '%', 'load as a percentage of the rated load'),
    MetadataKey('sensor_location', 'text', '', 'where the accelerometer sits and its axis'),
    # Ground truth.
    MetadataKey('condition', 'text', '', 'state of the gearbox in words'),
    MetadataKey('ground_truth_fault', 'text', '', 'the fault, as known from the source'),
    MetadataKey('spalled_teeth', 'int_list', '', 'indices of the spalled pinion teeth'),
    MetadataKey('h', 'int', '', 'healthy teeth between two spalled teeth (double spall only)'),
    MetadataKey('spall_radius_m', 'float', 'm', 'pit radius r (Eqs. 8-10)'),
    MetadataKey('spall_depth_m', 'float', 'm', 'pit depth h (Eqs. 8-10)'),
    MetadataKey('spall_count', 'int', '', 'pits per spalled tooth s'),
    MetadataKey('noise_std_ms2', 'float', 'm/s^2', 'standard deviation of the added sensor noise'),
    MetadataKey('seed', 'int', '', 'seed of the noise generator (empty: not seeded)'),
    # Provenance.
    MetadataKey('source', 'text', '', "origin of the samples: 'simulated' or 'measured'"),
    MetadataKey('dataset', 'text', '', 'name of the public data set'),
    MetadataKey('source_file', 'text', '', 'the file the samples were read from'),
    MetadataKey('source_column', 'text', '', 'column, channel or variable of that file'),
    MetadataKey('source_array', 'text', '', 'array of that file'),
    MetadataKey('source_sha256', 'text', '', 'SHA-256 of that file'),
    MetadataKey('source_unit', 'text', '', 'unit in that file, before conversion'),
    MetadataKey('unit_conversion', 'text', '', 'factor applied to reach m/s^2'),
    MetadataKey('fs_basis', 'text', '', 'where the sample rate comes from'),
    MetadataKey('teeth_basis', 'text', '', 'where the tooth counts come from'),
    MetadataKey('nominal_rpm_basis', 'text', '', 'where the nominal speed comes from'),
    MetadataKey('unit_basis', 'text', '', 'where the unit comes from'),
    MetadataKey('imported_by', 'text', '', 'the tool that wrote the bag'),
    MetadataKey('assumptions', 'text', '', 'assumptions made, separated by "; "'),
    MetadataKey('provenance', 'text', '', 'how the data came to be'),
    MetadataKey('licence', 'text', '', 'licence of the data'),
    # Added by the replay node to what it republishes.
    MetadataKey('replay_of', 'text', '', 'the bag being replayed'),
    MetadataKey('replay_stamps', 'text', '', 'restamped from start time, or original'),
    MetadataKey('replay_loop', 'text', '', 'whether the replay loops'),
)

#: Every key of the contract by name.
KEYS: Mapping[str, MetadataKey] = {k.name: k for k in _KEYS}
#: Keys the bag writer sets from its arguments; callers may not pass them.
WRITER_KEYS: frozenset[str] = frozenset({
    'format', 'fs_hz', 'channel', 'unit', 'start_ns', 'n_samples', 'frame_size', 'n_frames',
    'duration_s', 'full_scale_ms2', 'samples_sha256'})
_LEGACY: Mapping[str, str] = {old: k.name for k in _KEYS for old in k.legacy_names}

FS_HZ = KEYS['fs_hz'].name
CHANNEL = KEYS['channel'].name
UNIT_KEY = KEYS['unit'].name
START_NS = KEYS['start_ns'].name
NOMINAL_RPM = KEYS['nominal_rpm'].name
TEETH_PINION = KEYS['teeth_pinion'].name
TEETH_GEAR = KEYS['teeth_gear'].name
SPALLED_TEETH = KEYS['spalled_teeth'].name
H = KEYS['h'].name
SOURCE = KEYS['source'].name


def format_value(value: object) -> str:
    """Render a value as text: the one formatter of metadata and diagnostic key/values.

    ``None`` is ``''``; booleans ``'true'``/``'false'``; integers (Python or numpy) their
    decimal digits; reals (Python or numpy) the shortest text that reads back to the same
    float64 (``repr``: ``'0.1'``, ``'nan'``, ``'inf'``); strings unchanged; sequences and 1-D
    arrays comma-separated (``'3,5'``; empty: ``''``).

    Raises
    ------
    MetadataError
        For any other type (a mapping, an object...).
    """
    if value is None:
        return ''
    if isinstance(value, str):
        return value
    if isinstance(value, bool | np.bool_):
        return 'true' if value else 'false'
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, tuple | list) or (isinstance(value, np.ndarray) and value.ndim == 1):
        return ','.join(format_value(v) for v in value)
    msg = (f'value {value!r} has type {type(value).__name__}; expected str, int, float, bool, '
           f'None or a sequence of those')
    raise MetadataError(msg)


def _check_kind(key: MetadataKey, value: object, text: str) -> None:
    """Refuse a value of a known key that does not read back as its kind."""
    if text == '':
        return
    try:
        parsed = _parse(key, text)
    except MetadataError:
        parsed = None
    if parsed is None or isinstance(value, bool | np.bool_):
        unit = f' in {key.unit}' if key.unit else ''
        msg = (f'metadata[{key.name!r}] = {value!r} must be {_KIND_TEXT[key.kind]}{unit} '
               f'({key.meaning}) or empty')
        raise MetadataError(msg)


_KIND_TEXT = {'text': 'text', 'int': 'an integer', 'float': 'a number',
              'int_list': 'a list of integers'}


def metadata_text(metadata: Mapping[str, object], *, legacy: bool = False) -> dict[str, str]:
    """Validate a metadata mapping and return it as text, ready to be written or published.

    Keys must be non-empty strings without surrounding spaces; a key of :data:`KEYS` must
    hold a value of its kind (or ``None``/``''``: unknown); a legacy spelling is refused
    unless ``legacy`` (republishing an old bag): new data uses the current names. Other keys
    are carried as text.

    Raises
    ------
    MetadataError
        Naming the key, the value and what was expected.
    """
    if not isinstance(metadata, Mapping):
        msg = f'metadata must be a mapping of str to values, got {type(metadata).__name__}'
        raise MetadataError(msg)
    out: dict[str, str] = {}
    for name, value in metadata.items():
        if not isinstance(name, str) or not name or name != name.strip():
            msg = f'metadata key {name!r} must be a non-empty string without surrounding spaces'
            raise MetadataError(msg)
        if name in _LEGACY and not legacy:
            msg = (f'metadata key {name!r} is a legacy spelling, only read; write '
                   f'{_LEGACY[name]!r}')
            raise MetadataError(msg)
        try:
            text = format_value(value)
        except MetadataError:
            msg = (f'metadata[{name!r}] = {value!r} has type {type(value).__name__}; expected '
                   f'str, int, float, bool, None or a sequence of those')
            raise MetadataError(msg) from None
        if name in KEYS:
            _check_kind(KEYS[name], value, text)
        out[name] = text
    return out


def _parse(key: MetadataKey, text: str) -> str | int | float | tuple[int, ...]:
    try:
        if key.kind == 'int':
            number = float(text)
            if not number.is_integer():
                raise ValueError(text)
            return int(number)
        if key.kind == 'float':
            return float(text)
        if key.kind == 'int_list':
            return tuple(int(t) for t in text.split(',') if t.strip())
    except ValueError:
        msg = f'metadata {key.name}={text!r} is not {_KIND_TEXT[key.kind]}'
        raise MetadataError(msg) from None
    return text


def value_of(metadata: Mapping[str, str], name: str) -> str | int | float | tuple[int, ...] | None:
    """Read key ``name`` of :data:`KEYS` as its kind, from its name or a legacy spelling.

    Returns
    -------
    str, int, float, tuple of int or None
        ``None`` when the key (and every legacy spelling) is absent or empty.

    Raises
    ------
    MetadataError
        When ``name`` is not a key of the contract, or the text is not of the key's kind (the
        message names the key as found).
    """
    key = KEYS.get(name)
    if key is None:
        msg = f'{name!r} is not a metadata key of the contract; known: {sorted(KEYS)}'
        raise MetadataError(msg)
    for spelling in (key.name, *key.legacy_names):
        text = str(metadata.get(spelling, '')).strip()
        if text:
            return _parse(MetadataKey(spelling, key.kind, key.unit, key.meaning), text)
    return None


def nominal_rpm(metadata: Mapping[str, str]) -> float | None:
    """The nominal pinion speed in rev/min, ``None`` when absent, not finite or not > 0.

    Raises
    ------
    MetadataError
        When the value is not a number.
    """
    rpm = value_of(metadata, NOMINAL_RPM)
    assert rpm is None or isinstance(rpm, float)
    return rpm if rpm is not None and math.isfinite(rpm) and rpm > 0 else None


def parse_value(text: str) -> int | float | str:
    """Turn a string of an unknown key back into an int or float when it is one, else keep it."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def metadata_to_status(metadata: Mapping[str, object], *, hardware_id: str = '',
                       message: str = '', legacy: bool = False) -> DiagnosticStatus:
    """Pack a mapping (validated by :func:`metadata_text`) into a ``DiagnosticStatus``.

    Level OK, name :data:`METADATA_STATUS_NAME`, one KeyValue per item; ``legacy`` lets the
    legacy spellings of an old bag through.

    Raises
    ------
    MetadataError
        As :func:`metadata_text`.
    """
    # The ROS message classes only here: a bag or a file needs none (about 10 ms to import).
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    status = DiagnosticStatus()
    status.level = DiagnosticStatus.OK
    status.name = METADATA_STATUS_NAME
    status.hardware_id = hardware_id
    status.message = message
    text = metadata_text(metadata, legacy=legacy)
    status.values = [KeyValue(key=k, value=v) for k, v in text.items()]
    return status


def status_to_metadata(status: object) -> dict[str, str]:
    """Unpack the KeyValues of a ``DiagnosticStatus`` (rclpy or rosbags flavour)."""
    return {kv.key: kv.value for kv in status.values}  # type: ignore[attr-defined]
