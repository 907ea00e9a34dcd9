"""Build script for headchair_driver (ament_python; also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'headchair_driver'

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
    description='Serial-port driver for the wheelchair base: framed protocol, watchdog, '
                'reconnection.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'driver_node = headchair_driver.driver_node:main',
        ],
    },
)
