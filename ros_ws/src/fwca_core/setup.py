"""Build script of fwca_core (ament_python)."""

from setuptools import find_packages, setup

package_name = 'fwca_core'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='fwca developers',
    maintainer_email='dev@fwca.invalid',
    description='ROS-free core of fwca: physics, scenarios, collision-avoidance modules.',
    license='Apache-2.0',
)
