"""Helpers for a third-party DAQ bridge to publish contract-compliant frames (imports rclpy).

Example:
-------
>>> import rclpy
>>> from gear_msgs_py.bridge import FramePublisher
>>> rclpy.init()
>>> node = rclpy.create_node('my_daq_bridge')
>>> pub = FramePublisher(node, fs_hz=51200.0, channel='pinion_bearing_y', unit='g',
...                      metadata={'sensor_location': 'pinion bearing pedestal, LOA'})
>>> pub.publish(block_of_samples_in_g)  # doctest: +SKIP

The stamps follow the sample index from the first published block (taken from the node's
clock, or ``start_ns`` if the DAQ gives the acquisition time of sample 0), so a dropped
block on the DAQ side must be reported with :meth:`FramePublisher.skip` to keep the
timing right; the diagnosis then sees the gap and restarts its window.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import LaserScan

from gear_msgs_py.codec import Frame, FrameStamper, encode_frame
from gear_msgs_py.contract import DEFAULT_CHANNEL, FRAMES_TOPIC, METADATA_TOPIC, UNIT
from gear_msgs_py.errors import ParameterError
from gear_msgs_py.metadata import CHANNEL, FS_HZ, UNIT_KEY, metadata_to_status
from gear_msgs_py.qos import frames_qos, metadata_qos
from gear_msgs_py.recording import to_ms2

__all__ = ['MATCH_SETTLE_S', 'FramePublisher', 'wait_for_subscribers']


MATCH_SETTLE_S = 0.3
"""Time to keep waiting once a publisher has matched its subscribers, s.

A writer matches a reader when the reader's endpoint announcement arrives; the reader
matches the writer when the writer's announcement arrives the other way. The two are sent
at about the same time but not together: under load the reader's side came up to ~0.15 s
after the writer's, and best-effort frames sent in between are dropped by the reader. The
writer cannot see the reader's side, so it waits this long after its own match (and checks
that the match held)."""


def wait_for_subscribers(publisher: object, count: int = 1, *,
                         timeout_s: float = 10.0, settle_s: float = MATCH_SETTLE_S) -> bool:
    """Wait until ``publisher`` has ``count`` matched subscriptions or time runs out.

    Discovery runs in the middleware's own threads, so this needs no spinning and works
    whatever executor (or context) ``node`` belongs to. Once matched, it waits ``settle_s``
    more (:data:`MATCH_SETTLE_S`) for the subscribers' side of the match, and returns True
    only if ``count`` are still matched then.
    """
    deadline = time.monotonic() + timeout_s

    def matched() -> bool:
        return publisher.get_subscription_count() >= count  # type: ignore[attr-defined]

    while not matched():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    time.sleep(settle_s)
    return matched()


class FramePublisher:
    """Publish blocks of samples as contract frames on ``vibration/frames`` (relative).

    Parameters
    ----------
    node : rclpy.node.Node
        The bridge's node; its namespace selects the gearbox.
    fs_hz : float
        Sample rate of the DAQ in Hz.
    channel : str
        Channel name (letters, digits, ``_/.-``).
    unit : str
        Unit of the samples given to :meth:`publish`: 'm/s^2', 'g' or 'mm/s^2'; frames always
        carry m/s^2.
    start_ns : int, optional
        Acquisition time of the first sample in ns; default: the node clock at the first
        :meth:`publish`.
    full_scale_ms2 : float
        Sensor full-scale range in m/s^2 (``inf`` when unknown).
    metadata : mapping, optional
        Description of the measurement (sensor location, tooth counts, rpm, ...), published
        latched on ``vibration/metadata``.
    topic : str
        Frames topic, relative by default.
    """

    def __init__(self, node: Node, *, fs_hz: float, channel: str = DEFAULT_CHANNEL,
                 unit: str = UNIT, start_ns: int | None = None,
                 full_scale_ms2: float = math.inf,
                 metadata: Mapping[str, object] | None = None,
                 topic: str = FRAMES_TOPIC) -> None:
        to_ms2(np.zeros(1), unit)  # validates the unit now, not at the first block
        self._node = node
        self._unit = unit
        self._start_ns = start_ns
        self._stamper: FrameStamper | None = None
        self._fs_hz = fs_hz
        self._channel = channel
        self._full_scale = full_scale_ms2
        FrameStamper(fs_hz, 0, channel)  # validates fs and channel now
        self.publisher = node.create_publisher(LaserScan, topic, frames_qos())
        self.metadata_publisher = None
        if metadata is not None:
            self.metadata_publisher = node.create_publisher(DiagnosticStatus, METADATA_TOPIC,
                                                            metadata_qos())
            info = {FS_HZ: fs_hz, CHANNEL: channel, UNIT_KEY: UNIT, **metadata}
            self.metadata_publisher.publish(metadata_to_status(info, hardware_id=channel))

    @property
    def sample_index(self) -> int:
        """Running index of the next sample to publish."""
        return 0 if self._stamper is None else self._stamper.sample_index

    def _ensure_stamper(self) -> FrameStamper:
        if self._stamper is None:
            start = self._start_ns
            if start is None:
                start = self._node.get_clock().now().nanoseconds
            self._stamper = FrameStamper(self._fs_hz, start, self._channel,
                                         full_scale_ms2=self._full_scale)
        return self._stamper

    def frame(self, samples: object) -> Frame:
        """Build (without publishing) the next frame from a block in the bridge's unit."""
        return self._ensure_stamper().frame(to_ms2(np.asarray(samples), self._unit))

    def publish(self, samples: object) -> Frame:
        """Publish the next block of samples (in the bridge's unit) and return its frame."""
        frame = self.frame(samples)
        self.publisher.publish(encode_frame(frame))
        return frame

    def skip(self, n_samples: int) -> None:
        """Declare ``n_samples`` lost by the DAQ: the next frame's stamp jumps over them."""
        if n_samples < 0:
            msg = f'n_samples={n_samples} must be >= 0'
            raise ParameterError(msg)
        self._ensure_stamper().sample_index += n_samples
