
from setuptools import find_packages, setup

package_name = 'vswt_bringup'

data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='vswt',
    maintainer_email='vswt@example.org',
    description=(
        'The launcher, the simulation clock (lockstep), the recorder and replay nodes, the'
        ' run/compare/table1 orchestration and the `vswt` command line.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vswt = vswt_bringup.cli:main',
            'vswt-clock = vswt_bringup.clock_node:main',
            'vswt-recorder = vswt_bringup.recorder_node:main',
        ],
    },
)
