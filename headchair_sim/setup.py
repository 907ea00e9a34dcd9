"""Build script for headchair_sim (ament_python; also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'headchair_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='headchair developers',
    maintainer_email='dev@headchair.invalid',
    description='Simulated wheelchair (paper Eq. 28-29), serial chair emulator and experiment '
                'tools.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = headchair_sim.sim_node:main',
            'chair_emulator = headchair_sim.chair_emulator:main',
            'headchair_record = headchair_sim.experiments.record_node:main',
            'headchair_replay = headchair_sim.experiments.replay_node:main',
            'headchair_report = headchair_sim.experiments.report:main',
            'headchair_status = headchair_sim.experiments.status_node:main',
        ],
    },
)
