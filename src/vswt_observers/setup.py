
from setuptools import find_packages, setup

package_name = 'vswt_observers'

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
        'Observers of vswt: sliding mode observer (eqs 25-39) and nonlinear friction and '
        'disturbance observer (eqs 41-52).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vswt-smo = vswt_observers.smo_node:main',
            'vswt-nfdo = vswt_observers.nfdo_node:main',
            'vswt-wind_estimator = vswt_observers.wind_estimator_node:main',
        ],
    },
)
