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
    description='ROS plumbing shared by every headchair package: process life, parameter '
                'descriptors, the QoS of every contract topic, stamp conversion.',
    license='Apache-2.0',
)
