
from setuptools import find_packages, setup

package_name = 'vswt_wind'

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
        "Wind node of vswt: constant, step, ramp, sinusoid (the paper's profiles), IEC 61400-1 "
        "turbulence (Kaimal) and extreme operating gust, CSV, OpenFAST .hh and TurbSim .bts "
        "hub-height wind speed."
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vswt-wind = vswt_wind.wind_node:main',
        ],
    },
)
