from setuptools import find_packages, setup

package_name = 'swarm_tools'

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
    description='spill-swarm: tools: recorder, player, bag reader, run-folder writer, report and figures, Rerun export and live bridge',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = swarm_tools.recorder:main',
            'player = swarm_tools.player:main',
            'rerun_bridge = swarm_tools.rerun_bridge:main',
            'report = swarm_tools.report_cli:main',
        ],
    },
)
