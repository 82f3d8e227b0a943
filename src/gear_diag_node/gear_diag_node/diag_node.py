"""``diag_node``: streaming gear-fault diagnosis of contract frames (thin ROS shell).

Subscribes to ``vibration/frames`` (plus ``tacho/pinion_rpm`` and ``vibration/metadata``),
cuts the stream into windows of ``window_s`` every ``hop_s`` (:class:`SlidingWindow`, which
restarts on a dropped, duplicated or reordered frame instead of splicing across it), runs
:func:`gear_diag_node.dsp.pipeline.diagnose` on each window (a tracking VMD: warm-started
from the previous window, ``vmd_warm_max_iter`` sweeps) and publishes the result on
``/diagnostics`` (level with hysteresis) and the ``diagnosis/*`` numeric topics. All the
math lives in the libraries.

Threads: the executor thread only receives (decode, append to the ring buffer, hand the due
window over); one worker thread diagnoses. Reception is never blocked by a window being
processed, so the frames' reader queue cannot overflow while the diagnosis runs. Up to
``window_backlog`` windows wait for the worker, oldest first (a slow window delays the next
ones); when the diagnosis stays slower than ``hop_s`` the oldest waiting window is skipped
(counted in ``skipped_windows``), never frames.

Speed source, in order: the ``rpm`` parameter (> 0), a tachometer message younger than
``tacho_timeout_s``, ``nominal_rpm`` from the latched metadata, else estimated from the
mesh frequency and the tooth counts. Timeouts (stale, tacho) run on the node clock, so a
replay with ``use_sim_time`` and ``/clock`` ages them in bag time.

Defaults: every parameter's default is its value in the package's ``config/diag.yaml`` (one
source of truth): a node started without ``--params-file`` runs as one started with it.

Bad input: a malformed frame is dropped and counted by kind (``bad_frames`` and
``bad_frames_<kind>`` in the ``/diagnostics`` key/values, kinds from
:data:`gear_msgs_py.codec.FRAME_ERROR_KINDS`); gaps, duplicates and reordered frames are
counted as before. The log gets at most one line per kind per ``log_throttle_s``, with the
count since the previous line.

Shutdown: SIGINT or SIGTERM ends the node with exit code 0 while frames flow and while a
window is being processed (the worker finishes or drops that window and publishes nothing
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
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Float64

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
    Level,
    LevelHysteresis,
    SlidingWindow,
    WindowHandoff,
    WindowIntegration,
    classify_window,
    integrated_values,
)
from gear_msgs_py.codec import Continuity, decode_frame
from gear_msgs_py.contract import (
    DIAGNOSTICS_TOPIC,
    FRAMES_TOPIC,
    METADATA_TOPIC,
    RESULT_TOPICS,
    TACHO_TOPIC,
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
    'window_backlog': ('windows that may wait for the diagnosis, oldest first (1: only the '
                       'latest); beyond it the oldest is skipped', _int_range(1, 64)),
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
                          "'warn' or 'error'", None),
    'integration_baseline': ('.npz of the same machine when healthy (gear-diag analyze '
                             '--save-baseline): the integrated detection tests what changed '
                             "since ('': none)", None),
}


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


class DiagNode(Node):
    """Sliding-window VMD-FK diagnosis of one accelerometer stream."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('diag_node', **kwargs)
        defaults = shipped_parameters()
        for name, (text, rng) in NODE_PARAMETERS.items():
            ranges = {}
            if isinstance(rng, list) and rng and isinstance(rng[0], FloatingPointRange):
                ranges['floating_point_range'] = rng
            elif isinstance(rng, list) and rng:
                ranges['integer_range'] = rng
            self.declare_parameter(name, defaults[name], ParameterDescriptor(description=text,
                                                                             **ranges))
        for name in parameter_defaults():
            text = f'DiagnosisConfig.{name} (config/diag.yaml explains it; -1: automatic)'
            self.declare_parameter(name, defaults[name], ParameterDescriptor(description=text))
        self._window = self._make_window()
        self._epoch = 0  # incremented whenever self._window is replaced
        self._hysteresis = LevelHysteresis(self._p('raise_after'), self._p('clear_after'))
        # Tracking VMD state of the last diagnosed window: ((epoch, run), start, state).
        self._warm_start: tuple[tuple[int, int], int, object] | None = None
        self._handoff = WindowHandoff(self._p('window_backlog'))
        # Guards what both threads touch: hysteresis, last values/message, publishing.
        self._lock = threading.Lock()
        self._tacho: tuple[float, float] | None = None  # (rpm, node-clock time in s)
        self._metadata: dict[str, str] = {}
        self._metadata_settings: dict[str, float | int] = {}
        self._last_frame_time: float | None = None  # node clock, s
        self._bad_frames = 0
        self._bad_by_kind: Counter[str] = Counter()
        self._log_gate: dict[str, tuple[float, int]] = {}  # kind -> (last line, count then)
        self._closing = threading.Event()
        self._failed_windows = 0
        self._failed_integrations = 0
        self._integration = WindowIntegration()
        self._baselines = BaselineFiles()
        self._last_values: dict[str, object] = {}
        self._last_message = 'waiting for frames'
        self._config(65536.0)  # invalid YAML values stop the node here, with the reason
        _check_integration_level(self._p('integration_level'))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, results_qos())
        self._value_pubs = {key: self.create_publisher(Float64, topic, results_qos())
                            for key, (topic, _, _) in RESULT_TOPICS.items()}
        self.create_subscription(LaserScan, FRAMES_TOPIC, self._on_frame, frames_qos())
        self.create_subscription(Float64, TACHO_TOPIC, self._on_tacho, tacho_qos())
        self.create_subscription(DiagnosticStatus, METADATA_TOPIC, self._on_metadata,
                                 metadata_qos())
        self.create_timer(0.5, self._check_stale)
        ns = self.get_namespace().strip('/') or 'root'
        self._status_name = f'{self.get_fully_qualified_name().lstrip("/")}: gear diagnosis'
        self._hardware_id = self._p('hardware_id') or ns
        self._worker = threading.Thread(target=self._work, name='diag_worker', daemon=True)
        self._worker.start()
        self.get_logger().info(
            f'diagnosing {self.resolve_topic_name(FRAMES_TOPIC)}: window {self._p("window_s")}'
            f' s, hop {self._p("hop_s")} s, method {self._p("method")}')

    def close(self) -> None:
        """Stop the diagnosis thread (after the window it is on); nothing is published after."""
        self._closing.set()
        self._handoff.close()
        if self._worker.is_alive() and self._worker is not threading.current_thread():
            self._worker.join(timeout=30.0)

    def destroy_node(self) -> None:
        """Stop the diagnosis thread, then the node."""
        self.close()
        super().destroy_node()

    def _now_s(self) -> float:
        """Node-clock time in s: ROS time, or /clock under ``use_sim_time`` (bag replay)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _log_throttled(self, kind: str, total: int, text: str) -> None:
        """Log ``text`` unless a line of this ``kind`` was logged less than log_throttle_s ago."""
        now = time.monotonic()
        last = self._log_gate.get(kind)
        if last is not None and now - last[0] < self._p('log_throttle_s'):
            return
        since = total - (last[1] if last is not None else 0)
        self._log_gate[kind] = (now, total)
        suffix = f' ({since} of this kind since the last such line, {total} in all)'
        self.get_logger().warning(text + suffix)

    # -- parameters -------------------------------------------------------------------
    def _p(self, name: str):
        return self.get_parameter(name).value

    def _make_window(self, window_s: float | None = None,
                     hop_s: float | None = None) -> SlidingWindow:
        return SlidingWindow(window_s or self._p('window_s'), hop_s or self._p('hop_s'))

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        new = {p.name: p.value for p in params}
        window_s = new.get('window_s', self._p('window_s'))
        hop_s = new.get('hop_s', self._p('hop_s'))
        if hop_s > window_s:
            return SetParametersResult(successful=False,
                                       reason=f'hop_s={hop_s} must be <= window_s={window_s}')
        try:
            self._config(65536.0, overrides=new)
            _check_integration_level(new.get('integration_level',
                                             self._p('integration_level')))
        except (GearError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if 'window_s' in new or 'hop_s' in new:
            self._window = self._make_window(window_s, hop_s)
            self._epoch += 1
        if 'raise_after' in new or 'clear_after' in new:
            with self._lock:
                self._hysteresis = LevelHysteresis(
                    new.get('raise_after', self._p('raise_after')),
                    new.get('clear_after', self._p('clear_after')))
        return SetParametersResult(successful=True)

    def _rpm(self, parameter: float | None = None) -> tuple[float | None, str]:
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

    def _config(self, fs_hz: float, overrides: Mapping[str, object] | None = None
                ) -> DiagnosisConfig:
        values = {name: (overrides or {}).get(name, self._p(name))
                  for name in parameter_defaults()}
        values['families'] = [f for f in values['families'] if f.strip()]
        if self._p('prefer_metadata'):
            for key in ('teeth_pinion', 'teeth_gear'):
                if key in self._metadata_settings and not (overrides and key in overrides):
                    values[key] = int(self._metadata_settings[key])
        rpm, _ = self._rpm(values['rpm'])
        return config_from_parameters(values, fs_hz=fs_hz, rpm=rpm)

    # -- inputs -----------------------------------------------------------------------
    def _on_tacho(self, msg: Float64) -> None:
        if math.isfinite(msg.data) and msg.data > 0:
            self._tacho = (float(msg.data), self._now_s())

    def _on_metadata(self, msg: DiagnosticStatus) -> None:
        metadata = status_to_metadata(msg)
        try:
            settings = settings_from_metadata(metadata, self.resolve_topic_name(METADATA_TOPIC))
            self._config(65536.0, overrides={k: v for k, v in settings.items() if k != 'rpm'})
        except (GearError, ValueError) as exc:
            self.get_logger().error(f'ignoring measurement metadata: {exc}')
            return
        self._metadata, self._metadata_settings = metadata, settings
        self.get_logger().info(f'measurement metadata: {len(metadata)} keys, using {settings}')

    def _on_frame(self, msg: LaserScan) -> None:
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
        kind, windows = self._window.push(frame)
        if kind not in (Continuity.FIRST, Continuity.CONTIGUOUS):
            restarts = self._window.counters.restarts
            self._log_throttled(f'continuity:{kind.value}', restarts,
                                f'{kind.value} frame at stamp {frame.stamp_ns} ns: window '
                                f'restarted')
        for window in windows:
            # Several windows due at once (a burst after a stall) queue up like any other:
            # the handoff keeps the newest window_backlog of them.
            self._handoff.put((self._epoch, window))

    # -- processing and outputs (worker thread) ---------------------------------------
    def _work(self) -> None:
        while not self._handoff.closed:
            item = self._handoff.get(timeout_s=0.5)
            if item is None:
                continue
            epoch, window = item
            try:
                self._process(window, epoch)
            except Exception as exc:  # noqa: BLE001 - a running node logs and goes on
                if self._closing.is_set() or not self.context.ok():
                    return  # shutting down: the publishers are gone with the context
                self.get_logger().error(f'publishing window {window.index} failed: {exc!r}')

    def _warm_state(self, window, epoch: int):
        """Return the previous window's VMD state shifted to ``window`` (None: other run)."""
        if self._warm_start is None:
            return None
        key, start, state = self._warm_start
        hop = window.start_sample - start
        if key != (epoch, window.run) or hop <= 0 or state is None:
            return None
        return state.shifted(hop)

    def _process(self, window, epoch: int = 0) -> None:
        t0 = time.perf_counter()
        try:
            config = self._config(window.fs_hz)
            # 'shifted' needs the modes themselves (shifted here by the actual offset, windows
            # may have been skipped); 'fixed_point' only the centre frequencies.
            result = diagnose(window.samples, config,
                              warm_start=self._warm_state(window, epoch),
                              next_hop_samples=0 if config.vmd_warm_modes == 'shifted' else None)
        except Exception as exc:  # noqa: BLE001 - a running node logs, counts, goes on
            self._failed_windows += 1
            self._warm_start = None
            self.get_logger().error(f'window {window.index} failed '
                                    f'(#{self._failed_windows}): {exc!r}')
            return
        elapsed = time.perf_counter() - t0
        self._warm_start = ((epoch, window.run), window.start_sample,
                            getattr(result, 'vmd_warm_start', None))
        values = result.to_dict()
        values['processing_time_s'] = elapsed
        values['speed_source'] = self._rpm()[1] if config.rpm is not None else (
            values.get('speed_source', 'estimated from mesh'))
        values.update(self._integrate(window, epoch, config, values))
        raw = classify_window(values, kurtosis_warn=self._p('kurtosis_warn'),
                              integration_level=self._p('integration_level'))
        if self._closing.is_set():
            return
        with self._lock:
            level = self._hysteresis.update(raw)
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
            baseline = self._baselines.get(self._p('integration_baseline'))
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

    def _counters(self) -> dict[str, object]:
        c = self._window.counters
        return {'frames': c.frames, 'windows': c.windows, 'gaps': c.gaps,
                'missing_samples': c.missing_samples, 'duplicates': c.duplicates,
                'reordered': c.reordered, 'format_changes': c.format_changes,
                'window_restarts': c.restarts, 'bad_frames': self._bad_frames,
                **{f'bad_frames_{kind}': n for kind, n in sorted(self._bad_by_kind.items())},
                'failed_windows': self._failed_windows,
                'failed_integrations': self._failed_integrations,
                'skipped_windows': self._handoff.skipped}

    def _publish(self, level: Level, window_stamp_ns: int | None) -> None:
        status = DiagnosticStatus()
        status.level = _LEVEL_BYTES[level]
        status.name = self._status_name
        status.hardware_id = self._hardware_id
        status.message = self._last_message
        items = {**self._last_values, **self._counters()}
        if window_stamp_ns is not None:
            items['window_stamp_ns'] = window_stamp_ns
        status.values = [KeyValue(key=k, value=status_text(v)) for k, v in items.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self._diag_pub.publish(array)
        if level is Level.STALE:
            return
        for key, pub in self._value_pubs.items():
            if key in self._last_values:
                pub.publish(Float64(data=_as_float(self._last_values[key])))

    def _check_stale(self) -> None:
        if self._last_frame_time is None or self._hysteresis.level is Level.STALE:
            return
        if self._now_s() - self._last_frame_time > self._p('stale_timeout_s'):
            self._handoff.clear()
            with self._lock:
                self._hysteresis.mark_stale()
                self._last_message = (f'no frames for more than '
                                      f'{self._p("stale_timeout_s")} s')
                self._publish(Level.STALE, None)  # with the counters of the stream that ended
            self._window = self._make_window()
            self._epoch += 1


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
    return run_node('diag_node', DiagNode, args)
