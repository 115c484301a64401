import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'rins_tools'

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
    description='Tools of rins: the ./rins command line, the orchestrator of a run, the MCAP recorder and player, the batch engine and the reports.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = rins_tools.recorder:main',
            'player = rins_tools.player:main',
            'rins = rins_tools.cli:main',
            'emulated_ins = rins_tools.emulated_ins:main',
            'foxglove_bridge = rins_tools.foxglove_bridge:main',
        ],
    },
)
