"""Time-domain indicators of Section 4.3 (Eqs. 15-17), used to compare with Table 2.

The implementation is :mod:`gear_diag_node.dsp.stats` (one definition in the suite, NaN for
the undefined kurtosis and S_a of a constant signal); ``sa_parameter`` is its ``sa``.
"""

from __future__ import annotations

from gear_diag_node.dsp.stats import kurtosis, rms
from gear_diag_node.dsp.stats import sa as sa_parameter

__all__ = ['kurtosis', 'rms', 'sa_parameter']
