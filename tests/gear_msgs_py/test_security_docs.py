"""The README's security section: the PyPI Fast DDS has no security plugins."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

LIBS = sorted((Path(sys.prefix) / 'lib').glob('libfastrtps.so*'))


@pytest.mark.skipif(not LIBS, reason='Fast DDS from the PyPI wheels is not in this environment')
def test_the_pypi_fast_dds_is_built_without_the_builtin_security_plugins():
    data = LIBS[0].read_bytes()
    # Fast DDS registers its builtin plugins under these names when built with SECURITY=ON.
    for name in (b'builtin.PKI-DH', b'builtin.AES-GCM-GMAC', b'builtin.Access-Permissions'):
        assert name not in data
