from setuptools import find_packages, setup

package_name = 'hyst_plant_node'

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
    description=('Plant emulator of the hysteresis HIL bench: power amplifier, '
                 'hysteretic actuators, moving mass and sensors.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_node = hyst_plant_node.plant_node:main',
        ],
    },
)
