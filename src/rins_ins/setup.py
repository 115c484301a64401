import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'rins_ins'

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
    description='Strapdown navigation of the rotational INS: un-rotation by the gimbal angles, WGS-84 strapdown mechanisation, stream synchronisation, and the INS node publishing fix, odometry and navigation error.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ins_node = rins_ins.node:main',
        ],
    },
)
