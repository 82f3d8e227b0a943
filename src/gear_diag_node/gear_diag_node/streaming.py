"""Sliding analysis windows over a frame stream, and alarm hysteresis (no rclpy needed).

The diagnosis node is a thin shell around these two pieces:

* :class:`SlidingWindow` collects contiguous frames in a ring buffer and hands out a window
  of ``window_s`` every ``hop_s``. A dropped, duplicated, reordered or reformatted frame
  (see :class:`gear_msgs_py.codec.ContinuityChecker`) empties the buffer: a window never
  splices samples across a gap, because the splice is a step that looks like an impulse.
* :class:`WindowHandoff` passes windows from the thread that receives frames to the thread
  that diagnoses them without ever blocking reception: it holds the latest due window, and
  a window that was not taken before a newer one arrived is dropped and counted (the
  diagnosis falls behind by skipping windows, never by losing frames).
* :class:`LevelHysteresis` turns the per-window verdicts into the published level, so that
  one noisy window does not flip the state.
"""

from __future__ import annotations

import collections
import enum
import math
import operator
import os
import threading
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from gear_diag_node.dsp.errors import DiagnosisError, StreamError
from gear_diag_node.dsp.result import TOOTH_FAULT_KINDS
from gear_diag_node.dsp.tsa import IntegratedResult, IntegrationConfig, SynchronousIntegrator
from gear_diag_node.dsp.tsa_baseline import SynchronousBaseline
from gear_diag_node.dsp.tsa_baseline import load as load_baseline
from gear_msgs_py.codec import Continuity, ContinuityChecker, Frame

__all__ = ['BaselineFiles', 'Level', 'LevelHysteresis', 'SlidingWindow', 'StreamCounters',
           'Window', 'WindowHandoff', 'WindowIntegration', 'classify_window', 'integrated_values']



@dataclass(frozen=True, eq=False)
class Window:
    """One analysis window.

    Attributes
    ----------
    samples : numpy.ndarray
        ``window_samples`` contiguous float64 samples in m/s^2 (a copy).
    stamp_ns : int
        Acquisition time of the first sample in ns.
    fs_hz : float
        Sample rate in Hz.
    index : int
        Count of windows handed out since the last restart (0 for the first).
    start_sample : int
        Index of the first sample from the start of the contiguous run.
    run : int
        Restarts of the stream before this window (windows of one run share it).
    """

    samples: np.ndarray
    stamp_ns: int
    fs_hz: float
    index: int
    start_sample: int = 0
    run: int = 0


@dataclass
class StreamCounters:
    """What happened to the stream so far (published as diagnostic key/values)."""

    frames: int = 0
    samples: int = 0
    gaps: int = 0
    missing_samples: int = 0
    duplicates: int = 0
    reordered: int = 0
    format_changes: int = 0
    restarts: int = 0
    windows: int = 0


class SlidingWindow:
    """Ring buffer of contiguous samples handing out overlapping windows.

    Parameters
    ----------
    window_s : float
        Window length in s (the paper analyses 1 s at 65,536 Hz).
    hop_s : float
        Time between the starts of successive windows in s, 0 < hop_s <= window_s.
    """

    def __init__(self, window_s: float, hop_s: float) -> None:
        if not (math.isfinite(window_s) and window_s > 0):
            msg = f'window_s={window_s} must be > 0 s'
            raise StreamError(msg)
        if not (math.isfinite(hop_s) and 0 < hop_s <= window_s):
            msg = f'hop_s={hop_s} must be in (0, window_s={window_s}] s'
            raise StreamError(msg)
        self.window_s = window_s
        self.hop_s = hop_s
        self.counters = StreamCounters()
        self._checker = ContinuityChecker()
        self._fs_hz: float | None = None
        self._buf = np.empty(0)
        self._filled = 0  # samples held in _buf[:_filled]
        self._first_stamp_ns = 0  # stamp of _buf[0]
        self._run_start_ns = 0  # stamp of the first sample of the current contiguous run
        self._consumed = 0  # samples dropped from the front of the run so far
        self._next_start = 0  # run-relative index at which the next window starts
        self._windows_in_run = 0

    @property
    def fs_hz(self) -> float | None:
        """Sample rate of the current run (None before the first frame)."""
        return self._fs_hz

    def window_samples(self, fs_hz: float) -> int:
        """Window length in samples at ``fs_hz``."""
        return max(1, round(self.window_s * fs_hz))

    def hop_samples(self, fs_hz: float) -> int:
        """Hop in samples at ``fs_hz``."""
        return max(1, round(self.hop_s * fs_hz))

    def _restart(self, frame: Frame) -> None:
        self.counters.restarts += 1
        self._start_run(frame)

    def _start_run(self, frame: Frame) -> None:
        self._fs_hz = frame.fs_hz
        n_win = self.window_samples(frame.fs_hz)
        self._buf = np.empty(n_win + self.hop_samples(frame.fs_hz) + frame.n_samples)
        self._filled = 0
        self._run_start_ns = frame.stamp_ns
        self._first_stamp_ns = frame.stamp_ns
        self._consumed = 0
        self._next_start = 0
        self._windows_in_run = 0

    def push(self, frame: Frame) -> tuple[Continuity, list[Window]]:
        """Add a frame; return how it relates to the previous one and the windows now due.

        A non-contiguous frame restarts the run with this frame as its first samples, so the
        next window is due one full ``window_s`` later.
        """
        kind = self._checker.check(frame)
        c = self.counters
        c.frames += 1
        c.samples += frame.n_samples
        if kind is Continuity.FIRST:
            self._start_run(frame)
        elif kind is not Continuity.CONTIGUOUS:
            if kind is Continuity.GAP:
                c.gaps += 1
                c.missing_samples += self._checker.missing_samples
            elif kind is Continuity.DUPLICATE:
                c.duplicates += 1
            elif kind is Continuity.REORDERED:
                c.reordered += 1
            else:
                c.format_changes += 1
            self._restart(frame)
        return kind, self._append(frame)

    def _append(self, frame: Frame) -> list[Window]:
        assert self._fs_hz is not None
        n_win = self.window_samples(self._fs_hz)
        hop = self.hop_samples(self._fs_hz)
        data = frame.samples
        if self._filled + data.shape[0] > self._buf.shape[0]:
            grown = np.empty(self._filled + data.shape[0] + n_win)
            grown[:self._filled] = self._buf[:self._filled]
            self._buf = grown
        self._buf[self._filled:self._filled + data.shape[0]] = data
        self._filled += data.shape[0]
        windows = []
        # run-relative index of _buf[0] is self._consumed
        while self._consumed + self._filled >= self._next_start + n_win:
            lo = self._next_start - self._consumed
            samples = self._buf[lo:lo + n_win].copy()
            stamp = self._run_start_ns + round(self._next_start * 1e9 / self._fs_hz)
            windows.append(Window(samples=samples, stamp_ns=stamp, fs_hz=self._fs_hz,
                                  index=self._windows_in_run, start_sample=self._next_start,
                                  run=self.counters.restarts))
            self._windows_in_run += 1
            self.counters.windows += 1
            self._next_start += hop
        # keep only what later windows need
        drop = self._next_start - self._consumed
        if drop > 0:
            keep = self._filled - drop
            if keep > 0:
                self._buf[:keep] = self._buf[drop:self._filled]
            self._filled = max(keep, 0)
            self._consumed += drop
        return windows


class WindowHandoff:
    """Bounded queue of windows between the receiving thread and the diagnosing thread.

    :meth:`put` never blocks (it only takes a lock for a few instructions): the receiving
    thread keeps draining the frame queue whatever the diagnosis is doing. Up to ``backlog``
    windows wait, oldest first: a window that takes longer than the hop (the machine busy
    for a moment) delays the next ones instead of dropping them, and the diagnosis catches
    up as long as its mean time per window stays below the hop. When the diagnosis is slower
    for longer, the oldest waiting window is dropped for the newest and counted in
    :attr:`skipped`: results get sparser (and at most ``backlog`` windows late), the stream
    stays contiguous. ``backlog=1`` keeps only the latest window.

    Parameters
    ----------
    backlog : int
        Windows that may wait, >= 1.
    """

    def __init__(self, backlog: int = 1) -> None:
        backlog = operator.index(backlog)
        if backlog < 1:
            msg = f'backlog={backlog!r} must be >= 1 window'
            raise StreamError(msg)
        self.backlog = backlog
        self._cond = threading.Condition()
        self._pending: collections.deque[object] = collections.deque()
        self._closed = False
        self.skipped = 0
        self.taken = 0

    def put(self, item: object) -> None:
        """Offer the newest window (dropping, and counting, the oldest one beyond the backlog)."""
        with self._cond:
            if len(self._pending) >= self.backlog:
                self._pending.popleft()
                self.skipped += 1
            self._pending.append(item)
            self._cond.notify()

    def clear(self) -> None:
        """Drop the waiting windows (e.g. the stream restarted); not counted as skipped."""
        with self._cond:
            self._pending.clear()

    def get(self, timeout_s: float | None = None) -> object | None:
        """Take the oldest waiting window; wait up to ``timeout_s`` (None: until one or close)."""
        with self._cond:
            if not self._pending and not self._closed:
                self._cond.wait(timeout_s)
            if not self._pending:
                return None
            self.taken += 1
            return self._pending.popleft()

    def close(self) -> None:
        """Wake the consumer for good: :meth:`get` returns None from now on once empty."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._closed


class Level(enum.IntEnum):
    """Alarm levels, numerically equal to ``diagnostic_msgs/DiagnosticStatus`` levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


class LevelHysteresis:
    """Debounce per-window levels into the published level.

    The published level rises to a higher level only after ``raise_after`` consecutive
    windows at or above it, and falls only after ``clear_after`` consecutive windows below
    it, so one noisy window neither raises nor clears an alarm.

    Parameters
    ----------
    raise_after : int
        Consecutive windows needed to raise the level (>= 1).
    clear_after : int
        Consecutive windows needed to lower the level (>= 1).
    """

    def __init__(self, raise_after: int = 2, clear_after: int = 3) -> None:
        for name, value in (('raise_after', raise_after), ('clear_after', clear_after)):
            if not (isinstance(value, int) and value >= 1):
                msg = f'{name}={value!r} must be an integer >= 1'
                raise StreamError(msg)
        self.raise_after = raise_after
        self.clear_after = clear_after
        self.level = Level.OK
        self._history: list[Level] = []

    def reset(self) -> None:
        """Back to OK with no history (e.g. after the stream restarted)."""
        self.level = Level.OK
        self._history.clear()

    def update(self, raw: Level) -> Level:
        """Feed the level of one window; return the published level."""
        if raw is Level.STALE:
            msg = 'STALE is set by the node when frames stop, not per window'
            raise StreamError(msg)
        self._history.append(raw)
        del self._history[:-max(self.raise_after, self.clear_after)]
        if self.level is Level.STALE:
            # The stream came back: no all-clear (nor alarm) on one window's evidence; leave
            # STALE once raise_after windows are in, at the lowest level they agree on.
            recent = self._history[-self.raise_after:]
            if len(recent) == self.raise_after:
                self.level = min(recent)
            return self.level
        recent_up = self._history[-self.raise_after:]
        if len(recent_up) == self.raise_after:
            floor = min(recent_up)
            if floor > self.level:
                self.level = floor
                return self.level
        recent_down = self._history[-self.clear_after:]
        if len(recent_down) == self.clear_after:
            ceiling = max(recent_down)
            if ceiling < self.level:
                self.level = ceiling
        return self.level

    def mark_stale(self) -> Level:
        """Frames stopped: publish STALE until ``raise_after`` windows arrived again."""
        self.level = Level.STALE
        self._history.clear()
        return self.level


#: What an integrated detection (``integrated_fault_detected``) does to the level.
INTEGRATION_LEVELS = ('off', 'warn', 'error')


def classify_window(values: Mapping[str, object], *, kurtosis_warn: float = 0.0,
                    integration_level: str = 'error') -> Level:
    """Level of one window's diagnosis, before hysteresis.

    * ERROR: spalled teeth, ``fault_kind`` ``'single_tooth'`` or ``'double_tooth'`` (a tooth
      family, order 1 of the pinion or gear rate, matched and the impulses stand out of the
      synchronous average), or the synchronous averages over many windows show a spall
      impulse (``integrated_fault_detected``, see :class:`WindowIntegration`) and
      ``integration_level`` is ``'error'`` (``'warn'``: WARN; ``'off'``: published only).
    * WARN: another configured family matched (``fault_kind == 'non_tooth'``, e.g. a bearing
      order such as ``BPFO=3.57@pinion``), or nothing matched but the window is impulsive
      (kurtosis above ``kurtosis_warn``, when that is > 0; Gaussian noise is 3).
    * OK: otherwise.

    Parameters
    ----------
    values : mapping
        :meth:`~gear_diag_node.dsp.result.Diagnosis.to_dict` of the window: ``fault_detected``,
        ``fault_kind``, ``kurtosis``.
    kurtosis_warn : float
        Kurtosis threshold of the WARN level; 0 (the default) switches it off: the raw
        kurtosis of a gearbox signal is set by its mesh (4-7 on the healthy SpectraQuest
        records, 9.9 for the healthy model at 1500 rpm), so no fixed value separates faults.
    integration_level : {'error', 'warn', 'off'}
        Level an integrated detection raises.

    Raises
    ------
    StreamError
        If ``integration_level`` is not one of :data:`INTEGRATION_LEVELS`.
    """
    if integration_level not in INTEGRATION_LEVELS:
        msg = (f'integration_level={integration_level!r} must be one of '
               f'{INTEGRATION_LEVELS}')
        raise StreamError(msg)
    integrated = {'error': Level.ERROR, 'warn': Level.WARN}.get(integration_level)
    if integrated is Level.ERROR and values.get('integrated_fault_detected') is True:
        return Level.ERROR
    if values.get('fault_detected'):
        if values.get('fault_kind') in TOOTH_FAULT_KINDS:
            return Level.ERROR
        return Level.WARN
    kurt = values.get('kurtosis')
    if isinstance(kurt, int | float) and math.isfinite(kurt) and 0 < kurtosis_warn < kurt:
        return Level.WARN
    if integrated is Level.WARN and values.get('integrated_fault_detected') is True:
        return Level.WARN
    return Level.OK


def integrated_values(result: IntegratedResult | None) -> dict[str, object]:
    """The ``integrated_*`` key/values of a synchronous-averaging result (NaN when None).

    Keys: ``integrated_fault_detected``, ``_kind``, ``_faulty_shaft``, ``_h_estimate``,
    ``_tooth_positions``, ``_revolutions``, ``_integration_s``, ``_score``, ``_method``,
    ``_band_hz``, ``_fm0``, ``_fm4``, ``_na4``, ``_m6a``, ``_m8a``, ``_energy_ratio``,
    ``_baseline_shift_rev`` (the rotation that aligned ``integration_baseline``, rev; NaN
    without one) (see
    :meth:`~gear_diag_node.dsp.tsa.IntegratedResult.to_dict`).
    """
    if result is None:
        nan = math.nan
        return {'integrated_fault_detected': False, 'integrated_h_estimate': nan,
                'integrated_revolutions': 0, 'integrated_fm4': nan, 'integrated_na4': nan}
    d = result.to_dict()
    if d['h_estimate'] is None:
        d['h_estimate'] = math.nan
    return {f'integrated_{k}': v for k, v in d.items()}


class BaselineFiles:
    """The healthy references named by a parameter, each read once (again when it changes).

    :meth:`get` returns None for ``''`` and raises :class:`DiagnosisError` naming the file
    and the problem when it cannot be used, every time it is asked (a monitoring node logs it
    and publishes no integrated result rather than one without the reference it was told to
    use).
    """

    def __init__(self) -> None:
        self._cache: dict[str, tuple[float, SynchronousBaseline]] = {}

    def get(self, path: str) -> SynchronousBaseline | None:
        """The baseline at ``path`` (None for an empty path)."""
        if not path:
            return None
        try:
            mtime = os.stat(path).st_mtime
        except OSError as exc:
            msg = f'integration_baseline {path!r}: {exc.strerror or exc}'
            raise DiagnosisError(msg) from None
        cached = self._cache.get(path)
        if cached is None or cached[0] != mtime:
            cached = (mtime, load_baseline(path))
            self._cache[path] = cached
        return cached[1]


class WindowIntegration:
    """Running synchronous averages over the windows of a stream (diag_node's integration).

    The windows overlap; each sample is averaged once. The averages restart with a new
    stream run or window ring (``epoch``), a new sample rate, other tooth counts or settings,
    a missing speed, and (inside :class:`~gear_diag_node.dsp.tsa.SynchronousIntegrator`) a
    jump in the sample index or a speed change beyond ``config.speed_tolerance``.
    """

    def __init__(self) -> None:
        self._integrator: SynchronousIntegrator | None = None
        self._key: tuple[object, ...] | None = None

    @property
    def restarts(self) -> int:
        """Restarts of the current integrator (speed changes, gaps)."""
        return self._integrator.restarts if self._integrator is not None else 0

    def reset(self) -> None:
        """Drop the averages."""
        self._integrator = None
        self._key = None

    def update(self, window: Window, shaft_hz: float | None, config: IntegrationConfig, *,
               epoch: int = 0, baseline: SynchronousBaseline | None = None
               ) -> IntegratedResult | None:
        """Average the window's new samples; None when no speed is known (averages dropped).

        Parameters
        ----------
        window : Window
            The window just diagnosed.
        shaft_hz : float or None
            Pinion rotation frequency, Hz (given, tachometer, metadata or estimated).
        config : IntegrationConfig
            Settings (tooth counts included).
        epoch : int
            Changes when the caller replaces its window ring (a restart).
        baseline : SynchronousBaseline, optional
            Healthy reference (a different one restarts the averages).
        """
        if shaft_hz is None or not (math.isfinite(shaft_hz) and shaft_hz > 0):
            self.reset()
            return None
        key = (window.fs_hz, config, baseline)  # a baseline hashes by identity
        if key != self._key or self._integrator is None:
            self._integrator = SynchronousIntegrator(window.fs_hz, config, baseline=baseline)
            self._key = key
        return self._integrator.update(window.samples, float(shaft_hz),
                                       start_sample=window.start_sample,
                                       run=(epoch, window.run), evaluate=None)
