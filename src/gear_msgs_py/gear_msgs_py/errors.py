"""Exceptions of the gear-monitoring suite.

Every exception subclasses :class:`GearError` and the builtin that fits, so callers that
catch ``ValueError`` or ``OSError`` keep working. Each package keeps its own in an
``errors`` module: this one for :mod:`gear_msgs_py`, :mod:`gear_sim_node.model.errors` and
:mod:`gear_diag_node.dsp.errors` for the others.
"""

from __future__ import annotations

__all__ = ['BagError', 'FrameError', 'GearError', 'MetadataError', 'ParameterError',
           'RecordingError']


class GearError(Exception):
    """Base class of every error raised by the gear-monitoring packages.

    Its message is one line (a log line, a CLI's stderr line, a ROS parameter-rejection
    reason): line breaks of wrapped third-party messages it quotes become spaces.
    """

    def __str__(self) -> str:
        return ' '.join(super().__str__().split())


class FrameError(GearError, ValueError):
    """An accelerometer frame is malformed or does not match the contract.

    ``kind`` names what is wrong in a short stable word (``'non_finite'``, ``'over_range'``,
    ``'unit'``, ``'sample_rate'``, ...: :data:`gear_msgs_py.codec.FRAME_ERROR_KINDS`), so that a
    node can count bad frames by kind and throttle its log per kind.
    """

    def __init__(self, message: str, *, kind: str = 'malformed') -> None:
        super().__init__(message)
        self.kind = kind


class BagError(GearError, OSError):
    """A bag cannot be read or written (missing, corrupt, truncated or foreign)."""


class MetadataError(GearError, ValueError):
    """Measurement metadata is malformed: a key, a type or a value."""


class RecordingError(GearError, ValueError):
    """A recording file cannot be read or does not hold one usable channel."""


class ParameterError(GearError, ValueError):
    """A parameter of a call is outside its range (e.g. a continuity tolerance)."""
