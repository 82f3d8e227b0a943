"""Configuration of the diagnosis: :class:`DiagnosisConfig` (every threshold of Section 5).

The defaults are the paper's where it gives them (VMD K = 7, alpha = 2000, tau = 0, IMF
correlation threshold 0.6); the shipped ``config/diag.yaml`` (a ROS parameter file, read by
:mod:`gear_diag_node.parameters`) holds the values the node and ``gear-diag`` use. This module
knows nothing of ROS: ``None`` means "automatic" here.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from gear_diag_node.dsp.bearing import bearing_orders, parse_bearing
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.established import BAND_CHOICES
from gear_diag_node.dsp.families import DEFAULT_FAMILIES, FaultFamily, parse_family

__all__ = ['CHAINS', 'METHODS', 'Chain', 'DiagnosisConfig', 'Method', 'read_yaml_mapping']

Method = Literal['vmd-fk', 'fk', 'emd-fk']
METHODS: tuple[str, ...] = ('vmd-fk', 'fk', 'emd-fk')
Chain = Literal['paper', 'established']
#: ``'paper'``: Section 5 (``method`` selects VMD-FK, FK or EMD-FK); ``'established'``: the
#: bearing/gear chain of :mod:`gear_diag_node.dsp.established`.
CHAINS: tuple[str, ...] = ('paper', 'established')


@dataclass(frozen=True)
class DiagnosisConfig:
    """Everything :func:`diagnose` needs besides the signal.

    Attributes
    ----------
    fs_hz : float
        Sample rate, Hz.
    rpm : float or None
        Pinion speed, rev/min (given, or from a tachometer). ``None``: estimated from the
        mesh frequency in the spectrum and the tooth counts.
    teeth_pinion, teeth_gear : int
        Tooth counts (the paper's FZG pair: 16 and 24).
    method : {'vmd-fk', 'fk', 'emd-fk'}
        The proposed method, FK alone, or EMD + FK (Figs. 22-24).
    families : tuple of FaultFamily
        Candidate envelope families; pinion and gear tooth faults by default.
    chain : {'paper', 'established'}
        ``'paper'``: the paper's Section 5 chain (``method``); ``'established'``: synchronous
        residual, cepstral prewhitening and squared envelope spectrum for the bearing
        families, mesh residual and Fast Kurtogram for the tooth families, candidates scored
        on harmonics and sidebands (:mod:`~gear_diag_node.dsp.established`).
    bearings : tuple of str
        Bearing geometries ``n=..,d=..,D=..,angle=..[,shaft=..]``; each adds its BPFO, BPFI,
        BSF and FTF families (prefixed ``B2_``... from the second bearing on).
    ses_harmonics, slip_tol, speed_tol, p_false, bearing_band
        Established chain: harmonics scored per family, bearing slip and speed tolerances
        (relative), false-alarm probability per line, and the band of the bearing branch
        (see :func:`~gear_diag_node.dsp.candidates.score_candidates` and
        :class:`~gear_diag_node.dsp.established.ChainParams`).
    corr_threshold : float
        IMF selection threshold on the correlation with the signal (paper: 0.6).
    vmd_K, vmd_alpha, vmd_tau, vmd_tol, vmd_max_iter, vmd_init
        VMD parameters (paper: K = 7, alpha = 2000, tau = 0). ``vmd_tol`` is the reference
        codes' absolute test on ``u_diff``, (signal unit)^2.
    vmd_solver : {'anderson', 'admm'}
        Solver of a cold (not warm-started) VMD: offline analysis and the first streaming
        window. ``'anderson'`` (default, tau = 0 only): the fixed point of the ADMM sweeps by
        safeguarded Anderson acceleration of the centre frequencies (Walker & Ni 2011; see
        :func:`~gear_diag_node.dsp.vmd.vmd` and docs/vmd.md), about 5x fewer passes over the
        spectrum, the same answer as vmdpy's sweeps where those converge (per-mode
        correlation >= 0.999999). ``'admm'``: the reference codes' sweeps until ``vmd_tol``
        or ``vmd_max_iter``. Warm-started (streaming) windows always run ADMM sweeps.
    vmd_warm_max_iter : int
        Streaming (tracking) VMD: ADMM sweeps allowed for a window that is warm-started from
        the previous window's modes and centre frequencies (``diagnose(warm_start=...)``), so
        the iteration goes on across windows; 0: ``vmd_max_iter``. A cold window (the first
        one, or after a gap) always gets ``vmd_max_iter``. Offline analysis never warm-starts.
    vmd_warm_modes : {'shifted', 'fixed_point'}
        Initial modes of a warm-started window: ``'shifted'``, the previous window's modes
        shifted by the hop (the new samples at zero); ``'fixed_point'``, the fixed point of
        the mode update (tau = 0) for the previous window's centre frequencies, computed from
        this window's spectrum, so that the sweeps only track the centre frequencies (see
        :func:`~gear_diag_node.dsp.vmd.vmd`'s ``init_modes``).
    vmd_warm_rel_tol : float
        Stopping test of a warm-started window relative to the signal power,
        ``u_diff <= vmd_warm_rel_tol * N * rms^2`` (scale-invariant; see
        :func:`~gear_diag_node.dsp.vmd.vmd`'s ``relative_tol``); 0: ``vmd_tol`` (absolute).
    emd_max_imf : int
        Most IMFs for ``'emd-fk'``.
    emd_fixed_sifts : int
        Sifting iterations per IMF for ``'emd-fk'`` (0: PyEMD's default stopping rule).
    fk_nlevel : int or None
        Fast Kurtogram depth; ``None``: the deepest the window allows, ``floor(log2 N - 7)``.
    fk_min_bandwidth_hz : float or None
        Narrowest band allowed to win the kurtogram. ``None``: the mesh frequency, so the
        envelope resolves impulses one mesh period apart (H = 0); ``0``: no limit.
    fk_max_frequency_hz : float or None
        Highest upper band edge the kurtogram may offer, Hz. ``None``: ``fs / 2.56``, the
        usual analysis span (25.6 kHz at 65,536 Hz); ``fs / 2`` or more: no limit.
    mesh_residual : bool
        Subtract the mean and the mesh harmonics before the decomposition (see the module
        docstring); ``False`` runs the paper's chain on the raw window.
    fk_candidates : int
        Kurtogram bands examined, most impulsive first, none overlapping another by more than
        a quarter: 1 is the paper's method (the maximum only); with more, a runner-up band is
        used when the maximum shows no fault (another impulsive source holds it).
    band_transition : float
        Raised-cosine edge of the band-pass as a fraction of the band width.
    n_harmonics, harmonic_rel_tol, min_line_snr, min_harmonics
        Family matching (see :func:`~gear_diag_node.dsp.families.match_families`).
    min_band_kurtosis, min_kurtosis_z
        Impulsiveness gate on the selected band (see the module docstring).
    rpm_min, rpm_max : float
        Speed range searched when estimating from the mesh frequency, rev/min.
    h_min_peak_snr, h_min_second_ratio, h_min_second_over_third
        Impulse detection in the synchronous average (see
        :func:`~gear_diag_node.dsp.impulses.estimate_h`).

    """

    fs_hz: float
    rpm: float | None = None
    teeth_pinion: int = 16
    teeth_gear: int = 24
    method: Method = 'vmd-fk'
    families: tuple[FaultFamily, ...] = DEFAULT_FAMILIES
    chain: Chain = 'paper'
    bearings: tuple[str, ...] = ()
    ses_harmonics: int = 3
    slip_tol: float = 0.02
    speed_tol: float = 0.005
    p_false: float = 1e-3
    bearing_band: Literal['full', 'kurtogram'] = 'full'
    corr_threshold: float = 0.6
    vmd_K: int = 7  # noqa: N815 - the paper's symbol
    vmd_alpha: float = 2000.0
    vmd_tau: float = 0.0
    vmd_tol: float = 1e-7
    vmd_max_iter: int = 500
    vmd_init: int = 1
    vmd_solver: Literal['anderson', 'admm'] = 'anderson'
    vmd_warm_max_iter: int = 0
    vmd_warm_modes: Literal['shifted', 'fixed_point'] = 'shifted'
    vmd_warm_rel_tol: float = 0.0
    emd_max_imf: int = 8
    emd_fixed_sifts: int = 10
    fk_nlevel: int | None = None
    fk_min_bandwidth_hz: float | None = None
    fk_max_frequency_hz: float | None = None
    mesh_residual: bool = True
    fk_candidates: int = 1
    band_transition: float = 0.1
    n_harmonics: int = 5
    harmonic_rel_tol: float = 0.01
    min_line_snr: float = 4.0
    min_harmonics: int = 2
    min_band_kurtosis: float = 0.5
    min_kurtosis_z: float = 6.0
    rpm_min: float = 60.0
    rpm_max: float = 12000.0
    h_min_peak_snr: float = 8.0
    h_min_second_ratio: float = 0.3
    h_min_second_over_third: float = 1.2

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> DiagnosisError:
            return DiagnosisError(f'{name}={getattr(self, name)!r} must be {expected}')

        if not (isinstance(self.fs_hz, int | float) and self.fs_hz > 0
                and math.isfinite(self.fs_hz)):
            raise bad('fs_hz', 'a positive number of Hz')
        if self.rpm is not None and not (self.rpm > 0 and math.isfinite(self.rpm)):
            raise bad('rpm', 'None or a positive pinion speed in rev/min')
        for name in ('teeth_pinion', 'teeth_gear'):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or not 3 <= v <= 1000:
                raise bad(name, 'an integer tooth count in 3..1000')
        if self.method not in METHODS:
            raise bad('method', f'one of {METHODS}')
        fams = tuple(parse_family(f) if isinstance(f, str) else f for f in self.families)
        names = [f.name for f in fams]
        if len(set(names)) != len(names):
            raise bad('families', 'families with distinct names')
        bearings = tuple(str(b).strip() for b in self.bearings if str(b).strip())
        object.__setattr__(self, 'bearings', bearings)
        existing = {f.name: f for f in fams}
        for i, text in enumerate(bearings):
            for f in bearing_orders(parse_bearing(text)).families('' if i == 0 else f'B{i + 1}_'):
                if f.name not in existing:
                    fams += (f,)
                    existing[f.name] = f
                elif existing[f.name] != f:
                    raise bad('bearings', f'geometries whose {f.name} family does not clash '
                                          f'with the configured {existing[f.name].spec()}')
        if not fams:
            raise bad('families', 'a non-empty list of families (or bearings)')
        object.__setattr__(self, 'families', fams)
        if self.chain not in CHAINS:
            raise bad('chain', f'one of {CHAINS}')
        if self.bearing_band not in BAND_CHOICES:
            raise bad('bearing_band', f'one of {BAND_CHOICES}')
        if isinstance(self.ses_harmonics, bool) or int(self.ses_harmonics) != self.ses_harmonics \
                or not 1 <= self.ses_harmonics <= 50:
            raise bad('ses_harmonics', 'an integer in 1..50')
        for name in ('slip_tol', 'speed_tol'):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v < 0.1):
                raise bad(name, 'a relative tolerance in [0, 0.1)')
        if not (math.isfinite(self.p_false) and 0.0 < self.p_false < 1.0):
            raise bad('p_false', 'a false-alarm probability in (0, 1)')
        if not -1.0 < self.corr_threshold < 1.0:
            raise bad('corr_threshold', 'in (-1, 1)')
        if int(self.vmd_K) != self.vmd_K or not 1 <= self.vmd_K <= 32:
            raise bad('vmd_K', 'an integer mode count in 1..32')
        if not self.vmd_alpha > 0:
            raise bad('vmd_alpha', 'a positive bandwidth penalty')
        if not self.vmd_tau >= 0:
            raise bad('vmd_tau', '>= 0')
        if not self.vmd_tol > 0:
            raise bad('vmd_tol', 'a positive tolerance')
        if int(self.vmd_max_iter) != self.vmd_max_iter or self.vmd_max_iter < 1:
            raise bad('vmd_max_iter', 'an integer >= 1')
        if self.vmd_solver not in ('anderson', 'admm'):
            raise bad('vmd_solver', "'anderson' or 'admm'")
        if self.vmd_solver == 'anderson' and self.vmd_tau != 0.0:
            raise bad('vmd_solver', f"'admm' when vmd_tau={self.vmd_tau!r} is not 0 (the "
                      "'anderson' fixed-point map is that of tau = 0)")
        if int(self.vmd_warm_max_iter) != self.vmd_warm_max_iter or self.vmd_warm_max_iter < 0:
            raise bad('vmd_warm_max_iter', 'an integer >= 0 (0: vmd_max_iter)')
        if self.vmd_warm_modes not in ('shifted', 'fixed_point'):
            raise bad('vmd_warm_modes', "'shifted' or 'fixed_point'")
        if not (math.isfinite(self.vmd_warm_rel_tol) and 0.0 <= self.vmd_warm_rel_tol < 1.0):
            raise bad('vmd_warm_rel_tol', 'in [0, 1) (0: the absolute vmd_tol)')
        if self.vmd_init not in (0, 1, 2):
            raise bad('vmd_init', '0 (zero), 1 (uniform) or 2 (random)')
        if self.emd_max_imf == 0 or self.emd_max_imf < -1:
            raise bad('emd_max_imf', '-1 (all) or a positive count')
        if int(self.emd_fixed_sifts) != self.emd_fixed_sifts or self.emd_fixed_sifts < 0:
            raise bad('emd_fixed_sifts', 'an integer >= 0 (0: PyEMD default stopping)')
        if self.fk_nlevel is not None and (int(self.fk_nlevel) != self.fk_nlevel
                                           or self.fk_nlevel < 1):
            raise bad('fk_nlevel', 'None or an integer level >= 1')
        if self.fk_min_bandwidth_hz is not None and not self.fk_min_bandwidth_hz >= 0:
            raise bad('fk_min_bandwidth_hz', 'None (auto) or >= 0 Hz')
        if self.fk_max_frequency_hz is not None and not (
                0.0 < self.fk_max_frequency_hz <= 1e9):
            raise bad('fk_max_frequency_hz', 'None (fs / 2.56) or a positive frequency in Hz')
        if not isinstance(self.mesh_residual, bool):
            raise bad('mesh_residual', 'true or false')
        if int(self.fk_candidates) != self.fk_candidates or not 1 <= self.fk_candidates <= 16:
            raise bad('fk_candidates', 'an integer in 1..16')
        if not 0.0 <= self.band_transition <= 1.0:
            raise bad('band_transition', 'in [0, 1]')
        if int(self.n_harmonics) != self.n_harmonics or not 1 <= self.n_harmonics <= 50:
            raise bad('n_harmonics', 'an integer in 1..50')
        if int(self.min_harmonics) != self.min_harmonics or not (
                1 <= self.min_harmonics <= self.n_harmonics):
            raise bad('min_harmonics', f'an integer in 1..n_harmonics={self.n_harmonics}')
        if not 0 < self.harmonic_rel_tol < 0.2:
            raise bad('harmonic_rel_tol', 'in (0, 0.2)')
        for name in ('min_line_snr', 'h_min_peak_snr', 'h_min_second_over_third'):
            if not getattr(self, name) >= 1.0:
                raise bad(name, '>= 1')
        for name in ('min_band_kurtosis', 'min_kurtosis_z'):
            if not getattr(self, name) >= 0.0:
                raise bad(name, '>= 0')
        if not 0.0 < self.h_min_second_ratio <= 1.0:
            raise bad('h_min_second_ratio', 'in (0, 1]')
        if not 0 < self.rpm_min < self.rpm_max:
            raise bad('rpm_min', f'positive and below rpm_max={self.rpm_max}')

    def replace(self, **changes: Any) -> DiagnosisConfig:
        """Return a copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], **overrides: Any) -> DiagnosisConfig:
        """Build from a flat mapping of field names to values, then ``overrides``.

        Keys that are not fields (node-only parameters such as ``window_s``) are ignored;
        ``families`` may be a list of ``NAME=ORDER[@SHAFT]`` strings; ``None`` means
        "automatic" where the field allows it. (A ROS parameter file, where ``-1`` stands for
        ``None``, is read by :func:`gear_diag_node.parameters.config_from_parameter_file`.)

        Raises
        ------
        DiagnosisError
            If ``fs_hz`` is missing or a value is out of its range.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {k: v for k, v in values.items() if k in names}
        kwargs.update(overrides)
        if 'families' in kwargs:
            kwargs['families'] = tuple(
                parse_family(f) if isinstance(f, str) else f for f in kwargs['families'])
        if 'bearings' in kwargs:
            kwargs['bearings'] = tuple(kwargs['bearings'])
        if 'fs_hz' not in kwargs:
            msg = 'fs_hz is required (the sample rate in Hz)'
            raise DiagnosisError(msg)
        return cls(**kwargs)

    @classmethod
    def from_yaml(cls, path: str | Path, **overrides: Any) -> DiagnosisConfig:
        """Read a flat YAML mapping of field names to values (``null``: automatic).

        Raises
        ------
        DiagnosisError
            If the file cannot be read, is not a mapping, or a value is out of range.
        """
        return cls.from_mapping(read_yaml_mapping(path), **overrides)


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """The top-level mapping of a YAML configuration file.

    Raises
    ------
    DiagnosisError
        If the file cannot be read, is not YAML or holds no mapping.
    """
    import yaml

    from gear_msgs_py.yaml_io import safe_load

    try:
        data = safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        msg = f'{path}: cannot read the diagnosis configuration ({exc})'
        raise DiagnosisError(msg) from None
    if not isinstance(data, dict):
        msg = f'{path}: expected a YAML mapping'
        raise DiagnosisError(msg)
    return data
