from setuptools import find_packages, setup

package_name = 'sim_world'

setup(
    name=package_name,
    version='0.4.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spill-swarm developers',
    maintainer_email='dev@spill-swarm.org',
    description='spill-swarm: the world: double integrators of eq. 19, dispersant deposition, coverage metrics, the world node (owner of /clock)',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_world = sim_world.world_node:main',
        ],
    },
)
