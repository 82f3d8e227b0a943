"""CDR of the two message types a bag holds, written and read by hand (no rosbags, no rclpy).

:func:`frame_to_cdr` and :func:`metadata_to_cdr` pack the little-endian CDR (XCDR1, the
encapsulation ``rmw_fastrtps`` and rosbag2 use) of the two fixed layouts directly;
:func:`laser_scan_from_cdr` and :func:`status_values` read them back (either byte order,
padding skipped, every length checked against the buffer), and :data:`SCHEMAS` holds their
``ros2msg`` schema texts and RIHS01 type hashes. Importing rosbags and parsing the
definitions into its typestore took about 50 ms of every process that wrote or read a bag,
more than the rest of writing a one-second bag. ``tests/gear_msgs_py/test_cdr.py`` checks
the bytes, the decoded fields, the schemas and the hashes against the rosbags typestore of
:data:`JAZZY_MSG_DEFINITIONS` (:func:`typestore`, kept as that reference and for decoding
these types with rosbags) and rclpy.

The frames are serialised from :func:`gear_msgs_py.codec.laser_scan_fields`, the same field
mapping as the live :func:`~gear_msgs_py.codec.encode_frame`, so a bag's bytes are what rclpy
would publish.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final, NoReturn

import numpy as np

from gear_msgs_py.bag.layout import FRAMES_TYPE, METADATA_TYPE
from gear_msgs_py.codec import Frame, laser_scan_fields
from gear_msgs_py.errors import FrameError
from gear_msgs_py.metadata import METADATA_STATUS_NAME

__all__ = ['JAZZY_MSG_DEFINITIONS', 'SCHEMAS', 'LaserScanMessage', 'Schema', 'Types',
           'frame_to_cdr', 'laser_scan_from_cdr', 'metadata_to_cdr', 'status_values',
           'typestore']


@dataclass(frozen=True)
class Types:
    """The rosbags typestore of ROS 2 Jazzy and the message classes a bag uses."""

    store: Any
    laser_scan: Any
    header: Any
    time: Any
    status: Any
    key_value: Any


_TYPES: Types | None = None

#: The ROS 2 Jazzy definitions (``common_interfaces`` 5.3) of the types a bag holds and of
#: those they contain, fields and constants only. Registered into an empty typestore: the
#: whole Jazzy store is built from every distribution since Dashing (about 0.1 s of every
#: command that reads or writes a bag). Schemas, RIHS01 hashes and CDR bytes equal the
#: Jazzy store's (tests/gear_msgs_py/test_bag.py).
JAZZY_MSG_DEFINITIONS: Final[Mapping[str, str]] = {
    'builtin_interfaces/msg/Time': 'int32 sec\nuint32 nanosec\n',
    'std_msgs/msg/Header': 'builtin_interfaces/Time stamp\nstring frame_id\n',
    FRAMES_TYPE: (
        'std_msgs/Header header\n'
        'float32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n'
        'float32 time_increment\nfloat32 scan_time\n'
        'float32 range_min\nfloat32 range_max\n'
        'float32[] ranges\nfloat32[] intensities\n'),
    'diagnostic_msgs/msg/KeyValue': 'string key\nstring value\n',
    METADATA_TYPE: (
        'byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n'
        'byte level\nstring name\nstring message\nstring hardware_id\n'
        'diagnostic_msgs/KeyValue[] values\n'),
}


@dataclass(frozen=True)
class Schema:
    """What a bag records of a message type besides its messages.

    Attributes
    ----------
    msgdef : str
        The ``ros2msg`` schema text: the type's definition, then each type it contains after
        a line of 80 ``=`` and ``MSG: <type>`` (rosbag2's, and rosbags' ``generate_msgdef``).
    rihs01 : str
        The type's RIHS01 hash (REP 2011), ``topic_type_hash`` / ``type_description_hash``.
    """

    msgdef: str
    rihs01: str


_RULE = '=' * 80
#: Schema text and type hash of the two types of a bag, from :data:`JAZZY_MSG_DEFINITIONS`
#: (equal to the rosbags typestore's: tests/gear_msgs_py/test_cdr.py).
SCHEMAS: Final[Mapping[str, Schema]] = {
    FRAMES_TYPE: Schema(
        msgdef=(f'{JAZZY_MSG_DEFINITIONS[FRAMES_TYPE]}{_RULE}\nMSG: std_msgs/Header\n'
                f'{JAZZY_MSG_DEFINITIONS["std_msgs/msg/Header"]}{_RULE}\n'
                f'MSG: builtin_interfaces/Time\n'
                f'{JAZZY_MSG_DEFINITIONS["builtin_interfaces/msg/Time"]}'),
        rihs01='RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828'),
    METADATA_TYPE: Schema(
        msgdef=(f'{JAZZY_MSG_DEFINITIONS[METADATA_TYPE]}{_RULE}\nMSG: diagnostic_msgs/KeyValue\n'
                f'{JAZZY_MSG_DEFINITIONS["diagnostic_msgs/msg/KeyValue"]}'),
        rihs01='RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4'),
}

#: CDR encapsulation header: little-endian plain CDR (XCDR1), options 0.
_CDR_LE: Final = b'\x00\x01\x00\x00'
#: ``diagnostic_msgs/DiagnosticStatus.OK``.
_STATUS_OK: Final = 0


class _CdrWriter:
    """Little-endian CDR body: each primitive aligned to its size from the body's start."""

    def __init__(self) -> None:
        self.parts: list[bytes] = [_CDR_LE]
        self.size = 0  # bytes of the body (after the encapsulation header)

    def _put(self, data: bytes, align: int) -> None:
        pad = -self.size % align
        if pad:
            self.parts.append(bytes(pad))
        self.parts.append(data)
        self.size += pad + len(data)

    def u8(self, value: int) -> None:
        self._put(struct.pack('<B', value), 1)

    def i32_u32(self, signed: int, unsigned: int) -> None:
        self._put(struct.pack('<iI', signed, unsigned), 4)

    def u32(self, value: int) -> None:
        self._put(struct.pack('<I', value), 4)

    def string(self, text: str) -> None:
        data = text.encode('utf-8')
        self._put(struct.pack('<I', len(data) + 1) + data + b'\x00', 4)

    def float32s(self, values: np.ndarray) -> None:
        """A fixed run of float32 fields (``<f4`` bytes), no length."""
        self._put(values.astype('<f4', copy=False).tobytes(), 4)

    def float32_sequence(self, values: np.ndarray) -> None:
        self._put(struct.pack('<I', values.shape[0]) + values.astype('<f4', copy=False).tobytes(),
                  4)

    def getvalue(self) -> bytes:
        """The message: encapsulation header and body."""
        return b''.join(self.parts)


def typestore() -> Types:
    """The process's one typestore, from :data:`JAZZY_MSG_DEFINITIONS` on first use."""
    global _TYPES  # noqa: PLW0603 - one typestore per process, built lazily
    if _TYPES is None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        store = get_typestore(Stores.EMPTY)
        for name, text in JAZZY_MSG_DEFINITIONS.items():
            store.register(get_types_from_msg(text, name))
        t = store.types
        _TYPES = Types(store, t[FRAMES_TYPE], t['std_msgs/msg/Header'],
                       t['builtin_interfaces/msg/Time'], t[METADATA_TYPE],
                       t['diagnostic_msgs/msg/KeyValue'])
    return _TYPES


def frame_to_cdr(frame: Frame) -> bytes:
    """Serialise a frame as the LaserScan of :func:`gear_msgs_py.codec.encode_frame` (CDR).

    Fields in ``sensor_msgs/msg/LaserScan`` order: ``header`` (stamp sec int32, nanosec
    uint32, frame_id string), the seven float32 fields, ``ranges`` (the samples) and an empty
    ``intensities``.
    """
    f = laser_scan_fields(frame)
    out = _CdrWriter()
    out.i32_u32(f.sec, f.nanosec)
    out.string(f.frame_id)
    out.float32s(np.array([f.angle_min, f.angle_max, f.angle_increment, f.time_increment,
                           f.scan_time, f.range_min, f.range_max]))
    out.float32_sequence(f.ranges)
    out.u32(0)  # intensities: none
    return out.getvalue()


def metadata_to_cdr(metadata: Mapping[str, str], summary: str, hardware_id: str) -> bytes:
    """Serialise the metadata text as the latched ``DiagnosticStatus`` of the bag (CDR).

    Level OK, name :data:`~gear_msgs_py.metadata.METADATA_STATUS_NAME`, message ``summary``,
    ``hardware_id``, one ``KeyValue`` per item, in the mapping's order.
    """
    out = _CdrWriter()
    out.u8(_STATUS_OK)
    for text in (METADATA_STATUS_NAME, summary, hardware_id):
        out.string(text)
    out.u32(len(metadata))
    for key, value in metadata.items():
        out.string(key)
        out.string(value)
    return out.getvalue()


class _CdrReader:
    """A CDR message's body, read field by field with bounds checks.

    The encapsulation header chooses the byte order: ``00 01`` little-endian (what ROS 2
    publishes on x86 and ARM), ``00 00`` big-endian; padding bytes are skipped unread (Fast
    CDR leaves them as they were).
    """

    def __init__(self, raw: bytes | memoryview, what: str) -> None:
        self.raw = memoryview(raw).cast('B')
        self.what = what
        head = bytes(self.raw[:4])
        if len(head) < 4 or head[:2] not in (b'\x00\x01', b'\x00\x00'):
            self.fail(f'encapsulation header {head.hex(" ")!r}, expected 00 01 00 00 '
                      f'(little-endian CDR) or 00 00 00 00 (big-endian)')
        self.order = '<' if head[1] == 1 else '>'
        self.pos = 0  # offset in the body (after the header), from which alignment counts

    def fail(self, detail: str) -> NoReturn:
        raise FrameError(f'malformed {self.what} CDR: {detail}', kind='malformed')

    def _take(self, size: int, align: int) -> int:
        self.pos += -self.pos % align
        start = 4 + self.pos
        if size < 0 or start + size > len(self.raw):
            self.fail(f'{size} bytes at body offset {self.pos} run past its end '
                      f'({len(self.raw) - 4} bytes)')
        self.pos += size
        return start

    def unpack(self, fmt: str, align: int) -> tuple[Any, ...]:
        fmt = self.order + fmt
        return struct.unpack_from(fmt, self.raw, self._take(struct.calcsize(fmt), align))

    def u32(self) -> int:
        return int(self.unpack('I', 4)[0])

    def string(self) -> str:
        n = self.u32()
        if n == 0:
            return ''  # a length of 0 (no NUL, not what CDR writes) is taken as empty
        start = self._take(n, 1)
        data = bytes(self.raw[start:start + n])
        if data[-1] != 0:
            self.fail(f'a string of {n} bytes at body offset {self.pos - n} does not end '
                      'with NUL')
        try:
            return data[:-1].decode('utf-8')
        except UnicodeDecodeError as exc:
            self.fail(f'a string is not UTF-8 ({exc})')

    def float32_sequence(self) -> np.ndarray:
        n = self.u32()
        start = self._take(4 * n, 4)
        values = np.frombuffer(self.raw, dtype=f'{self.order}f4', count=n, offset=start)
        return values.astype('<f4', copy=False)


@dataclass(frozen=True)
class _Stamp:
    sec: int
    nanosec: int


@dataclass(frozen=True)
class _Header:
    stamp: _Stamp
    frame_id: str


@dataclass(frozen=True)
class LaserScanMessage:
    """The fields of a ``sensor_msgs/msg/LaserScan`` read from CDR (:func:`laser_scan_from_cdr`).

    Attribute names are the message's, so :func:`gear_msgs_py.codec.decode_frame` reads it as
    it reads an rclpy or rosbags message; ``ranges`` and ``intensities`` are little-endian
    float32 arrays (views of the buffer where it is little-endian).
    """

    header: _Header
    angle_min: float
    angle_max: float
    angle_increment: float
    time_increment: float
    scan_time: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    intensities: np.ndarray


def laser_scan_from_cdr(raw: bytes | memoryview) -> LaserScanMessage:
    """Read a serialised ``sensor_msgs/msg/LaserScan`` (any writer's: padding is not read).

    Raises
    ------
    FrameError
        ``kind='malformed'``: an unknown encapsulation, or a length that runs past the end.
    """
    r = _CdrReader(raw, 'LaserScan')
    sec, nanosec = r.unpack('iI', 4)
    frame_id = r.string()
    floats = r.unpack('7f', 4)
    ranges = r.float32_sequence()
    intensities = r.float32_sequence()
    return LaserScanMessage(_Header(_Stamp(sec, nanosec), frame_id), *floats, ranges=ranges,
                            intensities=intensities)


def status_values(raw: bytes | memoryview) -> dict[str, str]:
    """The key/values of a serialised ``diagnostic_msgs/msg/DiagnosticStatus``.

    Raises
    ------
    FrameError
        ``kind='malformed'``: an unknown encapsulation, or a length that runs past the end.
    """
    r = _CdrReader(raw, 'DiagnosticStatus')
    r.unpack('B', 1)  # level
    for _ in range(3):  # name, message, hardware_id
        r.string()
    values = {}
    for _ in range(r.u32()):
        key = r.string()
        values[key] = r.string()
    return values
