from setuptools import find_packages, setup

package_name = 'vswt_bag'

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
    description='rosbag2 (Jazzy) bags in MCAP storage, written and read without ROS.',
    license='Apache-2.0',
)
