"""A usable on-disk cache for numba's compiled kernels, also on a read-only install.

numba caches a ``cache=True`` function in the ``__pycache__`` beside its source, else in the
user's cache directory; when neither is writable (``colcon build --install-base /opt/...``
run by a service user without a home) it refuses to decorate the function and the import
fails. :func:`ensure_numba_cache` runs first in each package that compiles kernels: where
numba's own choice works it changes nothing; otherwise it points ``NUMBA_CACHE_DIR`` at a
user-writable directory (``$XDG_CACHE_HOME/gear-monitoring/numba``, else a per-user directory
under the system temp dir), so the kernels still compile once per machine, not per process.
An explicit ``NUMBA_CACHE_DIR`` is always respected.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ['cache_dir_candidates', 'can_write', 'ensure_numba_cache']


def can_write(path: Path) -> bool:
    """Whether files can be created in ``path``, or ``path`` can be created.

    access(2) answers for permissions and read-only mounts alike, without touching the disk.
    """
    while not path.exists():
        if path.parent == path:
            return False
        path = path.parent
    return path.is_dir() and os.access(path, os.W_OK | os.X_OK)


def _writable_dir(path: Path) -> bool:
    """Create ``path`` if needed; whether files can be created in it."""
    if not can_write(path):
        return False
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK | os.X_OK)


def _source_dirs_writable(package_dir: Path) -> bool:
    # numba's in-tree locator writes <module dir>/__pycache__ for every compiled module.
    dirs = [package_dir] + [Path(root) / d for root, subdirs, _ in os.walk(package_dir)
                            for d in subdirs if d != '__pycache__']
    return all(can_write(d / '__pycache__') for d in dirs)


def cache_dir_candidates(kind: str) -> tuple[Path, Path]:
    """The per-user cache directory for ``kind`` and its fallback, in order of preference.

    ``$XDG_CACHE_HOME/gear-monitoring/<kind>`` (else ``~/.cache/...``), then
    ``<system temp dir>/gear-monitoring-<kind>-<uid>`` for users without a writable home.
    Shared by numba's cache (here) and the compiled kernels
    (:func:`gear_msgs_py.compiled_kernels.kernel_dir`).
    """
    import tempfile

    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    uid = os.getuid() if hasattr(os, 'getuid') else 'user'
    return (Path(base) / 'gear-monitoring' / kind,
            Path(tempfile.gettempdir()) / f'gear-monitoring-{kind}-{uid}')


def ensure_numba_cache(package_dir: str | os.PathLike[str]) -> Path | None:
    """Make sure numba can cache the kernels of the package in ``package_dir``.

    Returns
    -------
    pathlib.Path or None
        The cache directory set (``NUMBA_CACHE_DIR``), or None where numba's default (beside
        the sources) is used or the user set one already.
    """
    if os.environ.get('NUMBA_CACHE_DIR'):
        return None
    if _source_dirs_writable(Path(package_dir)):
        return None
    for candidate in cache_dir_candidates('numba'):
        if _writable_dir(candidate):
            os.environ['NUMBA_CACHE_DIR'] = str(candidate)
            config = sys.modules.get('numba.core.config')
            if config is not None:  # numba imported already: it read the variable then
                config.CACHE_DIR = str(candidate)
            return candidate
    return None
