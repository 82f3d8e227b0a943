"""``yaml.safe_load`` with libyaml's parser where PyYAML has it.

The C parser (``yaml.CSafeLoader``) builds the same objects as the pure-Python one (the
constructor and the resolver are the same Python classes; only scanning and parsing move to
C) about 10x faster: reading a bag's ``metadata.yaml`` and the shipped parameter files was
about a tenth of a second of ``gear-diag analyze``. Errors are ``yaml.YAMLError`` either way.
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = ['safe_load']

_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def safe_load(text: str) -> Any:
    """Parse one YAML document of ``text`` with the safe constructor."""
    return yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader
