"""Mesh stiffness (Section 2): periodicity, magnitude, spalls at the right angles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_sim_node.model import (
    GearPairParams,
    ModelConfigError,
    SpallGeometry,
    build_mesh_stiffness,
)
from gear_sim_node.model.geometry import PairGeometry
from gear_sim_node.model.stiffness import hertz_stiffness, tooth_compliance

PITCH = 2 * math.pi / 16


def _iso6336_single_pair_n_per_m(z1: int, z2: int, width_m: float) -> float:
    """ISO 6336-1 method B: c'_th = 1/q', q' for x = 0, times C_M = 0.8, times B."""
    q = 0.04723 + 0.15551 / z1 + 0.25791 / z2  # mm um / N
    return 0.8 / q * (width_m * 1e3) * 1e6  # N/(mm um) * mm -> N/um -> N/m


def test_contact_ratio_of_the_16_24_pair_is_the_textbook_value() -> None:
    geo = PairGeometry.from_params(GearPairParams())
    assert geo.contact_ratio == pytest.approx(1.5503, abs=1e-3)


def test_healthy_tvms_repeats_every_mesh_period() -> None:
    ms = build_mesh_stiffness(GearPairParams())
    theta = np.linspace(0.0, 2 * math.pi, 4001)[:-1] + 1e-4
    k = ms.evaluate(theta)
    assert np.allclose(ms.evaluate(theta + PITCH), k, rtol=1e-12)
    # ...and it does vary within a period (single/double contact alternate).
    assert k.max() / k.min() > 1.4


def test_healthy_tvms_magnitude_lies_in_the_potential_energy_band() -> None:
    s = build_mesh_stiffness(GearPairParams()).summary()
    iso_single = _iso6336_single_pair_n_per_m(16, 24, 14e-3)  # 1.65e8 N/m
    iso_mean = iso_single * (0.75 * s.contact_ratio + 0.25)  # c_gamma_alpha * B = 2.3e8
    # Potential-energy results sit below ISO's empirical values (straight root, Sainsot
    # foundation); a factor-2 error (units, a lost term) would leave this band.
    assert 0.6 * iso_mean < s.mean_n_per_m < 1.1 * iso_mean
    assert 0.6 * iso_single < s.single_zone_mean_n_per_m < 1.1 * iso_single
    assert 1.5 < s.double_zone_mean_n_per_m / s.single_zone_mean_n_per_m < 2.0
    assert 1.0e8 < s.min_n_per_m < s.mean_n_per_m < s.max_n_per_m < 3.0e8


def test_components_have_the_expected_order_of_magnitude() -> None:
    pair = GearPairParams()
    geo = PairGeometry.from_params(pair)
    r1, _ = geo.contact_radii(np.array([geo.pinion.base_radius_m * math.tan(math.radians(20))]))
    c = tooth_compliance(pair, geo.pinion, r1)
    # Hertz (Eq. 6) is linear: pi E B / (4 (1 - nu^2)).
    assert float(hertz_stiffness(pair, 14e-3)) == pytest.approx(
        math.pi * 2.06e11 * 14e-3 / (4 * 0.91))
    assert 1e9 < 1 / c.bending[0] < 1e10
    assert 1e9 < 1 / c.shear[0] < 1e10
    assert 1 / c.axial[0] > 1e10  # axial compression is the stiffest term
    assert 1e8 < 1 / c.fillet[0] < 1e9


def test_single_spall_lowers_stiffness_once_per_revolution_at_its_pitch_point() -> None:
    pair = GearPairParams()
    healthy = build_mesh_stiffness(pair)
    tooth = 5
    ms = build_mesh_stiffness(pair, (tooth,), SpallGeometry())
    theta, k = ms.revolution(16384)
    _, k0 = healthy.revolution(16384)
    drop = 1.0 - k / k0
    lowered = drop > 0.01
    # One contiguous region per revolution ...
    assert np.count_nonzero(np.diff(lowered.astype(int)) == 1) == 1
    # ... centred where tooth 5 meets the gear at the pitch point.
    expected = tooth * PITCH + ms.geometry.pitch_point_angle_rad
    assert theta[np.argmax(drop)] == pytest.approx(expected, abs=0.01)
    assert 0.15 < drop.max() < 0.5


@pytest.mark.parametrize('h', [0, 1, 2])
def test_double_spall_lowers_stiffness_twice_h_plus_one_pitches_apart(h: int) -> None:
    pair = GearPairParams()
    ms = build_mesh_stiffness(pair, (3, 3 + h + 1), SpallGeometry())
    theta, k = ms.revolution(16384)
    _, k0 = build_mesh_stiffness(pair).revolution(16384)
    drop = 1.0 - k / k0
    lowered = drop > 0.01
    starts = np.flatnonzero(np.diff(lowered.astype(int)) == 1)
    assert len(starts) == 2
    centres = []
    for s in starts:
        seg = slice(s, s + 400)
        centres.append(theta[seg][np.argmax(drop[seg])])
    assert centres[1] - centres[0] == pytest.approx((h + 1) * PITCH, abs=2e-3)


def test_more_than_two_spalled_teeth_each_lower_stiffness() -> None:
    pair = GearPairParams()
    teeth = (0, 4, 9, 15)
    theta, k = build_mesh_stiffness(pair, teeth, SpallGeometry()).revolution(16384)
    _, k0 = build_mesh_stiffness(pair).revolution(16384)
    lowered = (1.0 - k / k0) > 0.01
    assert np.count_nonzero(np.diff(lowered.astype(int)) == 1) + int(lowered[0]) == 4


def test_paper_width_model_gives_a_smaller_dip_than_loaded_width() -> None:
    pair = GearPairParams()
    _, k0 = build_mesh_stiffness(pair).revolution(8192)
    _, kp = build_mesh_stiffness(pair, (0,), SpallGeometry(width_model='paper')).revolution(8192)
    _, kl = build_mesh_stiffness(pair, (0,), SpallGeometry()).revolution(8192)
    assert 0.005 < (1 - kp / k0).max() < (1 - kl / k0).max()


def test_spall_wider_than_the_face_is_rejected() -> None:
    with pytest.raises(ModelConfigError, match='covers the whole face width'):
        build_mesh_stiffness(GearPairParams(), (0,), SpallGeometry(radius_m=2.5e-3, count=3))


def test_spall_deeper_than_the_tooth_is_rejected() -> None:
    with pytest.raises(ModelConfigError, match='depth_m'):
        build_mesh_stiffness(GearPairParams(), (0,), SpallGeometry(depth_m=5e-3))


def test_out_of_range_parameters_name_the_field() -> None:
    with pytest.raises(ModelConfigError, match='face_width_m'):
        GearPairParams(face_width_m=-1.0)
    with pytest.raises(ModelConfigError, match='width_model'):
        SpallGeometry(width_model='bogus')


def _tooth_compliance_by_table(pair, wheel, r_contact, spall=None):
    """Eqs. 1-4 summed slice by slice over a contacts x slices table (the direct form)."""
    from gear_sim_node.model.stiffness import _slices, _spall_chord, effective_youngs_modulus

    sl = _slices(wheel)
    b, e_e, nu = pair.face_width_m, effective_youngs_modulus(pair, wheel), pair.poisson_ratio
    area, inertia = 2.0 * b * sl.y, b * (2.0 * sl.y) ** 3 / 12.0
    if spall is not None:
        chord = _spall_chord(sl.arc, wheel, spall)
        removed = spall.count * spall.depth_m * chord
        area_s = area - removed
        lever = sl.y - spall.depth_m / 2.0
        inertia = (inertia - spall.count * chord * spall.depth_m**3 / 12.0
                   - area * removed * lever**2 / area_s)
        area = area_s
    xj, yj = wheel.involute_point(r_contact)
    a1 = wheel.load_angle(r_contact)
    cos_a, sin_a = np.cos(a1), np.sin(a1)
    length = np.clip(xj[:, None] - sl.x0[None, :], 0.0, (sl.x1 - sl.x0)[None, :])
    s_far = np.clip(xj[:, None] - sl.x1[None, :], 0.0, None)
    inv_ei, inv_ea = 1.0 / (e_e * inertia)[None, :], 1.0 / (e_e * area)[None, :]
    c2 = (cos_a**2)[:, None]
    bend = ((c2 * (length**3 + 3 * length**2 * s_far + 3 * length * s_far**2) / 3.0
             - (cos_a * sin_a * yj)[:, None] * (length**2 + 2 * length * s_far)
             + (sin_a**2 * yj**2)[:, None] * length) * inv_ei).sum(axis=1)
    shear = ((12.0 * (1.0 + nu) / 5.0) * c2 * length * inv_ea).sum(axis=1)
    axial = ((sin_a**2)[:, None] * length * inv_ea).sum(axis=1)
    return bend, shear, axial


@pytest.mark.parametrize('spalled', [False, True])
@pytest.mark.parametrize('wheel_name', ['pinion', 'gear'])
def test_slice_sums_by_edge_moments_equal_the_slice_by_slice_table(wheel_name, spalled):
    # tooth_compliance sums Eqs. 1-4 over the slices by moments of the slice edges (O(N + M),
    # ~100x faster at start-up); the direct contacts x slices table is the oracle.
    from gear_sim_node.model import SimConfig, SpallGeometry

    pair = SimConfig().pair
    geo = PairGeometry.from_params(pair)
    s = np.linspace(geo.start_m, geo.end_m, 777)
    r_pinion, r_gear = geo.contact_radii(s)
    wheel, r = (geo.pinion, r_pinion) if wheel_name == 'pinion' else (geo.gear, r_gear)
    spall = SpallGeometry() if spalled else None
    got = tooth_compliance(pair, wheel, r, spall)
    for name, ref in zip(('bending', 'shear', 'axial'),
                         _tooth_compliance_by_table(pair, wheel, r, spall), strict=True):
        assert np.allclose(getattr(got, name), ref, rtol=1e-10, atol=0), name


def test_edge_moments_are_the_weighted_powers_of_the_distances_below():
    from gear_sim_node.model.stiffness import _edge_moments

    rng = np.random.default_rng(4)
    edges = np.sort(rng.uniform(0.03, 0.04, 300))
    weights = rng.uniform(0.5, 2.0, 300)
    x = np.concatenate([rng.uniform(0.029, 0.041, 50), edges[:5]])  # ties with edges too
    got = _edge_moments(x, edges, weights)
    d = np.clip(x[:, None] - edges[None, :], 0.0, None)
    for k in range(4):
        ref = (weights * np.where(d > 0, d**k, 0.0)).sum(axis=1)
        assert np.allclose(got[k], ref, rtol=1e-9, atol=1e-300 if k else 0), k
