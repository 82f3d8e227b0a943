"""``diag_node``: streaming gear-fault diagnosis of contract frames (thin ROS shell).

Subscribes to ``vibration/frames`` (plus ``tacho/pinion_rpm`` and ``vibration/metadata``),
cuts the stream into windows of ``window_s`` every ``hop_s`` (:class:`SlidingWindow`, which
restarts on a dropped, duplicated or reordered frame instead of splicing across it), runs
:func:`gear_diag_node.dsp.pipeline.diagnose` on each window (a tracking VMD: warm-started
from the previous window, ``vmd_warm_max_iter`` sweeps) and publishes the result on
``/diagnostics`` (level with hysteresis) and the ``diagnosis/*`` numeric topics. All the
math lives in the libraries.

Several gearboxes in one process: ``streams`` lists namespaces (``['/gearbox_1',
'/gearbox_2']``); the node then diagnoses ``<namespace>/vibration/frames`` (with that
namespace's tachometer and metadata) for each, publishes on ``<namespace>/diagnosis/*`` and
one status per stream on ``/diagnostics``, named ``<namespace>/diag_node: gear diagnosis``
(hardware_id: the namespace), as one node per gearbox would. Every stream keeps all its
state apart (:class:`_Stream`: window ring, hysteresis, warm start, tachometer, metadata,
counters, synchronous averages, stale clock); without ``streams`` the node is that one
stream in its own namespace, on the relative topics, so both forms run the same code.

Threads: the executor thread only receives (decode, append to the stream's ring buffer,
queue the due window); ``workers`` threads diagnose. Reception is never blocked by a window
being processed, so the frames' reader queues cannot overflow while the diagnosis runs. The
due windows of every stream wait in one bounded queue (:class:`FairWindowQueue`), handed out
oldest first across the streams, never two of one stream at a time (a window warm-starts
from the previous one of its stream, so a stream's windows are diagnosed in order). Up to
``window_backlog`` windows per stream wait (a slow window delays the next ones); when the
diagnosis stays slower than the hop the oldest window of the stream with the most waiting
is skipped (counted in that stream's ``skipped_windows``), never frames.

Speed source, per stream, in order: the ``rpm`` parameter (> 0, then the same for every
stream), a tachometer message younger than ``tacho_timeout_s``, ``nominal_rpm`` from the
latched metadata, else estimated from the mesh frequency and the tooth counts. Timeouts
(stale, tacho) run on the node clock, so a replay with ``use_sim_time`` and ``/clock`` ages
them in bag time.

Defaults: every parameter's default is its value in the package's ``config/diag.yaml`` (one
source of truth): a node started without ``--params-file`` runs as one started with it.
``streams`` and ``workers`` are read at start-up only (read-only parameters); a bad entry
in ``streams`` (not an absolute namespace, or listed twice) stops the node with one line
naming it.

Bad input: a malformed frame is dropped and counted by kind (``bad_frames`` and
``bad_frames_<kind>`` in the ``/diagnostics`` key/values, kinds from
:data:`gear_msgs_py.codec.FRAME_ERROR_KINDS`); gaps, duplicates and reordered frames are
counted as before, per stream. The log gets at most one line per kind and stream per
``log_throttle_s``, with the count since the previous line (prefixed with the stream's
namespace when the node has ``streams``).

Commissioning a baseline: the service ``~/save_integration_baseline``
(``std_srvs/srv/Trigger``) writes every stream's synchronous averages so far, of a machine
known to be healthy, to ``integration_baseline_save_path`` (``{stream}`` in it names each
stream's file, :func:`~gear_diag_node.streaming.stream_label`) and sets
``integration_baseline`` to that path: from the next window on, each stream's integrated
detection tests what changed since (its averages restart against the new reference). When
a stream has too few revolutions averaged, nothing is written (a fleet is commissioned
together); each file is written whole or not at all. The response says, per stream, the
file and the revolutions it holds, or why nothing (or what) was written.

Shutdown: SIGINT or SIGTERM ends the node with exit code 0 while frames flow and while a
window is being processed (the workers finish or drop their windows and publish nothing
once the context is gone).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import Counter
from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from gear_diag_node.dsp.config import DiagnosisConfig
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.io import settings_from_metadata
from gear_diag_node.dsp.pipeline import diagnose
from gear_diag_node.dsp.tsa import IntegrationConfig
from gear_diag_node.parameters import (
    config_from_parameters,
    default_config_path,
    parameter_defaults,
    read_parameter_file,
)
from gear_diag_node.streaming import (
    INTEGRATION_LEVELS,
    BaselineFiles,
    FairWindowQueue,
    Level,
    LevelHysteresis,
    SlidingWindow,
    WindowIntegration,
    baseline_path,
    check_baseline_template,
    classify_window,
    integrated_values,
    stream_namespaces,
)
from gear_msgs_py.codec import Continuity, decode_frame
from gear_msgs_py.contract import (
    DIAGNOSTICS_TOPIC,
    FRAMES_TOPIC,
    METADATA_TOPIC,
    RESULT_TOPICS,
    TACHO_TOPIC,
    in_namespace,
)
from gear_msgs_py.errors import GearError
from gear_msgs_py.metadata import format_value, status_to_metadata
from gear_msgs_py.node_runner import run_node
from gear_msgs_py.qos import frames_qos, metadata_qos, results_qos, tacho_qos

_LEVEL_BYTES = {Level.OK: DiagnosticStatus.OK, Level.WARN: DiagnosticStatus.WARN,
                Level.ERROR: DiagnosticStatus.ERROR, Level.STALE: DiagnosticStatus.STALE}


def _float_range(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


def _int_range(lo: int, hi: int) -> list[IntegerRange]:
    return [IntegerRange(from_value=lo, to_value=hi, step=1)]


#: Parameters of the node itself: name -> (description, range); rclpy enforces the ranges.
#: Their defaults, and those of the diagnosis parameters (every field of DiagnosisConfig,
#: validated by DiagnosisConfig itself), are the values in config/diag.yaml.
NODE_PARAMETERS: dict[str, tuple[str, object]] = {
    'window_s': ('analysis window length, s', _float_range(0.05, 20.0)),
    'hop_s': ('time between window starts, s (<= window_s)', _float_range(0.01, 20.0)),
    'streams': ("namespaces of the streams to diagnose, e.g. ['/gearbox_1', '/gearbox_2']: "
                "each on <namespace>/vibration/frames with a status of its own ([''], the "
                "default: the node's own namespace only); start-up only", None),
    'workers': ('diagnosis threads, shared by the streams (one window of a stream at a '
                'time, in order); start-up only', _int_range(1, 8)),
    'window_backlog': ('windows per stream that may wait for the diagnosis, oldest first '
                       '(1: only the latest); beyond it one is skipped', _int_range(1, 64)),
    'expected_fs_hz': ('reject frames of another sample rate, Hz (0: accept any)',
                       _float_range(0.0, 10.0e6)),
    'kurtosis_warn': ('WARN when the window kurtosis exceeds this and no family matched '
                      '(0: off; a healthy gearbox reads 4-10)', _float_range(0.0, 1000.0)),
    'raise_after': ('consecutive windows needed to raise the level', _int_range(1, 100)),
    'clear_after': ('consecutive windows needed to lower the level', _int_range(1, 100)),
    'stale_timeout_s': ('STALE when no frame arrived for this long (node clock), s',
                        _float_range(0.1, 3600.0)),
    'tacho_timeout_s': ('ignore tachometer readings older than this (node clock), s',
                        _float_range(0.1, 3600.0)),
    'hardware_id': ('DiagnosticStatus.hardware_id (default: the namespace)', None),
    'prefer_metadata': ('tooth counts (and nominal rpm) from vibration/metadata, when the '
                        'source publishes them, win over teeth_pinion/teeth_gear', None),
    'log_throttle_s': ('at most one log line per kind of bad input per this long, s',
                       _float_range(0.0, 3600.0)),
    'integrate': ('keep synchronous averages across windows (diagnosis/integrated/*)', None),
    'integration_angle_source': ("shaft angle of the averages: 'speed' (the speed used, "
                                 "constant per window) or 'mesh_phase' (tracks a drift)", None),
    'integration_false_alarm': ('false-alarm probability per integrated decision',
                                _float_range(1e-15, 0.1)),
    'integration_speed_tolerance': ('relative speed change that restarts the averages',
                                    _float_range(1e-4, 0.4)),
    'integration_evaluate_s': ('re-run the integrated detection after this much new signal, '
                               's (0: every window)', _float_range(0.0, 3600.0)),
    'integration_level': ("level an integrated detection raises: 'off' (published only), "
                          "'warn', 'error', or 'baseline' (error when tested against "
                          'integration_baseline, published only without one)', None),
    'integration_baseline': ('.npz of the same machine when healthy (gear-diag analyze '
                             '--save-baseline, or ~/save_integration_baseline): the '
                             'integrated detection tests what changed since; {stream} in '
                             "the path names each stream's own file ('': none)", None),
    'integration_baseline_save_path': ('where ~/save_integration_baseline writes the '
                                       "streams' averages as baselines (.npz; {stream} names "
                                       "each stream's file, needed with several streams; "
                                       "'': the service refuses)", None),
}


#: Parameters read once, at start-up (declared read-only).
START_UP_PARAMETERS = frozenset({'streams', 'workers'})


def _check_integration_level(value: object) -> None:
    if value not in INTEGRATION_LEVELS:
        msg = f'integration_level={value!r} must be one of {INTEGRATION_LEVELS}'
        raise DiagnosisError(msg)


def status_text(value: object) -> str:
    """A /diagnostics value as text.

    Scalars and lists by the contract's one formatter (:func:`gear_msgs_py.metadata.
    format_value`); structured values (the ranked ``candidates``: a list of mappings) as
    compact JSON a dashboard can parse.
    """
    if isinstance(value, Mapping) or (isinstance(value, list | tuple)
                                      and any(isinstance(v, Mapping) for v in value)):
        return json.dumps(value, separators=(',', ':'), default=_json_default)
    return format_value(value)


def _json_default(value: object) -> object:
    item = getattr(value, 'item', None)  # numpy scalars
    return item() if callable(item) else str(value)


def shipped_parameters() -> dict[str, object]:
    """Every parameter of the node with its default from ``config/diag.yaml``.

    Raises
    ------
    gear_diag_node.dsp.errors.DiagnosisError
        If the file lacks a parameter the node declares (a packaging error).
    """
    values = read_parameter_file(default_config_path())
    names = [*NODE_PARAMETERS, *parameter_defaults()]
    missing = [name for name in names if name not in values]
    if missing:
        msg = f'{default_config_path()}: lacks the diag_node parameters {missing}'
        raise DiagnosisError(msg)
    return {name: values[name] for name in names}


def _as_float(value: object) -> float:
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    if isinstance(value, int | float):
        return float(value)
    return math.nan


class _Stream:
    """Everything diag_node keeps for one accelerometer stream (one gearbox).

    The window ring and its epoch, the hysteresis, the tracking VMD's warm start, the
    tachometer and metadata, the counters of bad frames and failed windows, the synchronous
    averages (against the node's shared baselines), the last values and message, the stale
    clock, and the stream's endpoints: the three subscriptions, its ``diagnosis/*``
    publishers and its own publisher on
    ``/diagnostics`` (each keeps the stream's last status latched for a late dashboard).

    A node without ``streams`` holds one of these in its own namespace, on the contract's
    relative topics (remappings apply as to any node); with ``streams``, one per namespace on
    absolute topics (:func:`gear_msgs_py.contract.in_namespace`). The status is named
    ``<namespace>/<node name>: gear diagnosis`` either way, as a node of its own in that
    namespace would name it.

    Threads: the executor thread receives (:meth:`on_frame`, :meth:`on_tacho`,
    :meth:`on_metadata`), checks staleness and applies parameter changes; one worker at a
    time diagnoses (:meth:`process`: the queue hands a stream to one worker until it is done
    with the window). ``lock`` guards what both touch: hysteresis, last values and message,
    publishing.

    Parameters
    ----------
    node : DiagNode
        The node: parameters, clock, logger, endpoints.
    namespace : str
        The stream's namespace (absolute).
    own : bool
        True for the node's own namespace on relative topics (no ``streams``).
    """

    def __init__(self, node: DiagNode, namespace: str, *, own: bool) -> None:
        self._node = node
        self.namespace = namespace
        self._own = own
        label = namespace.strip('/')
        self.status_name = (f'{label}/{node.get_name()}' if label else node.get_name()) \
            + ': gear diagnosis'
        hardware_id = self._p('hardware_id')
        label = label or 'root'
        if own:
            self.hardware_id = hardware_id or label
        else:
            self.hardware_id = f'{hardware_id}/{label}' if hardware_id else label
        self._log_prefix = '' if own else f'{namespace}: '
        self.window = self._make_window()
        self.epoch = 0  # incremented whenever self.window is replaced
        self.hysteresis = LevelHysteresis(self._p('raise_after'), self._p('clear_after'))
        # Tracking VMD state of the last diagnosed window: ((epoch, run), start, state).
        self._warm_start: tuple[tuple[int, int], int, object] | None = None
        self.lock = threading.Lock()
        self._tacho: tuple[float, float] | None = None  # (rpm, node-clock time in s)
        self._metadata: dict[str, str] = {}
        self._metadata_settings: dict[str, float | int] = {}
        self._last_frame_time: float | None = None  # node clock, s
        self._bad_frames = 0
        self._bad_by_kind: Counter[str] = Counter()
        self._log_gate: dict[str, tuple[float, int]] = {}  # kind -> (last line, count then)
        self._failed_windows = 0
        self._failed_integrations = 0
        self._integration = WindowIntegration()
        # The worker updates the averages while the executor thread may copy them out for a
        # baseline (save_integration_baseline): this keeps the copy whole.
        self._integration_lock = threading.Lock()
        self._last_values: dict[str, object] = {}
        self._last_message = 'waiting for frames'
        self._queue: FairWindowQueue | None = None
        self._closing: threading.Event | None = None

    def topic(self, name: str) -> str:
        """A contract topic of this stream (relative for the node's own namespace)."""
        return name if self._own else in_namespace(self.namespace, name)

    def open(self, queue: FairWindowQueue, closing: threading.Event) -> None:
        """Create the stream's endpoints; due windows go to ``queue``."""
        node = self._node
        self._queue, self._closing = queue, closing
        # No default event handlers on the publishers: rclpy adds two waitables per publisher
        # for them (incompatible QoS and type: a log line, which the subscriber also logs),
        # and the executor goes over every waitable at every wake-up, i.e. at every frame and
        # every tachometer message. With 26 publishers per stream a wake-up took 0.37-0.69 ms
        # of CPU for one stream and 3.4-3.8 ms for eight (~1 core at 256 messages/s); without,
        # 0.13-0.22 and 0.42-0.84 ms (spin_once with nothing ready, 2 runs each).
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        self._diag_pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                               results_qos(), event_callbacks=quiet)
        self._value_pubs = {key: node.create_publisher(Float64, self.topic(topic),
                                                       results_qos(), event_callbacks=quiet)
                            for key, (topic, _, _) in RESULT_TOPICS.items()}
        node.create_subscription(LaserScan, self.topic(FRAMES_TOPIC), self.on_frame,
                                 frames_qos())
        node.create_subscription(Float64, self.topic(TACHO_TOPIC), self.on_tacho, tacho_qos())
        node.create_subscription(DiagnosticStatus, self.topic(METADATA_TOPIC),
                                 self.on_metadata, metadata_qos())

    def _p(self, name: str):
        return self._node.get_parameter(name).value

    def _now_s(self) -> float:
        """Node-clock time in s: ROS time, or /clock under ``use_sim_time`` (bag replay)."""
        return self._node.get_clock().now().nanoseconds * 1e-9

    def log(self, level: str, text: str) -> None:
        """Log a line of this stream (prefixed with its namespace when the node has several)."""
        getattr(self._node.get_logger(), level)(self._log_prefix + text)

    def _log_throttled(self, kind: str, total: int, text: str) -> None:
        """Log ``text`` unless a line of this ``kind`` was logged less than log_throttle_s ago."""
        now = time.monotonic()
        last = self._log_gate.get(kind)
        if last is not None and now - last[0] < self._p('log_throttle_s'):
            return
        since = total - (last[1] if last is not None else 0)
        self._log_gate[kind] = (now, total)
        suffix = f' ({since} of this kind since the last such line, {total} in all)'
        self.log('warning', text + suffix)

    # -- parameters -------------------------------------------------------------------
    def _make_window(self, window_s: float | None = None,
                     hop_s: float | None = None) -> SlidingWindow:
        return SlidingWindow(window_s or self._p('window_s'), hop_s or self._p('hop_s'))

    def restart_window(self, window_s: float, hop_s: float) -> None:
        """New window length or hop: a new ring (the next window is cold)."""
        self.window = self._make_window(window_s, hop_s)
        self.epoch += 1

    def set_hysteresis(self, raise_after: int, clear_after: int) -> None:
        """New hysteresis counts (the level starts again from OK)."""
        with self.lock:
            self.hysteresis = LevelHysteresis(raise_after, clear_after)

    def rpm(self, parameter: float | None = None) -> tuple[float | None, str]:
        """The speed to use, rev/min, and where it comes from."""
        rpm = self._p('rpm') if parameter is None else parameter
        if rpm > 0:
            return float(rpm), 'parameter'
        if self._tacho is not None and (self._now_s() - self._tacho[1]
                                        < self._p('tacho_timeout_s')):
            return self._tacho[0], 'tachometer'
        nominal = self._metadata_settings.get('rpm')
        if nominal is not None and nominal > 0:
            return float(nominal), 'metadata'
        return None, 'estimated from mesh'

    def config(self, fs_hz: float, overrides: Mapping[str, object] | None = None
               ) -> DiagnosisConfig:
        """The diagnosis configuration of this stream: parameters, metadata, speed."""
        values = {name: (overrides or {}).get(name, self._p(name))
                  for name in parameter_defaults()}
        values['families'] = [f for f in values['families'] if f.strip()]
        if self._p('prefer_metadata'):
            for key in ('teeth_pinion', 'teeth_gear'):
                if key in self._metadata_settings and not (overrides and key in overrides):
                    values[key] = int(self._metadata_settings[key])
        rpm, _ = self.rpm(values['rpm'])
        return config_from_parameters(values, fs_hz=fs_hz, rpm=rpm)

    # -- inputs (executor thread) -----------------------------------------------------
    def on_tacho(self, msg: Float64) -> None:
        if math.isfinite(msg.data) and msg.data > 0:
            self._tacho = (float(msg.data), self._now_s())

    def on_metadata(self, msg: DiagnosticStatus) -> None:
        metadata = status_to_metadata(msg)
        try:
            source = self._node.resolve_topic_name(self.topic(METADATA_TOPIC))
            settings = settings_from_metadata(metadata, source)
            self.config(65536.0, overrides={k: v for k, v in settings.items() if k != 'rpm'})
        except (GearError, ValueError) as exc:
            self.log('error', f'ignoring measurement metadata: {exc}')
            return
        self._metadata, self._metadata_settings = metadata, settings
        self.log('info', f'measurement metadata: {len(metadata)} keys, using {settings}')

    def on_frame(self, msg: LaserScan) -> None:
        expected = self._p('expected_fs_hz') or None
        try:
            frame = decode_frame(msg, expected_fs_hz=expected)
        except GearError as exc:
            kind = getattr(exc, 'kind', 'malformed')
            self._bad_frames += 1
            self._bad_by_kind[kind] += 1
            self._log_throttled(f'bad:{kind}', self._bad_by_kind[kind],
                                f'dropped a malformed frame ({kind}): {exc}')
            return
        self._last_frame_time = self._now_s()
        kind, windows = self.window.push(frame)
        if kind not in (Continuity.FIRST, Continuity.CONTIGUOUS):
            restarts = self.window.counters.restarts
            self._log_throttled(f'continuity:{kind.value}', restarts,
                                f'{kind.value} frame at stamp {frame.stamp_ns} ns: window '
                                f'restarted')
        for window in windows:
            # Several windows due at once (a burst after a stall) queue up like any other:
            # the queue keeps the newest window_backlog per stream of them.
            self._queue.put(self, (self.epoch, window))

    # -- processing and outputs (one worker thread at a time) -------------------------
    def _warm_state(self, window, epoch: int):
        """Return the previous window's VMD state shifted to ``window`` (None: other run)."""
        if self._warm_start is None:
            return None
        key, start, state = self._warm_start
        hop = window.start_sample - start
        if key != (epoch, window.run) or hop <= 0 or state is None:
            return None
        return state.shifted(hop)

    def process(self, window, epoch: int = 0) -> None:
        """Diagnose one window of this stream and publish the result."""
        t0 = time.perf_counter()
        try:
            config = self.config(window.fs_hz)
            # 'shifted' needs the modes themselves (shifted here by the actual offset, windows
            # may have been skipped); 'fixed_point' only the centre frequencies.
            result = diagnose(window.samples, config,
                              warm_start=self._warm_state(window, epoch),
                              next_hop_samples=0 if config.vmd_warm_modes == 'shifted' else None)
        except Exception as exc:  # noqa: BLE001 - a running node logs, counts, goes on
            self._failed_windows += 1
            self._warm_start = None
            self.log('error', f'window {window.index} failed (#{self._failed_windows}): '
                               f'{exc!r}')
            return
        elapsed = time.perf_counter() - t0
        self._warm_start = ((epoch, window.run), window.start_sample,
                            getattr(result, 'vmd_warm_start', None))
        values = result.to_dict()
        values['processing_time_s'] = elapsed
        values['speed_source'] = self.rpm()[1] if config.rpm is not None else (
            values.get('speed_source', 'estimated from mesh'))
        values.update(self._integrate(window, epoch, config, values))
        raw = classify_window(values, kurtosis_warn=self._p('kurtosis_warn'),
                              integration_level=self._p('integration_level'))
        if self._closing.is_set():
            return
        with self.lock:
            level = self.hysteresis.update(raw)
            self._last_values = values
            self._last_message = _summary(values, raw, level)
            self._publish(level, window.stamp_ns)

    def _integrate(self, window, epoch: int, config: DiagnosisConfig,
                   values: Mapping[str, object]) -> dict[str, object]:
        """The window's contribution to the running synchronous averages (integrated_*)."""
        if not self._p('integrate'):
            self._integration.reset()
            return integrated_values(None)
        t0 = time.perf_counter()
        shaft = values.get('shaft_hz')
        shaft_hz = config.rpm / 60.0 if config.rpm is not None else (
            float(shaft) if isinstance(shaft, int | float) else None)
        try:
            settings = IntegrationConfig(
                teeth_pinion=config.teeth_pinion, teeth_gear=config.teeth_gear,
                angle_source=self._p('integration_angle_source'),
                false_alarm=self._p('integration_false_alarm'),
                speed_tolerance=self._p('integration_speed_tolerance'),
                evaluate_every_s=self._p('integration_evaluate_s'))
            baseline = self._node.baselines.get(
                baseline_path(self._p('integration_baseline'), self.namespace))
            with self._integration_lock:
                result = self._integration.update(window, shaft_hz, settings, epoch=epoch,
                                                  baseline=baseline)
        except (GearError, ValueError) as exc:
            self._failed_integrations += 1
            self._integration.reset()
            self._log_throttled('integration', self._failed_integrations,
                                f'window {window.index}: synchronous averages restarted: {exc}')
            result = None
        out = integrated_values(result)
        out['integration_time_s'] = time.perf_counter() - t0
        return out

    def integration_baseline(self):
        """The stream's synchronous averages so far as a baseline (a copy).

        Raises
        ------
        DiagnosisError
            No averages yet, or too few revolutions (the message says how much was averaged).
        """
        with self._integration_lock:
            return self._integration.baseline()

    def _counters(self) -> dict[str, object]:
        c = self.window.counters
        return {'frames': c.frames, 'windows': c.windows, 'gaps': c.gaps,
                'missing_samples': c.missing_samples, 'duplicates': c.duplicates,
                'reordered': c.reordered, 'format_changes': c.format_changes,
                'window_restarts': c.restarts, 'bad_frames': self._bad_frames,
                **{f'bad_frames_{kind}': n for kind, n in sorted(self._bad_by_kind.items())},
                'failed_windows': self._failed_windows,
                'failed_integrations': self._failed_integrations,
                'skipped_windows': self._queue.skipped[self]}

    def _publish(self, level: Level, window_stamp_ns: int | None) -> None:
        status = DiagnosticStatus()
        status.level = _LEVEL_BYTES[level]
        status.name = self.status_name
        status.hardware_id = self.hardware_id
        status.message = self._last_message
        items = {**self._last_values, **self._counters()}
        if window_stamp_ns is not None:
            items['window_stamp_ns'] = window_stamp_ns
        status.values = [KeyValue(key=k, value=status_text(v)) for k, v in items.items()]
        array = DiagnosticArray()
        array.header.stamp = self._node.get_clock().now().to_msg()
        array.status = [status]
        self._diag_pub.publish(array)
        if level is Level.STALE:
            return
        for key, pub in self._value_pubs.items():
            if key in self._last_values:
                pub.publish(Float64(data=_as_float(self._last_values[key])))

    def check_stale(self) -> None:
        """STALE when no frame came for ``stale_timeout_s`` (node clock); then a new ring."""
        if self._last_frame_time is None or self.hysteresis.level is Level.STALE:
            return
        if self._now_s() - self._last_frame_time > self._p('stale_timeout_s'):
            self._queue.clear(self)
            with self.lock:
                self.hysteresis.mark_stale()
                self._last_message = (f'no frames for more than '
                                      f'{self._p("stale_timeout_s")} s')
                self._publish(Level.STALE, None)  # with the counters of the stream that ended
            self.window = self._make_window()
            self.epoch += 1


class DiagNode(Node):
    """Sliding-window VMD-FK diagnosis of one accelerometer stream, or of several.

    Without ``streams`` (the default) the node diagnoses the stream of its own namespace;
    with ``streams`` one per listed namespace, each with all its state of its own
    (:class:`_Stream`), on ``workers`` diagnosis threads that share one
    :class:`~gear_diag_node.streaming.FairWindowQueue`.
    """

    def __init__(self, **kwargs: object) -> None:
        super().__init__('diag_node', **kwargs)
        defaults = shipped_parameters()
        for name, (text, rng) in NODE_PARAMETERS.items():
            ranges = {}
            if isinstance(rng, list) and rng and isinstance(rng[0], FloatingPointRange):
                ranges['floating_point_range'] = rng
            elif isinstance(rng, list) and rng:
                ranges['integer_range'] = rng
            self.declare_parameter(name, defaults[name], ParameterDescriptor(
                description=text, read_only=name in START_UP_PARAMETERS, **ranges))
        for name in parameter_defaults():
            text = f'DiagnosisConfig.{name} (config/diag.yaml explains it; -1: automatic)'
            self.declare_parameter(name, defaults[name], ParameterDescriptor(description=text))
        namespaces = stream_namespaces(self._streams_parameter())
        #: The healthy references of ``integration_baseline`` (one node-wide parameter), read
        #: once for all streams.
        self.baselines = BaselineFiles()
        self._streams = ([_Stream(self, ns, own=False) for ns in namespaces] if namespaces
                         else [_Stream(self, self.get_namespace(), own=True)])
        for stream in self._streams:  # invalid YAML values stop the node here, with the reason
            stream.config(65536.0)
        _check_integration_level(self._p('integration_level'))
        self._check_baseline_paths({})
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_service(Trigger, '~/save_integration_baseline', self._save_baseline)
        self._closing = threading.Event()
        self._queue = FairWindowQueue(self._streams, self._p('window_backlog'))
        for stream in self._streams:
            stream.open(self._queue, self._closing)
        self.create_timer(0.5, self._check_stale)
        self._workers = [threading.Thread(target=self._work, name=f'diag_worker_{i}',
                                          daemon=True)
                         for i in range(self._p('workers'))]
        for worker in self._workers:
            worker.start()
        topics = ', '.join(self.resolve_topic_name(s.topic(FRAMES_TOPIC))
                           for s in self._streams)
        self.get_logger().info(
            f'diagnosing {topics}: window {self._p("window_s")} s, hop {self._p("hop_s")} s, '
            f'method {self._p("method")}, {len(self._workers)} worker(s)')

    def close(self) -> None:
        """Stop the diagnosis threads (after their current windows); nothing is published after."""
        self._closing.set()
        self._queue.close()
        deadline = time.monotonic() + 30.0
        for worker in self._workers:
            if worker.is_alive() and worker is not threading.current_thread():
                worker.join(timeout=max(0.0, deadline - time.monotonic()))

    def destroy_node(self) -> None:
        """Stop the diagnosis threads, then the node."""
        self.close()
        super().destroy_node()

    def _p(self, name: str):
        return self.get_parameter(name).value

    def _streams_parameter(self) -> list[str]:
        """The ``streams`` entries; ``streams:=[]`` (rcl gives an empty list no type) is none."""
        try:
            return list(self._p('streams'))
        except ParameterUninitializedException:
            return []

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        new = {p.name: p.value for p in params}
        window_s = new.get('window_s', self._p('window_s'))
        hop_s = new.get('hop_s', self._p('hop_s'))
        if hop_s > window_s:
            return SetParametersResult(successful=False,
                                       reason=f'hop_s={hop_s} must be <= window_s={window_s}')
        try:
            for stream in self._streams:
                stream.config(65536.0, overrides=new)
            _check_integration_level(new.get('integration_level',
                                             self._p('integration_level')))
            self._check_baseline_paths(new)
        except (GearError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        for stream in self._streams:
            if 'window_s' in new or 'hop_s' in new:
                stream.restart_window(window_s, hop_s)
            if 'raise_after' in new or 'clear_after' in new:
                stream.set_hysteresis(new.get('raise_after', self._p('raise_after')),
                                      new.get('clear_after', self._p('clear_after')))
        return SetParametersResult(successful=True)

    def _check_baseline_paths(self, new: Mapping[str, object]) -> None:
        for name, streams in (('integration_baseline', 0),
                              ('integration_baseline_save_path', len(self._streams))):
            check_baseline_template(name, str(new.get(name, self._p(name))), streams=streams)

    def _save_baseline(self, request: Trigger.Request, response: Trigger.Response
                       ) -> Trigger.Response:
        """``~/save_integration_baseline``: every stream's averages as its baseline, or none."""
        del request
        template = self._p('integration_baseline_save_path')
        if not template:
            response.success = False
            response.message = ('integration_baseline_save_path is empty: set it to the file '
                                'to write, e.g. /var/lib/gear/{stream}.npz')
            return response
        baselines, problems = [], []
        for stream in self._streams:
            try:
                baselines.append((stream, stream.integration_baseline()))
            except GearError as exc:
                problems.append(f'{stream.namespace}: {exc}')
        if problems:  # all or none: a fleet is commissioned together
            response.success = False
            response.message = 'nothing written: ' + '; '.join(problems)
            return response
        written = []
        try:
            for stream, baseline in baselines:
                path = baseline.save(baseline_path(template, stream.namespace))
                written.append(f'{stream.namespace}: {path} ({baseline.pinion.raw_revolutions} '
                               f'rev, {baseline.integration_s:.1f} s)')
        except (OSError, ValueError, GearError) as exc:  # a running node answers, never dies
            response.success = False
            where = getattr(exc, 'filename', None) or 'a baseline'
            response.message = (f'writing {where} failed ({exc}); integration_baseline left '
                                f'as it was; written before it: {"; ".join(written) or "none"}')
            self.get_logger().error(f'save_integration_baseline: {response.message}')
            return response
        result = self.set_parameters([Parameter('integration_baseline', value=template)])[0]
        response.success = bool(result.successful)
        response.message = '; '.join(written) + (
            '; integration_baseline set: the averages restart against it' if result.successful
            else f'; integration_baseline not set: {result.reason}')
        self.get_logger().info(f'save_integration_baseline: {response.message}')
        return response

    # -- workers ----------------------------------------------------------------------
    def _work(self) -> None:
        while not self._queue.closed:
            got = self._queue.get(timeout_s=0.5)
            if got is None:
                continue
            stream, (epoch, window) = got
            try:
                stream.process(window, epoch)
            except Exception as exc:  # noqa: BLE001 - a running node logs and goes on
                if self._closing.is_set() or not self.context.ok():
                    return  # shutting down: the publishers are gone with the context
                stream.log('error', f'publishing window {window.index} failed: {exc!r}')
            finally:
                self._queue.done(stream)

    def _check_stale(self) -> None:
        for stream in self._streams:
            stream.check_stale()


def _summary(values: Mapping[str, object], raw: Level, level: Level) -> str:
    """One line for DiagnosticStatus.message (the key/values carry the full precision)."""
    def num(key: str, fmt: str) -> str:
        value = values.get(key)
        return format(value, fmt) if isinstance(value, int | float) else '?'

    if values.get('fault_detected'):
        text = (f"{values.get('faulty_shaft')} fault ({values.get('fault_family')} family) at "
                f"{num('fault_frequency_hz', '.2f')} Hz")
        if values.get('h_estimate') is not None:
            interval = values.get('impulse_interval_s')
            spacing = f'{1e3 * interval:.2f} ms' if isinstance(interval, float) else '?'
            text += (f", H={values['h_estimate']} (impulses {spacing} apart, "
                     f"confidence {num('h_confidence', '.2f')})")
    else:
        text = f"no fault family matched (kurtosis {num('kurtosis', '.2f')})"
    revs = values.get('integrated_revolutions')
    if values.get('integrated_fault_detected') is True:
        h = values.get('integrated_h_estimate')
        h_text = f', H={h:g}' if isinstance(h, int | float) and math.isfinite(h) else ''
        text += f'; integrated over {revs} rev: {values.get("integrated_kind")} spall{h_text}'
    elif isinstance(revs, int) and revs > 0:
        text += f'; integrated over {revs} rev: no spall'
    if raw is not level:
        text += f' [this window: {raw.name}]'
    return text


def main(args: list[str] | None = None) -> int:
    """Console script and ROS executable ``diag_node``; returns the exit code."""
    # A node diagnoses window after window: scipy's complex FFTs are worth their import.
    from gear_diag_node.dsp import fft

    fft.use_scipy()
    return run_node('diag_node', DiagNode, args)
