from glob import glob

from setuptools import find_packages, setup

package_name = 'sim_world'

setup(
    name=package_name,
    version='0.1.0',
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
    description='spill-swarm: sim_world',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_world = sim_world.world_node:main',
            'reference_sim = sim_world.reference_cli:main',
            'recorder = sim_world.recorder:main',
            'mission = sim_world.mission_cli:main',
            'report = sim_world.report_cli:main',
            'bench = sim_world.bench:main',
            'study = sim_world.study:main',
            'player = sim_world.player:main',
            'rerun_bridge = sim_world.rerun_bridge:main',
        ],
    },
)
