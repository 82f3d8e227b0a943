"""CDR of the two message types a bag holds, through the rosbags typestore (no rclpy).

The frames are serialised from :func:`gear_msgs_py.codec.laser_scan_fields`, the same field
mapping as the live :func:`~gear_msgs_py.codec.encode_frame`, so a bag's bytes are what rclpy
would publish.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from gear_msgs_py.bag.layout import FRAMES_TYPE, METADATA_TYPE
from gear_msgs_py.codec import Frame, laser_scan_fields
from gear_msgs_py.metadata import METADATA_STATUS_NAME

__all__ = ['JAZZY_MSG_DEFINITIONS', 'Types', 'frame_to_cdr', 'metadata_to_cdr', 'status_values',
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
    """Serialise a frame as the LaserScan of :func:`gear_msgs_py.codec.encode_frame`."""
    t = typestore()
    f = laser_scan_fields(frame)
    msg = t.laser_scan(
        header=t.header(stamp=t.time(sec=f.sec, nanosec=f.nanosec), frame_id=f.frame_id),
        angle_min=f.angle_min, angle_max=f.angle_max, angle_increment=f.angle_increment,
        time_increment=f.time_increment, scan_time=f.scan_time,
        range_min=f.range_min, range_max=f.range_max, ranges=f.ranges,
        intensities=np.empty(0, dtype=np.float32),
    )
    return bytes(t.store.serialize_cdr(msg, FRAMES_TYPE))


def metadata_to_cdr(metadata: Mapping[str, str], summary: str, hardware_id: str) -> bytes:
    """Serialise the metadata text as the latched ``DiagnosticStatus`` of the bag."""
    t = typestore()
    msg = t.status(level=t.status.OK, name=METADATA_STATUS_NAME, message=summary,
                   hardware_id=hardware_id,
                   values=[t.key_value(key=k, value=v) for k, v in metadata.items()])
    return bytes(t.store.serialize_cdr(msg, METADATA_TYPE))


def status_values(raw: bytes | memoryview) -> dict[str, str]:
    """The key/values of a serialised metadata ``DiagnosticStatus``."""
    msg = typestore().store.deserialize_cdr(raw, METADATA_TYPE)
    return {kv.key: kv.value for kv in msg.values}
