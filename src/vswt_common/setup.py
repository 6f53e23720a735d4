import os

from setuptools import find_packages, setup

package_name = 'vswt_common'

data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]

# The turbine's Table A1 lives once, in the repository's config/; install it with the package
# so that an installed node finds it without the source tree.
_config = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'config')
if os.path.isdir(_config):
    for _root, _dirs, _files in os.walk(_config):
        _rel = os.path.relpath(_root, os.path.join(_config, '..'))
        data_files.append((os.path.join('share', package_name, _rel),
                           [os.path.join(_root, f) for f in sorted(_files)
                            if f.endswith(('.yaml', '.csv'))]))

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
        'Shared runtime of the vswt nodes: turbine parameters (Table A1), parameter schemas and '
        'validation, topic names and QoS, the lockstep handshake and the node runner.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
