"""rosbag2 bags of accelerometer frames, MCAP storage, CDR (no rclpy needed).

Layout
------
A bag is a directory, exactly as ``ros2 bag record -s mcap`` on Jazzy writes it::

    <name>/metadata.yaml        rosbag2 metadata, version 9
    <name>/<name>_0.mcap        MCAP, profile ``ros2``, zstd-compressed chunks

Topics (absolute names, as rosbag2 records them; the replay node publishes them relative to
its namespace):

* ``/vibration/frames``: ``sensor_msgs/msg/LaserScan`` frames (see :mod:`gear_msgs_py.codec`),
  contiguous: frame k+1 starts exactly N_k/fs after frame k. Offered QoS: best effort, volatile,
  keep last :data:`~gear_msgs_py.contract.FRAMES_QUEUE_DEPTH`.
* ``/vibration/metadata``: one ``diagnostic_msgs/msg/DiagnosticStatus`` whose ``values`` hold
  the bag metadata as key/value strings, logged at the first frame's stamp. Offered QoS:
  reliable, transient local, keep last 1, so ``ros2 bag play`` republishes it latched.

The same key/value pairs are stored a second time as an MCAP *metadata record* named
:data:`METADATA_RECORD_NAME` (Foxglove lists it under the file's metadata) and a third time as
``custom_data`` in ``metadata.yaml`` (readable with a text editor and ``rosbag2_py``). The
reader checks that every copy agrees.

What matches rosbag2 Jazzy (``rosbag2_storage_mcap/src/mcap_storage.cpp``,
``rosbag2_storage/src/rosbag2_storage/qos.cpp``): schema encoding ``ros2msg`` with the full
message definition text (dependencies appended after ``MSG:`` separators); channel message
encoding ``cdr``; channel user data ``offered_qos_profiles`` (the YAML list as a string, enum
names as strings since version 9) and ``topic_type_hash`` (RIHS01); a metadata record
``rosbag2`` with key ``serialized_metadata`` holding the bag metadata; log time and publish time
per message; ``metadata.yaml`` fields and order of ``YAML::convert<BagMetadata>::encode``.

Timestamps are integer nanoseconds. Every message's log time is the acquisition time of its
first sample (``header.stamp``), so ``ros2 bag play`` paces the frames at the recording's rate.

Modules
-------
:mod:`~gear_msgs_py.bag.layout` (names, QoS), :mod:`~gear_msgs_py.bag.cdr` (serialisation),
:mod:`~gear_msgs_py.bag.writer`, :mod:`~gear_msgs_py.bag.reader`,
:mod:`~gear_msgs_py.bag.results` (what the reader returns). The metadata keys and their text
are :mod:`gear_msgs_py.metadata`'s.
"""

from __future__ import annotations

__all__ = [
    'BAG_FORMAT',
    'FRAMES_BAG_TOPIC',
    'METADATA_BAG_TOPIC',
    'METADATA_RECORD_NAME',
    'BagInfo',
    'RecordedSignal',
    'iter_frames',
    'open_frames_bag',
    'read_frames_bag',
    'write_frames_bag',
]

# The names are loaded when first used (PEP 562): a process that writes a bag does not import
# the reader, nor one that reads it the writer.
_HOMES = {
    'BAG_FORMAT': 'layout', 'FRAMES_BAG_TOPIC': 'layout', 'METADATA_BAG_TOPIC': 'layout',
    'METADATA_RECORD_NAME': 'layout', 'BagInfo': 'results', 'RecordedSignal': 'results',
    'iter_frames': 'reader', 'open_frames_bag': 'reader', 'read_frames_bag': 'reader',
    'write_frames_bag': 'writer',
}


def __getattr__(name: str) -> object:
    home = _HOMES.get(name)
    if home is None:
        msg = f'module {__name__!r} has no attribute {name!r}'
        raise AttributeError(msg)
    import importlib

    value = getattr(importlib.import_module(f'{__name__}.{home}'), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
