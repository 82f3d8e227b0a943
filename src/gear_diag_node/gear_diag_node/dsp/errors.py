"""Exceptions of the diagnosis library (:mod:`gear_diag_node.dsp`).

Each subclasses :class:`gear_msgs_py.errors.GearError` and the builtin that fits, so callers
catching ``ValueError`` keep working.
"""

from __future__ import annotations

from gear_msgs_py.errors import GearError

__all__ = ['DiagnosisError', 'InputSignalError', 'KurtogramError', 'MissingSampleRateError',
           'StreamError', 'VMDError', 'VMDParameterError', 'VMDSignalError']


class DiagnosisError(GearError, ValueError):
    """A diagnosis cannot be made with the given signal or configuration."""


class KurtogramError(DiagnosisError):
    """The Fast Kurtogram was asked for a level the signal length does not allow."""


class InputSignalError(DiagnosisError):
    """An input file or signal cannot be analysed (unreadable, too short, wrong rate)."""


class MissingSampleRateError(InputSignalError):
    """An input file carries no sample rate and none was given."""


class VMDError(DiagnosisError):
    """Base class of the VMD errors (a ``ValueError``)."""


class VMDParameterError(VMDError):
    """A VMD parameter is out of its range or of the wrong type."""


class VMDSignalError(VMDError):
    """The signal or a warm-start state cannot be decomposed: shape, dtype, length, finiteness."""


class StreamError(DiagnosisError):
    """A streaming parameter or call is invalid (window, hop, hysteresis counts, levels)."""
