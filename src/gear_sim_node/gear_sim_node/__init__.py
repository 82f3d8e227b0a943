"""gear_sim_node package."""

from pathlib import Path as _Path

from gear_msgs_py.blas_threads import limit_blas_threads as _limit_blas_threads
from gear_msgs_py.numba_cache import ensure_numba_cache as _ensure_numba_cache

# Before numpy is imported: one BLAS thread per process unless the user set the variables.
_limit_blas_threads()

# Before any compiled module is imported: numba picks its cache directory when it decorates.
_ensure_numba_cache(_Path(__file__).parent)
