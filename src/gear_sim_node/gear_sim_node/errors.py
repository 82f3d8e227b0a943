"""Exceptions of :mod:`gear_sim_node`: the model's and the replay node's, one hierarchy.

Every class subclasses :class:`gear_msgs_py.errors.GearError` and the builtin that fits.
The model's own live in :mod:`gear_sim_node.model.errors` (the model library is importable
alone) and are listed here too.
"""

from __future__ import annotations

from gear_msgs_py.errors import GearError
from gear_sim_node.model.errors import ModelConfigError, ModelError

__all__ = ['ModelConfigError', 'ModelError', 'ReplayError']


class ReplayError(GearError, ValueError):
    """The replay cannot start: bad parameter or unreadable bag."""
