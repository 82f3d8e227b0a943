"""The topic contract of the gear-fault monitoring suite (no rclpy needed).

Every name here is relative, so that ``ros2 run ... --ros-args -r __ns:=/gearbox_2`` puts a
whole gearbox (simulator or DAQ bridge, diagnosis, dashboards) in its own namespace. The one
exception is :data:`DIAGNOSTICS_TOPIC`: ROS tools (``diagnostic_aggregator``,
``rqt_robot_monitor``, Foxglove's diagnostics panel) read the absolute ``/diagnostics``, so the
diagnosis node publishes there and puts its namespace into the status ``name``.

Message types (all from ``common_interfaces``, so no rosidl build step is needed):

=========================  ==================================  ===============================
topic                      type                                QoS
=========================  ==================================  ===============================
``vibration/frames``       ``sensor_msgs/msg/LaserScan``       sensor data, depth 64
``vibration/metadata``     ``diagnostic_msgs/msg/DiagnosticStatus``  reliable, transient local
``tacho/pinion_rpm``       ``std_msgs/msg/Float64``            reliable, depth 10
``/diagnostics``           ``diagnostic_msgs/msg/DiagnosticArray``   reliable, transient local
``diagnosis/<quantity>``   ``std_msgs/msg/Float64``            reliable, transient local
=========================  ==================================  ===============================

See :mod:`gear_msgs_py.codec` for how a frame maps onto ``LaserScan``.

One process may also serve several gearboxes (``diag_node``'s ``streams``): it then joins
the relative names to each gearbox's namespace with :func:`in_namespace`, and checks the
namespaces it is given with :func:`is_namespace`.
"""

from __future__ import annotations

import re
from typing import Final

from gear_msgs_py.errors import ParameterError

#: Accelerometer frames, ``sensor_msgs/msg/LaserScan`` (see :mod:`gear_msgs_py.codec`).
FRAMES_TOPIC: Final = 'vibration/frames'
#: Description of the measurement chain and, for simulated data, the ground truth.
#: ``diagnostic_msgs/msg/DiagnosticStatus`` whose ``values`` are key/value pairs; latched.
METADATA_TOPIC: Final = 'vibration/metadata'
#: Pinion (input shaft) speed from a tachometer or the simulator, in rev/min.
TACHO_TOPIC: Final = 'tacho/pinion_rpm'
#: The ROS diagnostics convention: ``diagnostic_msgs/msg/DiagnosticArray``.
DIAGNOSTICS_TOPIC: Final = '/diagnostics'

#: Plain numeric results, one ``std_msgs/msg/Float64`` topic each, for dashboards.
#: Key: the field of the diagnosis; value: ``(relative topic, unit, meaning)``.
RESULT_TOPICS: Final[dict[str, tuple[str, str, str]]] = {
    'fault_detected': ('diagnosis/fault_detected', '1',
                       '1.0 when a fault family is matched, else 0.0'),
    'fault_frequency_hz': ('diagnosis/fault_frequency_hz', 'Hz',
                           'fundamental of the matched envelope-spectrum family (NaN if none)'),
    'h_estimate': ('diagnosis/h_estimate', 'teeth',
                   'healthy teeth between two spalled teeth (NaN: no double spall seen)'),
    'h_confidence': ('diagnosis/h_confidence', '1', 'confidence of the H estimate in [0, 1]'),
    'impulse_interval_s': ('diagnosis/impulse_interval_s', 's',
                           'spacing of the two impulses per revolution, (H+1)*t_m'),
    'kurtosis': ('diagnosis/kurtosis', '1', 'kurtosis of the window, Eq. 16 (3 for Gaussian)'),
    'rms': ('diagnosis/rms', 'm/s^2', 'RMS of the window, Eq. 15'),
    'sa': ('diagnosis/sa', '1', 'third-moment parameter S_a of the window, Eq. 17'),
    'crest_factor': ('diagnosis/crest_factor', '1', 'peak / RMS of the window'),
    'band_center_hz': ('diagnosis/band_center_hz', 'Hz', 'centre of the Fast Kurtogram band'),
    'band_width_hz': ('diagnosis/band_width_hz', 'Hz', 'width of the Fast Kurtogram band'),
    'band_kurtosis': ('diagnosis/band_kurtosis', '1', 'spectral kurtosis of the selected band'),
    'shaft_hz': ('diagnosis/shaft_hz', 'Hz', 'pinion shaft rotation frequency used'),
    'mesh_hz': ('diagnosis/mesh_hz', 'Hz', 'gear mesh frequency used'),
    'processing_time_s': ('diagnosis/processing_time_s', 's', 'wall time to process the window'),
    'integrated_fault_detected': (
        'diagnosis/integrated/fault_detected', '1',
        '1.0 when the synchronous averages since the last restart show a spall impulse'),
    'integrated_h_estimate': (
        'diagnosis/integrated/h_estimate', 'teeth',
        'H from the impulse pair in the synchronous averages (NaN: no pair)'),
    'integrated_revolutions': (
        'diagnosis/integrated/revolutions', 'rev',
        'pinion revolutions averaged since the last restart'),
    'integrated_fm4': ('diagnosis/integrated/fm4', '1',
                       'FM4 (kurtosis of the difference signal) of the faulty shaft\'s TSA'),
    'integrated_na4': ('diagnosis/integrated/na4', '1',
                       'NA4 of the latest TSA record over the run ensemble'),
}

#: Sample rate of the paper's acquisition (B&K 3560C) and of the simulator, in Hz.
DEFAULT_FS_HZ: Final = 65536.0
#: The only unit frames may carry: SI acceleration.
UNIT: Final = 'm/s^2'
#: Standard gravity in m/s^2 (ISO 80000-3), for recordings in g.
G_MS2: Final = 9.80665
#: Default channel name: pinion acceleration along the line of action (the paper's a_py).
DEFAULT_CHANNEL: Final = 'a_py'
#: Depth of the frame queue. At 65,536 Hz and 4,096-sample frames this is 4 s of data, enough
#: to ride out a short stall of the subscriber without losing frames.
FRAMES_QUEUE_DEPTH: Final = 64


#: The form :func:`is_namespace` accepts, in words (for error messages).
NAMESPACE_FORM: Final = ("an absolute ROS namespace such as '/gearbox_0': '/'-separated names "
                         "of letters, digits and '_', none starting with a digit, no trailing "
                         "'/'")
_NAMESPACE = re.compile(r'/|(/[A-Za-z_][A-Za-z0-9_]*)+')


def is_namespace(text: object) -> bool:
    """Whether ``text`` is an absolute ROS 2 namespace (:data:`NAMESPACE_FORM`; ``/`` too).

    The rules are rmw's (``rmw_validate_namespace``): absolute, tokens of letters, digits and
    underscores not starting with a digit, no empty token, no trailing slash but for the root.
    """
    return isinstance(text, str) and _NAMESPACE.fullmatch(text) is not None


def in_namespace(namespace: str, topic: str) -> str:
    """A relative topic of this contract inside ``namespace``, as an absolute name.

    ``in_namespace('/gearbox_1', FRAMES_TOPIC)`` is ``'/gearbox_1/vibration/frames'``;
    ``in_namespace('/', FRAMES_TOPIC)`` is ``'/vibration/frames'``. An absolute ``topic``
    (:data:`DIAGNOSTICS_TOPIC`) is returned unchanged.

    Raises
    ------
    gear_msgs_py.errors.ParameterError
        If ``namespace`` is not one (:func:`is_namespace`).
    """
    if topic.startswith('/'):
        return topic
    if not is_namespace(namespace):
        msg = f'namespace {namespace!r}: expected {NAMESPACE_FORM}'
        raise ParameterError(msg)
    return f'{namespace.rstrip("/")}/{topic}'
