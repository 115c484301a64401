import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'rins_turntable'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'),
         [f for f in glob('config/*') if os.path.isfile(f)]),
        (os.path.join('share', package_name, 'urdf'), glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='rins developers',
    maintainer_email='rins-dev@example.com',
    description='Dual-axis gimbal (turntable) of the rotational INS: the encoder model, the gimbal URDF and the turntable node publishing the gimbal state, joint states and /tf of a rins_kinematics schedule.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'turntable_node = rins_turntable.node:main',
        ],
    },
)
