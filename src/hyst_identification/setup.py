from setuptools import find_packages, setup

package_name = 'hyst_identification'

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
    description='Offline identification and training whose output is model files: characterisation data sets, PSO, JA fit, NN inverse, LS-SVM, operator models, phaser design.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hyst_calibrate_truth = hyst_identification.calibrate_truth:main',
            'hyst_characterise = hyst_identification.characterise:main',
            'hyst_identify = hyst_identification.identify:main',
            'hyst_identify_lssvm = hyst_identification.lssvm_fit:main',
            'hyst_identify_operator = hyst_identification.operator_nn:main',
            'hyst_design_phaser = hyst_identification.phaser_design:main',
            'hyst_identify_residual = hyst_identification.residual_nn:main',
            'hyst_calibrate_preisach = hyst_identification.preisach_calibration:main',
        ],
    },
)
