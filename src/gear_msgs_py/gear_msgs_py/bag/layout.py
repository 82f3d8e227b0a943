"""Names and constants of the bag layout: topics, types, records, QoS, MCAP framing."""

from __future__ import annotations

from typing import Final

from gear_msgs_py.contract import FRAMES_QUEUE_DEPTH, FRAMES_TOPIC, METADATA_TOPIC

__all__ = [
    'BAG_FORMAT', 'CHUNK_SIZE', 'FRAMES_BAG_TOPIC', 'FRAMES_TYPE', 'MCAP_MAGIC',
    'METADATA_BAG_TOPIC', 'METADATA_RECORD_NAME', 'METADATA_TYPE', 'OFFERED_QOS',
    'ROSBAG2_VERSION',
]

#: Topic names inside the bag (rosbag2 records fully qualified names).
FRAMES_BAG_TOPIC: Final = '/' + FRAMES_TOPIC
METADATA_BAG_TOPIC: Final = '/' + METADATA_TOPIC
FRAMES_TYPE: Final = 'sensor_msgs/msg/LaserScan'
METADATA_TYPE: Final = 'diagnostic_msgs/msg/DiagnosticStatus'
#: Name of the MCAP metadata record holding the bag metadata.
METADATA_RECORD_NAME: Final = 'gear_monitoring'
#: Value of the ``format`` key: identifies a bag written by this module.
BAG_FORMAT: Final = 'gear_monitoring.frames/1'
#: rosbag2 metadata version written (Jazzy).
ROSBAG2_VERSION: Final = 9
#: Uncompressed MCAP chunk size (rosbag2's ``zstd_small`` preset uses 4 MiB, mcap's default
#: 768 KiB).
CHUNK_SIZE: Final = 1 << 20
MCAP_MAGIC: Final = b'\x89MCAP0\r\n'
#: RMW_DURATION_INFINITE as rosbag2 serialises it.
_INFINITE: Final = {'sec': 9223372036, 'nsec': 854775807}


def _qos(*, reliable: bool, transient_local: bool, depth: int) -> dict[str, object]:
    """One offered QoS profile as rosbag2 (metadata version 9) serialises it."""
    return {
        'history': 'keep_last',
        'depth': depth,
        'reliability': 'reliable' if reliable else 'best_effort',
        'durability': 'transient_local' if transient_local else 'volatile',
        'deadline': dict(_INFINITE),
        'lifespan': dict(_INFINITE),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(_INFINITE),
        'avoid_ros_namespace_conventions': False,
    }


#: Offered QoS per topic (one publisher each).
OFFERED_QOS: Final = {
    FRAMES_BAG_TOPIC: [_qos(reliable=False, transient_local=False, depth=FRAMES_QUEUE_DEPTH)],
    METADATA_BAG_TOPIC: [_qos(reliable=True, transient_local=True, depth=1)],
}
