"""``yaml.safe_load`` and ``yaml.safe_dump`` through libyaml where PyYAML has it.

The C parser (``yaml.CSafeLoader``) builds the same objects as the pure-Python one (the
constructor and the resolver are the same Python classes; only scanning and parsing move to
C) about 10x faster: reading a bag's ``metadata.yaml`` and the shipped parameter files was
about a tenth of a second of ``gear-diag analyze``. Errors are ``yaml.YAMLError`` either way.
The C emitter (``yaml.CSafeDumper``, the same representer) writes a bag's metadata about 4x
faster, byte for byte as the pure-Python one (``tests/gear_msgs_py/test_yaml_io.py``, on every
catalog bag).
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = ['safe_dump', 'safe_load']

_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


def safe_load(text: str) -> Any:
    """Parse one YAML document of ``text`` with the safe constructor."""
    return yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader


def safe_dump(data: Any, **options: Any) -> str:
    """``yaml.safe_dump(data, **options)`` (one document, returned as text)."""
    return yaml.dump(data, Dumper=_DUMPER, **options)
