import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'rins_imu_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'),
         [f for f in glob('config/*') if os.path.isfile(f)]),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='rins developers',
    maintainer_email='rins-dev@example.com',
    description='IMU emulator of the rotational INS: the gyro/accelerometer error model and noise applied to the exact truth increments of rins_kinematics, and the IMU node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'imu_sim_node = rins_imu_sim.node:main',
        ],
    },
)
