"""Build script of fwca_sim (ament_python): installs the node executables into lib/fwca_sim."""

from setuptools import find_packages, setup

package_name = 'fwca_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', ['launch/swarm.launch.py']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='fwca developers',
    maintainer_email='dev@fwca.invalid',
    description='ROS 2 nodes of fwca: world simulator, per-aircraft agent, recorder.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'world = fwca_sim.world_node:main',
            'agent = fwca_sim.agent_node:main',
            'recorder = fwca_sim.recorder_node:main',
        ],
    },
)
