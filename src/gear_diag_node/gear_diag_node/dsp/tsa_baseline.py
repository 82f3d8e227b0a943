"""A healthy reference for the synchronous averages: the wheel's own pattern, to compare with.

Over minutes of averaging the noise shrinks and what is left of a healthy wheel is its own
tooth-to-tooth pattern (pitch and profile errors, a second stage, the transfer path): angle
locked, deterministic, and no spall, yet the detectors of :mod:`.tsa` cannot tell it from one
on a single record (docs/accuracy.md, "Measured records"). Condition monitoring compares with
the same machine when it was healthy (a baseline, the reference condition that trending is
done against): the detectors then test what *changed*, and the pattern cancels.

:class:`SynchronousBaseline` holds, per shaft, the raw TSA with its per-order noise and the
envelope averages of every band with their revolution variances, as a
:class:`~.tsa.SynchronousIntegrator` had them at the end of a healthy record
(:meth:`~.tsa.SynchronousIntegrator.baseline`). Saved as ``.npz`` (:meth:`save`, :func:`load`).
A baseline belongs to one machine, sensor, speed and load: the bins, bands, tooth counts and
angle source must match, and the speed must be within ``MAX_SPEED_MISMATCH``.

Runs start at different shaft angles (without a tacho the angle reference is the run's first
sample, or a mesh-phase zero on an unknown tooth), so the baseline is aligned to the current
average first: the circular shift, to a fraction of a bin, at which the raw TSAs correlate
best over the orders the detectors test (:func:`align_shift`, :func:`rotate`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from gear_diag_node.dsp.errors import DiagnosisError

__all__ = ['BASELINE_FORMAT', 'MAX_SPEED_MISMATCH', 'ShaftBaseline', 'SynchronousBaseline',
           'align_shift', 'load', 'rotate']

BASELINE_FORMAT = 1
"""Version of the ``.npz`` layout written by :meth:`SynchronousBaseline.save`."""

MAX_SPEED_MISMATCH = 0.05
"""Largest relative difference of the shaft speed from the baseline's (5 %): beyond, the
excitation of the structure differs and so does the pattern (record a baseline per speed)."""


@dataclass(frozen=True, eq=False)
class ShaftBaseline:
    """The averages of one shaft in a healthy record.

    Attributes
    ----------
    raw_mean : numpy.ndarray
        ``(P,)`` raw TSA, m/s^2 (bins of :class:`~.tsa.AngleBinner`).
    raw_order_variance : numpy.ndarray
        ``(P // 2 + 1,)`` variance of each order's amplitude in ``rfft(raw_mean)``.
    raw_revolutions : int
        Revolutions in the raw TSA.
    envelope_mean : numpy.ndarray
        ``(B, Q)`` squared-envelope averages of the ``B`` bands, (m/s^2)^2.
    envelope_rev_variance : numpy.ndarray
        ``(B, Q)`` their variances over revolutions.
    envelope_revolutions : int
        Revolutions in the envelope averages.
    """

    raw_mean: np.ndarray
    raw_order_variance: np.ndarray
    raw_revolutions: int
    envelope_mean: np.ndarray
    envelope_rev_variance: np.ndarray
    envelope_revolutions: int


@dataclass(frozen=True, eq=False)
class SynchronousBaseline:
    """Healthy reference of both shafts (see the module docstring).

    Attributes
    ----------
    fs_hz : float
        Sample rate, Hz.
    shaft_hz : float
        Pinion rotation frequency of the healthy record, Hz.
    teeth_pinion, teeth_gear : int
        Tooth counts.
    bands_hz : numpy.ndarray
        ``(B, 2)`` edges of the envelope bands, Hz.
    angle_source : {'speed', 'mesh_phase'}
        How the shaft angle was counted (an average smears differently with each).
    integration_s : float
        Signal time averaged, s.
    pinion, gear : ShaftBaseline
        The averages of each shaft.
    """

    fs_hz: float
    shaft_hz: float
    teeth_pinion: int
    teeth_gear: int
    bands_hz: np.ndarray
    angle_source: Literal['speed', 'mesh_phase']
    integration_s: float
    pinion: ShaftBaseline
    gear: ShaftBaseline

    def shaft(self, name: Literal['pinion', 'gear']) -> ShaftBaseline:
        """The baseline of the named shaft."""
        return self.pinion if name == 'pinion' else self.gear

    def check_matches(self, fs_hz: float, shaft_hz: float, teeth: tuple[int, int],
                      bands_hz: list[tuple[float, float]], raw_bins: tuple[int, int],
                      envelope_bins: tuple[int, int], angle_source: str) -> None:
        """Raise :class:`DiagnosisError` naming what differs from the current averages."""
        def bad(what: str, ours: object, theirs: object) -> DiagnosisError:
            return DiagnosisError(f'baseline {what} is {ours}, the signal has {theirs}: '
                                  'record a baseline of this machine at this speed')

        if not math.isclose(self.fs_hz, fs_hz, rel_tol=1e-9):
            raise bad('fs_hz', f'{self.fs_hz:g}', f'{fs_hz:g}')
        if self.angle_source != angle_source:
            raise bad('angle_source', repr(self.angle_source), repr(angle_source))
        if (self.teeth_pinion, self.teeth_gear) != tuple(teeth):
            raise bad('teeth (pinion, gear)', (self.teeth_pinion, self.teeth_gear), teeth)
        mismatch = abs(shaft_hz - self.shaft_hz) / self.shaft_hz
        if mismatch > MAX_SPEED_MISMATCH:
            raise bad('shaft_hz', f'{self.shaft_hz:.4g}',
                      f'{shaft_hz:.4g} ({100 * mismatch:.1f} % off, at most '
                      f'{100 * MAX_SPEED_MISMATCH:g} %)')
        if self.bands_hz.shape != (len(bands_hz), 2) or not np.allclose(
                self.bands_hz, np.asarray(bands_hz, dtype=np.float64), rtol=1e-9):
            raise bad('bands', f'{len(self.bands_hz)} bands', f'{len(bands_hz)} other bands')
        for i, name in enumerate(('pinion', 'gear')):
            b = self.shaft(name)  # type: ignore[arg-type]
            p, q = int(raw_bins[i]), int(envelope_bins[i])
            if b.raw_mean.shape[0] != p or b.envelope_mean.shape[1] != q:
                raise bad(f'{name} bins (raw, envelope)',
                          (b.raw_mean.shape[0], b.envelope_mean.shape[1]), (p, q))

    def save(self, path: str | Path) -> Path:
        """Write the baseline as ``.npz`` (the suffix is added if missing); return the path.

        The file is written whole or not at all: beside the target, then renamed over it, so
        a node that reads the path (:class:`gear_diag_node.streaming.BaselineFiles`) never
        sees a half-written file, and an old baseline stays until the new one is complete.
        """
        out = Path(path)
        if out.suffix != '.npz':
            out = out.with_name(out.name + '.npz')
        arrays: dict[str, np.ndarray] = {
            'format': np.array(BASELINE_FORMAT),
            'fs_hz': np.array(self.fs_hz), 'shaft_hz': np.array(self.shaft_hz),
            'teeth': np.array([self.teeth_pinion, self.teeth_gear]),
            'bands_hz': self.bands_hz, 'integration_s': np.array(self.integration_s),
            'angle_source': np.array(self.angle_source)}
        for name in ('pinion', 'gear'):
            b = self.shaft(name)  # type: ignore[arg-type]
            arrays.update({
                f'{name}_raw_mean': b.raw_mean,
                f'{name}_raw_order_variance': b.raw_order_variance,
                f'{name}_raw_revolutions': np.array(b.raw_revolutions),
                f'{name}_envelope_mean': b.envelope_mean,
                f'{name}_envelope_rev_variance': b.envelope_rev_variance,
                f'{name}_envelope_revolutions': np.array(b.envelope_revolutions)})
        out.parent.mkdir(parents=True, exist_ok=True)
        partial = out.with_name(f'.{out.name}.partial-{os.getpid()}')
        try:
            with partial.open('wb') as f:
                np.savez_compressed(f, **arrays)
            partial.replace(out)
        except BaseException:
            partial.unlink(missing_ok=True)
            raise
        return out


def load(path: str | Path) -> SynchronousBaseline:
    """Read a baseline written by :meth:`SynchronousBaseline.save`.

    Raises
    ------
    DiagnosisError
        The file is missing, not a baseline, of another format version, or a field has the
        wrong shape or is not finite (the message names the field).
    """
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as data:
            fields = {k: np.asarray(data[k]) for k in data.files}
    except FileNotFoundError:
        msg = f'baseline {p}: no such file'
        raise DiagnosisError(msg) from None
    except (OSError, ValueError) as exc:
        msg = f'baseline {p}: not an .npz baseline ({exc})'
        raise DiagnosisError(msg) from None

    def field(name: str, ndim: int) -> np.ndarray:
        if name not in fields:
            msg = f'baseline {p}: field {name!r} is missing'
            raise DiagnosisError(msg)
        v = fields[name]
        if v.ndim != ndim or v.dtype.kind not in 'fiu' or not np.all(np.isfinite(v)):
            msg = (f'baseline {p}: field {name!r} must be a finite {ndim}-D number array, '
                   f'got shape {v.shape} of {v.dtype}')
            raise DiagnosisError(msg)
        return v

    version = int(field('format', 0))
    if version != BASELINE_FORMAT:
        msg = f'baseline {p}: format {version}, this version reads {BASELINE_FORMAT}'
        raise DiagnosisError(msg)
    teeth = field('teeth', 1)
    bands = field('bands_hz', 2).astype(np.float64)
    if teeth.shape != (2,) or bands.shape[1:] != (2,):
        msg = f'baseline {p}: teeth must be (2,) and bands_hz (B, 2)'
        raise DiagnosisError(msg)
    fs, speed = float(field('fs_hz', 0)), float(field('shaft_hz', 0))
    if not (fs > 0 and speed > 0):
        msg = f'baseline {p}: fs_hz={fs:g} and shaft_hz={speed:g} must be positive'
        raise DiagnosisError(msg)
    source = str(fields.get('angle_source', ''))
    if source not in ('speed', 'mesh_phase'):
        msg = f"baseline {p}: field 'angle_source' must be 'speed' or 'mesh_phase', got {source!r}"
        raise DiagnosisError(msg)
    shafts = []
    for name in ('pinion', 'gear'):
        raw = field(f'{name}_raw_mean', 1).astype(np.float64)
        order_var = field(f'{name}_raw_order_variance', 1).astype(np.float64)
        env = field(f'{name}_envelope_mean', 2).astype(np.float64)
        env_var = field(f'{name}_envelope_rev_variance', 2).astype(np.float64)
        revs = (int(field(f'{name}_raw_revolutions', 0)),
                int(field(f'{name}_envelope_revolutions', 0)))
        if (order_var.shape != (raw.shape[0] // 2 + 1,) or env.shape[0] != bands.shape[0]
                or env_var.shape != env.shape or min(revs) < 2
                or float(env.min(initial=0.0)) < 0.0):
            msg = (f'baseline {p}: the {name} averages are inconsistent (shapes {raw.shape}, '
                   f'{order_var.shape}, {env.shape}, {env_var.shape}; revolutions {revs})')
            raise DiagnosisError(msg)
        shafts.append(ShaftBaseline(raw, order_var, revs[0], env, env_var, revs[1]))
    return SynchronousBaseline(fs_hz=fs, shaft_hz=speed, teeth_pinion=int(teeth[0]),
                               teeth_gear=int(teeth[1]), bands_hz=bands,
                               angle_source=source,  # type: ignore[arg-type]
                               integration_s=float(field('integration_s', 0)),
                               pinion=shafts[0], gear=shafts[1])


def align_shift(current: np.ndarray, reference: np.ndarray, *,
                orders: np.ndarray | None = None) -> float:
    """Circular shift ``s`` (fractional bins) that brings ``reference`` closest to ``current``.

    The maximum of the circular cross-correlation of the two raw TSAs (means removed): the
    best whole bin, then refined between its neighbours on a grid of 1/32 bin and a parabola
    through the best three points, the correlation at a fractional shift being the
    band-limited (Fourier) interpolation of the averages. The mesh-periodic part correlates
    equally at every whole pitch; the tooth-to-tooth pattern (what the baseline is for) picks
    the tooth. The sub-bin part matters: a pattern shifted by ``d`` bins leaves ``2 pi m d / P``
    of itself at order ``m`` in the difference.

    Parameters
    ----------
    current, reference : numpy.ndarray
        ``(P,)`` averages over the same bins.
    orders : numpy.ndarray, optional
        ``(P // 2 + 1,)`` bool: the orders to match (default all). The detectors test the
        tooth-to-tooth pattern, not the mesh harmonics: matching the whole TSA lets the mesh
        harmonics, whose phase moves a little with load, pull the shift by 0.01-0.02 pitch
        on a measured record, and the pattern then cancels only in part.

    Returns
    -------
    float
        ``s`` in ``[0, P)``.
    """
    a = np.asarray(current, dtype=np.float64)
    b = np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1 or a.shape[0] < 4:
        msg = f'current {a.shape} and reference {b.shape} must be the same 1-D bins (>= 4)'
        raise DiagnosisError(msg)
    p = a.shape[0]
    cross = np.fft.rfft(a - a.mean()) * np.conj(np.fft.rfft(b - b.mean()))
    if orders is not None:
        cross = np.where(np.asarray(orders, dtype=bool), cross, 0.0)
    whole = int(np.argmax(np.fft.irfft(cross, p)))
    k = np.arange(cross.shape[0])
    weight = np.where((k == 0) | (2 * k == p), 1.0, 2.0)
    grid = whole + np.linspace(-1.0, 1.0, 65)
    corr = (weight * cross * np.exp(2j * np.pi * np.outer(grid, k) / p)).real.sum(axis=1)
    i = int(np.clip(np.argmax(corr), 1, grid.shape[0] - 2))
    y0, y1, y2 = corr[i - 1], corr[i], corr[i + 1]
    curve = y0 - 2.0 * y1 + y2
    offset = 0.5 * (y0 - y2) / curve if curve < 0 else 0.0
    step = grid[1] - grid[0]
    return float((grid[i] + float(np.clip(offset, -1.0, 1.0)) * step) % p)


def rotate(values: np.ndarray, shift_bins: float) -> np.ndarray:
    """``values`` over the revolution (last axis) turned by ``shift_bins`` (fractional).

    The band-limited circular shift (``np.roll`` for whole bins): every order ``k`` of the
    last axis times ``exp(-2 pi i k s / P)``; the Nyquist order, whose phase is not defined
    for a real signal, is scaled by ``cos(pi s)``.
    """
    x = np.asarray(values, dtype=np.float64)
    p = x.shape[-1]
    spec = np.fft.rfft(x, axis=-1)
    k = np.arange(spec.shape[-1])
    phase = np.exp(-2j * np.pi * k * shift_bins / p)
    if p % 2 == 0:
        phase[-1] = math.cos(math.pi * shift_bins)
    return np.fft.irfft(spec * phase, p, axis=-1)
