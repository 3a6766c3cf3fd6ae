from setuptools import find_packages, setup

package_name = 'hyst_experiments'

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
    description='Experiments on the bench: scenarios, the experiment runner, the batch path, run summaries and the analysis of bags, studies on Dask (hyst_experiment, hyst_analyze, hyst_study).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hyst_experiment = hyst_experiments.runner:main',
            'hyst_demo = hyst_experiments.demo:main',
            'hyst_params = hyst_experiments.param_docs:main',
            'hyst_analyze = hyst_experiments.tools.analyze:main',
            'hyst_study = hyst_experiments.study.cli:main',
        ],
    },
)
