"""Build script for headchair_control (ament_python; also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'headchair_control'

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
    description='Kinematic head-to-velocity controller, inverse-dynamics compensation and the '
                'safety gate (paper section 3).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'kinematic_node = headchair_control.kinematic_node:main',
            'dynamic_node = headchair_control.dynamic_node:main',
        ],
    },
)
