from setuptools import find_packages, setup

package_name = 'hyst_reliability'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hyst bench maintainers',
    maintainer_email='bench@hyst-bench.org',
    description='The reliability harness: fault scenarios with separate processes, network namespaces, bad-input suites and docs/RELIABILITY.md.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hyst_reliability = hyst_reliability.report:main',
            'hyst_lockstep_loss = hyst_reliability.lockstep_loss:main',
        ],
    },
)
