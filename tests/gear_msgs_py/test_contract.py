import re
from pathlib import Path

from gear_msgs_py import contract

README = (Path(__file__).resolve().parents[2] / 'README.md').read_text()


def test_every_topic_but_diagnostics_is_relative_so_namespaces_work():
    names = [contract.FRAMES_TOPIC, contract.METADATA_TOPIC, contract.TACHO_TOPIC,
             *(t for t, _, _ in contract.RESULT_TOPICS.values())]
    assert all(not n.startswith('/') for n in names)
    assert contract.DIAGNOSTICS_TOPIC == '/diagnostics'
    assert len(set(names)) == len(names)


def test_a_gearbox_namespace_joins_the_relative_topics_and_bad_namespaces_are_refused():
    import pytest

    from gear_msgs_py.errors import ParameterError

    assert contract.in_namespace('/gearbox_1', contract.FRAMES_TOPIC) == \
        '/gearbox_1/vibration/frames'
    assert contract.in_namespace('/plant/gb_2', contract.TACHO_TOPIC) == \
        '/plant/gb_2/tacho/pinion_rpm'
    assert contract.in_namespace('/', contract.METADATA_TOPIC) == '/vibration/metadata'
    assert contract.in_namespace('/gearbox_1', contract.DIAGNOSTICS_TOPIC) == '/diagnostics'
    for good in ('/', '/gearbox_1', '/_a/b2/C'):
        assert contract.is_namespace(good), good
    for bad in ('', 'gearbox_1', '/gearbox_1/', '//a', '/a//b', '/1a', '/a b', '/a-b', None):
        assert not contract.is_namespace(bad), bad
    with pytest.raises(ParameterError, match="namespace 'gearbox_1': expected an absolute"):
        contract.in_namespace('gearbox_1', contract.FRAMES_TOPIC)


def test_readme_table_lists_every_topic_of_the_contract_with_its_unit():
    rows = {m[1]: m[2] for m in re.finditer(r'^\| `([^`]+)` \| `([^`]+)` \|', README, re.M)}
    assert rows[contract.FRAMES_TOPIC] == 'sensor_msgs/msg/LaserScan'
    assert rows[contract.DIAGNOSTICS_TOPIC] == 'diagnostic_msgs/msg/DiagnosticArray'
    for key, (topic, unit, _) in contract.RESULT_TOPICS.items():
        assert rows.get(topic) == 'std_msgs/msg/Float64', f'{key}: {topic} not in README'
        line = next(line for line in README.splitlines() if f'| `{topic}` |' in line)
        assert line.rstrip().endswith(f'| {unit.replace("^2", "²")} |'), line


#: The ROS shells: the only modules allowed to import rclpy (nodes, the DAQ bridge helper, QoS).
ROS_MODULES = frozenset({'gear_msgs_py.bridge', 'gear_msgs_py.qos', 'gear_diag_node.diag_node',
                         'gear_sim_node.sim_node', 'gear_sim_node.replay_node'})


def _all_modules() -> list[str]:
    import importlib.util
    import pkgutil

    names = []
    for package in ('gear_msgs_py', 'gear_sim_node', 'gear_diag_node', 'gear_model_gap'):
        spec = importlib.util.find_spec(package)
        names.append(package)
        names += [m.name for m in pkgutil.walk_packages(spec.submodule_search_locations,
                                                        prefix=f'{package}.')]
    return sorted(names)


def test_every_library_module_imports_without_rclpy():
    import subprocess
    import sys

    libraries = [m for m in _all_modules() if m not in ROS_MODULES]
    assert {'gear_diag_node.dsp.pipeline', 'gear_sim_node.model.simulator',
            'gear_msgs_py.metadata', 'gear_diag_node.parameters'} <= set(libraries)
    code = ('import importlib, sys\n'
            f'for name in {libraries!r}:\n'
            '    importlib.import_module(name)\n'
            '    assert "rclpy" not in sys.modules, (name, sorted(m for m in sys.modules '
            'if "rcl" in m))\n')
    subprocess.run([sys.executable, '-c', code], check=True)


def test_the_modules_allowed_rclpy_are_the_ros_shells_and_exist():
    import importlib.util

    for name in ROS_MODULES:
        source = importlib.util.find_spec(name).origin
        with open(source, encoding='utf-8') as f:
            assert 'rclpy' in f.read(), name
