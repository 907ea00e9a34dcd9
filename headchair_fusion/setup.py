"""Build script for headchair_fusion (ament_python; also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'headchair_fusion'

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
    description='Decentralized Kalman fusion of the homography and optical-flow head yaw '
                '(paper section 2.3).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fusion_node = headchair_fusion.fusion_node:main',
        ],
    },
)
