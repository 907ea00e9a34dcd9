"""Build script for headchair_panel (ament_python; also installable with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'headchair_panel'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['static/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='headchair developers',
    maintainer_email='dev@headchair.invalid',
    description="How people drive the chair: the caregiver's web panel and the user's "
                'hands-free arm/disarm gesture.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'headchair_panel = headchair_panel.panel_node:main',
            'gesture_node = headchair_panel.gesture_node:main',
        ],
    },
)
