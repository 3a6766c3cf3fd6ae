from setuptools import find_packages, setup

package_name = 'hyst_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['fastdds_bench.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hyst bench maintainers',
    maintainer_email='bench@hyst-bench.org',
    description=('Bench interface of the hysteresis HIL bench: topics, QoS, channel map,'
                 ' stamps and typed parameter sets.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
    },
)
