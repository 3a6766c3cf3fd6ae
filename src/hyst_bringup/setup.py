from glob import glob

from setuptools import find_packages, setup

package_name = 'hyst_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/models', glob('models/*.npz')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hyst bench maintainers',
    maintainer_email='bench@hyst-bench.org',
    description='Bring-up of the hysteresis HIL bench: scenarios, launch files, '
                'experiment runner, recorder, replay and analysis.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = hyst_bringup.recorder_node:main',
            'hyst_experiment = hyst_bringup.experiment:main',
            'hyst_demo = hyst_bringup.demo:main',
            'hyst_params = hyst_bringup.param_docs:main',
            'hyst_results_reluctance = hyst_bringup.results.reluctance:main',
            'hyst_bench_mnn = hyst_bringup.bench.mnn:main',
            'hyst_bench_lssvm = hyst_bringup.bench.lssvm:main',
            'hyst_bench_cores = hyst_bringup.bench.cores:main',
            'hyst_bench = hyst_bringup.bench.report:main',
            'hyst_characterise = hyst_bringup.characterise:main',
            'hyst_identify = hyst_bringup.identification.identify:main',
            'hyst_identify_lssvm = hyst_bringup.identification.lssvm_fit:main',
            'hyst_identify_operator = hyst_bringup.identification.operator_nn:main',
            'hyst_design_phaser = hyst_bringup.identification.phaser_design:main',
            'hyst_identify_residual = hyst_bringup.identification.residual_nn:main',
            'hyst_results_pseudo_phaser = hyst_bringup.results.pseudo_phaser:main',
            'hyst_sweep = hyst_bringup.results.latm:main',
            'hyst_results_lssvm = hyst_bringup.results.lssvm_rst:main',
            'hyst_tune_latm = hyst_bringup.results.latm_tune:main',
            'hyst_bench_latm = hyst_bringup.bench.latm:main',
            'hyst_analyze = hyst_bringup.tools.analyze:main',
            'hyst_replay = hyst_bringup.tools.replay:main',
            'hyst_bag_info = hyst_bringup.tools.bag_info:main',
            'hyst_bench_bag = hyst_bringup.bench.bag_read:main',
            'hyst_reliability = hyst_bringup.reliability.report:main',
            'hyst_lockstep_loss = hyst_bringup.reliability.lockstep_loss:main',
            'hyst_compare = hyst_bringup.results.compare:main',
        ],
    },
)
