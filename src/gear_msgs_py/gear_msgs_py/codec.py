"""Accelerometer frames and their mapping onto ``sensor_msgs/msg/LaserScan`` (no rclpy needed).

Why ``LaserScan``
-----------------
A frame is a block of equally spaced samples of one channel. Among the stamped types of
``common_interfaces``, ``LaserScan`` is the one whose *documented* semantics already are those
of a regularly sampled block:

=====================  =====================================================================
LaserScan field        meaning in a frame
=====================  =====================================================================
``header.stamp``       acquisition time of the **first** sample (LaserScan: "acquisition time
                       of the first ray in the scan")
``header.frame_id``    ``"<channel>[<unit>]"``, e.g. ``"a_py[m/s^2]"``: channel name and unit
``time_increment``     sample period 1/fs in s (LaserScan: "time between measurements")
``scan_time``          frame duration N/fs in s (LaserScan: "time between scans")
``range_min/max``      full-scale range of the sensor in m/s^2 (samples beyond it are invalid)
``ranges``             the N samples, float32, in m/s^2
``angle_*``            0 (unused); ``intensities``: empty
=====================  =====================================================================

``float32[]`` is a contiguous little-endian buffer in CDR, so encoding and decoding are memory
copies (no per-sample Python loop), and generic tools (Foxglove's Plot panel, PlotJuggler) plot
``ranges`` against its index. ``Float32MultiArray`` has no header; ``Image`` has no sample rate.

Dropped, duplicated and reordered frames are detected from the stamps alone, because every
publisher derives the stamp from the running sample index (:class:`FrameStamper`): frame k+1
must start exactly N_k/fs after frame k (:class:`ContinuityChecker`, tolerance half a sample).
"""

from __future__ import annotations

import array
import enum
import math
import re
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Final

import numpy as np

from gear_msgs_py.contract import DEFAULT_CHANNEL, UNIT
from gear_msgs_py.errors import FrameError, ParameterError
from gear_msgs_py.validation import real_signal

if TYPE_CHECKING:
    from sensor_msgs.msg import LaserScan

#: The ``kind`` of every :class:`FrameError` the codec raises (what a node counts by).
FRAME_ERROR_KINDS = ('not_a_frame', 'malformed', 'frame_id', 'unit', 'channel', 'sample_rate',
                     'scan_time', 'full_scale', 'stamp', 'shape', 'length', 'dtype',
                     'non_finite', 'over_range')

__all__ = [
    'FRAME_ERROR_KINDS',
    'Continuity',
    'ContinuityChecker',
    'Frame',
    'FrameStamper',
    'decode_frame',
    'encode_frame',
    'LaserScanFields',
    'check_full_scale',
    'format_frame_id',
    'laser_scan_fields',
    'parse_frame_id',
    'validate_samples',
]

#: Largest frame accepted, in samples (16 s at 65,536 Hz); larger frames starve DDS.
MAX_FRAME_SAMPLES: Final = 1 << 20
#: Lowest and highest sample rates accepted, in Hz.
FS_RANGE_HZ: Final = (1.0, 10.0e6)
_FRAME_ID = re.compile(r'^(?P<channel>[A-Za-z0-9_/.\-]+)\[(?P<unit>[^\[\]]+)\]$')
_FLOAT32_EPS: Final = 2.0**-23


@dataclass(frozen=True, eq=False)
class Frame:
    """A block of equally spaced samples of one accelerometer channel.

    Parameters
    ----------
    samples : numpy.ndarray
        1-D float32 samples in m/s^2.
    stamp_ns : int
        Acquisition time of the first sample, integer nanoseconds since the epoch of the
        publisher's clock (wall clock for live data, the bag's clock for replays).
    fs_hz : float
        Sample rate in Hz.
    channel : str
        Channel name, e.g. ``'a_py'`` (pinion acceleration along the line of action).
    unit : str
        Physical unit of the samples; the contract allows only ``'m/s^2'``.
    full_scale_ms2 : float
        Full-scale range of the sensor in m/s^2; ``inf`` when unknown.
    """

    samples: np.ndarray
    stamp_ns: int
    fs_hz: float
    channel: str = DEFAULT_CHANNEL
    unit: str = UNIT
    full_scale_ms2: float = math.inf

    def __post_init__(self) -> None:
        samples = validate_samples(self.samples, full_scale_ms2=self.full_scale_ms2)
        object.__setattr__(self, 'samples', samples)
        object.__setattr__(self, 'stamp_ns', _validate_stamp(self.stamp_ns))
        object.__setattr__(self, 'fs_hz', _validate_fs(self.fs_hz))
        _validate_channel(self.channel)
        if self.unit != UNIT:
            msg = f'unit={self.unit!r} is not allowed: frames carry SI acceleration {UNIT!r}'
            raise FrameError(msg, kind='unit')

    @property
    def n_samples(self) -> int:
        """Number of samples in the frame."""
        return int(self.samples.shape[0])

    @property
    def duration_ns(self) -> float:
        """Duration N/fs of the frame in nanoseconds (not rounded)."""
        return self.n_samples * 1e9 / self.fs_hz

    @property
    def end_stamp_ns(self) -> float:
        """Stamp at which the next contiguous frame starts, in nanoseconds (not rounded)."""
        return self.stamp_ns + self.duration_ns

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Frame):
            return NotImplemented
        return (
            self.stamp_ns == other.stamp_ns
            and self.fs_hz == other.fs_hz
            and self.channel == other.channel
            and self.unit == other.unit
            and self.full_scale_ms2 == other.full_scale_ms2
            and self.samples.tobytes() == other.samples.tobytes()
        )

    __hash__ = None  # type: ignore[assignment]


def validate_samples(samples: object, *, full_scale_ms2: float = math.inf) -> np.ndarray:
    """Return ``samples`` as a C-contiguous float32 array, or raise :class:`FrameError`.

    Parameters
    ----------
    samples : array_like
        1-D real samples in m/s^2, 1 to ``MAX_FRAME_SAMPLES`` long, all finite.
    full_scale_ms2 : float
        Samples with a magnitude above this value are rejected.
    """
    out = real_signal(samples, name='samples', max_length=MAX_FRAME_SAMPLES, dtype=np.float32,
                      error=FrameError)
    if not (isinstance(full_scale_ms2, float | int) and full_scale_ms2 > 0):
        msg = f'full_scale_ms2={full_scale_ms2!r} must be > 0 (inf when unknown)'
        raise FrameError(msg, kind='full_scale')
    check_full_scale(out, full_scale_ms2)
    return out


def check_full_scale(samples: np.ndarray, full_scale_ms2: float) -> None:
    """Raise :class:`FrameError` naming the first largest sample beyond +/-``full_scale_ms2``."""
    if math.isfinite(full_scale_ms2):
        peak = int(np.argmax(np.abs(samples)))
        if abs(float(samples[peak])) > full_scale_ms2:
            msg = (f'samples[{peak}] = {samples[peak]} m/s^2 exceeds the full-scale range '
                   f'+/-{full_scale_ms2} m/s^2')
            raise FrameError(msg, kind='over_range')


def _validate_stamp(stamp_ns: object) -> int:
    if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, int | np.integer):
        msg = f'stamp_ns={stamp_ns!r} must be an integer number of nanoseconds'
        raise FrameError(msg, kind='stamp')
    value = int(stamp_ns)
    if not 0 <= value < 2**63:
        msg = f'stamp_ns={value} must be in [0, 2**63)'
        raise FrameError(msg, kind='stamp')
    return value


def _validate_fs(fs_hz: object) -> float:
    try:
        value = float(fs_hz)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        msg = f'fs_hz={fs_hz!r} must be a number in Hz'
        raise FrameError(msg, kind='sample_rate') from None
    lo, hi = FS_RANGE_HZ
    if not (math.isfinite(value) and lo <= value <= hi):
        msg = f'fs_hz={value} must be in [{lo}, {hi}] Hz'
        raise FrameError(msg, kind='sample_rate')
    return value


def _validate_channel(channel: object) -> None:
    if not isinstance(channel, str) or not _FRAME_ID.match(f'{channel}[x]'):
        msg = (f'channel={channel!r} must be a non-empty name of letters, digits and '
               f"'_/.-'")
        raise FrameError(msg, kind='channel')


def format_frame_id(channel: str, unit: str = UNIT) -> str:
    """Return the ``header.frame_id`` of a frame: ``'<channel>[<unit>]'``."""
    return f'{channel}[{unit}]'


def parse_frame_id(frame_id: str) -> tuple[str, str]:
    """Split a ``header.frame_id`` into ``(channel, unit)``, or raise :class:`FrameError`."""
    match = _FRAME_ID.match(frame_id)
    if match is None:
        msg = (f"header.frame_id={frame_id!r} must be '<channel>[<unit>]', "
               f"e.g. 'a_py[{UNIT}]'")
        raise FrameError(msg, kind='frame_id')
    return match['channel'], match['unit']


@dataclass(frozen=True, eq=False)
class LaserScanFields:
    """The ``LaserScan`` field values of a frame: the one mapping, for rclpy and for CDR.

    Attributes
    ----------
    sec, nanosec : int
        ``header.stamp``: the acquisition time of the first sample.
    frame_id : str
        ``header.frame_id``: ``'<channel>[<unit>]'``.
    time_increment : float
        Sample period 1/fs, s.
    scan_time : float
        Frame duration N/fs, s.
    range_min, range_max : float
        -/+ the full-scale range, m/s^2 (+-inf when unknown).
    ranges : numpy.ndarray
        The samples, little-endian float32.

    The angles are 0: the frame is a time series, not a scan.
    """

    sec: int
    nanosec: int
    frame_id: str
    time_increment: float
    scan_time: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    angle_min: float = 0.0
    angle_max: float = 0.0
    angle_increment: float = 0.0


def laser_scan_fields(frame: Frame) -> LaserScanFields:
    """Field values of the ``LaserScan`` that carries ``frame`` (see the module docstring)."""
    sec, nanosec = divmod(frame.stamp_ns, 1_000_000_000)
    full_scale = frame.full_scale_ms2
    return LaserScanFields(
        sec=sec, nanosec=nanosec, frame_id=format_frame_id(frame.channel, frame.unit),
        time_increment=1.0 / frame.fs_hz, scan_time=frame.n_samples / frame.fs_hz,
        range_min=-full_scale, range_max=full_scale,
        ranges=frame.samples.astype('<f4', copy=False))


def encode_frame(frame: Frame) -> LaserScan:
    """Map a :class:`Frame` onto a ``sensor_msgs/msg/LaserScan`` (:func:`laser_scan_fields`).

    The samples are copied once into the message buffer; no per-sample Python code runs.
    """
    # The ROS message classes only here: a bag or a file needs none (about 15 ms to import).
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import LaserScan

    f = laser_scan_fields(frame)
    msg = LaserScan()
    msg.header.stamp = Time(sec=f.sec, nanosec=f.nanosec)
    msg.header.frame_id = f.frame_id
    msg.angle_min = f.angle_min
    msg.angle_max = f.angle_max
    msg.angle_increment = f.angle_increment
    msg.time_increment = f.time_increment
    msg.scan_time = f.scan_time
    msg.range_min = f.range_min
    msg.range_max = f.range_max
    buf = array.array('f')
    buf.frombytes(f.ranges.tobytes())
    msg.ranges = buf
    return msg


def _fs_from_period(time_increment: float) -> float:
    """Recover fs from the float32 sample period; integer rates come back exactly."""
    fs = 1.0 / float(time_increment)
    nearest = round(fs)
    if nearest >= 1 and abs(fs - nearest) <= 2.0 * _FLOAT32_EPS * fs:
        return float(nearest)
    return fs


def decode_frame(msg: object, *, expected_fs_hz: float | None = None,
                 expected_channel: str | None = None) -> Frame:
    """Turn a ``LaserScan`` (rclpy or rosbags flavour) back into a validated :class:`Frame`.

    Parameters
    ----------
    msg : sensor_msgs.msg.LaserScan
        The message; any object with the same attributes works (e.g. a rosbags message).
    expected_fs_hz : float, optional
        Reject frames whose sample rate differs from this one by more than float32 precision.
    expected_channel : str, optional
        Reject frames of another channel.

    Raises
    ------
    FrameError
        Naming the field and the expected value: malformed ``frame_id``, wrong unit, sample
        period not positive, ``scan_time`` inconsistent with the number of samples, NaN/inf
        samples, samples beyond the full-scale range, sample-rate or channel mismatch.
    """
    try:
        return _decode_frame(msg, expected_fs_hz, expected_channel)
    except FrameError:
        raise
    except AttributeError as exc:
        msg_ = f'not a LaserScan frame: missing field {exc.name!r}'
        raise FrameError(msg_, kind='not_a_frame') from exc
    except (TypeError, ValueError, OverflowError, UnicodeError, BufferError) as exc:
        # A field of the wrong type (a hostile or foreign publisher): still a FrameError.
        text = ' '.join(str(exc).split())
        msg_ = f'malformed LaserScan frame: {type(exc).__name__}: {text}'
        raise FrameError(msg_, kind='malformed') from exc


def _decode_frame(msg: object, expected_fs_hz: float | None,
                  expected_channel: str | None) -> Frame:
    try:
        header = msg.header  # type: ignore[attr-defined]
        stamp = header.stamp
        time_increment = float(msg.time_increment)  # type: ignore[attr-defined]
        scan_time = float(msg.scan_time)  # type: ignore[attr-defined]
        range_max = float(msg.range_max)  # type: ignore[attr-defined]
        range_min = float(msg.range_min)  # type: ignore[attr-defined]
        ranges = msg.ranges  # type: ignore[attr-defined]
    except AttributeError as exc:
        msg_ = f'not a LaserScan frame: missing field {exc.name!r}'
        raise FrameError(msg_, kind='not_a_frame') from exc
    channel, unit = parse_frame_id(header.frame_id)
    if unit != UNIT:
        msg_ = f'header.frame_id unit {unit!r} is not allowed, expected {UNIT!r}'
        raise FrameError(msg_, kind='unit')
    if not (math.isfinite(time_increment) and time_increment > 0.0):
        msg_ = f'time_increment={time_increment} must be the sample period 1/fs > 0 s'
        raise FrameError(msg_, kind='sample_rate')
    fs_hz = _fs_from_period(time_increment)
    samples = np.frombuffer(ranges, dtype=np.float32) if len(ranges) else np.empty(0, np.float32)
    n = samples.shape[0]
    if n and not math.isclose(scan_time, n / fs_hz, rel_tol=1e-5):
        msg_ = (f'scan_time={scan_time} s does not match {n} samples at {fs_hz} Hz '
                f'(expected {n / fs_hz} s)')
        raise FrameError(msg_, kind='scan_time')
    if not range_min <= 0.0 <= range_max or range_min != -range_max:
        msg_ = (f'range_min={range_min}, range_max={range_max}: expected a symmetric full-scale '
                f'range -F..+F in m/s^2 (inf when unknown)')
        raise FrameError(msg_, kind='full_scale')
    if expected_fs_hz is not None and not math.isclose(fs_hz, expected_fs_hz,
                                                       rel_tol=4 * _FLOAT32_EPS):
        msg_ = f'time_increment gives fs={fs_hz} Hz, expected {expected_fs_hz} Hz'
        raise FrameError(msg_, kind='sample_rate')
    if expected_channel is not None and channel != expected_channel:
        msg_ = f'header.frame_id channel {channel!r}, expected {expected_channel!r}'
        raise FrameError(msg_, kind='channel')
    stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    if not 0 <= int(stamp.nanosec) < 1_000_000_000:
        msg_ = f'header.stamp.nanosec={stamp.nanosec} must be in [0, 1e9)'
        raise FrameError(msg_, kind='stamp')
    try:
        return Frame(samples=samples.copy(), stamp_ns=stamp_ns, fs_hz=fs_hz, channel=channel,
                     unit=unit, full_scale_ms2=range_max if range_max > 0 else math.inf)
    except FrameError as exc:
        raise FrameError(f'ranges: {exc}', kind=exc.kind) from None


class FrameStamper:
    """Cut a continuous sample stream into frames whose stamps follow the sample index.

    ``stamp = start_ns + round(index * 1e9 / fs)``, computed exactly with rationals, so that
    stamps never drift from the samples, whatever the publishing timer does.

    Parameters
    ----------
    fs_hz : float
        Sample rate in Hz.
    start_ns : int
        Acquisition time of sample 0, in ns.
    channel : str
        Channel name written into every frame.
    full_scale_ms2 : float
        Full-scale range of the sensor in m/s^2 (``inf`` when unknown).
    """

    def __init__(self, fs_hz: float, start_ns: int, channel: str = DEFAULT_CHANNEL, *,
                 full_scale_ms2: float = math.inf) -> None:
        self.fs_hz = _validate_fs(fs_hz)
        self._fs = Fraction(self.fs_hz)
        self.start_ns = _validate_stamp(start_ns)
        _validate_channel(channel)
        self.channel = channel
        self.full_scale_ms2 = full_scale_ms2
        self.sample_index = 0

    def stamp_of(self, index: int) -> int:
        """Stamp in ns of the sample with the given running index."""
        return self.start_ns + round(Fraction(index * 1_000_000_000) / self._fs)

    def frame(self, samples: object) -> Frame:
        """Return the next frame holding ``samples`` and advance the sample index."""
        out = Frame(samples=samples, stamp_ns=self.stamp_of(self.sample_index),  # type: ignore[arg-type]
                    fs_hz=self.fs_hz, channel=self.channel, full_scale_ms2=self.full_scale_ms2)
        self.sample_index += out.n_samples
        return out

    def restart(self, start_ns: int) -> None:
        """Start a new run at ``start_ns``: sample index 0 again (e.g. after a bag loop)."""
        self.start_ns = _validate_stamp(start_ns)
        self.sample_index = 0


class Continuity(enum.Enum):
    """How a frame relates to the one received before it."""

    FIRST = 'first'
    """No frame before (or the checker was reset)."""
    CONTIGUOUS = 'contiguous'
    """Starts where the previous frame ended, within half a sample."""
    GAP = 'gap'
    """Starts later: frames (or samples) were dropped."""
    DUPLICATE = 'duplicate'
    """Same stamp as the previous frame."""
    REORDERED = 'reordered'
    """Starts before the previous frame ended: out of order or overlapping."""
    FORMAT_CHANGE = 'format_change'
    """Sample rate or channel differs from the previous frame."""


class ContinuityChecker:
    """Classify each incoming frame against the previous one (see :class:`Continuity`).

    Parameters
    ----------
    tolerance_samples : float
        Allowed stamp error in samples; 0.5 accepts the rounding of integer-ns stamps.
    """

    def __init__(self, tolerance_samples: float = 0.5) -> None:
        if not 0.0 < tolerance_samples < 1.0:
            msg = f'tolerance_samples={tolerance_samples} must be in (0, 1)'
            raise ParameterError(msg)
        self.tolerance_samples = tolerance_samples
        self._last: Frame | None = None
        #: Samples missing before the last frame classified as GAP (0 otherwise).
        self.missing_samples = 0

    def reset(self) -> None:
        """Forget the previous frame: the next one is FIRST."""
        self._last = None
        self.missing_samples = 0

    def check(self, frame: Frame) -> Continuity:
        """Classify ``frame`` and remember it as the previous frame."""
        last, self._last = self._last, frame
        self.missing_samples = 0
        if last is None:
            return Continuity.FIRST
        if frame.fs_hz != last.fs_hz or frame.channel != last.channel:
            return Continuity.FORMAT_CHANGE
        tol_ns = self.tolerance_samples * 1e9 / frame.fs_hz
        if abs(frame.stamp_ns - last.stamp_ns) <= tol_ns:
            return Continuity.DUPLICATE
        delta_ns = frame.stamp_ns - last.end_stamp_ns
        if abs(delta_ns) <= tol_ns:
            return Continuity.CONTIGUOUS
        if delta_ns > 0:
            self.missing_samples = round(delta_ns * frame.fs_hz / 1e9)
            return Continuity.GAP
        return Continuity.REORDERED
