from setuptools import find_packages, setup

package_name = 'uav_agent'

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
    maintainer='spill-swarm developers',
    maintainer_email='dev@spill-swarm.org',
    description='spill-swarm: uav_agent',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'uav_agent = uav_agent.agent_node:main',
            'uav_agent_container = uav_agent.container:main',
        ],
    },
)
