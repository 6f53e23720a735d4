from setuptools import find_packages, setup

package_name = 'vswt_analysis'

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
    description=('Everything computed from the bags, without ROS: series, metrics, loads, report,'
                 ' Tables 1 and 2, scenario sets, plots and the in-process study harness.'),
    license='Apache-2.0',
)
