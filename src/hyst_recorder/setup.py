from setuptools import find_packages, setup

package_name = 'hyst_recorder'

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
    description="The bench's recorder node and its bag library (rosbag2 MCAP writer, readers, repair) with the bag tools: hyst_bag_info, hyst_replay.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = hyst_recorder.recorder_node:main',
            'hyst_replay = hyst_recorder.tools.replay:main',
            'hyst_bag_info = hyst_recorder.tools.bag_info:main',
        ],
    },
)
