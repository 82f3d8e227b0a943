"""gear_sim_node package."""

from pathlib import Path as _Path

from gear_msgs_py.numba_cache import ensure_numba_cache as _ensure_numba_cache

# Before any compiled module is imported: numba picks its cache directory when it decorates.
_ensure_numba_cache(_Path(__file__).parent)
