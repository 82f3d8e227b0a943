import math

import pytest

from gear_diag_node.dsp.bearing import BearingGeometry, bearing_orders, parse_bearing
from gear_diag_node.dsp.errors import DiagnosisError

MFPT = 'n=8,d=0.235,D=1.245,angle=0'


def test_the_mfpt_geometry_gives_the_orders_its_documentation_states():
    # Independent oracle: the data set's README (its NiceBearing.m), not this code.
    o = bearing_orders(parse_bearing(MFPT))
    assert o.ftf == pytest.approx(0.4056, abs=5e-5)
    assert o.bpfo == pytest.approx(3.2450, abs=5e-5)
    assert o.bpfi == pytest.approx(4.7550, abs=5e-5)
    assert o.bsf == pytest.approx(2.5546, abs=5e-5)


@pytest.mark.parametrize('n,d,big_d,angle', [(8, 0.235, 1.245, 0.0), (9, 7.94, 39.04, 0.0),
                                             (16, 5.0, 40.0, 15.0), (12, 10.0, 60.0, 40.0)])
def test_kinematic_identities_hold_for_any_geometry(n, d, big_d, angle):
    o = bearing_orders(BearingGeometry(n=n, d=d, D=big_d, angle_deg=angle))
    # Outer race fixed: the elements pass a point of it at n times the cage rate, and the
    # inner race sees them at n times the shaft-minus-cage rate.
    assert o.bpfo == pytest.approx(n * o.ftf)
    assert o.bpfi == pytest.approx(n * (1.0 - o.ftf))
    assert o.bpfo + o.bpfi == pytest.approx(n)
    r = d / big_d * math.cos(math.radians(angle))
    assert o.bsf == pytest.approx((big_d / (2 * d)) * (1 - r * r))


def test_a_contact_angle_brings_bpfo_and_bpfi_closer_to_half_n():
    flat = bearing_orders(BearingGeometry(n=10, d=8.0, D=40.0))
    angled = bearing_orders(BearingGeometry(n=10, d=8.0, D=40.0, angle_deg=30.0))
    assert abs(angled.bpfi - angled.bpfo) < abs(flat.bpfi - flat.bpfo)


def test_bearing_families_carry_the_orders_and_the_shaft():
    fams = bearing_orders(parse_bearing(MFPT + ',shaft=gear')).families()
    assert [f.name for f in fams] == ['BPFO', 'BPFI', 'BSF', 'FTF']
    assert all(f.shaft == 'gear' and not f.is_tooth_family for f in fams)
    assert fams[0].order == pytest.approx(3.245, abs=1e-4)


def test_parse_bearing_defaults_the_contact_angle_to_zero():
    assert parse_bearing('n=8,d=0.235,D=1.245').angle_deg == 0.0


@pytest.mark.parametrize('text,match', [
    ('n=8,d=0.235', 'lacks D'),
    ('n=8,d=0.235,D=1.245,x=3', "item 'x=3' is not KEY=VALUE"),
    ('n=8.5,d=0.235,D=1.245', 'n=.*must be an integer'),
    ('n=8,d=abc,D=1.245', 'could not convert'),
    ('n=8,d=1.3,D=1.245', r'd=1.3 must be smaller than the pitch diameter D=1.245'),
    ('n=2,d=0.235,D=1.245', r'n=2 must be an integer count of rolling elements in 3..200'),
    ('n=8,d=0.235,D=1.245,angle=95', r'angle=95.0 must be a contact angle in \[0, 90\)'),
    ('n=8,d=0.235,D=1.245,shaft=spindle', "shaft='spindle' must be 'pinion' or 'gear'"),
    ('n=8,d=-1,D=1.245', 'd=-1.0 must be a positive diameter'),
])
def test_bad_bearing_text_is_refused_naming_the_field(text, match):
    with pytest.raises(DiagnosisError, match=match):
        parse_bearing(text)
