"""colcon build of src/ lays the packages out where ros2 run and the ament index look."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = {
    'gear_msgs_py': ['file_bridge'],
    'gear_sim_node': ['sim_node', 'replay_node'],
    'gear_diag_node': ['diag_node'],
    'gear_model_gap': ['gear-model-gap'],
}


@pytest.fixture(scope='module')
def install_base(tmp_path_factory):
    root = tmp_path_factory.mktemp('colcon')
    colcon = Path(sys.executable).parent / 'colcon'
    result = subprocess.run(
        [str(colcon), '--log-base', str(root / 'log'), 'build', '--base-paths',
         str(REPO / 'src'), '--build-base', str(root / 'build'), '--install-base',
         str(root / 'install')],
        cwd=root, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    for name in PACKAGES:
        assert f'Finished <<< {name}' in result.stdout
    return root / 'install'


@pytest.mark.parametrize('package', sorted(PACKAGES))
def test_every_executable_lands_where_ros2_run_looks(install_base, package):
    from ament_index_python.packages import get_package_prefix

    prefix_path = os.pathsep.join(str(install_base / p) for p in PACKAGES)
    os.environ['AMENT_PREFIX_PATH'] = prefix_path
    try:
        prefix = Path(get_package_prefix(package))
    finally:
        del os.environ['AMENT_PREFIX_PATH']
    assert prefix == install_base / package
    # ros2 run <package> <exe> executes <prefix>/lib/<package>/<exe>
    for exe in PACKAGES[package]:
        path = prefix / 'lib' / package / exe
        assert path.is_file(), f'{path} missing'
        assert os.access(path, os.X_OK), f'{path} not executable'
    assert (prefix / 'share' / package / 'package.xml').is_file()
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    assert marker.is_file()


@pytest.mark.parametrize('package', ['gear_sim_node', 'gear_diag_node'])
def test_launch_and_config_files_are_installed_into_share(install_base, package):
    share = install_base / package / 'share' / package
    launches = sorted(p.name for p in (share / 'launch').glob('*.launch.py'))
    configs = sorted(p.name for p in (share / 'config').glob('*.yaml'))
    assert launches, f'no launch files in {share}'
    assert configs, f'no YAML parameters in {share}'
    assert launches == sorted(p.name for p in (REPO / 'src' / package / 'launch')
                              .glob('*.launch.py'))


def test_installed_executable_runs_from_the_install_tree(install_base, tmp_path):
    exe = install_base / 'gear_msgs_py' / 'lib' / 'gear_msgs_py' / 'file_bridge'
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(
        str(install_base / p / 'lib' / 'python3.11' / 'site-packages') for p in PACKAGES)}
    result = subprocess.run([str(exe), '--help'], capture_output=True, text=True, env=env,
                            cwd=tmp_path, timeout=60)
    assert result.returncode == 0, result.stderr
    assert 'gear-file-bridge' in result.stdout
