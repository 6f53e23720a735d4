
from setuptools import find_packages, setup

package_name = 'vswt_controller'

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
        'Controllers of vswt, one node each on the same topics: SWTC (eq. 84), SMC, QSMC, PI, QFT, '
        'their full-range pairs and NREL ROSCO.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vswt-swtc = vswt_controller.swtc_node:main',
            'vswt-qsmc = vswt_controller.qsmc_node:main',
            'vswt-smc = vswt_controller.smc_node:main',
            'vswt-pi = vswt_controller.pi_node:main',
            'vswt-qft = vswt_controller.qft_node:main',
            'vswt-openloop = vswt_controller.openloop_node:main',
            'vswt-rosco = vswt_controller.rosco_node:main',
            'vswt-swtc_pi = vswt_controller.full_range_node:main_swtc_pi',
            'vswt-qft_full = vswt_controller.full_range_node:main_qft_full',
            'vswt-smc_full = vswt_controller.full_range_node:main_smc_full',
            'vswt-qsmc_full = vswt_controller.full_range_node:main_qsmc_full',
        ],
    },
)
