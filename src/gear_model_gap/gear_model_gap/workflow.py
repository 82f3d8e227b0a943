"""The model-gap workflow: which effect of the library the model lacks, fitted and scored.

1. The model (:mod:`.rig`) is simulated and both records are reduced to the features of
   :mod:`.features`. Per feature, z = (model - measured) / sqrt(e_m^2 + e_s^2 + r^2): the
   difference in units of its estimation noise (standard errors e of both records) plus a
   resolution r (:data:`RESOLUTION`), so deterministic features do not get infinite weight.
2. **The gap** is sqrt(mean z^2): unit-free; about 1 when the model explains the record to
   the noise of the features, larger by the factor the disagreement exceeds that noise.
3. Greedy forward selection: every effect of :mod:`.effects` not yet in the model is
   evaluated at its starting points; the best :data:`FULL_FITS`, and with each the other
   variants of its effect (the other shaft of an eccentricity), are fitted by least squares
   (``scipy.optimize.least_squares``, trust region, on z; an effect the model is linear in,
   the TE, by superposition of basis simulations, :meth:`_Evaluator._affine`) and scored
   with the Bayesian
   information criterion BIC = chi^2 + k ln n (chi^2 = sum z^2, n features, k parameters;
   Schwarz 1978), the chi^2 change divided by the overdispersion c-hat = chi^2 / (n - k)
   of the fitted model when that exceeds 1 (quasi-likelihood, Burnham & Anderson 2002):
   a misfit that stays far above the noise does not count as evidence for a small
   improvement. The best one is kept when it lowers this BIC by more than
   :data:`BIC_EVIDENCE` (strong evidence, Kass & Raftery 1995); otherwise, or once the gap
   is at the noise of the features (<= :data:`GAP_AT_NOISE`), the search stops.
   Once a second effect is in, the earlier ones are refitted with it (one backfitting
   cycle, :func:`_backfit`): forward selection fits each effect with the ones before it
   fixed, and the first one takes part of the others' signatures.
   Parameter uncertainties are the square roots of the diagonal of (J^T J)^-1 at the
   optimum, scaled by the reduced chi^2 when that exceeds 1.
   Two effects are candidates only where the record shows their signature: a speed
   fluctuation where a mesh-phase modulation line is read alike from every mesh harmonic
   and the strongest line is as spread as that index makes it
   (:func:`~gear_model_gap.features.phase_modulation_line`), a noise floor where the
   record holds more non-synchronous content than the current model and that excess is
   Gaussian (:func:`~gear_model_gap.features.nonsynchronous_excess`), and only at a level
   that adds no more than :data:`NOISE_FLOOR_EXCESS_RATIO` times that excess: otherwise
   their smearing or broadband fill would stand in for causes outside the library.
   When the record holds impulsive or tonal content not locked to the shafts (and no
   speed line), only the line views are compared, less the features that content moves
   beyond :data:`~gear_model_gap.features.CONTAMINATION_Z` noise units
   (:func:`~gear_model_gap.features.line_view_contamination`).
4. Features still off by more than :data:`UNEXPLAINED_Z` are reported as the unexplained
   residual with where they look (band, order, harmonic) and, for impulsive residuals, the
   part of the pinion revolution (the envelope profiles aligned by circular correlation);
   a non-Gaussian non-synchronous excess left by the final model comes first (impulsive:
   not locked to the shafts, as a bearing defect; tonal: a line, with its frequency).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from gear_model_gap.effects import EFFECTS, Effect, EffectContext, ParamSpec, spall_offset
from gear_model_gap.errors import ModelGapError
from gear_model_gap.features import (
    CONTAMINATION_Z,
    MIN_SHAFT_MODULATION,
    NONSYNCHRONOUS_LINE,
    FeatureSet,
    NonSynchronousExcess,
    PhaseModulationLine,
    ShaftModulation,
    compute_features,
    feature_spec,
    line_view_contamination,
    nonsynchronous_excess,
    phase_modulation_line,
    remove_nonsynchronous_lines,
    shaft_modulation,
)
from gear_model_gap.rig import RigModel
from gear_sim_node.model import ModelConfigError, ModelError, SimConfig, simulate

__all__ = ['BIC_EVIDENCE', 'RESOLUTION', 'GapResult', 'Step', 'run_model_gap',
           'shaft_modulation_starts']

#: Resolution of a feature added to its noise (unit of the feature, by view prefix).
RESOLUTION: dict[str, float] = {'line': 0.2, 'bandmean': 0.2, 'bandmed': 0.2, 'sb': 0.2,
                                'am': 0.01, 'pm': 0.01, 'env': 0.2, 'stat': 0.01}
#: BIC decrease an effect must bring (Kass & Raftery 1995: > 6 is strong evidence).
BIC_EVIDENCE = 6.0
#: Candidates fitted fully per step (the others are scored at their best starting point).
FULL_FITS = 2
#: One-parameter fits that simulate every trial (bearing stiffness, mesh damping, an extra
#: spall's radius on a healthy model; :func:`_fit_scalar`): grid points around the start
#: and their spacing (internal units: decades for a log parameter), extensions of the grid
#: when its best point is at an edge, and the tolerance of the refinement.
SCALAR_GRID = 7
SCALAR_STEP = 0.2
SCALAR_EXTENSIONS = 2
SCALAR_XATOL = 0.005
#: |z| above which a feature is unexplained.
UNEXPLAINED_Z = 3.0
#: Longest simulated record, s.
MAX_MODEL_S = 4.0
#: Simulated records kept (a study passes one cache to every case of a rig).
SIM_CACHE_SIZE = 160
#: Largest RMS error, re the record's RMS, of an affine effect's superposition against a
#: direct simulation (the model's own linearity holds to 1e-14).
AFFINE_TOLERANCE = 1e-6
#: Cycles of each :func:`_backfit_round` over the effects it refits by least squares.
BACKFIT_CYCLES = 2
#: Rounds of :func:`_backfit` at most, and the least relative chi^2 drop that earns another.
BACKFIT_ROUNDS = 4
BACKFIT_MIN_GAIN = 0.02
#: Gap at or below which the model is at the noise of the features.
GAP_AT_NOISE = 2.0
#: Views compared when the record holds non-Gaussian content not locked to the shafts: the
#: mesh lines and their shaft sidebands, each where that content moves it by no more than
#: ``CONTAMINATION_Z`` noise units (:func:`~gear_model_gap.features.line_view_contamination`).
SYNCHRONOUS_VIEWS = ('line', 'sb')
#: A fitted noise floor may add at most this many times the non-synchronous power that the
#: record holds beyond the model. Additive noise is all non-synchronous, and the excess of a
#: Gaussian noise is measured to a few per cent (the average over L periods keeps 1/L of it,
#: L >= NONSYNC_MIN_PERIODS): a floor that adds far more is the fit's way of filling a
#: spectrum that something synchronous (a modulation the model lacks) has reshaped.
NOISE_FLOOR_EXCESS_RATIO = 3.0


@dataclass(frozen=True)
class Step:
    """One effect added to the model.

    Attributes
    ----------
    effect : str
        Effect id.
    variant : str
        Discrete choice (the shaft of an eccentricity, the tooth of an extra spall).
    description : str
        Physics.
    params : dict
        Fitted values (SI names).
    uncertainty : dict
        One standard deviation of each fitted value.
    gap_before, gap_after : float
        The gap without and with the effect.
    score : float
        BIC decrease, overdispersion-corrected (positive: the effect is supported).
    bic : float
        Running BIC of the model with the effect (chi^2 of the plain model minus the
        scores).
    competitors : dict
        Score of the other candidates of this step (at their best start when not fitted).
    gap_fitted : float or None
        The gap with this effect fitted and the earlier ones as they were, when the earlier
        ones were then refitted (:func:`_backfit`; ``gap_after`` is the gap after that);
        None when nothing was refitted.
    refitted : tuple of str
        Keys of the earlier effects whose values this step's refit changed.

    ``params`` and ``uncertainty`` are the values of the final model: a later step's refit
    updates them; the gaps are those of the model as it was after this step.
    """

    effect: str
    variant: str
    description: str
    params: dict[str, float]
    uncertainty: dict[str, float]
    gap_before: float
    gap_after: float
    score: float
    bic: float
    competitors: dict[str, float] = field(default_factory=dict)
    gap_fitted: float | None = None
    refitted: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {'effect': self.effect, 'variant': self.variant,
                'description': self.description,
                'params': {k: float(v) for k, v in self.params.items()},
                'uncertainty': {k: float(v) for k, v in self.uncertainty.items()},
                'gap_before': float(self.gap_before), 'gap_after': float(self.gap_after),
                'gap_fitted': None if self.gap_fitted is None else float(self.gap_fitted),
                'refitted': list(self.refitted),
                'score': float(self.score), 'bic': float(self.bic),
                'competitors': {k: float(v) for k, v in self.competitors.items()}}


@dataclass(frozen=True, eq=False)
class GapResult:
    """Result of :func:`run_model_gap`.

    Attributes
    ----------
    gap_initial, gap_final : float
        The gap of the plain model and of the model with every step.
    steps : tuple of Step
        Effects in the order found.
    unexplained : tuple of dict
        Residuals no effect explains: ``feature``, ``z``, ``where``, ``view``.
    verdict : str
        One sentence.
    measured, initial, final : FeatureSet
        Features of the record, the plain model, the final model.
    z_initial, z_final : numpy.ndarray
        Per-feature z before and after.
    sources : tuple of str
        Where the model's values came from.
    simulations : int
        Simulations run.
    revolution : dict
        Part of the pinion revolution of the largest envelope residual (when unexplained).
    features_compared : int
        Features the gap is over (fitted and scored; all are reported). 0 when content
        not locked to the shafts takes over every line-view feature: nothing can then be
        named, and the gaps are 0 over no feature.
    moved_features : tuple of str
        Line-view features left out because content not locked to the shafts moves them
        beyond ``CONTAMINATION_Z`` noise units (empty unless that content was found).
    """

    gap_initial: float
    gap_final: float
    steps: tuple[Step, ...]
    unexplained: tuple[dict[str, object], ...]
    verdict: str
    measured: FeatureSet
    initial: FeatureSet
    final: FeatureSet
    z_initial: np.ndarray
    z_final: np.ndarray
    sources: tuple[str, ...]
    simulations: int
    revolution: dict[str, float] = field(default_factory=dict)
    stage_features: tuple[FeatureSet, ...] = ()
    features_compared: int = 0
    moved_features: tuple[str, ...] = ()

    @property
    def found(self) -> tuple[str, ...]:
        """Effect ids in the order found."""
        return tuple(s.effect for s in self.steps)

    def gap_text(self) -> str:
        """'initial -> final over N features', or why there is no gap."""
        if self.features_compared == 0:
            return 'none (no feature compared)'
        return (f'{self.gap_initial:.2f} -> {self.gap_final:.2f} over '
                f'{self.features_compared} features')

    def to_dict(self) -> dict[str, object]:
        """The report object (``report.json``, ``--json``)."""
        return {
            'gap_initial': float(self.gap_initial), 'gap_final': float(self.gap_final),
            'gap_definition': 'sqrt(mean over the compared features of z^2), z = (model - '
                              'measured) / sqrt(noise_measured^2 + noise_model^2 + '
                              'resolution^2); ~1 = at the noise of the features',
            'features_compared': int(self.features_compared),
            'moved_features': list(self.moved_features),
            'steps': [s.to_dict() for s in self.steps],
            'unexplained': [dict(u) for u in self.unexplained],
            'verdict': self.verdict,
            'revolution': dict(self.revolution),
            'sources': list(self.sources), 'simulations': int(self.simulations),
            'features': {n: {'measured': float(m), 'model_initial': float(a),
                             'model_final': float(b), 'z_initial': float(zi),
                             'z_final': float(zf), 'where': w}
                         for n, m, a, b, zi, zf, w in zip(
                             self.measured.names, self.measured.values, self.initial.values,
                             self.final.values, self.z_initial, self.z_final,
                             self.measured.where, strict=True)},
        }


@dataclass(frozen=True)
class _Applied:
    effect: Effect
    params: tuple[float, ...]


class _Evaluator:
    """Simulate (cached per configuration), apply output effects, compute z."""

    def __init__(self, measured: FeatureSet, ctx: EffectContext | None, spec, base: SimConfig,
                 sim_cache: dict[SimConfig, np.ndarray] | None) -> None:
        self.measured = measured
        self.ctx = ctx
        self.spec = spec
        self.base = base
        self.runs = 0
        self._sims: dict[SimConfig, np.ndarray] = {} if sim_cache is None else sim_cache
        self._bases: dict[tuple, tuple[np.ndarray, list[np.ndarray]] | None] = {}
        res = np.array([RESOLUTION[n.split('_')[0]] for n in measured.names])
        self._res2 = res * res
        self.mask = np.ones(len(measured.names), dtype=bool)
        self.n = len(measured.names)

    def compare_only(self, views: Sequence[str], exclude: np.ndarray | None = None) -> None:
        """Fit and score only the features of these views, less those ``exclude`` marks.

        ``exclude``: a boolean per feature. All features are still reported.
        """
        self.mask = np.array([n.split('_')[0] in views for n in self.measured.names])
        if exclude is not None:
            self.mask &= ~exclude
        self.n = int(np.count_nonzero(self.mask))

    def noise_units(self, feats: FeatureSet) -> np.ndarray:
        """The denominator of z for the model's ``feats``: each feature's noise unit."""
        return np.sqrt(self.measured.errors ** 2 + feats.errors ** 2 + self._res2)

    def record(self, config: SimConfig) -> np.ndarray:
        if config not in self._sims:
            if len(self._sims) >= SIM_CACHE_SIZE:
                self._sims.pop(next(iter(self._sims)))
            self._sims[config] = simulate(config).a_py
            self.runs += 1
        return self._sims[config]

    def signal(self, applied: Sequence[_Applied]) -> np.ndarray:
        config = self.dynamic_config(applied)
        # The first affine effect is applied last, by superposition on the other changes.
        affine = next((a for a in applied if a.effect.kind == 'dynamic'
                       and a.effect.affine_basis is not None), None)
        x = self.record(config) if affine is None else self._affine(config, affine)
        for a in sorted((a for a in applied if a.effect.kind == 'output'),
                        key=lambda a: a.effect.order):
            x = a.effect.apply_signal(x, a.params, self.ctx)
        return x

    def dynamic_config(self, applied: Sequence[_Applied]) -> SimConfig:
        """The model configuration of ``applied``'s dynamic effects but an affine one."""
        config = self.base
        affine = False
        for a in applied:
            if a.effect.kind != 'dynamic':
                continue
            if a.effect.affine_basis is not None and not affine:
                affine = True
            else:
                config = a.effect.apply_config(config, a.params, self.ctx)
        return config

    def affine_basis(self, config: SimConfig, a: _Applied
                     ) -> tuple[np.ndarray, list[np.ndarray]] | None:
        """(zero, deltas) of effect ``a`` on ``config``, None where superposition fails.

        Checked once against a direct simulation at ``a``'s parameters (the first asked for).
        """
        eff = a.effect
        ref = eff.affine_basis(self.ctx)
        key = (config, eff.key, ref)
        if key not in self._bases:
            zero = self.record(eff.apply_config(config, tuple(0.0 for _ in ref), self.ctx))
            deltas = []
            for i, r in enumerate(ref):
                unit = tuple(r if j == i else 0.0 for j in range(len(ref)))
                deltas.append(self.record(eff.apply_config(config, unit, self.ctx)) - zero)
            direct = self.record(eff.apply_config(config, a.params, self.ctx))
            combined = _superpose(zero, deltas, a.params, ref)
            err = float(np.std(combined - direct)) / max(float(np.std(direct)), 1e-300)
            self._bases[key] = (zero, deltas) if err <= AFFINE_TOLERANCE else None
        return self._bases[key]

    def _affine(self, config: SimConfig, a: _Applied) -> np.ndarray:
        """The record of ``config`` with effect ``a``, by superposition when it holds."""
        basis = self.affine_basis(config, a)
        if basis is None:
            return self.record(a.effect.apply_config(config, a.params, self.ctx))
        zero, deltas = basis
        return _superpose(zero, deltas, a.params, a.effect.affine_basis(self.ctx))

    def features(self, applied: Sequence[_Applied]) -> FeatureSet | None:
        try:
            x = self.signal(applied)
        except (ModelError, ModelConfigError):
            return None  # a trial the model cannot take (a pit deeper than the tooth)
        if not np.all(np.isfinite(x)):
            return None
        try:
            return compute_features(x, self.spec)
        except ModelGapError:
            return None

    def z_all(self, feats: FeatureSet | None) -> np.ndarray:
        """The z of every feature (reported)."""
        if feats is None:
            return np.full(self.mask.size, 1e3)
        m = self.measured
        return (feats.values - m.values) / self.noise_units(feats)

    def z(self, feats: FeatureSet | None) -> np.ndarray:
        """The z of the compared features (fitted and scored)."""
        return self.z_all(feats)[self.mask]


def _superpose(zero: np.ndarray, deltas: Sequence[np.ndarray], params: Sequence[float],
               ref: Sequence[float]) -> np.ndarray:
    """``zero + sum_i params_i / ref_i * deltas_i``: a record from its affine basis."""
    return zero + sum(p / r * d for p, r, d in zip(params, ref, deltas, strict=True))


def _gap(z: np.ndarray) -> float:
    """RMS of the compared z (0 when no feature is compared: nothing can be named)."""
    return float(np.sqrt(np.mean(z * z))) if z.size else 0.0


def _to_internal(specs, values) -> np.ndarray:
    return np.array([math.log10(v) if s.log else v for s, v in zip(specs, values, strict=True)])


def _to_physical(specs, u) -> tuple[float, ...]:
    return tuple(float(10.0 ** x) if s.log else float(x) for s, x in zip(specs, u, strict=True))


@dataclass
class _Fit:
    effect: Effect
    params: tuple[float, ...]
    z: np.ndarray
    feats: FeatureSet | None
    chi2: float
    uncertainty: dict[str, float]


def _cheap(eff: Effect) -> bool:
    """An effect whose trials need no new simulation (output, or dynamic and affine)."""
    return eff.kind == 'output' or eff.affine_basis is not None


def _fit(ev: _Evaluator, current: list[_Applied], eff: Effect, start: tuple[float, ...],
         max_nfev: int) -> _Fit:
    """Fit ``eff`` from ``start`` by least squares on z, the effects of ``current`` fixed."""
    if not eff.params(ev.ctx):
        f = ev.features([*current, _Applied(eff, ())])
        z = ev.z(f)
        return _Fit(eff, (), z, f, float(z @ z), {})
    applied, f, z, chi2, sd = _refit(ev, [*current, _Applied(eff, start)], [len(current)],
                                     max_nfev, diff_step=1e-3 if _cheap(eff) else 2e-2)
    specs = list(eff.params(ev.ctx))
    return _Fit(eff, applied[-1].params, z, f, chi2,
                {s.name: v for s, v in zip(specs, sd[0], strict=True)})


def _refit(ev: _Evaluator, applied: list[_Applied], which: Sequence[int], max_nfev: int, *,
           diff_step: float = 1e-3
           ) -> tuple[list[_Applied], FeatureSet | None, np.ndarray, float, list[list[float]]]:
    """Least squares on z over the parameters of ``applied[i]``, ``i`` in ``which``, jointly.

    The other effects stay as they are; the fit starts from the current parameters
    (``scipy.optimize.least_squares``, trust region reflective, internal coordinates).

    Returns
    -------
    tuple
        The effects with the fitted parameters, their features, z, chi^2, and per fitted
        effect the 1-sigma of each parameter (:func:`_uncertainty`).
    """
    groups = [(i, list(applied[i].effect.params(ev.ctx))) for i in which]
    specs = [s for _, sp in groups for s in sp]
    lo, hi = _internal_bounds(specs)
    u0 = np.clip(np.concatenate([_to_internal(sp, applied[i].params) for i, sp in groups]),
                 lo + 1e-9, hi - 1e-9)

    def with_params(u: np.ndarray) -> list[_Applied]:
        out, k = list(applied), 0
        for i, sp in groups:
            out[i] = _Applied(applied[i].effect, _to_physical(sp, u[k:k + len(sp)]))
            k += len(sp)
        return out

    def resid(u: np.ndarray) -> np.ndarray:
        return ev.z(ev.features(with_params(u)))

    sol = scipy.optimize.least_squares(resid, u0, bounds=(lo, hi), method='trf',
                                       diff_step=diff_step, max_nfev=max_nfev, x_scale='jac')
    fitted = with_params(sol.x)
    f = ev.features(fitted)
    z = ev.z(f)
    chi2 = float(z @ z)
    sd = _uncertainty(specs, sol.x, sol.jac, chi2, ev.n)
    per, k = [], 0
    for _, sp in groups:
        per.append(sd[k:k + len(sp)])
        k += len(sp)
    return fitted, f, z, chi2, per


def _internal_bounds(specs: Sequence[ParamSpec]) -> tuple[np.ndarray, np.ndarray]:
    """The parameters' bounds in internal coordinates (decades for a log parameter)."""
    lo = np.array([math.log10(s.lower) if s.log else s.lower for s in specs])
    hi = np.array([math.log10(s.upper) if s.log else s.upper for s in specs])
    return lo, hi


def _uncertainty(specs: Sequence[ParamSpec], u: Sequence[float], jac: np.ndarray, chi2: float,
                 n: int) -> list[float]:
    """1-sigma of each parameter at ``u``, physical units, in the order of ``specs``.

    sqrt(diag (J^T J)^-1) of the Jacobian ``jac`` (n, k) of z in internal coordinates, scaled
    by the reduced chi-square when it exceeds 1.
    """
    try:
        cov = np.linalg.pinv(jac.T @ jac) * max(chi2 / max(n - len(specs), 1), 1.0)
    except (np.linalg.LinAlgError, ValueError):  # pragma: no cover - degenerate Jacobian
        return [float('nan')] * len(specs)
    unc = []
    for s, ui, var in zip(specs, u, np.diag(cov), strict=True):
        sd = math.sqrt(max(float(var), 0.0))
        unc.append((10.0 ** ui * math.log(10.0) * sd) if s.log else sd)
    return unc


def _fit_scalar(ev: _Evaluator, current: list[_Applied], eff: Effect, start: tuple[float, ...]
                ) -> _Fit:
    """Fit a one-parameter effect that needs a new simulation per trial: a grid, then Brent.

    A least-squares step needs a finite-difference Jacobian, a simulation each, and the two
    evaluations affordable left a bearing stiffness where it started (a bearing 9x softer
    fitted at 0.19 instead of 0.11: gap 59.3 -> 22.8). The chi-square of the one parameter
    is evaluated on a grid of :data:`SCALAR_GRID` points spaced :data:`SCALAR_STEP` around
    the start (internal coordinates: decades for a log parameter), extended while its best
    point is at the grid's edge, and the best grid point refined by bounded Brent (Brent
    1973, ch. 5; ``scipy.optimize.minimize_scalar``) between its neighbours. The grid
    matters: with stiff bearings the simulated response bifurcates (it repeats only every
    few hunting periods, step 0), and the chi-square has narrow valleys a local search from
    one start misses. The uncertainty is that of the linearised model at the minimum (one
    more simulation), scaled by the reduced chi-square when it exceeds one, as in
    :func:`_fit`.
    """
    (spec,) = eff.params(ev.ctx)
    lo, hi = (float(b[0]) for b in _internal_bounds([spec]))
    centre = float(np.clip(_to_internal([spec], start)[0], lo, hi))
    seen: dict[float, tuple[float, FeatureSet | None, np.ndarray]] = {}  # u: chi2, feats, z

    def chi2(u: float) -> float:
        u = float(min(max(u, lo), hi))
        if u not in seen:
            f = ev.features([*current, _Applied(eff, _to_physical([spec], [u]))])
            z = ev.z(f)
            seen[u] = (float(z @ z), f, z)
        return seen[u][0]

    def best() -> float:
        return min(seen, key=lambda u: seen[u][0])

    half = SCALAR_GRID // 2
    grid = [centre + k * SCALAR_STEP for k in range(-half, half + 1)]
    for _ in range(SCALAR_EXTENSIONS + 1):
        values = [chi2(u) for u in grid]
        k = int(np.argmin(values))
        if 0 < k < len(grid) - 1 or not lo < grid[k] < hi:
            break
        sign = 1 if k == len(grid) - 1 else -1  # the best is at an open edge: go on
        grid = [grid[k] + sign * j * SCALAR_STEP for j in range(1, half + 1)] + [grid[k]]
        grid.sort()
    u_grid = best()
    a, b = max(lo, u_grid - SCALAR_STEP), min(hi, u_grid + SCALAR_STEP)
    scipy.optimize.minimize_scalar(chi2, bounds=(a, b), method='bounded',
                                   options={'xatol': SCALAR_XATOL, 'maxiter': 12})
    best_u = best()  # the best point evaluated (Brent's or the grid's)
    chi2_best, f, z = seen[best_u]
    h = 2e-2 if best_u + 2e-2 <= hi else -2e-2
    z_h = ev.z(ev.features([*current, _Applied(eff, _to_physical([spec], [best_u + h]))]))
    jac = ((z_h - z) / h)[:, np.newaxis]
    unc = {spec.name: (_uncertainty([spec], [best_u], jac, chi2_best, ev.n)[0] if np.any(jac)
                       else float('nan'))}
    return _Fit(eff, _to_physical([spec], [best_u]), z, f, chi2_best, unc)


#: Starts of an affine effect kept from :func:`_affine_line_starts` (the best distinct ones).
AFFINE_LINE_STARTS = 2


def _mesh_line_phasors(records: np.ndarray, fs_hz: float, mesh_hz: float, n_lines: int
                       ) -> np.ndarray:
    """(records, n_lines): complex amplitudes of mesh harmonics 1..n_lines (projections).

    Each record (a row of ``records``) projected on exp(-j 2 pi h f_m t) over its whole
    length; the harmonics' exponentials as powers of the first.
    """
    n = records.shape[1]
    first = np.exp(-2j * math.pi * mesh_hz / fs_hz * np.arange(n))
    basis = np.empty((n, n_lines), dtype=np.complex128)
    basis[:, 0] = first
    for h in range(1, n_lines):
        basis[:, h] = basis[:, h - 1] * first
    return records @ basis * (2.0 / n)


def _affine_line_starts(ev: _Evaluator, current: list[_Applied], eff: Effect,
                        starts: Sequence[tuple[float, ...]]) -> list[tuple[float, ...]]:
    """Starts of an affine effect at which the model's mesh lines match the record's.

    The model's record is affine in the effect's parameters (zero + sum_i p_i / r_i
    delta_i), so the complex amplitude of every mesh line is too: L_k(p) = Z_k + sum_i p_i /
    r_i D_ik. The ``line`` features (10 log10 of each line's power re all lines') are then
    predicted for any p from these few complex numbers, calibrated per line on the full
    features at the first start (which absorbs the output effects, the window and the noise
    of both records), and fitted to the measured ones by least squares from every start in
    ``starts``, without a simulation. A line's power is |Z_k + c D_k|^2: a valley between
    destructive and constructive interference that the grid of ``starts`` can miss (study
    case 26: a 2x TE of 1.49e-6 m lies in a valley 0.5 decade wide, between grid nodes 2e-7
    and 1e-6 m, and the fit stayed at 6e-8 m, gap 2.61 -> 2.24; from the line start it closes
    to the noise). Returns at most :data:`AFFINE_LINE_STARTS` distinct ones, best first.
    """
    if not starts:
        return []
    first = _Applied(eff, tuple(starts[0]))
    basis = ev.affine_basis(ev.dynamic_config([*current, first]), first)
    # Every line is in the features' reference (the power of all lines); the compared
    # ones are fitted (a record with impulsive content compares only some).
    n_lines = ev.spec.n_lines
    idx = np.array([ev.measured.names.index(f'line_h{h}') for h in range(1, n_lines + 1)])
    compared = ev.mask[idx]
    if basis is None or np.count_nonzero(compared) < 2:
        return []
    idx = idx[compared]
    zero, deltas = basis
    ref = np.array(eff.affine_basis(ev.ctx))
    phasors = _mesh_line_phasors(np.array([zero, *deltas]), ev.spec.fs_hz, ev.spec.mesh_hz,
                                 n_lines)
    z0, d = phasors[0], phasors[1:]

    def rel_db(params: np.ndarray) -> np.ndarray:
        lines = z0 + (params / ref) @ d
        power = np.maximum(np.abs(lines) ** 2, 1e-300)
        return 10.0 * np.log10(power / power.sum())[compared]

    feats = ev.features([*current, first])
    if feats is None:
        return []
    specs = list(eff.params(ev.ctx))
    p_first = np.array(starts[0], dtype=np.float64)
    units = ev.noise_units(feats)[idx]
    calib = feats.values[idx] - rel_db(p_first)
    target = ev.measured.values[idx]
    lo, hi = _internal_bounds(specs)

    def resid(u: np.ndarray) -> np.ndarray:
        return (calib + rel_db(np.array(_to_physical(specs, u))) - target) / units

    found = []
    for start in starts:
        u0 = np.clip(_to_internal(specs, start), lo + 1e-9, hi - 1e-9)
        sol = scipy.optimize.least_squares(resid, u0, bounds=(lo, hi), method='trf')
        found.append((float(sol.cost), tuple(np.round(sol.x, 3))))
    out: list[tuple[float, ...]] = []
    for _, u in sorted(found):
        p = _to_physical(specs, np.array(u))
        if p not in out:
            out.append(p)
    return out[:AFFINE_LINE_STARTS]


def _start_families(ev: _Evaluator, current: list[_Applied], eff: Effect,
                    gap: dict[str, float]) -> list[list[tuple[float, ...]]]:
    """Starting points of ``eff`` beside ``current``, within its bounds, by family.

    Its own (read from ``gap``, measured minus model) and, for an affine effect, a second
    family: those matched to the record's mesh lines (:func:`_affine_line_starts`). The
    best start of each family is fitted (:func:`_best_starts`): a line start that matches
    the lines best can lie in a valley of the other features that leads the fit elsewhere
    (study case 139, a TE beside a gear eccentricity: the best line start had chi^2 4490
    against the grid's 6684, and fitted to a gap of 16.21 against the grid start's 15.86;
    a transfer path, at 15.99, was then taken first).
    """
    specs = list(eff.params(ev.ctx))
    own = [_clip_start(specs, start) for start in eff.starts(ev.ctx, gap)]
    if eff.affine_basis is None:
        return [own]
    return [own, _affine_line_starts(ev, current, eff, own)]


def _best_starts(ev: _Evaluator, applied: list[_Applied], i: int,
                 families: Sequence[Sequence[tuple[float, ...]]],
                 excess: NonSynchronousExcess, known: tuple[float, tuple] | None = None
                 ) -> list[tuple[float, tuple[float, ...]]]:
    """The best admissible start of each family for effect ``applied[i]``, best first.

    (chi^2, start) pairs; ``known`` is a start of known chi^2 (the current values) that
    competes in the first family.
    """
    eff = applied[i].effect
    out = []
    for k, family in enumerate(families):
        best = known if k == 0 else None
        for start in family:
            if not _noise_floor_admissible(eff, start, excess):
                continue
            z = ev.z(ev.features([*applied[:i], _Applied(eff, start), *applied[i + 1:]]))
            c = float(z @ z)
            if best is None or c < best[0]:
                best = (c, start)
        if best is not None and all(best[1] != b[1] for b in out):
            out.append(best)
    return sorted(out, key=lambda b: b[0])


def _clip_start(specs: Sequence[ParamSpec], start: tuple[float, ...]) -> tuple[float, ...]:
    """A starting point moved inside the parameters' bounds."""
    return tuple(min(max(v, s.lower), s.upper) for v, s in zip(start, specs, strict=True))


def _gap_by_feature(ev: _Evaluator, feats: FeatureSet) -> dict[str, float]:
    """Measured minus model per compared feature (what the starting points read)."""
    m = ev.measured
    return {name: float(d) for name, d, on in zip(
        m.names, m.values - feats.values, ev.mask, strict=True) if on}


@dataclass
class _Backfit:
    applied: list[_Applied]
    feats: FeatureSet
    z: np.ndarray
    chi2: float
    uncertainty: dict[int, dict[str, float]]  # by position in ``applied``


def _backfit(ev: _Evaluator, current: list[_Applied], chi2: float, max_nfev: int,
             excess: NonSynchronousExcess) -> _Backfit | None:
    """Refit the earlier effects once a new one is in the model (backfitting).

    Forward selection fits each effect with the ones before it fixed, so the first effect
    fitted takes what it can of the others' signatures (an eccentricity fitted before the
    bearing stiffness the record also lacks took its sidebands' level with the wrong
    mesh-timing index; a transmission error fitted after an eccentricity kept the
    eccentricity's compromise). Once the newest effect is in, the effects are fitted again
    one at a time with all the others fixed: the backfitting algorithm (Hastie & Tibshirani
    1990, "Generalized additive models", sect. 4.3; the Gauss-Seidel iteration over the
    terms of an additive model), in rounds of :func:`_backfit_round`, until a round lowers
    the chi^2 by less than :data:`BACKFIT_MIN_GAIN` of it, at most :data:`BACKFIT_ROUNDS`.
    A single round is not enough when the newest effect is one that simulates every trial
    (study case 149: a mesh damping fitted at 0.045 beside a transfer path fitted before it,
    at 2332 Hz; the transfer path refitted alone moved to 2069 Hz and the gap only 9.2 ->
    7.3; alternating, mesh damping 0.030, 0.024, 0.0237 for a hidden 0.0235, mode 2050 Hz
    for 2051, gap 0.74). A noise floor must stay admissible
    (:func:`_noise_floor_admissible`).

    Returns
    -------
    _Backfit or None
        The refitted model when it lowers the chi^2, else None.
    """
    newest = len(current) - 1
    free = [i for i, a in enumerate(current) if _cheap(a.effect) and a.params]
    scalars = [i for i, a in enumerate(current)
               if not _cheap(a.effect) and len(a.params) == 1]
    # The newest effect was just fitted with the others fixed: refitting it alone first
    # would find what it found.
    if newest < 1 or not (any(i < newest for i in free) or any(i < newest for i in scalars)):
        return None
    best = None
    unc: dict[int, dict[str, float]] = {}
    for _ in range(BACKFIT_ROUNDS):
        before = best.chi2 if best else chi2
        best = _backfit_round(ev, list(best.applied) if best else list(current), free,
                              scalars, before, max_nfev, excess, best, unc)
        if best is None or best.chi2 > (1.0 - BACKFIT_MIN_GAIN) * before:
            break
    return best


def _backfit_round(ev: _Evaluator, applied: list[_Applied], free: list[int],
                   scalars: list[int], chi2: float, max_nfev: int,
                   excess: NonSynchronousExcess, best: _Backfit | None,
                   unc: dict[int, dict[str, float]]) -> _Backfit | None:
    """One round of :func:`_backfit`; the best model so far (``best``, of ``chi2``) or better.

    Every effect whose trials need no new simulation (:func:`_cheap`, indices ``free``),
    the earlier ones first and the newest last, is fitted again from the better of its
    current values and its own starting points read from the gap the others leave (a
    least-squares refit from the current values alone would stay in a valley the start
    chose; from the best of each family of :func:`_start_families`, the better fit kept),
    :data:`BACKFIT_CYCLES` times over; then all of them are polished together by
    least squares. Then every one-parameter effect that simulates every trial (indices
    ``scalars``: a bearing stiffness, a mesh damping, a spall radius) is fitted again from
    its value by the grid and Brent of :func:`_fit_scalar`, each followed by a polish (study
    case 128: a bearing 9x softer fitted at 0.057 before the speed fluctuation beside it was
    in, and a transfer path then took what that left). Other effects stay as fitted.
    """
    ctx = ev.ctx
    newest = len(applied) - 1
    order = [i for i in free if i < newest] + [i for i in free if i == newest]
    for i in order * BACKFIT_CYCLES:
        eff = applied[i].effect
        specs = list(eff.params(ctx))
        others = applied[:i] + applied[i + 1:]
        base = ev.features(others)
        if base is None:
            continue
        chi2_now = best.chi2 if best else chi2  # of ``applied`` as it is
        # The current values are a start whose chi^2 is known; the others are evaluated.
        known = ((chi2_now, applied[i].params)
                 if _noise_floor_admissible(eff, applied[i].params, excess) else None)
        trials = _best_starts(ev, applied, i,
                              _start_families(ev, others, eff, _gap_by_feature(ev, base)),
                              excess, known)
        refits = [_refit(ev, [*applied[:i], _Applied(eff, st), *applied[i + 1:]], [i],
                         max_nfev) for _, st in trials]
        if not refits:
            continue
        fitted, f, z, c, sd = min(refits, key=lambda r: r[3])
        if (f is not None and c < chi2_now
                and _noise_floor_admissible(eff, fitted[i].params, excess)):
            applied = fitted
            unc[i] = {s.name: v for s, v in zip(specs, sd[0], strict=True)}
            best = _Backfit(applied, f, z, c, dict(unc))
    best = _polish(ev, applied, free, max_nfev, excess, best, chi2, unc)
    if best is not None:
        applied = list(best.applied)
    for i in scalars:
        others = applied[:i] + applied[i + 1:]
        fit = _fit_scalar(ev, others, applied[i].effect, applied[i].params)
        if fit.feats is None or fit.chi2 >= (best.chi2 if best else chi2):
            continue
        applied = [*applied[:i], _Applied(applied[i].effect, fit.params), *applied[i + 1:]]
        unc[i] = fit.uncertainty
        best = _Backfit(applied, fit.feats, fit.z, fit.chi2, dict(unc))
        best = _polish(ev, applied, free, max_nfev, excess, best, best.chi2, unc)
        applied = list(best.applied)
    return best


def _polish(ev: _Evaluator, applied: list[_Applied], free: list[int], max_nfev: int,
            excess: NonSynchronousExcess, best: _Backfit | None, chi2: float,
            unc: dict[int, dict[str, float]]) -> _Backfit | None:
    """All the effects of ``free`` refitted together by least squares, kept if better."""
    if not free:
        return best
    ctx = ev.ctx
    fitted, f, z, c, sd = _refit(ev, applied, free, max_nfev)
    admissible = all(_noise_floor_admissible(fitted[i].effect, fitted[i].params, excess)
                     for i in free)
    if f is not None and admissible and c < (best.chi2 if best else chi2):
        for i, s_i in zip(free, sd, strict=True):
            unc[i] = {s.name: v for s, v in zip(fitted[i].effect.params(ctx), s_i,
                                                 strict=True)}
        best = _Backfit(fitted, f, z, c, dict(unc))
    return best


def _noise_floor_admissible(eff: Effect, params: tuple[float, ...],
                            excess: NonSynchronousExcess) -> bool:
    """Whether a noise floor of these parameters fits the record's non-synchronous excess.

    Its added power re the result, ``level^2 / (1 + level^2)``, must not exceed
    :data:`NOISE_FLOOR_EXCESS_RATIO` times the measured excess (not checked when the
    excess could not be measured, kind ``unknown``). Other effects always pass.
    """
    if eff.id != 'noise_floor' or excess.kind not in ('gaussian', 'weak'):
        return True
    level = float(params[0])
    added = level * level / (1.0 + level * level)
    measured = max(excess.power_fraction - excess.model_fraction, 0.0)
    return added <= NOISE_FLOOR_EXCESS_RATIO * measured


def _candidates(current: list[_Applied], allowed: set[str] | None, spalled: bool,
                excess: NonSynchronousExcess, teeth: int) -> list[Effect]:
    used = {a.effect.id for a in current}
    out = []
    for e in EFFECTS:
        if allowed is not None and e.id not in allowed:
            continue
        if e.id == 'noise_floor' and excess.kind not in ('gaussian', 'weak', 'unknown'):
            continue  # no Gaussian non-synchronous excess for an additive noise to explain
        if e.id in used and not e.repeatable:
            continue
        if e.id == 'extra_spall' and e.variant != 'next' and (
                not spalled or spall_offset(e.variant) > teeth // 2):
            # Healthy teeth are all alike: one position is enough; with a spall, offsets
            # beyond half the teeth repeat the nearer ones mirrored (shifted in time).
            continue
        if e.id == 'transfer_path' and sum(a.effect.id == 'transfer_path' for a in current) >= 2:
            continue
        out.append(e)
    return out


def run_model_gap(signal: np.ndarray, fs_hz: float, rig: RigModel, *,
                  model_duration_s: float | None = None,
                  effects: Sequence[str] | None = None,
                  max_steps: int = 3, max_nfev: int = 6,
                  progress: Callable[[str], None] | None = None,
                  sim_cache: dict[SimConfig, np.ndarray] | None = None) -> GapResult:
    """Compare a record with the model of its rig and name what the model lacks.

    Parameters
    ----------
    signal : numpy.ndarray
        The measured record (any unit).
    fs_hz : float
        Its sample rate, Hz (the model is simulated at this rate).
    rig : RigModel
        The model of the rig (:func:`~gear_model_gap.rig.rig_model`).
    model_duration_s : float, optional
        Simulated length, s; default the record's length up to :data:`MAX_MODEL_S` (the
        same segments on both sides, so a noise-free model output compares exactly).
    effects : sequence of str, optional
        Effect ids allowed (default: the whole library).
    max_steps : int
        Effects added at most.
    max_nfev : int
        Function evaluations per least-squares fit.
    progress : callable, optional
        Called with a short message per step (UI stays in the caller).
    sim_cache : dict, optional
        Simulated records by configuration, shared between calls on the same rig.

    Raises
    ------
    ModelGapError
        If the record cannot be analysed at this rig's frequencies, or an effect id is
        unknown.
    """
    known = {e.id for e in EFFECTS}
    allowed = None if effects is None else set(effects)
    if allowed is not None and not allowed <= known:
        msg = (f'effects={sorted(allowed - known)} are not in the library (expected some of '
               f'{sorted(known)})')
        raise ModelGapError(msg)
    x = np.asarray(signal, dtype=np.float64).ravel()
    if model_duration_s is None:
        model_duration_s = min(max(x.size / float(fs_hz), 0.5), MAX_MODEL_S)
    if not 0.5 <= model_duration_s <= 60.0:
        msg = f'model_duration_s={model_duration_s!r} is outside the expected range [0.5, 60]'
        raise ModelGapError(msg)
    cfg = rig.config.replace(fs_hz=float(fs_hz), duration_s=float(model_duration_s))
    spec = feature_spec(fs_hz, cfg.shaft_hz, cfg.pair.pinion.teeth, cfg.pair.gear.teeth)
    measured = compute_features(x, spec)
    say = progress or (lambda _msg: None)
    ev = _Evaluator(measured, None, spec, cfg, sim_cache)
    current: list[_Applied] = []
    feats0 = ev.features(current)  # the plain model: no effect, so no context needed
    if feats0 is None:
        msg = 'the model of this rig gives no analysable record (check rpm, teeth, fs)'
        raise ModelGapError(msg)
    # Lines not locked to the shafts (an interference line) are no effect of the library:
    # they are taken out of the record and reported, not fitted by a wrong effect.
    pm_line = phase_modulation_line(x, spec)
    x, removed_lines, excess0 = remove_nonsynchronous_lines(x, ev.signal(current), spec,
                                                            pm_line=pm_line)
    if removed_lines:
        say('removed non-synchronous lines at ' + ', '.join(
            f'{ln["freq_hz"]:.1f} Hz' for ln in removed_lines))
    # The record's excess over the model with the first k steps (the model changes only
    # when a step is added).
    excess_by_steps = {0: excess0}

    def excess_now() -> NonSynchronousExcess:
        k = len(current)
        if k not in excess_by_steps:
            excess_by_steps[k] = nonsynchronous_excess(x, ev.signal(current), spec)
        return excess_by_steps[k]

    if removed_lines:
        measured = compute_features(x, spec)
        ev.measured = measured
        pm_line = phase_modulation_line(x, spec)  # of the record without the lines
    # Other non-Gaussian content not locked to the shafts (the impulses of a bearing
    # defect) moves every broadband view; only the views at the shaft-locked lines are then
    # compared, and of them only the features that content does not move beyond their noise
    # (its harmonics and floor reach the sidebands of a weak mesh line). Not with a speed
    # fluctuation, whose smearing is itself non-synchronous.
    outside = None
    moved: list[str] = []
    if not pm_line.speed_like and excess0.kind in ('impulsive', 'tonal'):
        outside = excess0
        shift = line_view_contamination(x, ev.signal(current), spec, measured, feats0,
                                        excess0.multiple)
        exclude = shift > CONTAMINATION_Z * ev.noise_units(feats0)
        ev.compare_only(SYNCHRONOUS_VIEWS, exclude)
        moved = [n for n, e in zip(measured.names, exclude, strict=True) if e]
        say(f'compared the line views only, {ev.n} features of them ({len(moved)} moved by '
            f'the non-synchronous content beyond their noise): {excess0.where}')
    # Only a speed-like line gives the speed fluctuation starts (none: pm_peak_hz 0).
    speed = pm_line if pm_line.speed_like else PhaseModulationLine(0.0, 0.0, 0, {}, False, '')
    ctx = EffectContext(fs_hz=float(fs_hz), pinion_hz=spec.pinion_hz, gear_hz=spec.gear_hz,
                        mesh_hz=spec.mesh_hz, base=cfg, pm_peak_hz=speed.freq_hz,
                        pm_peak_rad=speed.beta_rad, pm_peak_phase_rad=speed.phase_rad,
                        pm_full_index_rad=speed.full_index_rad, pm_sine_fit=speed.sine_fit,
                        shaft_modulation=shaft_modulation_starts(
                            shaft_modulation(x, spec), shaft_modulation(ev.signal([]), spec)))
    ev.ctx = ctx
    z0 = ev.z(feats0)
    z_cur, feats_cur = z0, feats0
    chi2_cur = float(z0 @ z0)
    bic_cur = chi2_cur
    n = ev.n
    steps: list[Step] = []
    stages = [feats0]
    say(f'gap of the plain model {_gap(z0):.2f}')
    for _ in range(int(max_steps)):
        if _gap(z_cur) <= GAP_AT_NOISE:
            break  # at the noise of the features: nothing left to name
        # The starting points read the compared features only.
        gap_meas = _gap_by_feature(ev, feats_cur)
        scored = []
        excess = excess_now()
        for eff in _candidates(current, allowed, bool(cfg.spalled_teeth), excess,
                               cfg.pair.pinion.teeth):
            best = _best_starts(ev, [*current, _Applied(eff, ())], len(current),
                                _start_families(ev, current, eff, gap_meas), excess)
            if best:
                k = len(eff.params(ctx))
                scored.append((best[0][0] + k * math.log(n), eff, [s for _, s in best]))
        if not scored:
            break
        scored.sort(key=lambda s: s[0])
        fits = []
        k_on = sum(len(a.params) for a in current)
        # Fitted fully: the best FULL_FITS candidates, and with each the other variants of
        # its effect (the other shaft of an eccentricity), so that the shaft is the fit's
        # choice, not that of a starting point.
        siblings: set[str] = set()
        unfitted = []
        for entry in scored:
            _, eff, starts = entry
            if len(fits) >= FULL_FITS and eff.id not in siblings:
                unfitted.append(entry)
                continue
            start = starts[0]
            if _cheap(eff):
                fit = min((_fit(ev, current, eff, st, max_nfev) for st in starts),
                          key=lambda f: f.chi2)
            elif len(eff.params(ctx)) == 1:
                fit = _fit_scalar(ev, current, eff, start)
            else:
                fit = _fit(ev, current, eff, start, 2)
            if not _noise_floor_admissible(eff, fit.params, excess):
                say(f'{eff.key}: level {fit.params[0]:.3g} adds more power than the '
                    'non-synchronous excess; not admitted')
                continue
            fits.append((_evidence(chi2_cur, fit.chi2, len(fit.params), k_on, n), fit))
            if eff.variant and _cheap(eff) and fit.params:
                siblings.add(eff.id)
        if not fits:
            break
        fits.sort(key=lambda f: -f[0])
        score, fit = fits[0]
        competitors = {f.effect.key: sc for sc, f in fits[1:]}
        competitors.update({e.key: _evidence(chi2_cur, b - len(e.params(ctx)) * math.log(n),
                                             len(e.params(ctx)), k_on, n)
                            for b, e, _ in unfitted})
        say(f'best candidate {fit.effect.key}: evidence {score:.1f}')
        if score <= BIC_EVIDENCE or fit.feats is None:
            break
        specs = list(fit.effect.params(ctx))
        bic_cur += -score
        steps.append(Step(
            effect=fit.effect.id, variant=fit.effect.variant,
            description=fit.effect.description,
            params={s.name: v for s, v in zip(specs, fit.params, strict=True)},
            uncertainty=fit.uncertainty, gap_before=_gap(z_cur), gap_after=_gap(fit.z),
            score=score, bic=bic_cur, competitors=competitors))
        current.append(_Applied(fit.effect, fit.params))
        z_cur, feats_cur, chi2_cur = fit.z, fit.feats, fit.chi2
        refit = _backfit(ev, current, chi2_cur, max_nfev, excess)
        if refit is not None:
            say(f'earlier effects refitted with {fit.effect.key}: gap {_gap(z_cur):.2f} -> '
                f'{_gap(refit.z):.2f}')
            moved_keys = []
            for i, a in enumerate(refit.applied):
                if a.params != current[i].params:
                    specs_i = list(a.effect.params(ctx))
                    steps[i] = dataclasses.replace(
                        steps[i], params={s.name: v for s, v in zip(specs_i, a.params,
                                                                     strict=True)},
                        uncertainty=refit.uncertainty.get(i, steps[i].uncertainty))
                    if i < len(current) - 1:
                        moved_keys.append(a.effect.key)
            steps[-1] = dataclasses.replace(steps[-1], gap_after=_gap(refit.z),
                                            gap_fitted=_gap(z_cur), refitted=tuple(moved_keys))
            current[:] = refit.applied
            z_cur, feats_cur, chi2_cur = refit.z, refit.feats, refit.chi2
        stages.append(feats_cur)
    z_all0, z_all = ev.z_all(feats0), ev.z_all(feats_cur)
    unexplained = _unexplained(measured, z_all)
    excess = outside if outside is not None else excess_now()
    if excess.kind in ('impulsive', 'tonal'):
        where = excess.where + (
            f'; only the line views were compared, {ev.n} of their features ({len(moved)} '
            'moved by this content beyond their noise were not)' if outside is not None
            else '')
        unexplained.insert(0, {'feature': 'nonsynchronous_residual', 'z': excess.z,
                               'where': where, 'view': 'residual',
                               'sense': 'model below measurement'})
    for ln in reversed(removed_lines):  # the strongest first
        how = ('; the synchronous average leaves it' if ln['test'] == 'kurtosis' else
               f'; {abs(ln["offset_hz"]):.3f} Hz off the shafts\' grid of '
               f'{ln["grid_hz"]:.3f} Hz, {ln["z"]:.0f} standard errors')
        unexplained.insert(0, {
            'feature': 'nonsynchronous_line', 'z': ln['z'],
            'where': (f'{NONSYNCHRONOUS_LINE} at {ln["freq_hz"]:.1f} Hz, '
                      f'{100 * ln["rms_re_record"]:.1f} % of the record RMS (removed before '
                      f'the comparison: electrical interference or another machine{how})'),
            'view': 'residual', 'sense': 'model below measurement'})
    revolution = {}
    if any(str(u['view']) in ('env', 'stat') for u in unexplained):
        revolution = _revolution_residual(measured, feats_cur)
    verdict = _verdict(steps, unexplained, _gap(z_cur), revolution, ev.n)
    return GapResult(gap_initial=_gap(z0), gap_final=_gap(z_cur), steps=tuple(steps),
                     unexplained=tuple(unexplained), verdict=verdict, measured=measured,
                     initial=feats0, final=feats_cur, z_initial=z_all0, z_final=z_all,
                     sources=rig.sources, simulations=ev.runs, revolution=revolution,
                     stage_features=tuple(stages), features_compared=ev.n,
                     moved_features=tuple(moved))


#: A modulation of the plain model below this fraction of the record's is taken as none.
OWN_MODULATION_FRACTION = 0.1


def shaft_modulation_starts(measured: ShaftModulation, model: ShaftModulation
                            ) -> dict[str, tuple[tuple[float, float], ...]]:
    """Eccentricity starts (depth, 1x mesh phase-modulation index rad) read from the record.

    Per shaft, what the record's demodulated mesh harmonic reads at that shaft's rate
    (:func:`~gear_model_gap.features.shaft_modulation`), when the index read stands above
    its noise (:meth:`~gear_model_gap.features.ShaftModulation.significant`; a depth in its
    noise gives the depth 0: the starts add the usual depths). The record's angle re the
    model's is unknown, so only magnitudes compare: where the plain model has a modulation of its
    own at that rate (a spall), an eccentricity may add to it or take from it, and both the
    sum and the difference are starts.
    """
    def candidates(read: float, own: float) -> list[float]:
        if own < OWN_MODULATION_FRACTION * read:
            return [read]
        return sorted(v for v in {abs(read - own), read + own} if v >= MIN_SHAFT_MODULATION)

    out = {}
    for shaft in ('pinion', 'gear'):
        if not measured.significant('pm', shaft):
            # A reading in the noise is no start: from a tiny index and depth, a fit found
            # a phase modulation of 0.04 rad in the noise of a record whose plain gap was
            # 2.4, and named a gear eccentricity for a small extra spall (study case 69).
            out[shaft] = ()
            continue
        betas = candidates(measured.pm_rad[shaft], model.pm_rad[shaft])
        depths = (candidates(measured.am_depth[shaft], model.am_depth[shaft])
                  if measured.significant('am', shaft) else [])
        out[shaft] = tuple((d, b) for d in depths or [0.0] for b in betas)  # () if no beta
    return out


def _evidence(chi2_before: float, chi2_after: float, k: int, k_on: int, n: int) -> float:
    """BIC decrease of adding ``k`` parameters, with the chi^2 change divided by c-hat.

    c-hat = chi^2_after / (n - k_on - k), at least 1: when the model with the effect still
    misfits by more than the noise (other causes are missing, or the features are not
    independent), the chi^2 change is overdispersed and counts 1 / c-hat as much, as in the
    quasi-likelihood criteria (QAIC) of Burnham & Anderson (2002), sect. 2.5.
    """
    c_hat = max(1.0, chi2_after / max(n - k_on - k, 1))
    return (chi2_before - chi2_after) / c_hat - k * math.log(n)


def _unexplained(measured: FeatureSet, z: np.ndarray) -> list[dict[str, object]]:
    out = []
    for name, zi, where in zip(measured.names, z, measured.where, strict=True):
        if abs(zi) > UNEXPLAINED_Z:
            out.append({'feature': name, 'z': float(zi), 'where': where,
                        'view': name.split('_')[0],
                        'sense': 'model below measurement' if zi < 0 else
                                 'model above measurement'})
    out.sort(key=lambda u: -abs(float(u['z'])))
    return out


def _revolution_residual(measured: FeatureSet, model: FeatureSet) -> dict[str, float]:
    """Where in the pinion revolution the measured squared envelope exceeds the model's.

    The record's start angle is unknown, so the model's profile is first rotated to its
    best circular correlation with the measured one.
    """
    m, s = measured.envelope_profile, model.envelope_profile
    corr = [float(np.dot(m, np.roll(s, k))) for k in range(m.size)]
    r = m - np.roll(s, int(np.argmax(corr)))
    i = int(np.argmax(r))
    return {'angle_deg_from': 10.0 * i, 'angle_deg_to': 10.0 * (i + 1),
            'excess_re_mean': float(r[i])}


def _verdict(steps: Sequence[Step], unexplained: Sequence[dict[str, object]], gap: float,
             revolution: dict[str, float], compared: int) -> str:
    if not steps and gap <= GAP_AT_NOISE and not unexplained:
        return 'no missing effect found: the model explains the record to the noise of ' \
               'the features'
    parts = []
    if not compared:
        parts.append('nothing could be compared: content not locked to the shafts moves '
                     'every feature of the line views beyond its noise')
    elif steps:
        names = ', '.join(s.effect + (f' ({s.variant})' if s.variant else '') for s in steps)
        parts.append(f'missing effects found: {names}')
    else:
        parts.append('no effect of the library explains the gap')
    if unexplained:
        views = sorted({str(u['view']) for u in unexplained})
        where = '; '.join(str(u['where']) for u in unexplained[:3])
        text = f'unexplained residual ({", ".join(views)}): {where}'
        if revolution:
            text += (f'; impulsive excess at pinion angle {revolution["angle_deg_from"]:.0f}-'
                     f'{revolution["angle_deg_to"]:.0f} deg re the model')
        parts.append(text)
    elif steps:
        parts.append('the rest is at the noise of the features')
    return '; '.join(parts)
