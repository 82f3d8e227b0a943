"""Build script of the ``gear_model_gap`` ament_python package (colcon and pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'gear_model_gap'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'tests']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='gear-monitoring maintainers',
    maintainer_email='maintainers@gear-monitoring.invalid',
    description=('Model-gap workflow: which physical effect the gear model lacks to explain '
                 'a measurement, fitted and scored; the gear-model-gap tool.'),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'gear-model-gap = gear_model_gap.cli:main',
        ],
    },
)
