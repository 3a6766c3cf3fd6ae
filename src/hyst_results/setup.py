from setuptools import find_packages, setup

package_name = 'hyst_results'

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
    description='Result documents: each command reruns an experiment family and writes its document under docs/results.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hyst_results_reluctance = hyst_results.reluctance:main',
            'hyst_results_pseudo_phaser = hyst_results.pseudo_phaser:main',
            'hyst_sweep = hyst_results.latm_sweep:main',
            'hyst_results_lssvm = hyst_results.lssvm_rst:main',
            'hyst_tune_latm = hyst_results.latm_tune:main',
            'hyst_compare = hyst_results.compare:main',
            'hyst_results_studies = hyst_results.studies:main',
            'hyst_truth_sensitivity = hyst_results.truth_sensitivity:main',
        ],
    },
)
