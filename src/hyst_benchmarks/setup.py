from setuptools import find_packages, setup

package_name = 'hyst_benchmarks'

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
    description='Benchmarks of the bench (make bench): ping-pong, lockstep loop, core step costs, recorder rate, wall-clock timing; writes docs/PERFORMANCE.md.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hyst_benchmark_mnn = hyst_benchmarks.mnn:main',
            'hyst_benchmark_lssvm = hyst_benchmarks.lssvm:main',
            'hyst_benchmark_cores = hyst_benchmarks.cores:main',
            'hyst_benchmark = hyst_benchmarks.report:main',
            'hyst_benchmark_latm = hyst_benchmarks.latm:main',
            'hyst_benchmark_bag = hyst_benchmarks.bag_read:main',
            'hyst_benchmark_study = hyst_benchmarks.study_engine:main',
            'hyst_benchmark_pso = hyst_benchmarks.pso_fit:main',
        ],
    },
)
