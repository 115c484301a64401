import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'rins_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={package_name: ['scenarios/*.yaml']},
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
    description='ROS-free foundations of rins: units, WGS-84 Earth model, rotations, configuration keys and the scenario schema with the built-in scenarios.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
