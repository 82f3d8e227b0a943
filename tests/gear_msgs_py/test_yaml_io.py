"""gear_msgs_py.yaml_io: libyaml's parser and emitter give what PyYAML's Python ones give."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from gear_msgs_py import yaml_io
from gear_msgs_py.bag.layout import OFFERED_QOS

REPO = Path(__file__).resolve().parents[2]
CATALOG = sorted(REPO.glob('bags/**/metadata.yaml'))


def test_the_catalog_is_there():
    assert len(CATALOG) >= 10


@pytest.mark.parametrize('path', CATALOG, ids=lambda p: p.parent.name)
def test_a_bags_metadata_is_read_and_written_as_the_python_yaml_does(path):
    # The bag writer emits metadata.yaml, rosbag2's serialized_metadata and the QoS
    # profiles with yaml_io.safe_dump; its bytes must stay what yaml.safe_dump writes.
    text = path.read_text(encoding='utf-8')
    data = yaml_io.safe_load(text)
    assert data == yaml.safe_load(text)
    for obj in (data, data['rosbag2_bagfile_information']):
        assert yaml_io.safe_dump(obj, sort_keys=False) == yaml.safe_dump(obj, sort_keys=False)


def test_the_qos_profiles_are_written_as_the_python_yaml_does():
    for profiles in OFFERED_QOS.values():
        options = dict(sort_keys=False, default_flow_style=False)
        assert yaml_io.safe_dump(profiles, **options) == yaml.safe_dump(profiles, **options)


def test_awkward_values_are_written_as_the_python_yaml_does():
    data = {'text': 'ünïcödé: "quoted" and \'single\'', 'long': 'x ' * 120, 'empty': '',
            'none': None, 'yes': 'yes', 'float': 1e-300, 'nan': float('nan'),
            'nested': [{'a': [1, 2.5, True]}, []], 'multi': 'line one\nline two'}
    for options in ({}, {'sort_keys': False}, {'default_flow_style': False}):
        assert yaml_io.safe_dump(data, **options) == yaml.safe_dump(data, **options), options
