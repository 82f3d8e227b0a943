"""Sliding analysis windows over a frame stream, and alarm hysteresis (no rclpy needed).

The diagnosis node is a thin shell around these pieces:

* :class:`SlidingWindow` collects contiguous frames in a ring buffer and hands out a window
  of ``window_s`` every ``hop_s``. A dropped, duplicated, reordered or reformatted frame
  (see :class:`gear_msgs_py.codec.ContinuityChecker`) empties the buffer: a window never
  splices samples across a gap, because the splice is a step that looks like an impulse.
* :class:`FairWindowQueue` passes windows from the thread that receives frames to the
  threads that diagnose them without ever blocking reception: a bounded queue shared by
  every stream of the node, oldest window first across streams, one window of a stream at a
  time; beyond its bound a window is dropped and counted (the diagnosis falls behind by
  skipping windows, never by losing frames), from the stream with the most waiting.
  :func:`stream_namespaces` checks the list of streams a node is given.
* :class:`LevelHysteresis` turns the per-window verdicts into the published level, so that
  one noisy window does not flip the state.
* :class:`WindowIntegration` keeps a stream's synchronous averages across windows;
  :class:`BaselineFiles` reads the healthy references they are tested against, and
  :func:`baseline_path` names one per stream (a ``{stream}`` in the path:
  :func:`stream_label`).
"""

from __future__ import annotations

import collections
import enum
import itertools
import math
import operator
import os
import threading
import time
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from gear_diag_node.dsp.errors import DiagnosisError, StreamError
from gear_diag_node.dsp.result import TOOTH_FAULT_KINDS
from gear_diag_node.dsp.tsa import IntegratedResult, IntegrationConfig, SynchronousIntegrator
from gear_diag_node.dsp.tsa_baseline import SynchronousBaseline
from gear_diag_node.dsp.tsa_baseline import load as load_baseline
from gear_msgs_py.codec import Continuity, ContinuityChecker, Frame
from gear_msgs_py.contract import NAMESPACE_FORM, is_namespace

__all__ = ['STREAM_PLACEHOLDER', 'BaselineFiles', 'FairWindowQueue', 'Level', 'LevelHysteresis',
           'SlidingWindow', 'StreamCounters', 'Window', 'WindowIntegration', 'baseline_path',
           'check_baseline_template', 'classify_window', 'integrated_values', 'stream_label',
           'stream_namespaces']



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


def stream_namespaces(entries: Sequence[str] | None, parameter: str = 'streams'
                      ) -> tuple[str, ...]:
    """The namespaces of a list parameter such as diag_node's ``streams``, checked.

    Blank entries are skipped: ROS cannot declare an empty string array, so the shipped
    default is ``['']`` (no entry: the node diagnoses the one stream of its own namespace).

    Parameters
    ----------
    entries : sequence of str or None
        The parameter's value (None: not set).
    parameter : str
        Its name, for the error message.

    Returns
    -------
    tuple of str
        The namespaces in the given order (empty: none given).

    Raises
    ------
    StreamError
        If an entry is not an absolute namespace (:data:`gear_msgs_py.contract.
        NAMESPACE_FORM`) or is listed twice; the message names the parameter, the entry
        and the expected form.
    """
    out: list[str] = []
    for i, entry in enumerate(entries or ()):
        if isinstance(entry, str) and not entry.strip():
            continue
        if not is_namespace(entry):
            msg = f'{parameter}[{i}]={entry!r} is not a namespace: expected {NAMESPACE_FORM}'
            raise StreamError(msg)
        if entry in out:
            msg = (f'{parameter}[{i}]={entry!r} is listed twice: each stream is diagnosed '
                   f'once, list every namespace one time')
            raise StreamError(msg)
        out.append(entry)
    return tuple(out)


class FairWindowQueue:
    """Bounded queue of the due windows of several streams, shared by the diagnosis workers.

    * :meth:`put` never blocks (it only takes a lock for a few instructions): the receiving
      thread keeps draining the frame queues whatever the diagnosis is doing.
    * :meth:`get` hands out the oldest window of the stream that has waited longest for a
      worker, of the streams that no other worker holds, and the stream stays held until
      :meth:`done`: a stream's windows are diagnosed one at a time and in order (each
      warm-starts from the previous one), while windows of other streams go to the other
      workers. A stream waits from the arrival of a window into its empty queue, or from its
      last hand-out when windows are left (a dropped window does not reset the wait). While
      the diagnosis keeps up that is oldest window first across the streams; when it does
      not, it is round robin over them. (Oldest window first alone, with the drops below,
      locks onto the phases of periodic streams: streams whose windows arrive just after
      others' lost nearly all of them while those lost none, ``tests/gear_diag_node/
      test_streaming.py``.)
    * Up to ``backlog`` windows per stream wait, ``backlog * len(streams)`` in all, shared: a
      window that takes longer than the hop (the machine busy for a moment) delays the next
      ones instead of dropping them. Beyond the total, the oldest window of the stream with
      the most waiting (of those, the one whose oldest window is oldest) is dropped and
      counted in that stream's :attr:`skipped`: a stream that falls behind loses its own
      windows first, not the others'. Results get sparser (and at most about ``backlog``
      hops late per stream), every stream stays contiguous.

    With one stream this is a first-in first-out queue of ``backlog`` windows that drops its
    oldest (``backlog=1``: only the latest window).

    Parameters
    ----------
    streams : sequence of hashable
        The streams (keys of :meth:`put`), at least one, distinct.
    backlog : int
        Windows that may wait per stream, >= 1.
    """

    def __init__(self, streams: Sequence[Hashable], backlog: int = 1) -> None:
        backlog = operator.index(backlog)
        if backlog < 1:
            msg = f'backlog={backlog!r} must be >= 1 window'
            raise StreamError(msg)
        streams = list(streams)
        if not streams or len(set(streams)) != len(streams):
            msg = f'streams={streams!r}: expected at least one stream, each once'
            raise StreamError(msg)
        self.backlog = backlog
        self.capacity = backlog * len(streams)
        self._cond = threading.Condition()
        self._pending: dict[Hashable, collections.deque[tuple[int, object]]] = {
            s: collections.deque() for s in streams}
        self._held: set[Hashable] = set()
        self._clock = itertools.count()  # ticks at every arrival and every hand-out
        # Per stream: the tick since which it has been waiting for a worker (None: no window).
        self._waiting_since: dict[Hashable, int | None] = dict.fromkeys(streams)
        self._closed = False
        #: Windows dropped per stream because the total backlog was exceeded.
        self.skipped: dict[Hashable, int] = dict.fromkeys(streams, 0)
        #: Windows handed out by :meth:`get`, all streams.
        self.taken = 0

    def put(self, stream: Hashable, item: object) -> None:
        """Queue the newest window of ``stream`` (dropping one beyond the total backlog)."""
        with self._cond:
            tick = next(self._clock)
            if not self._pending[stream]:
                self._waiting_since[stream] = tick
            self._pending[stream].append((tick, item))
            if self._count() > self.capacity:
                # The stream with the most waiting; of those, the one whose oldest is oldest.
                def most_waiting(s: Hashable) -> tuple[int, int]:
                    queue = self._pending[s]
                    return len(queue), -queue[0][0] if queue else 0

                victim = max(self._pending, key=most_waiting)
                self._pending[victim].popleft()
                self.skipped[victim] += 1
            self._cond.notify_all()

    def _longest_waiting_free(self) -> Hashable | None:
        """The stream not held that has waited longest for a worker (None: no window).

        A stream waits from the arrival of a window into its empty queue, or from its last
        hand-out when windows are left; a dropped window does not reset the wait. Ties
        (never two events on one tick) go to the older head window.
        """
        best, best_key = None, None
        for stream, queue in self._pending.items():
            if not queue or stream in self._held:
                continue
            key = (self._waiting_since[stream], queue[0][0])
            if best_key is None or key < best_key:
                best, best_key = stream, key
        return best

    def get(self, timeout_s: float | None = None) -> tuple[Hashable, object] | None:
        """Take the longest-waiting window of a stream not held; wait up to ``timeout_s``.

        Returns ``(stream, item)``, the stream now held by the caller until it calls
        :meth:`done` (also when the window fails), or None on time-out or once closed and
        nothing can be handed out.
        """
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        with self._cond:
            while True:
                stream = self._longest_waiting_free()
                if stream is not None:
                    _, item = self._pending[stream].popleft()
                    self._held.add(stream)
                    tick = next(self._clock)
                    self._waiting_since[stream] = tick if self._pending[stream] else None
                    self.taken += 1
                    return stream, item
                if self._closed:
                    return None
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return None
                self._cond.wait(remaining)

    def done(self, stream: Hashable) -> None:
        """The window of ``stream`` taken by :meth:`get` is finished: the stream is free."""
        with self._cond:
            self._held.discard(stream)
            self._cond.notify_all()

    def clear(self, stream: Hashable) -> None:
        """Drop the waiting windows of ``stream`` (e.g. it went stale); not counted as skipped."""
        with self._cond:
            self._pending[stream].clear()
            self._waiting_since[stream] = None

    def waiting(self, stream: Hashable | None = None) -> int:
        """Windows waiting, of ``stream`` or of all streams (None)."""
        with self._cond:
            return self._count() if stream is None else len(self._pending[stream])

    def _count(self) -> int:
        """Windows waiting in all streams (the caller holds the lock)."""
        return sum(map(len, self._pending.values()))

    def close(self) -> None:
        """Wake every worker for good: :meth:`get` returns None from now on once empty."""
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
INTEGRATION_LEVELS = ('off', 'warn', 'error', 'baseline')


def classify_window(values: Mapping[str, object], *, kurtosis_warn: float = 0.0,
                    integration_level: str = 'error') -> Level:
    """Level of one window's diagnosis, before hysteresis.

    * ERROR: spalled teeth, ``fault_kind`` ``'single_tooth'`` or ``'double_tooth'`` (a tooth
      family, order 1 of the pinion or gear rate, matched and the impulses stand out of the
      synchronous average), or the synchronous averages over many windows show a spall
      impulse (``integrated_fault_detected``, see :class:`WindowIntegration`) and
      ``integration_level`` is ``'error'`` (``'warn'``: WARN; ``'off'``: published only;
      ``'baseline'``: ERROR when that result was tested against a healthy baseline,
      i.e. ``integrated_baseline_shift_rev`` is a number, published only without one).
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
    integration_level : {'error', 'warn', 'off', 'baseline'}
        Level an integrated detection raises. ``'baseline'`` is the shipped setting: on the
        measured SpectraQuest records a healthy gearbox's own pattern is flagged without a
        reference (16 of 16 records), and against the first half of the same record it is
        not (0 of 16, docs/accuracy.md "Measured records").

    Raises
    ------
    StreamError
        If ``integration_level`` is not one of :data:`INTEGRATION_LEVELS`.
    """
    if integration_level not in INTEGRATION_LEVELS:
        msg = (f'integration_level={integration_level!r} must be one of '
               f'{INTEGRATION_LEVELS}')
        raise StreamError(msg)
    if integration_level == 'baseline':
        shift = values.get('integrated_baseline_shift_rev')
        against = isinstance(shift, int | float) and math.isfinite(shift)
        integration_level = 'error' if against else 'off'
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


#: Stands for the stream in a baseline path (``/var/lib/gear/{stream}.npz``): one file per
#: gearbox of a node that diagnoses several (:func:`stream_label`).
STREAM_PLACEHOLDER = '{stream}'


def stream_label(namespace: str) -> str:
    """A stream's namespace as one file-name component: ``/plant/box_3`` -> ``plant-box_3``.

    ROS names hold letters, digits, ``_`` and ``/``, so ``-`` for ``/`` cannot make two
    namespaces one name; the root namespace is ``root``.
    """
    label = namespace.strip('/')
    return label.replace('/', '-') if label else 'root'


def baseline_path(template: str, namespace: str) -> str:
    """The baseline file of the stream in ``namespace``: ``{stream}`` replaced ('' stays '')."""
    return template.replace(STREAM_PLACEHOLDER, stream_label(namespace))


def check_baseline_template(name: str, template: str, *, streams: int) -> None:
    """Refuse a baseline path parameter that cannot name the file of every stream.

    Parameters
    ----------
    name : str
        The parameter (named in the error).
    template : str
        Its value: '' (none), or a path ending in ``.npz`` that holds :data:`STREAM_PLACEHOLDER`
        when ``streams`` > 1 and the files are to be written.
    streams : int
        Streams of the node; 0 when the path is only read (several streams may then share
        one reference, as identical gearboxes can).

    Raises
    ------
    DiagnosisError
        Naming the parameter, the value and what is expected.
    """
    if not template:
        return
    if not template.endswith('.npz'):
        msg = f'{name}={template!r} must be a path ending in .npz (or empty)'
        raise DiagnosisError(msg)
    if streams > 1 and STREAM_PLACEHOLDER not in template:
        msg = (f'{name}={template!r} must hold {STREAM_PLACEHOLDER} when the node diagnoses '
               f'{streams} streams (one file per gearbox, e.g. /var/lib/gear/'
               f'{STREAM_PLACEHOLDER}.npz)')
        raise DiagnosisError(msg)


class BaselineFiles:
    """The healthy references named by a parameter, each read once (again when it changes).

    :meth:`get` returns None for ``''`` and raises :class:`DiagnosisError` naming the file
    and the problem when it cannot be used, every time it is asked (a monitoring node logs it
    and publishes no integrated result rather than one without the reference it was told to
    use). Safe to share between threads (diag_node's workers): a file is read by one of them.
    """

    def __init__(self) -> None:
        self._cache: dict[str, tuple[float, SynchronousBaseline]] = {}
        self._lock = threading.Lock()

    def get(self, path: str) -> SynchronousBaseline | None:
        """The baseline at ``path`` (None for an empty path)."""
        if not path:
            return None
        try:
            mtime = os.stat(path).st_mtime
        except OSError as exc:
            msg = f'integration_baseline {path!r}: {exc.strerror or exc}'
            raise DiagnosisError(msg) from None
        with self._lock:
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

    def baseline(self) -> SynchronousBaseline:
        """The averages so far as a healthy reference (commissioning a machine known healthy).

        Raises
        ------
        DiagnosisError
            No averages yet (no speed, or restarted), or fewer than two revolutions of a shaft.
        """
        if self._integrator is None:
            msg = 'no synchronous averages yet (no window with a known speed since the start)'
            raise DiagnosisError(msg)
        return self._integrator.baseline()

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
