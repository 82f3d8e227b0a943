"""rig_model: the compared model is configured from the input's metadata and a YAML."""

import math

import pytest

from gear_model_gap.errors import ModelGapError
from gear_model_gap.rig import rig_model
from gear_sim_node.model import SimConfig


def test_without_a_yaml_the_model_is_the_table_1_pair_at_the_input_speed_and_rate():
    rig = rig_model(fs_hz=32768.0, rpm=3000.0, teeth_pinion=16, teeth_gear=24)
    base = SimConfig()
    assert rig.config.pair == base.pair
    assert (rig.config.rpm, rig.config.fs_hz) == (3000.0, 32768.0)
    assert any('Table 1' in s for s in rig.sources)


def test_other_tooth_counts_rescale_the_wheel_bodies_as_discs():
    rig = rig_model(fs_hz=65536.0, rpm=1500.0, teeth_pinion=32, teeth_gear=48)
    p = rig.config.pair
    assert (p.pinion.teeth, p.gear.teeth) == (32, 48)
    # Steel disc of the pitch radius 32 x 4.5 mm / 2, face width 14 mm, bore radius 10 mm.
    r, b, w = 0.072, 0.010, 0.014
    mass = 7850.0 * math.pi * (r * r - b * b) * w
    assert p.pinion.mass_kg == pytest.approx(mass, rel=1e-9)
    assert p.pinion.inertia_kgm2 == pytest.approx(0.5 * mass * (r * r + b * b), rel=1e-9)
    assert rig.config.input_torque_nm == SimConfig().input_torque_nm


def test_a_yaml_model_is_used_and_the_torque_from_the_input_balances_the_load(tmp_path):
    path = tmp_path / 'rig.yaml'
    path.write_text('pair:\n  module_m: 0.002\n  face_width_m: 0.012\n', encoding='utf-8')
    rig = rig_model(fs_hz=65536.0, rpm=1800.0, torque_nm=10.0, model_yaml=path)
    assert rig.config.pair.module_m == 0.002
    assert rig.config.load_torque_nm == pytest.approx(10.0 * 24 / 16)


def test_a_yaml_with_an_unknown_key_is_refused_naming_it(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('pair:\n  modul_m: 0.002\n', encoding='utf-8')
    with pytest.raises(ModelGapError, match='modul_m'):
        rig_model(fs_hz=65536.0, rpm=1800.0, model_yaml=path)
