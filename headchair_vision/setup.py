"""Build script for headchair_vision (ament_python; also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'headchair_vision'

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
    description='Camera sources, face and eye features, homography and optical-flow head pose '
                '(paper section 2.1-2.2).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'camera_node = headchair_vision.camera_node:main',
            'vision_node = headchair_vision.vision_node:main',
            'headchair_estimate = headchair_vision.estimate:main',
        ],
    },
)
