from glob import glob

from setuptools import find_packages, setup

package_name = 'swarm_mission'

setup(
    name=package_name,
    version='0.4.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/scenarios', glob('scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spill-swarm developers',
    maintainer_email='dev@spill-swarm.org',
    description='spill-swarm: the mission: scenarios and their loader, launcher and mission CLI, reference simulator, study, bench',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mission = swarm_mission.mission_cli:main',
            'reference_sim = swarm_mission.reference_cli:main',
            'bench = swarm_mission.bench:main',
            'study = swarm_mission.study:main',
            'radio_study = swarm_mission.radio_study:main',
            'safety_study = swarm_mission.safety_study:main',
            'sensing_study = swarm_mission.sensing_study:main',
            'study_report = swarm_mission.sweep:report_main',
            'discovery_server = swarm_mission.discovery:main',
            'example_forecast = swarm_mission.forecast_files:main',
        ],
    },
)
