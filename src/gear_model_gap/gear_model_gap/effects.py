"""The effect library: physical extensions of the gear model, each with few parameters.

Every effect has a stable id, a physical definition, parameters with units and physical
bounds, and starting points for its fit. Two kinds:

* **output** effects act between the mesh and the sensor and are applied to a simulated
  record analytically (no new simulation): ``speed_fluctuation``, ``eccentricity``,
  ``transfer_path``, ``noise_floor`` (applied in that order: the mesh motion is modulated,
  then carried to the sensor, then measured with noise);
* **dynamic** effects change the model itself and need a new simulation:
  ``transmission_error``, ``extra_spall``, ``bearing_stiffness``, ``mesh_damping``.

==================  ==========================================================================
id                  definition (parameters)
==================  ==========================================================================
transfer_path       one structural mode between mesh and sensor:
                    H(f) = 1 + g 2 j zeta r / (1 - r^2 + 2 j zeta r), r = f / f_n, so
                    |H(f_n)| = 1 + g (f_n Hz, zeta, gain g). Another mode is a second step.
noise_floor         additive Gaussian background / sensor noise, PSD proportional to
                    (f / f_0)^(s / 3.01) (s dB per octave, f_0 the geometric centre of
                    0.5 f_m .. 0.45 fs), standard deviation ``level`` x RMS of the model
transmission_error  Eq. 13 amplitude scaled by ``te_scale`` plus 2x and 3x harmonics of the
                    static transmission error (m), :mod:`gear_sim_node.model.
                    effects_te_harmonics`
eccentricity        an eccentric wheel on the pinion or the gear shaft (named in ``shaft``):
                    its centre moves radially by e cos(psi) and tangentially by e sin(psi),
                    psi = 2 pi f_shaft t + phi. The radial part modulates the mesh load
                    (amplitude, depth m), the tangential part the mesh timing (phase, index
                    beta = 2 pi e / p_b rad at the mesh frequency, p_b the base pitch):
                    y(t) = x(t + beta sin(psi) / (2 pi f_m)) (1 + m cos(psi)), beta >= 0
                    (the features add the two sidebands of a line, so they do not see the
                    sense of rotation, the sign of beta) (McFadden 1986: AM and PM of the
                    mesh)
speed_fluctuation   periodic speed variation omega = omega_0 (1 + eps cos(2 pi f_v t + phi)):
                    the record is resampled at the warped time t + eps (sin(2 pi f_v t +
                    phi) - sin phi) / (2 pi f_v) and its amplitude follows the speed as
                    (omega / omega_0)^n (f_v Hz, eps, n, phase; n = 2 for a pattern fixed
                    to the shaft angle below the structure's resonances)
extra_spall         a circular spall (Eqs. 8-10) on a pinion tooth the model does not have:
                    variant ``next`` or ``+k`` teeth from the model's first spall (k up to
                    half the teeth; a healthy model: ``next``, any tooth is alike), radius m
                    fitted on a healthy model, else the model's spall geometry
bearing_stiffness   both bearing stiffnesses times ``scale`` (Table 1: 3.5e9 N/m)
mesh_damping        mesh damping ratio zeta_m of c_m = 2 zeta_m sqrt(k_m m_e)
==================  ==========================================================================

References: McFadden, P. D. (1986), Detecting fatigue cracks in gears by amplitude and phase
demodulation of the meshing vibration, J. Vib. Acoust. 108: 165-170 (AM / PM of the mesh);
Randall, R. B. (1982), A new method of modeling gear faults, J. Mech. Design 104: 259-267.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from gear_model_gap.features import spline_reader
from gear_sim_node.model import SimConfig

__all__ = ['EFFECTS', 'EFFECT_IDS', 'Effect', 'EffectContext', 'ParamSpec', 'effect_by_id',
           'warped_reader']


@dataclass(frozen=True)
class ParamSpec:
    """One fitted parameter: name (SI unit in the name), bounds, log or linear scale."""

    name: str
    lower: float
    upper: float
    log: bool = True


@dataclass(frozen=True, eq=False)
class EffectContext:
    """What the effects need to know about the rig and the measurement."""

    fs_hz: float
    pinion_hz: float
    gear_hz: float
    mesh_hz: float
    base: SimConfig
    pm_peak_hz: float
    pm_peak_rad: float = 0.0
    """A speed-like phase-modulation line of the record (frequency Hz, 1x index rad), or 0."""
    pm_peak_phase_rad: float = 0.0
    """The phase of the speed that line implies, rad, t from the record's first sample."""
    pm_full_index_rad: float = 0.0
    """That line's 1x index where two mesh harmonics read it alike at the top (read in full,
    not low), rad; else 0."""
    pm_sine_fit: tuple[float, ...] = ()
    """(frequency Hz, 1x index rad, phase rad) of that line read by a least-squares sinusoid
    where the record holds only a few of its cycles (:attr:`~gear_model_gap.features.
    PhaseModulationLine.sine_fit`); else empty."""
    shaft_modulation: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    """Per shaft, (depth, 1x mesh phase-modulation index rad) pairs the record's excess over
    the plain model reads at that shaft's rate (:func:`~gear_model_gap.workflow.
    shaft_modulation_starts`); the eccentricity starts there too."""
    seed: int = 12345

    def white(self, n: int) -> np.ndarray:
        """Unit white noise of length ``n``, the same on every call (a smooth fit)."""
        return np.random.default_rng(self.seed).standard_normal(n)


Bounds = Callable[[EffectContext], Sequence[ParamSpec]]
Starts = Callable[[EffectContext, dict[str, float]], list[tuple[float, ...]]]


@dataclass(frozen=True, eq=False)
class Effect:
    """One effect of the library.

    Attributes
    ----------
    id : str
        Stable id (report and JSON key).
    description : str
        Physics in one line.
    kind : {'output', 'dynamic'}
        Applied to a simulated record, or a change of the simulated model.
    order : int
        Position among the output effects (signal chain order).
    params : callable
        ``ctx -> ParamSpec list``.
    starts : callable
        ``(ctx, gap by feature) -> starting points``.
    apply_signal : callable or None
        ``(x, params, ctx) -> x`` for output effects.
    apply_config : callable or None
        ``(config, params, ctx) -> config`` for dynamic effects.
    variant : str
        Discrete choice fixed for this entry (the shaft of an eccentricity).
    repeatable : bool
        May be added more than once (another structural mode).
    affine_basis : callable or None
        For a dynamic effect the model is linear in: ``ctx -> reference value of each
        parameter``. The record at ``p`` is then ``x(0) + sum_i (p_i / r_i) (x(r_i e_i) -
        x(0))``, from ``1 + len(p)`` simulations shared by every trial (the evaluator checks
        the superposition once against a direct simulation and falls back to simulating).
    """

    id: str
    description: str
    kind: str
    order: int
    params: Bounds
    starts: Starts
    apply_signal: Callable[[np.ndarray, tuple[float, ...], EffectContext], np.ndarray] | None
    apply_config: Callable[[SimConfig, tuple[float, ...], EffectContext], SimConfig] | None
    variant: str = ''
    repeatable: bool = False
    affine_basis: Callable[[EffectContext], tuple[float, ...]] | None = None

    @property
    def key(self) -> str:
        """Id plus variant (unique in :data:`EFFECTS`)."""
        return f'{self.id}:{self.variant}' if self.variant else self.id


# --- output effects ----------------------------------------------------------------------

def _tp_params(ctx: EffectContext) -> list[ParamSpec]:
    return [ParamSpec('natural_hz', 0.5 * ctx.mesh_hz, 0.45 * ctx.fs_hz),
            ParamSpec('damping_ratio', 0.005, 0.3), ParamSpec('gain', 0.05, 200.0)]


def _tp_apply(x: np.ndarray, p: tuple[float, ...], ctx: EffectContext) -> np.ndarray:
    fn, zeta, g = p
    spec = np.fft.rfft(x)
    r = np.fft.rfftfreq(x.size, 1.0 / ctx.fs_hz) / fn
    h = 1.0 + g * (2j * zeta * r) / (1.0 - r * r + 2j * zeta * r)
    return np.fft.irfft(spec * h, x.size)


def _band_centres(gap: dict[str, float], prefix: str) -> list[tuple[int, float]]:
    return sorted(((int(k.split('_')[1]), v) for k, v in gap.items()
                   if k.startswith(prefix)), key=lambda kv: kv[0])


def _tp_gain(lift_db: float, median_db: float) -> float:
    """Starting gain of a mode from how far it lifts a level above the median one (dB)."""
    return min(max(10.0 ** (max(lift_db - median_db, 1.0) / 20.0) - 1.0, 0.1), 100.0)


def _tp_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    # gap = measured - model: a mode lifts the bands around it above the others (levels are
    # re the mesh lines, which the mode lifts too, so the lift is taken re the median band).
    # Start at the 3 bands most lifted, the gain from the lift; and where the mesh lines are
    # lifted most (_tp_line_starts): the band levels also move with what an earlier step
    # left (study case 150: a spall's impulses lift the bands of 4.8 kHz, where the fit then
    # stayed, gap 10.4 -> 6.1, while the mode at 5.7 kHz lifts the 7th mesh harmonic; from
    # the line start it closes to 0.4).
    edges = np.geomspace(0.5 * ctx.mesh_hz, 0.45 * ctx.fs_hz, 17)
    bands = _band_centres(gap, 'bandmean_')
    if not bands:
        return _tp_line_starts(ctx, gap)
    median = float(np.median([v for _, v in bands]))
    out = _tp_line_starts(ctx, gap)
    for rank, (k, lift) in enumerate(sorted(bands, key=lambda kv: -kv[1])[:3]):
        # Across the most lifted band (bands are 27 % wide) five frequencies, else its centre.
        for u in (np.linspace(0.1, 0.9, 5) if rank == 0 else (0.5,)):
            fc = edges[k] * (edges[k + 1] / edges[k]) ** u
            out.append((float(fc), 0.05, _tp_gain(lift, median)))
    return out


def _tp_line_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    """Starting points of a transfer path from the mesh lines alone.

    Used when the bands are not compared (content not locked to the shafts moves them): at
    the 3 harmonics most lifted re the median line, and halfway to each neighbour of the
    first, the gain from the lift.
    """
    lines = [(int(k[len('line_h'):]), v) for k, v in gap.items() if k.startswith('line_h')]
    if not lines:
        return []
    median = float(np.median([v for _, v in lines]))
    out = []
    for rank, (h, lift) in enumerate(sorted(lines, key=lambda kv: -kv[1])[:3]):
        for u in ((-0.5, 0.0, 0.5) if rank == 0 else (0.0,)):
            out.append((float((h + u) * ctx.mesh_hz), 0.05, _tp_gain(lift, median)))
    return out


def _noise_params(ctx: EffectContext) -> list[ParamSpec]:
    return [ParamSpec('level', 1e-5, 30.0), ParamSpec('slope_db_per_octave', -12.0, 6.0,
                                                      log=False)]


def _noise_apply(x: np.ndarray, p: tuple[float, ...], ctx: EffectContext) -> np.ndarray:
    level, slope = p
    w = np.fft.rfft(ctx.white(x.size))
    f = np.fft.rfftfreq(x.size, 1.0 / ctx.fs_hz)
    f0 = math.sqrt(0.5 * ctx.mesh_hz * 0.45 * ctx.fs_hz)
    fc = np.maximum(f, 0.5 * ctx.mesh_hz)
    n = np.fft.irfft(w * (fc / f0) ** (slope / (20.0 * math.log10(2.0))), x.size)
    n *= level * float(np.std(x)) / max(float(np.std(n)), 1e-300)
    return x + n


def _noise_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    floor_gap = max((v for k, v in gap.items() if k.startswith('bandmed_')), default=0.0)
    # A floor lifted by D dB over most of the band needs noise of roughly that size.
    del floor_gap
    return [(1e-3, 0.0), (1e-2, 0.0), (1e-1, 0.0), (1.0, 0.0), (0.1, -6.0)]


#: Largest mesh phase-modulation index of an eccentricity, rad (a tangential run-out of 8 %
#: of the base pitch).
ECC_MAX_PM_RAD = 0.5
#: Starting mesh phase-modulation indices of an eccentricity fit, rad.
ECC_START_PM_RAD = (0.0, 0.05, 0.12, 0.25)


def _ecc_params(ctx: EffectContext) -> list[ParamSpec]:
    specs = [ParamSpec('depth', 1e-3, 1.0),
             ParamSpec('pm_index_rad', 0.0, ECC_MAX_PM_RAD, log=False)]
    # The phase re the teeth matters only when a spall breaks the symmetry of the teeth.
    if ctx.base.spalled_teeth:
        specs.append(ParamSpec('phase_rad', -math.pi, math.pi, log=False))
    return specs


#: Upsampling before the quintic spline that reads a record at warped times
#: (:func:`warped_reader`: error -96 dB re a simulated record at 1500 and 4500 rpm).
READ_UPSAMPLING = 2


def warped_reader(x: np.ndarray, up: int = READ_UPSAMPLING
                  ) -> Callable[[np.ndarray], np.ndarray]:
    """A function reading ``x`` at fractional sample positions, band-limited, for a time warp.

    The record and its mirror image (an even extension: no jump where the FFT's periodic
    extension joins its ends) upsampled by ``up`` through the FFT, then a quintic spline
    through the upsampled record's first half. Read at the warped times of an eccentric
    wheel (simulated records at 1500 and 4500 rpm, index 0.1 rad), it errs by -96 dB re the
    signal, against -63 dB for :func:`~gear_model_gap.features.band_limited_reader` (a
    polyphase filter, whose passband ripple and transition band limit it whatever the
    spline: x4, quintic, -63 dB); on pure tones, -115 dB at 12 kHz and -74 dB at 24 kHz,
    against -66 and -46 dB. That error had been 30 dB above what the wheel puts at pinion
    orders 2 and 3 of a noise-free record's envelope, and the fit could not close the gap
    (model-gap study cases 27 and 67, 4500 rpm). Positions outside the record are clipped.
    """
    mirrored = np.concatenate([np.asarray(x, dtype=np.float64), x[::-1]])
    return spline_reader(scipy.signal.resample(mirrored, mirrored.size * up)[:x.size * up], up,
                         5)


#: Band-limited readers of the last records read (a fit reads one record at many trial
#: parameters: the upsampling and the spline are built once, not per trial). Each entry holds
#: its record, so the identity test cannot match a new array at a reused address.
_READERS: list[tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]] = []
_READERS_KEPT = 4


def _read_at(x: np.ndarray, fs_hz: float, tau_s: np.ndarray) -> np.ndarray:
    """The record read at the times ``tau_s`` (s from its first sample), band-limited.

    The records passed are never written to afterwards (every effect returns a new array), so
    a reader built for the same array object reads the same samples.
    """
    reader = next((read for record, read in _READERS if record is x), None)
    if reader is None:
        reader = warped_reader(x)
        _READERS.insert(0, (x, reader))
        del _READERS[_READERS_KEPT:]
    return reader(tau_s * fs_hz)


def _ecc_apply(shaft: str):
    def apply(x: np.ndarray, p: tuple[float, ...], ctx: EffectContext) -> np.ndarray:
        f = ctx.pinion_hz if shaft == 'pinion' else ctx.gear_hz
        t = np.arange(x.size) / ctx.fs_hz
        depth, beta = p[0], p[1]
        psi = 2.0 * math.pi * f * t + (p[2] if len(p) > 2 else 0.0)
        if beta:
            x = _read_at(x, ctx.fs_hz, t + beta * np.sin(psi) / (2.0 * math.pi * ctx.mesh_hz))
        return x * (1.0 + depth * np.cos(psi))
    return apply


def _ecc_starts(shaft: str) -> Starts:
    def starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
        s = 'p' if shaft == 'pinion' else 'g'
        lift = max(gap.get(f'sb_{s}1_h1', 0.0), 0.0)
        m_lift = min(0.03 * 10.0 ** (lift / 40.0), 0.9)
        phases = (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi) if ctx.base.spalled_teeth \
            else (None,)
        # The features see the phase modulation through its sidebands' power, even in the
        # index (both senses alike): at beta = 0 their derivative in beta is zero, so a fit
        # started there never leaves it. The starts cover the index's range instead.
        pairs = [(m, b) for m in (0.03, 0.3, m_lift) for b in ECC_START_PM_RAD]
        # The valleys of the index are a few hundredths of a radian wide (study case 152:
        # gap 3.3 at the hidden 0.18, 18 at 0.14 and 22 at 0.22), narrower than that grid:
        # the index the record's demodulated mesh harmonic reads is a start too.
        for m_read, b_read in ctx.shaft_modulation.get(shaft, ()):
            pairs += [(m, min(b_read, ECC_MAX_PM_RAD)) for m in (m_read, m_lift) if m > 0]
        pairs = list(dict.fromkeys(pairs))
        return [pair if ph is None else (*pair, ph) for pair in pairs for ph in phases]
    return starts


#: Range of the speed exponent n of a speed fluctuation's amplitude, (omega / omega_0)^n.
SPEED_EXPONENT_RANGE = (-4.0, 4.0)
#: Its starting value: a vibration pattern fixed to the shaft angle, read at a varying
#: speed, has an acceleration proportional to the speed squared.
SPEED_EXPONENT_KINEMATIC = 2.0
#: Depths of a speed fluctuation's starting points, as multiples of the depth the
#: phase-modulation line reads. The reading is never high and up to ~25x low for a
#: modulation deeper than the tracker's pass band (:func:`~gear_model_gap.features.
#: phase_modulation_line`); the step, 1.25, is finer than the depth's valleys, whose
#: relative width is about 1 / (k beta_1) at mesh harmonic k (study case 116: beta_1 2 rad,
#: the line read 2.4x low, and the fit from the old four starts stayed in a valley that
#: left a gap of 10.5 and an eccentricity to fill it; from the right valley, 1.0).
SPEED_START_DEPTH_FACTORS = tuple(1.25 ** k for k in range(15))
#: The same where several harmonics read the index alike, so it is not read low: about
#: the reading only (study case 155: from the wide grid, a 1.9 % fluctuation beside a soft
#: bearing was fitted at 9 %, which took the bearing's share of the gap, and an
#: eccentricity and a mesh damping were named instead of the bearing).
SPEED_START_DEPTH_FACTORS_READ = (0.8, 1.0, 1.25)


def _speed_params(ctx: EffectContext) -> list[ParamSpec]:
    return [ParamSpec('frequency_hz', 0.2, 0.45 * ctx.mesh_hz), ParamSpec('depth', 1e-5, 0.1),
            ParamSpec('speed_exponent', *SPEED_EXPONENT_RANGE, log=False),
            ParamSpec('phase_rad', -2.0 * math.pi, 2.0 * math.pi, log=False)]


def _speed_apply(x: np.ndarray, p: tuple[float, ...], ctx: EffectContext) -> np.ndarray:
    """The steady record at the angle a fluctuating speed reaches, scaled by (omega/omega_0)^n.

    Speed omega_0 (1 + eps cos(2 pi f_v t + phi)), angle theta(t) = omega_0 (t + eps
    (sin(2 pi f_v t + phi) - sin phi) / (2 pi f_v)): the steady record is read at the time
    where the steady machine had that angle (band-limited, :func:`_read_at`). The phase
    phi matters because a record holds a fraction of a cycle beyond its whole ones (a
    hidden phase of 2.87 rad at 3.78 Hz, fitted at 0, left a gap of 5.4 and an eccentricity
    to fill it; 1.2 at 0 rad). A vibration pattern s fixed to the angle has the
    acceleration s'' omega^2 + s' d omega / dt: its first term is the steady record times
    (omega / omega_0)^2, the second smaller by eps f_v / (k f_m) at mesh harmonic k (below
    1e-3 here) and left out. Where the mesh harmonics sweep across the structure's resonances
    the amplitude follows the speed otherwise (the simulator's own RMS goes as omega^-1.9 at
    1500 rpm, omega^0 at 3000, omega^-2.3 at 4500 rpm), so the exponent n is fitted,
    starting at the kinematic 2.
    """
    fv, eps, exponent, phi = p
    t = np.arange(x.size) / ctx.fs_hz
    arg = 2.0 * math.pi * fv * t + phi
    tau = t + eps * (np.sin(arg) - math.sin(phi)) / (2.0 * math.pi * fv)
    return _read_at(x, ctx.fs_hz, tau) * (1.0 + eps * np.cos(arg)) ** exponent


def _speed_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    """Start at the measured speed-like phase-modulation line, and only there.

    ``pm_peak_hz`` is 0 unless the record holds a phase-modulation line whose index grows
    with the mesh harmonic (:func:`~gear_model_gap.features.phase_modulation_line`): without
    one, a speed fluctuation is not a candidate, so it cannot absorb broadband or
    non-synchronous content that only its smearing imitates. The depths run from the one the
    line's index beta_1 implies, eps = beta_1 f_v / f_m, up by
    :data:`SPEED_START_DEPTH_FACTORS` (about the index read in full only,
    :data:`SPEED_START_DEPTH_FACTORS_READ`, when two harmonics read it alike), plus those
    of a phase modulation of std s at harmonic 1 (eps = sqrt(2) s f_v / f_m); the
    amplitude exponent starts at the kinematic 2 and, at the line's own depth, also at 0;
    the phase at the one the line's wobble has. Where the record holds only a few cycles of
    the line, the frequency, index and phase of its least-squares sinusoid
    (``pm_sine_fit``) are starts too, at :data:`SPEED_START_DEPTH_FACTORS_READ` about that
    index: the Hann peak is biased there (study case 108: a 0.50 Hz fluctuation peaks at
    1.63 Hz, where the fit stayed, gap 2.76 -> 1.24; from the sinusoid's 0.50 Hz it closes
    to the noise).
    """
    if ctx.pm_peak_hz <= 0:
        return []
    fv, phi = ctx.pm_peak_hz, ctx.pm_peak_phase_rad

    def depth(eps: float) -> float:  # within the fit's bounds
        return min(max(eps, 1.2e-5), 0.09)

    if ctx.pm_full_index_rad > 0:
        read = ctx.pm_full_index_rad * fv / ctx.mesh_hz
        eps = [k * read for k in SPEED_START_DEPTH_FACTORS_READ]
    else:
        read = ctx.pm_peak_rad * fv / ctx.mesh_hz
        eps = [k * read for k in SPEED_START_DEPTH_FACTORS]
    eps += [math.sqrt(2.0) * s * fv / ctx.mesh_hz for s in (0.05, 0.5)]
    starts = [(fv, depth(e), SPEED_EXPONENT_KINEMATIC, phi) for e in eps]
    if ctx.pm_sine_fit:
        f_s, beta_s, phi_s = ctx.pm_sine_fit
        starts += [(f_s, depth(k * beta_s * f_s / ctx.mesh_hz), SPEED_EXPONENT_KINEMATIC, phi_s)
                   for k in SPEED_START_DEPTH_FACTORS_READ]
    return [*dict.fromkeys(starts), (fv, depth(read), 0.0, phi)]


# --- dynamic effects ---------------------------------------------------------------------

def _te_params(ctx: EffectContext) -> list[ParamSpec]:
    return [ParamSpec('te_scale', 0.05, 20.0), ParamSpec('te_2x_m', 1e-9, 3e-5),
            ParamSpec('te_3x_m', 1e-9, 3e-5)]


def _te_apply(c: SimConfig, p: tuple[float, ...], ctx: EffectContext) -> SimConfig:
    pair = dataclasses.replace(c.pair, te_amplitude_m=c.pair.te_amplitude_m * p[0])
    ext = dataclasses.replace(c.extensions, te_harmonics_m=(float(p[1]), float(p[2])))
    return c.replace(pair=pair, extensions=ext)


def _te_reference(ctx: EffectContext) -> tuple[float, ...]:
    """The TE enters the mesh force linearly (Eq. 13: k_m (delta - e)): unit references."""
    a1 = max(ctx.base.pair.te_amplitude_m, 1e-7)
    return (1.0, a1, a1)


def _te_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    a1 = max(ctx.base.pair.te_amplitude_m, 1e-7)
    # A log grid about the model's own TE (each trial is a superposition, no simulation).
    return [(s, h * a1, h * a1) for s in (0.4, 0.7, 1.5, 2.5) for h in (0.1, 0.5)]


def _spall_params(ctx: EffectContext) -> list[ParamSpec]:
    # The model has one spall geometry for every tooth: with spalls already in the model the
    # extra one takes their geometry and only its tooth is chosen.
    if ctx.base.spalled_teeth:
        return []
    return [ParamSpec('radius_m', 1e-4, 4e-3)]


def _spall_apply(tooth_choice: str):
    def apply(c: SimConfig, p: tuple[float, ...], ctx: EffectContext) -> SimConfig:
        tooth = _extra_tooth(c, tooth_choice)
        # The extra pit keeps the model's depth and count; its radius is fitted when the
        # model has no spall of its own.
        spall = dataclasses.replace(c.spall, radius_m=float(p[0])) if p else c.spall
        return c.replace(spalled_teeth=(*c.spalled_teeth, tooth), spall=spall)
    return apply


#: Most teeth between the model's first spall and an extra one that are tried. Offsets k and
#: z - k give the same pattern shifted in time (every feature is shift-invariant), so
#: 1 .. z // 2 are distinct: all of them for a pinion of up to 33 teeth.
MAX_SPALL_OFFSET = 16


def spall_offset(variant: str) -> int:
    """Teeth from the model's first spall of an ``extra_spall`` variant ('next', '+k')."""
    return 1 if variant == 'next' else int(variant.lstrip('+'))


def _extra_tooth(c: SimConfig, choice: str) -> int:
    z = c.pair.pinion.teeth
    have = set(c.spalled_teeth)
    if not have:
        return 0
    first = min(have)
    offset = spall_offset(choice)
    for k in range(z):
        t = (first + offset + k) % z
        if t not in have:
            return t
    return first  # pragma: no cover - every tooth spalled


def _spall_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    if ctx.base.spalled_teeth:
        return [()]
    return [(0.5e-3,), (1.2e-3,)]


def _bearing_params(ctx: EffectContext) -> list[ParamSpec]:
    return [ParamSpec('scale', 0.02, 50.0)]


def _bearing_apply(c: SimConfig, p: tuple[float, ...], ctx: EffectContext) -> SimConfig:
    def scaled(g):
        b = dataclasses.replace(g.bearing, stiffness_n_per_m=min(
            max(g.bearing.stiffness_n_per_m * p[0], 1e5), 1e12))
        return dataclasses.replace(g, bearing=b)
    pair = dataclasses.replace(c.pair, pinion=scaled(c.pair.pinion), gear=scaled(c.pair.gear))
    return c.replace(pair=pair)


def _bearing_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    return [(0.2,), (5.0,)]


def _damping_params(ctx: EffectContext) -> list[ParamSpec]:
    return [ParamSpec('damping_ratio', 0.003, 0.6)]


def _damping_apply(c: SimConfig, p: tuple[float, ...], ctx: EffectContext) -> SimConfig:
    return c.replace(pair=dataclasses.replace(c.pair, mesh_damping_ratio=float(p[0])))


def _damping_starts(ctx: EffectContext, gap: dict[str, float]) -> list[tuple[float, ...]]:
    z = ctx.base.pair.mesh_damping_ratio
    return [(max(z / 3.0, 0.004),), (min(z * 2.5, 0.5),)]


EFFECTS: tuple[Effect, ...] = (
    Effect('transfer_path', 'a structural mode between mesh and sensor (frequency, damping, '
           'gain)', 'output', 2, _tp_params, _tp_starts, _tp_apply, None, repeatable=True),
    Effect('noise_floor', 'additive background / sensor noise (level re the model RMS, '
           'spectral slope)', 'output', 3, _noise_params, _noise_starts, _noise_apply, None),
    Effect('transmission_error', 'amplitude of the short-period transmission error and its '
           '2x, 3x harmonics', 'dynamic', 0, _te_params, _te_starts, None, _te_apply,
           affine_basis=_te_reference),
    Effect('eccentricity', 'once-per-revolution modulation by an eccentric pinion',
           'output', 1, _ecc_params, _ecc_starts('pinion'), _ecc_apply('pinion'), None,
           variant='pinion'),
    Effect('eccentricity', 'once-per-revolution modulation by an eccentric gear',
           'output', 1, _ecc_params, _ecc_starts('gear'), _ecc_apply('gear'), None,
           variant='gear'),
    Effect('speed_fluctuation', 'periodic speed variation (frequency, depth, amplitude '
           'exponent, phase)', 'output', 0,
           _speed_params, _speed_starts, _speed_apply, None),
    Effect('extra_spall', 'a spall on a pinion tooth the model does not have (next tooth)',
           'dynamic', 0, _spall_params, _spall_starts, None, _spall_apply('next'),
           variant='next'),
    *(Effect('extra_spall', f'a spall on a pinion tooth the model does not have ({k} teeth '
             'from its first spall)', 'dynamic', 0, _spall_params, _spall_starts, None,
             _spall_apply(f'+{k}'), variant=f'+{k}')
      for k in range(2, MAX_SPALL_OFFSET + 1)),
    Effect('bearing_stiffness', 'bearing stiffness of both shafts scaled', 'dynamic', 0,
           _bearing_params, _bearing_starts, None, _bearing_apply),
    Effect('mesh_damping', 'mesh damping ratio', 'dynamic', 0, _damping_params,
           _damping_starts, None, _damping_apply),
)

#: The stable effect ids, in library order.
EFFECT_IDS: tuple[str, ...] = tuple(dict.fromkeys(e.id for e in EFFECTS))


def effect_by_id(effect_id: str) -> tuple[Effect, ...]:
    """All entries (variants) of ``effect_id``; KeyError if unknown."""
    out = tuple(e for e in EFFECTS if e.id == effect_id)
    if not out:
        raise KeyError(effect_id)
    return out
