
from setuptools import find_packages, setup

package_name = 'vswt_plant'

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
        'The 8-state nonlinear 5 MW variable-speed wind turbine (eqs 1-19, 22) as a ROS 2 node: '
        'publishes the measured rotor speed and, on a separate evaluation topic, the ground truth.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vswt-plant = vswt_plant.plant_node:main',
            'vswt-anemometer = vswt_plant.anemometer_node:main',
        ],
    },
)
