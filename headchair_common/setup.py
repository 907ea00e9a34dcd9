"""Build script for headchair_common (ament_python; also installable with plain pip)."""
from setuptools import find_packages, setup

PACKAGE = 'headchair_common'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='headchair developers',
    maintainer_email='dev@headchair.invalid',
    description='Shared by every headchair executable: rclpy start-up, spinning, signal '
                'shutdown, and the safety gate\'s buttons as every person-facing interface '
                'presses them.',
    license='Apache-2.0',
)
