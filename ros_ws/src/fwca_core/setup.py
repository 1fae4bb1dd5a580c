"""Build script of fwca_core (ament_python)."""

from pathlib import Path

from setuptools import find_packages, setup

package_name = 'fwca_core'
# The project's data (config/, scenarios/ at the repository root) goes to share/fwca_core/, where
# fwca_core.paths finds it in an install that is not a checkout.
ROOT = Path('..', '..', '..')


def _data(folder):
    """Return setup()'s data_files entries of every file under ROOT/folder, by directory."""
    entries = {}
    for path in sorted((ROOT / folder).rglob('*')):
        if path.is_file() and '__pycache__' not in path.parts:
            target = Path('share', package_name, path.parent.relative_to(ROOT))
            entries.setdefault(str(target), []).append(str(path))
    return list(entries.items())


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *_data('config'),
        *_data('scenarios'),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='fwca developers',
    maintainer_email='dev@fwca.invalid',
    description='ROS-free core of fwca: physics, scenarios, collision-avoidance modules.',
    license='Apache-2.0',
)
