"""Build script of the ``gear_sim_node`` ament_python package (colcon and pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'gear_sim_node'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'tests']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='gear-monitoring maintainers',
    maintainer_email='maintainers@gear-monitoring.invalid',
    description=(
                 '6-DOF spur-gear dynamic model with circular spalls on pinion teeth '
                 '(potential-energy TVMS), the simulator and bag-replay nodes, and the gear-sim '
                 'tool.'),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'sim_node = gear_sim_node.sim_node:main',
            'replay_node = gear_sim_node.replay_node:main',
            'gear-sim = gear_sim_node.cli:main',
        ],
    },
)
