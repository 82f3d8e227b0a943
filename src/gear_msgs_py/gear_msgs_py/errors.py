"""Exceptions of the gear-monitoring suite.

Every exception subclasses :class:`GearError` and the builtin that fits, so callers that
catch ``ValueError`` or ``OSError`` keep working.
"""

from __future__ import annotations


class GearError(Exception):
    """Base class of every error raised by the gear-monitoring packages."""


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
