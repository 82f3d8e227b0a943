"""Time-varying mesh stiffness by the potential-energy method (Section 2 of the paper).

Each tooth is a non-uniform cantilever (Fig. 2) over the real involute profile and the root
region, cut into thin slices of constant section. For a contact point j the inverse bending,
shear and axial stiffnesses are the sums of Eq. 1 over the slices below it; the fillet
foundation follows Sainsot et al. (2004) (Eq. 5), the contact is Hertzian (Eq. 6), and one tooth
pair combines all of them in series (Eq. 7). In the double-contact zone the two pairs act in
parallel. A spalled pinion tooth has the contact width, section area and area moment of
Eqs. 8-10 on the slices and contact points the circular pits cover.

Notes on the printed equations (see docs/model.md):

* Eq. 1 as printed drops the y_j^2 sin^2 a_j term of the squared moment and halves the cross
  term; here the slice integral of [(x_j - x) cos a_j - y_j sin a_j]^2 / (E I) is used exactly:
  [cos^2 a (L^3 + 3 L^2 S + 3 L S^2)/3 - y_j cos a sin a (L^2 + 2 L S) + y_j^2 sin^2 a L]/(E I).
* Eq. 10's last term is the parallel-axis correction for the shift of the neutral axis; with
  A_0 = 2 B y, A_s = s h dB and A' = A_0 - A_s it reads A_0 A_s (y - h/2)^2 / A' (the printed
  numerator A' is a typo for A_0; with A' the term would not depend on the shift at all).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gear_sim_node.model.errors import ModelConfigError
from gear_sim_node.model.geometry import PairGeometry, WheelGeometry
from gear_sim_node.model.kernels import KERNELS
from gear_sim_node.model.params import GearPairParams, SpallGeometry

__all__ = [
    'SAINSOT_COEFFS',
    'MeshStiffness',
    'StepStiffness',
    'ToothCompliance',
    'TvmsSummary',
    'build_mesh_stiffness',
    'effective_youngs_modulus',
    'hertz_stiffness',
]

#: Sainsot, Velex & Duverger (2004), Table 1: rows L*, M*, P*, Q*; columns A..F of
#: X* = A/theta_f^2 + B h_f^2 + C h_f/theta_f + D/theta_f + E h_f + F.
SAINSOT_COEFFS = np.array([
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
])

_N_ROOT = 120
_N_INVOLUTE = 900
#: Samples of one tooth pair's stiffness over its contact (entry to exit).
N_CONTACT = 2049


def effective_youngs_modulus(pair: GearPairParams, wheel: WheelGeometry) -> float:
    """E_e of Eq. 4: E for a narrow tooth (B/H_p < 5, plane stress), E/(1 - nu^2) otherwise."""
    ratio = pair.face_width_m / wheel.pitch_thickness_m
    e = pair.youngs_modulus_pa
    return e if ratio < 5.0 else e / (1.0 - pair.poisson_ratio**2)


def hertz_stiffness(pair: GearPairParams, width_m: np.ndarray | float) -> np.ndarray:
    """k_h = pi E B / (4 (1 - nu^2)) of Eq. 6 for contact width ``width_m``, in N/m."""
    return np.asarray(math.pi * pair.youngs_modulus_pa * np.asarray(width_m)
                      / (4.0 * (1.0 - pair.poisson_ratio**2)))


@dataclass(frozen=True)
class _Slices:
    """Cantilever slices of one tooth: bounds x0..x1 (m), half thickness y, flank arc."""

    x0: np.ndarray
    x1: np.ndarray
    y: np.ndarray
    arc: np.ndarray


def _slices(wheel: WheelGeometry) -> _Slices:
    x_root, y_root = wheel.root_point
    parts_x = []
    parts_y = []
    parts_arc = []
    if wheel.root_radius_m < wheel.base_radius_m:
        x_base, _ = wheel.involute_point(wheel.base_radius_m)
        xb = np.linspace(x_root, float(x_base), _N_ROOT + 1)
        parts_x.append(xb)
        parts_y.append(np.full(_N_ROOT, y_root))
        parts_arc.append(np.full(_N_ROOT, -1.0))  # below the involute: never spalled
        r_start = wheel.base_radius_m
    else:
        r_start = wheel.root_radius_m
    # Finer near the base circle, where the involute turns fastest.
    u = np.linspace(0.0, 1.0, _N_INVOLUTE + 1) ** 1.5
    r = r_start + (wheel.tip_radius_m - r_start) * u
    xi, _ = wheel.involute_point(r)
    r_mid = 0.5 * (r[1:] + r[:-1])
    _, y_mid = wheel.involute_point(r_mid)
    parts_x.append(xi if not parts_x else xi[1:])
    parts_y.append(y_mid)
    parts_arc.append(wheel.arc_from_base(r_mid))
    x = np.concatenate(parts_x)
    return _Slices(x0=x[:-1], x1=x[1:], y=np.concatenate(parts_y),
                   arc=np.concatenate(parts_arc))


def _spall_chord(arc: np.ndarray, wheel: WheelGeometry, spall: SpallGeometry) -> np.ndarray:
    """Chord dB of one circular pit at flank arc positions ``arc`` (Eq. 8), in m."""
    center = wheel.pitch_arc_m + spall.center_offset_m
    d = arc - center
    inside = (np.abs(d) < spall.radius_m) & (arc >= 0.0)
    chord = np.zeros_like(arc)
    chord[inside] = 2.0 * np.sqrt(spall.radius_m**2 - d[inside] ** 2)
    return chord


@dataclass(frozen=True)
class ToothCompliance:
    """Inverse stiffnesses of one tooth at a set of contact points, in m/N."""

    bending: np.ndarray
    shear: np.ndarray
    axial: np.ndarray
    fillet: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Sum of the four (the tooth part of Eq. 7)."""
        return self.bending + self.shear + self.axial + self.fillet


def _edge_moments(x: np.ndarray, edges: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``F_k(x) = sum_{e_i < x} w_i (x - e_i)^k`` for k = 0 .. 3 at every ``x``: (4, N).

    Binomial expansion over the edges below ``x`` (prefix sums of ``w e^m`` over the sorted
    edges, in coordinates from the lowest edge so that the expansion cancels little; the
    tooth compliance from it agrees with the direct slice-by-slice sum to ~1e-11 relative,
    tests/gear_sim_node/test_model_stiffness.py).
    """
    order = np.argsort(edges, kind='stable')
    e = edges[order] - edges[order[0]]
    w = weights[order]
    u = x - edges[order[0]]
    prefix = [np.concatenate([[0.0], np.cumsum(w * e**m)]) for m in range(4)]
    below = np.searchsorted(e, u, side='left')  # edges strictly below u
    p0, p1, p2, p3 = (q[below] for q in prefix)
    f1 = u * p0 - p1
    f2 = u * u * p0 - 2.0 * u * p1 + p2
    f3 = u**3 * p0 - 3.0 * u * u * p1 + 3.0 * u * p2 - p3
    return np.stack([p0, f1, f2, f3])


def tooth_compliance(pair: GearPairParams, wheel: WheelGeometry, r_contact: np.ndarray,
                     spall: SpallGeometry | None = None) -> ToothCompliance:
    """Eqs. 1-5 (and 8-10 with ``spall``) for contact points at radii ``r_contact``.

    Parameters
    ----------
    pair : GearPairParams
        Material and face width.
    wheel : WheelGeometry
        The wheel whose tooth is loaded.
    r_contact : numpy.ndarray
        Radii of the contact points in m (on the involute, r_b <= r <= r_a).
    spall : SpallGeometry, optional
        Pits on this tooth's loaded flank.
    """
    r_contact = np.asarray(r_contact, dtype=float)
    sl = _slices(wheel)
    b = pair.face_width_m
    e_e = effective_youngs_modulus(pair, wheel)
    nu = pair.poisson_ratio
    area = 2.0 * b * sl.y  # Eq. 2
    inertia = b * (2.0 * sl.y) ** 3 / 12.0  # Eq. 3
    if spall is not None:
        chord = _spall_chord(sl.arc, wheel, spall)
        removed = spall.count * spall.depth_m * chord  # s h dB
        area_s = area - removed  # Eq. 9
        lever = sl.y - spall.depth_m / 2.0
        if np.any(area_s <= 0.0) or np.any((removed > 0) & (spall.depth_m >= sl.y)):
            y_min = float(sl.y[removed > 0].min()) if np.any(removed > 0) else 0.0
            msg = (f'spall depth_m={spall.depth_m!r} is not below the tooth half thickness '
                   f'{y_min:.4g} m where the pits are')
            raise ModelConfigError(msg)
        inertia_s = (inertia - spall.count * chord * spall.depth_m**3 / 12.0
                     - area * removed * lever**2 / area_s)  # Eq. 10, parallel-axis term
        if np.any(inertia_s <= 0.0):
            msg = f'spall depth_m={spall.depth_m!r} leaves no bending section at the pits'
            raise ModelConfigError(msg)
        area, inertia = area_s, inertia_s

    xj, yj = wheel.involute_point(r_contact)
    a1 = wheel.load_angle(r_contact)
    cos_a, sin_a = np.cos(a1), np.sin(a1)
    # Slice i below contact j spans lever arms S to S + L from the contact (Eq. 1), with
    # S + L = d0 = max(x_j - x0_i, 0) and S = d1 = max(x_j - x1_i, 0); so L^3 + 3 L^2 S +
    # 3 L S^2 = d0^3 - d1^3, L^2 + 2 L S = d0^2 - d1^2 and L = d0 - d1. The sums over the
    # slices are moments of the slice edges below x_j (_edge_moments): O(slices + contacts)
    # instead of a contacts x slices table.
    inv_ei = 1.0 / (e_e * inertia)
    inv_ea = 1.0 / (e_e * area)
    # Row k: the sum over the slices of w (d0^k - d1^k), w = 1 / (E I) or 1 / (E A).
    by_ei = _edge_moments(xj, sl.x0, inv_ei) - _edge_moments(xj, sl.x1, inv_ei)
    length_by_ea = (_edge_moments(xj, sl.x0, inv_ea) - _edge_moments(xj, sl.x1, inv_ea))[1]
    c2 = cos_a**2
    bend = (c2 * by_ei[3] / 3.0 - cos_a * sin_a * yj * by_ei[2] + sin_a**2 * yj**2 * by_ei[1])
    shear = (12.0 * (1.0 + nu) / 5.0) * c2 * length_by_ea
    axial = sin_a**2 * length_by_ea

    # Eq. 5, Sainsot et al. (2004).
    x_root, y_root = wheel.root_point
    theta_f = math.atan2(y_root, x_root)
    s_f = 2.0 * theta_f * wheel.root_radius_m
    h_f = wheel.root_radius_m / wheel.bore_radius_m
    basis = np.array([1.0 / theta_f**2, h_f**2, h_f / theta_f, 1.0 / theta_f, h_f, 1.0])
    l_s, m_s, p_s, q_s = SAINSOT_COEFFS @ basis
    u_f = xj - wheel.root_radius_m - yj * np.tan(a1)
    ratio = u_f / s_f
    fillet = cos_a**2 / (b * e_e) * (l_s * ratio**2 + m_s * ratio
                                     + p_s * (1.0 + q_s * np.tan(a1) ** 2))
    return ToothCompliance(bending=bend, shear=shear, axial=axial, fillet=fillet)


@dataclass(frozen=True)
class TvmsSummary:
    """Statistics of the mesh stiffness over one pinion revolution, N/m."""

    mean_n_per_m: float
    min_n_per_m: float
    max_n_per_m: float
    single_zone_mean_n_per_m: float
    double_zone_mean_n_per_m: float
    contact_ratio: float


@dataclass(frozen=True, eq=False)
class StepStiffness:
    """k_m over the steps of an integration block (:meth:`MeshStiffness.step_values`).

    Attributes
    ----------
    k_start : numpy.ndarray
        k_m at each step start, N/m.
    k_a, k_b : numpy.ndarray
        k_m over each step, before and after its split (equal when not split), N/m.
    split : numpy.ndarray
        int64: 0, or the split point of a step with a jump, in step / 2^split_levels
        (1 .. 2^split_levels - 1).
    event_pos : numpy.ndarray
        int64: -1, or the position of the jump in the step in step / 2^split_levels
        (0 .. 2^split_levels; 0 and 2^split_levels are not split).
    event_frac : numpy.ndarray
        Fraction of the step at which k_m jumps, in [0, 1]; -1 where it does not. Exactly 0
        when ``k_start`` already holds the jump (it lies within 1e-9 pitch after the step
        start), so that the sample at the step start is the value after the jump.
    event_turns : numpy.ndarray
        Pinion angle of the jump in pitches (0 where none).
    """

    k_start: np.ndarray
    k_a: np.ndarray
    k_b: np.ndarray
    split: np.ndarray
    event_pos: np.ndarray
    event_frac: np.ndarray
    event_turns: np.ndarray


@dataclass(frozen=True, eq=False)
class MeshStiffness:
    """k_m(theta) of the pair over one pinion revolution.

    Pinion tooth j enters contact at pinion angle j * 2 pi / z_p and leaves it
    ``span_angle_rad`` later; while two pairs are in contact their stiffnesses add.

    Attributes
    ----------
    geometry : PairGeometry
        Line-of-action geometry.
    curves : numpy.ndarray
        (z_p, N_CONTACT) stiffness of the pair formed by pinion tooth j, sampled uniformly over
        its contact from entry to exit, N/m.
    spalled_teeth : tuple of int
        Teeth whose curve includes the pits.
    """

    geometry: PairGeometry
    curves: np.ndarray
    spalled_teeth: tuple[int, ...]

    @property
    def pitch_angle_rad(self) -> float:
        """Angular pitch of the pinion."""
        return self.geometry.pitch_angle_rad

    @property
    def span_angle_rad(self) -> float:
        """Pinion rotation during one pair's contact."""
        return self.geometry.span_angle_rad

    @property
    def double_end_rad(self) -> float:
        """Local angle (after a tooth's entry) where the previous pair leaves contact."""
        return self.span_angle_rad - self.pitch_angle_rad

    def evaluate(self, theta_rad: np.ndarray | float, *, after_event: bool = True
                 ) -> np.ndarray:
        """k_m at pinion angles ``theta_rad`` (any real values), N/m.

        At an entry/exit angle (within 1e-9 of a pitch, far below one integration step, so
        rounding of the accumulated angle cannot pick a side at random) the value after the
        event is returned, or before it with ``after_event=False``. Between the samples of
        ``curves`` k is interpolated linearly.
        """
        theta = np.asarray(theta_rad, dtype=float)
        out = np.empty(theta.shape)
        KERNELS.evaluate_many(self.curves, self.span_angle_rad, self.pitch_angle_rad,
                       self.double_end_rad, np.ascontiguousarray(theta).reshape(-1),
                       bool(after_event), out.reshape(-1))
        return out

    def step_values(self, turns_b: np.ndarray, split_levels: int) -> StepStiffness:
        """Per-step stiffness for the integrator, from the angles at the step boundaries.

        Parameters
        ----------
        turns_b : numpy.ndarray
            Pinion angle at the N + 1 boundaries of N steps in pitches, i.e. angle over
            2 pi / z_p (increasing). Pitches, not radians, so that whole revolutions can be
            removed from the running angle exactly (subtracting a multiple of z_p).
        split_levels : int
            A step that contains a jump of k_m is split at the nearest multiple of
            step / 2^split_levels.

        Returns
        -------
        StepStiffness
            See there. Each step's k is its Simpson average (k(theta_n) + 4 k(mid) +
            k(theta_{n+1}^-)) / 6: second order like the midpoint value for smooth k, and much
            closer at the square-root edges of the pits' chord (Eq. 8); the parts of a step
            with a jump use the value at their midpoints, each on its side of the jump.
        """
        turns_b = np.ascontiguousarray(turns_b, dtype=np.float64)
        n = max(turns_b.shape[0] - 1, 0)
        res = StepStiffness(k_start=np.empty(n), k_a=np.empty(n), k_b=np.empty(n),
                            split=np.empty(n, dtype=np.int64),
                            event_pos=np.empty(n, dtype=np.int64), event_frac=np.empty(n),
                            event_turns=np.empty(n))
        if n:
            KERNELS.step_values(self.curves, self.span_angle_rad, self.pitch_angle_rad,
                         self.double_end_rad, turns_b, int(split_levels), res.k_start, res.k_a,
                         res.k_b, res.split, res.event_pos, res.event_frac, res.event_turns)
        return res

    def revolution(self, n_points: int = 16384) -> tuple[np.ndarray, np.ndarray]:
        """(angle in rad, k_m in N/m) on a uniform grid over one revolution."""
        theta = np.arange(n_points) * (2.0 * math.pi / n_points)
        return theta, self.evaluate(theta)

    def summary(self, n_points: int = 16384) -> TvmsSummary:
        """Mean/min/max and zone means over one revolution."""
        theta, k = self.revolution(n_points)
        local = np.mod(theta, self.pitch_angle_rad)
        double = local < self.double_end_rad
        return TvmsSummary(
            mean_n_per_m=float(k.mean()), min_n_per_m=float(k.min()),
            max_n_per_m=float(k.max()),
            single_zone_mean_n_per_m=float(k[~double].mean()),
            double_zone_mean_n_per_m=float(k[double].mean()),
            contact_ratio=self.geometry.contact_ratio)

    @property
    def k_range(self) -> tuple[float, float]:
        """Lowest single-pair and highest double-pair value, N/m."""
        lo = float(self.curves.min())
        _, k = self.revolution(8192)
        return lo, float(max(k.max(), self.curves.max()))


def build_mesh_stiffness(pair: GearPairParams, spalled_teeth: tuple[int, ...] = (),
                         spall: SpallGeometry | None = None) -> MeshStiffness:
    """Compute :class:`MeshStiffness` (cached on the frozen, hashable parameters)."""
    return _build_cached(pair, tuple(spalled_teeth), spall or SpallGeometry())


@lru_cache(maxsize=32)
def _pair_curve(pair: GearPairParams, spall: SpallGeometry | None) -> np.ndarray:
    geo = PairGeometry.from_params(pair)
    s = np.linspace(geo.start_m, geo.end_m, N_CONTACT)
    r1, r2 = geo.contact_radii(s)
    comp_p = tooth_compliance(pair, geo.pinion, r1, spall)
    comp_g = tooth_compliance(pair, geo.gear, r2, None)
    width = np.full_like(s, pair.face_width_m)
    if spall is not None:
        chord = _spall_chord(geo.pinion.arc_from_base(r1), geo.pinion, spall)
        width = width - spall.count * chord  # reduced contact width, Eq. 8
        if np.any(width <= 0.0):
            msg = (f'spall count={spall.count} x diameter {2 * spall.radius_m!r} m covers the '
                   f'whole face width {pair.face_width_m!r} m')
            raise ModelConfigError(msg)
    k_h = hertz_stiffness(pair, width)
    teeth = comp_p.total + comp_g.total
    if spall is not None and spall.width_model == 'loaded-width':
        teeth = teeth * (pair.face_width_m / width)
    inv = 1.0 / k_h + teeth  # Eq. 7
    return 1.0 / inv


@lru_cache(maxsize=64)
def _build_cached(pair: GearPairParams, spalled: tuple[int, ...],
                  spall: SpallGeometry) -> MeshStiffness:
    geo = PairGeometry.from_params(pair)
    z = geo.pinion.teeth
    for t in spalled:
        if not 0 <= t < z:
            msg = f'spalled tooth {t} is outside the expected range [0, {z - 1}]'
            raise ModelConfigError(msg)
    healthy = _pair_curve(pair, None)
    curves = np.repeat(healthy[None, :], z, axis=0)
    if spalled:
        curves[list(spalled)] = _pair_curve(pair, spall)
    curves.setflags(write=False)
    return MeshStiffness(geometry=geo, curves=curves, spalled_teeth=spalled)
