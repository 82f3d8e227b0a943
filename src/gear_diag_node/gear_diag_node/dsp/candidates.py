r"""Ranked fault candidates: each family scored on its harmonics and its modulation sidebands.

The squared envelope spectrum (SES) of a localised fault shows a family of lines at the
harmonics of its repetition rate, and, where the fault passes through a load zone or is
carried round by a rotating part, sidebands at the modulation rate (Randall & Antoni 2011
[1]_, Sec. 2 and Fig. 4; Smith & Randall 2015 [2]_, Sec. 4.1, whose diagnosis classes rest on
exactly this evidence):

=====================  =======================  ======================================
family                 carrier lines             sidebands
=====================  =======================  ======================================
outer race (BPFO)      k BPFO                    none (the defect does not move)
inner race (BPFI)      k BPFI                    k BPFI +- f_shaft
rolling element (BSF)  k BSF, k <= 2 n (even)    k BSF +- FTF
tooth fault (order 1)  k f_shaft                 m f_mesh +- f_shaft (when in the band)
=====================  =======================  ======================================

Search. Rolling elements slip, so a bearing line lies up to 1-2 % off its kinematic value
[1]_. A common slip factor ``s`` is searched for the whole family in ``|s| <= slip_tol``
(the lines of one defect share it), the one that maximises the summed log amplitude at
``k f0 (1 + s)``; each harmonic's peak is then taken within one line of its predicted place,
or two where the tolerance spans more than two lines (slip jitter widens bearing lines); the
bin must be a local maximum, not the flank of a stronger line outside the window.
Tooth families turn with the shaft, so their tolerance is the speed
uncertainty ``speed_tol`` instead. The fundamental reported is the least-squares fit of the
line frequencies found against their harmonic numbers.

Significance. A line counts when its peak exceeds ``c`` times the median of the SES in the
neighbourhood (half the fundamental on each side, the search window excluded). For a noise
floor the SES magnitude of a bin is Rayleigh distributed, ``P(A > c med) = 2^{-c^2}``, so with
``M`` bins searched the threshold for a false-alarm probability ``p_false`` per line is
``c = sqrt(log2(M / p_false))``: the threshold follows the frequency resolution instead of
being a constant tuned to a record.

Attribution. The first three harmonics of each shaft rate (unbalance, misalignment, run-out)
are not counted for another family that would need a higher harmonic number for them. A peak
claimed by two families goes to the one that the rest of the spectrum supports best (the
summed ``log10(snr)`` of its uncontested lines; ties to the lower harmonic number): an FTF
family, whose eighth harmonic is BPFO on an 8-element bearing, does not win on BPFO's lines,
and a BPFI family does not take the third BPFO harmonic lying 1 % from its second. A tooth
family whose only line is the 1x shaft line is not eligible (run-out, not a tooth fault).
Sidebands are searched only around the carriers found.

Score. ``sum log10(snr)`` over the significant harmonics plus half of that over the
significant sidebands; a family is *eligible* with at least ``min_harmonics`` significant
harmonics among which the first or the second. Candidates are ranked eligible first, then by
score.

References
----------
.. [1] R. B. Randall, J. Antoni, "Rolling element bearing diagnostics - A tutorial",
   Mechanical Systems and Signal Processing 25(2), 485-520, 2011.
.. [2] W. A. Smith, R. B. Randall, "Rolling element bearing diagnostics using the Case
   Western Reserve University data: A benchmark study", Mechanical Systems and Signal
   Processing 64-65, 100-131, 2015.

"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gear_diag_node.dsp.envelope import EnvelopeSpectrum
from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.families import FaultFamily, ShaftSpeeds
from gear_diag_node.dsp.stats import median

__all__ = ['Candidate', 'CandidateRanking', 'line_threshold', 'modulation_hz',
           'score_candidates']

#: Harmonics of each shaft rate taken as run-out/unbalance/misalignment explanations.
_SHAFT_EXPLAINED_HARMONICS = 3


@dataclass(frozen=True)
class Candidate:
    """Evidence for one configured family in one envelope spectrum.

    Attributes
    ----------
    family : FaultFamily
        The family.
    nominal_hz : float
        ``order * f_shaft``, Hz.
    fundamental_hz : float
        Least-squares fundamental of the harmonics found (``nominal_hz * (1 + slip)`` when
        none), Hz.
    slip : float
        Relative offset of the common line pattern from ``nominal_hz`` (negative: below).
    harmonics_searched : tuple of int
        Harmonic numbers below the band limit.
    harmonics_found : tuple of int
        Significant harmonics attributed to this family.
    harmonic_snr : tuple of float
        Peak over local median floor of each searched harmonic.
    sidebands_found : tuple of str
        Significant sidebands, ``'k-'``/``'k+'`` around harmonic (or mesh multiple) ``k``.
    modulation_hz : float or None
        Sideband spacing searched, Hz (``None``: this family has none).
    score : float
        ``sum log10(snr)`` of the significant harmonics plus half that of the sidebands.
    eligible : bool
        Enough harmonics (see the module docstring).
    note : str
        Why not eligible ('' when eligible).

    """

    family: FaultFamily
    nominal_hz: float
    fundamental_hz: float
    slip: float
    harmonics_searched: tuple[int, ...]
    harmonics_found: tuple[int, ...]
    harmonic_snr: tuple[float, ...]
    sidebands_found: tuple[str, ...]
    modulation_hz: float | None
    score: float
    eligible: bool
    note: str = ''

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready evidence (the ``candidates`` entries of a diagnosis)."""
        return {
            'family': self.family.name,
            'shaft': self.family.shaft,
            'order': self.family.order,
            'nominal_hz': self.nominal_hz,
            'fundamental_hz': self.fundamental_hz,
            'slip': self.slip,
            'harmonics_found': list(self.harmonics_found),
            'sidebands_found': list(self.sidebands_found),
            'score': self.score,
            'eligible': self.eligible,
        }


@dataclass(frozen=True)
class CandidateRanking:
    """All candidates, eligible first, then by decreasing score.

    Attributes
    ----------
    candidates : tuple of Candidate
        Ranked.
    best : Candidate or None
        The first eligible candidate.

    """

    candidates: tuple[Candidate, ...]

    @property
    def best(self) -> Candidate | None:
        """The highest-scoring eligible candidate, ``None`` if there is none."""
        first = self.candidates[0] if self.candidates else None
        return first if first is not None and first.eligible else None

    @property
    def runner_up(self) -> Candidate | None:
        """The second candidate in the ranking (eligible or not)."""
        return self.candidates[1] if len(self.candidates) > 1 else None


def line_threshold(n_bins: int, p_false: float) -> float:
    """Peak/median ratio a noise floor exceeds with probability ``p_false`` in ``n_bins``.

    Rayleigh magnitudes: ``P(A > c med) = 2^{-c^2}`` per bin, so ``c = sqrt(log2(M / p))``.

    Examples
    --------
    >>> round(line_threshold(10, 1e-3), 2)
    3.65

    """
    if not 0.0 < p_false < 1.0:
        msg = f'p_false={p_false!r} must be a probability in (0, 1)'
        raise DiagnosisError(msg)
    return math.sqrt(max(math.log2(max(int(n_bins), 1) / p_false), 1.0))


def modulation_hz(family: FaultFamily, families: Sequence[FaultFamily],
                  speeds: ShaftSpeeds) -> float | None:
    """Sideband spacing expected around ``family``'s lines, Hz (see the module table).

    BPFI-named families are modulated by their shaft rate; BSF-named ones by the rate of a
    configured FTF-named family on the same shaft (``None`` if there is none); tooth families
    (order 1) by their shaft rate around the mesh multiples; others (BPFO, FTF...) by nothing.
    """
    name = family.name.upper()
    if family.is_tooth_family or 'BPFI' in name:
        return speeds.shaft_hz(family.shaft)
    if 'BSF' in name:
        ftf = next((f for f in families if 'FTF' in f.name.upper()
                    and f.shaft == family.shaft), None)
        return ftf.order * speeds.shaft_hz(ftf.shaft) if ftf is not None else None
    return None


def _local(amp: np.ndarray, df: float, f: float, half_bins: float, floor_hz: float,
           ceiling: float) -> tuple[float, float, int]:
    """(peak frequency, peak/floor, bins searched) of the strongest bin within f +- half.

    ``ceiling`` is ``amp[1:].max()`` (the floor never goes below 1e-9 of it).
    """
    n = amp.shape[0]
    i0 = max(1, int(math.ceil(f / df - half_bins - 1e-9)))
    i1 = min(n - 1, int(math.floor(f / df + half_bins + 1e-9)) + 1)
    if i1 <= i0:
        return f, 0.0, 0
    i = i0 + int(np.argmax(amp[i0:i1]))
    # A peak, not the flank of a stronger line just outside the window.
    if (i == i0 and amp[i - 1] > amp[i]) or (i == i1 - 1 and i + 1 < n and amp[i + 1] > amp[i]):
        return i * df, 0.0, i1 - i0
    j0 = max(1, int((f - floor_hz) / df))
    j1 = min(n, int((f + floor_hz) / df) + 1)
    around = np.concatenate([amp[j0:i0], amp[i1:j1]])
    floor = float(median(around)) if around.size >= 8 else float(median(amp[1:]))
    floor = max(floor, ceiling * 1e-9, np.finfo(float).tiny)
    # Parabolic interpolation on the log amplitude for the line frequency.
    fi = i * df
    if 0 < i < n - 1:
        a, b, c = np.log(np.maximum(amp[i - 1:i + 2], 1e-300))
        den = a - 2.0 * b + c
        if den < 0:
            fi += float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) * df
    return fi, float(amp[i] / floor), i1 - i0


def slip_log_amplitude(amp: np.ndarray, n_bins: int | None = None) -> np.ndarray:
    """Log of the local maximum over +-1 bin, the surface a slip or speed search reads.

    :func:`_common_slip` here and ``established.refine_speeds`` search it. The neighbours
    wrap around (bin 0's left one is the last bin), the floor is ``1e-12`` of the largest
    bin.

    Parameters
    ----------
    amp : numpy.ndarray
        Amplitude spectrum, bins from 0 Hz.
    n_bins : int, optional
        Only the first ``n_bins`` values (the same numbers as the whole surface's first
        ``n_bins``): a search below a frequency needs no more. Default: every bin.
    """
    n = amp.shape[0]
    m = n if n_bins is None else max(1, min(n, int(n_bins)))
    if m == n:
        amp_max = np.maximum(np.maximum(amp, np.roll(amp, 1)), np.roll(amp, -1))
    else:
        left = np.empty(m)
        left[0], left[1:] = amp[-1], amp[:m - 1]
        amp_max = np.maximum(np.maximum(amp[:m], left), amp[1:m + 1])
    return np.log(amp_max + float(amp.max()) * 1e-12 + np.finfo(float).tiny)


def _common_slip(freqs: np.ndarray, log_amp: np.ndarray, df: float, f0: float,
                 ks: Sequence[int], tol: float) -> float:
    """Slip in [-tol, tol] maximising sum_k log amp(k f0 (1 + s)) (local max over +-1 bin).

    ``freqs`` are the bin frequencies and ``log_amp`` is :func:`slip_log_amplitude` of the
    spectrum (computed once for all families).
    """
    if not ks or tol <= 0:
        return 0.0
    step = 0.25 * df / (max(ks) * f0)
    grid = np.arange(-tol, tol + step / 2, step)
    total = np.zeros(grid.shape[0])
    for k in ks:
        total += np.interp(k * f0 * (1.0 + grid), freqs, log_amp)
    # Ties (flat regions) to the smallest |slip|.
    best = np.flatnonzero(total >= total.max() - 1e-12)
    return float(grid[best[np.argmin(np.abs(grid[best]))]])


def score_candidates(
    spectrum: EnvelopeSpectrum,
    families: Iterable[FaultFamily],
    speeds: ShaftSpeeds,
    *,
    max_freq_hz: float,
    n_harmonics: int = 3,
    slip_tol: float = 0.02,
    speed_tol: float = 0.005,
    p_false: float = 1e-3,
    min_harmonics: int = 2,
) -> CandidateRanking:
    """Score every family on its harmonics and sidebands and rank them.

    Parameters
    ----------
    spectrum : EnvelopeSpectrum
        (Squared) envelope spectrum of the analysed band.
    families : iterable of FaultFamily
        Configured families.
    speeds : ShaftSpeeds
        Shaft and mesh rates.
    max_freq_hz : float
        Highest line searched, Hz (a band ``B`` wide keeps modulation up to ``B / 2`` on both
        sides of its centre).
    n_harmonics : int
        Harmonics searched per family, 1..50.
    slip_tol : float
        Largest relative slip of a non-tooth (bearing) family, in [0, 0.1).
    speed_tol : float
        Relative speed uncertainty (tooth families, and added to ``slip_tol``), in [0, 0.1).
    p_false : float
        False-alarm probability per line (see the module docstring), in (0, 1).
    min_harmonics : int
        Significant harmonics needed for eligibility, 1..``n_harmonics``.

    Returns
    -------
    CandidateRanking

    Raises
    ------
    DiagnosisError
        If a parameter is out of its range or no family is given.

    """
    fams = tuple(families)
    if not fams:
        msg = 'families must hold at least one FaultFamily'
        raise DiagnosisError(msg)
    if int(n_harmonics) != n_harmonics or not 1 <= n_harmonics <= 50:
        msg = f'n_harmonics={n_harmonics!r} must be an integer in 1..50'
        raise DiagnosisError(msg)
    if int(min_harmonics) != min_harmonics or not 1 <= min_harmonics <= n_harmonics:
        msg = f'min_harmonics={min_harmonics!r} must be an integer in 1..{n_harmonics}'
        raise DiagnosisError(msg)
    for name, v in (('slip_tol', slip_tol), ('speed_tol', speed_tol)):
        if not (math.isfinite(v) and 0.0 <= v < 0.1):
            msg = f'{name}={v!r} must be in [0, 0.1)'
            raise DiagnosisError(msg)
    if not (math.isfinite(max_freq_hz) and max_freq_hz > 0):
        msg = f'max_freq_hz={max_freq_hz!r} must be a positive frequency in Hz'
        raise DiagnosisError(msg)
    line_threshold(1, p_false)  # validates p_false
    amp = np.asarray(spectrum.amplitude, dtype=float)
    df = float(spectrum.resolution_hz)
    f_mesh = speeds.mesh_hz
    # What every family's search reads, computed once per spectrum: the slip search reads
    # below max_freq_hz - 1.875 df (its harmonics' condition below and its grid's last step).
    n_read = min(amp.shape[0], int(max_freq_hz / df) + 2)
    freqs = np.arange(n_read) * df
    log_amp = slip_log_amplitude(amp, n_read)
    ceiling = spectrum.max_line

    shaft_rates = sorted({speeds.pinion_hz, speeds.gear_hz})

    def shaft_line(f: float, k: int, fam: FaultFamily, tol_hz: float) -> bool:
        """``f`` is a low harmonic (1x-3x) of a shaft rate, below ``fam``'s harmonic k."""
        for f_s in shaft_rates:
            if fam.is_tooth_family and f_s == speeds.shaft_hz(fam.shaft):
                continue
            j = round(f / f_s)
            if (1 <= j <= _SHAFT_EXPLAINED_HARMONICS and j < k
                    and abs(f - j * f_s) <= tol_hz + j * f_s * speed_tol):
                return True
        return False

    raw: list[tuple] = []
    for fam in fams:
        f0 = fam.order * speeds.shaft_hz(fam.shaft)
        tol = speed_tol + (0.0 if fam.is_tooth_family else slip_tol)
        ks: list[int] = []
        # A ball defect strikes both races once per spin revolution: its ball-pass lines are
        # the even BSF harmonics, so a BSF family is searched over twice as many harmonics.
        k_max = 2 * int(n_harmonics) if 'BSF' in fam.name.upper() else int(n_harmonics)
        for k in range(1, k_max + 1):
            if k * f0 * (1.0 + tol) + 2.0 * df > max_freq_hz:
                break
            # A line at a mesh multiple belongs to the mesh, not to a shaft family.
            m = round(k * f0 / f_mesh)
            if m >= 1 and abs(k * f0 - m * f_mesh) < k * f0 * tol + 2.0 * df:
                continue
            ks.append(k)
        slip = _common_slip(freqs, log_amp, df, f0, ks, tol)
        floor_hz = max(10.0 * df, 0.5 * f0)
        snrs: list[float] = []
        found: list[int] = []
        line_hz: list[float] = []
        for k in ks:
            window_bins = max(1.0, k * f0 * tol / df)
            # The peak may sit one bin off (leakage), or up to two where the slip's jitter
            # widens a bearing line, never further than the tolerance allows.
            half = max(1.0, min(2.0, k * f0 * tol / df))
            fk, snr, _ = _local(amp, df, k * f0 * (1.0 + slip), half, floor_hz, ceiling)
            snrs.append(snr)
            c = line_threshold(int(2 * window_bins + 1), p_false)
            if snr >= c and not shaft_line(fk, k, fam, 2.0 * df):
                found.append(k)
                line_hz.append(fk)
        raw.append((fam, f0, slip, tuple(ks), tuple(snrs),
                    dict(zip(found, line_hz, strict=True))))

    # Attribution: a peak claimed by several families goes to the one that the rest of the
    # spectrum supports best (score of its uncontested lines), ties to the lower harmonic.
    claims = [(r[0].name, k, f, r[4][r[3].index(k)]) for r in raw for k, f in r[5].items()]

    def contested(name: str, f: float) -> list[tuple[str, int]]:
        return [(n, j) for n, j, g, _ in claims if n != name and abs(f - g) <= 2.0 * df]

    support: dict[str, float] = {}
    for fam, *_rest in raw:
        support[fam.name] = sum(math.log10(s) for n, _, g, s in claims
                                if n == fam.name and not contested(n, g))

    cands: list[Candidate] = []
    for fam, f0, slip, ks_t, snr_t, lines in raw:
        kept: dict[int, float] = {}
        for k, f in lines.items():
            rivals = contested(fam.name, f)
            mine = (support[fam.name], -k)
            if any((support[n], -j) > mine for n, j in rivals):
                continue
            kept[k] = f
        found = sorted(kept)
        log_sum = sum(math.log10(snr_t[ks_t.index(k)]) for k in found)
        mod = modulation_hz(fam, fams, speeds)
        sidebands: list[str] = []
        if mod is not None:
            # Sidebands only around carriers that are there: the family's own lines (or,
            # for a tooth family, the mesh multiples in the band).
            if fam.is_tooth_family:
                carriers = [(m, m * f_mesh) for m in range(1, 4)] if found else []
            else:
                carriers = [(k, kept[k]) for k in found]
            for k, fc in carriers:
                for sign, label in ((-1.0, '-'), (1.0, '+')):
                    f_sb = fc + sign * mod
                    if f_sb <= 2.0 * df or f_sb + 2.0 * df > max_freq_hz:
                        continue
                    _, snr, _ = _local(amp, df, f_sb, 2.0, max(10.0 * df, 0.5 * mod),
                                       ceiling)
                    if snr >= line_threshold(5, p_false):
                        sidebands.append(f'{k}{label}')
                        log_sum += 0.5 * math.log10(snr)
        if found:
            kk = np.array(found, dtype=float)
            fundamental = float(np.sum(kk * np.array([kept[k] for k in found]))
                                / np.sum(kk * kk))
        else:
            fundamental = f0 * (1.0 + slip)
        note = ''
        eligible = len(found) >= min_harmonics and (1 in found or 2 in found)
        if fam.is_tooth_family and found and max(found) < 2:
            eligible = False
            note = 'only the 1x shaft line: run-out or unbalance, not a tooth fault'
        elif not eligible:
            note = (f'{len(found)} significant harmonic(s) {found}; needs {min_harmonics} '
                    'including the first or second')
        cands.append(Candidate(
            family=fam, nominal_hz=f0, fundamental_hz=fundamental,
            slip=fundamental / f0 - 1.0, harmonics_searched=ks_t,
            harmonics_found=tuple(found), harmonic_snr=snr_t,
            sidebands_found=tuple(sidebands), modulation_hz=mod, score=float(log_sum),
            eligible=bool(eligible), note=note))
    cands.sort(key=lambda c: (not c.eligible, -c.score))
    return CandidateRanking(candidates=tuple(cands))
