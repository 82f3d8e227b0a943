"""Exceptions of the model-gap workflow."""

from gear_msgs_py.errors import GearError

__all__ = ['ModelGapError']


class ModelGapError(GearError, ValueError):
    """Bad input to the model-gap workflow (the message names the field, value and range)."""
