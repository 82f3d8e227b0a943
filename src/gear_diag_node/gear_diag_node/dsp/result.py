"""Result of the diagnosis of one window: :class:`Diagnosis` and its JSON form."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np

from gear_diag_node.dsp.envelope import EnvelopeSpectrum
from gear_diag_node.dsp.families import FamilyAnalysis
from gear_diag_node.dsp.impulses import ImpulseAnalysis
from gear_diag_node.dsp.kurtogram import KurtogramResult
from gear_diag_node.dsp.stats import time_synchronous_average
from gear_diag_node.dsp.vmd import VMDResult, VMDWarmStart

__all__ = ['FAULT_KINDS', 'TOOTH_FAULT_KINDS', 'Diagnosis', 'FaultKind']

FaultKind = Literal['healthy', 'single_tooth', 'double_tooth', 'non_tooth']
#: Every value of :attr:`Diagnosis.fault_kind`.
FAULT_KINDS: tuple[str, ...] = ('healthy', 'single_tooth', 'double_tooth', 'non_tooth')
#: The kinds that mean spalled teeth (a tooth family, order 1, with impulses): an alarm.
TOOTH_FAULT_KINDS: tuple[str, ...] = ('single_tooth', 'double_tooth')


def _json(metadata: bool = True) -> dict[str, bool]:
    return {'json': metadata}


def _array() -> Any:
    return field(default=None, repr=False, compare=False, metadata=_json(False))


@dataclass(frozen=True, eq=False)
class Diagnosis:
    """Result of :func:`~gear_diag_node.dsp.pipeline.diagnose` for one window.

    Scalars (in :meth:`to_dict`) follow the topic contract; arrays and intermediate results
    (``modes``, ``kurtogram``...) are for plots and are left out of :meth:`to_dict`, as is
    ``vmd_warm_start``, the state to pass as ``warm_start`` for the next window.

    Attributes
    ----------
    fault_detected : bool
        Impulsive band and a matched family (see the module docstring).
    fault_kind : str
        ``'healthy'``, ``'single_tooth'``, ``'double_tooth'`` or ``'non_tooth'`` (a
        configured non-tooth family, e.g. a bearing, matched).
    fault_frequency_hz : float or None
        Fundamental of the matched family, refined from its lines, Hz.
    fault_family : str or None
        Name of the matched family.
    faulty_shaft : str or None
        ``'pinion'`` or ``'gear'``.
    h_estimate : int or None
        Healthy teeth between the two spalled teeth, the shorter way round (double only).
    h_confidence : float
        In [0, 1] (0 unless double).
    h_raw : float or None
        Unrounded ``spacing / t_m - 1``.
    impulse_interval_s : float or None
        Spacing of the two impulses (double) or the revolution period (single), s.
    band_center_hz, band_width_hz, band_kurtosis, band_kurtosis_z, fk_level
        The Fast Kurtogram's best band.
    kurtosis, rms, sa, crest_factor : float
        Of the input window (Eqs. 16, 15, 17).
    shaft_hz, gear_hz, mesh_hz : float
        Pinion rate, gear rate, mesh frequency used, Hz.
    speed_source : str
        ``'rpm'`` or ``'mesh'`` (estimated).
    method : str
        The method used.
    selected_imfs : tuple of int
        Indices (0-based) of the IMFs summed (empty for ``'fk'``).
    imf_correlations : tuple of float
        Correlation of each IMF with the signal.
    selection_fallback : bool
        No IMF passed the threshold; the best one was used.
    lines_found : tuple of int
        Harmonic numbers of the matched family found.
    notes : tuple of str
        Human-readable remarks (fallbacks, why no fault...).
    n_samples : int
    fs_hz : float
    processing_time_s : float
        Wall time of :func:`~gear_diag_node.dsp.pipeline.diagnose`, s.
    chain : str
        ``'paper'`` or ``'established'`` (see :class:`~gear_diag_node.dsp.config.DiagnosisConfig`).
    candidates : tuple of dict
        Every configured family ranked with its evidence (``family``, ``fundamental_hz``,
        ``harmonics_found``, ``sidebands_found``, ``score``...), the verdict first when there
        is one; the second is the runner-up a dashboard can show.

    """

    fault_detected: bool
    fault_kind: FaultKind
    fault_frequency_hz: float | None
    fault_family: str | None
    faulty_shaft: str | None
    h_estimate: int | None
    h_confidence: float
    h_raw: float | None
    impulse_interval_s: float | None
    band_center_hz: float
    band_width_hz: float
    band_kurtosis: float
    band_kurtosis_z: float
    fk_level: float
    kurtosis: float
    rms: float
    sa: float
    crest_factor: float
    shaft_hz: float
    gear_hz: float
    mesh_hz: float
    speed_source: str
    method: str
    selected_imfs: tuple[int, ...]
    imf_correlations: tuple[float, ...]
    selection_fallback: bool
    lines_found: tuple[int, ...]
    notes: tuple[str, ...]
    n_samples: int
    fs_hz: float
    processing_time_s: float
    vmd_n_iter: int | None = None
    vmd_converged: bool | None = None
    chain: str = 'paper'
    candidates: tuple[dict[str, Any], ...] = ()
    # Arrays and intermediate results: not in to_dict().
    #: The IMFs: an array (EMD) or the VMD result, whose modes are synthesised only when
    #: :attr:`modes` is read (the chain itself needs only the sum of the selected ones).
    mode_source: np.ndarray | VMDResult | None = _array()
    modes_center_hz: np.ndarray | None = _array()
    reconstructed: np.ndarray | None = _array()
    kurtogram: KurtogramResult | None = _array()
    filtered: np.ndarray | None = _array()
    envelope: np.ndarray | None = _array()
    spectrum: EnvelopeSpectrum | None = _array()
    families: FamilyAnalysis | None = _array()
    impulses: ImpulseAnalysis | None = _array()
    #: (raw window, fs_hz, pinion_hz) of :attr:`tsa`, which is computed when first read.
    tsa_source: tuple[np.ndarray, float, float] | None = _array()
    vmd_warm_start: VMDWarmStart | None = _array()

    @property
    def modes(self) -> np.ndarray | None:
        """The IMFs ``(K, N)`` in the signal's unit (None for the FK and established chains)."""
        source = self.mode_source
        return source.modes if isinstance(source, VMDResult) else source

    @cached_property
    def tsa(self) -> np.ndarray | None:
        """Time-synchronous average of the raw window over pinion revolutions, m/s^2.

        One revolution at the native resolution (:func:`~gear_diag_node.dsp.stats.
        time_synchronous_average`); None when the window holds no whole revolution. Computed
        on first access: the chain does not use it.
        """
        if self.tsa_source is None:
            return None
        x, fs_hz, shaft_hz = self.tsa_source
        return time_synchronous_average(x, fs_hz, shaft_hz)[0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready scalars (``None`` for missing values, lists for tuples)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if not f.metadata.get('json', True):
                continue
            v = getattr(self, f.name)
            if isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, float) and not math.isfinite(v):
                v = None
            out[f.name] = v
        return out
