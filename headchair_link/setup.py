"""Build script for headchair_link (ament_python; also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'headchair_link'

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
    description='Authenticated relay between the camera computer and the chair computer.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'link_node = headchair_link.link_node:main',
            'headchair_pair = headchair_link.pair:main',
        ],
    },
)
