"""Rewrite the wheel-build machine's Python paths baked into the ROS wheels' CMake files.

About twenty `*__rosidl_generator_pyExport.cmake` files in the ros-jazzy wheels name
`/opt/python/cp311-cp311/...` include and numpy paths that exist only where the wheels were built;
building a custom interface package fails until they name this interpreter's (PLATFORM.md, fix 3).
Idempotent: run it as often as you like.

Usage: python fix_wheel_cmake.py VENV
"""

from pathlib import Path
import re
import sys
import sysconfig

import numpy

BAKED_NUMPY = re.compile(
    r'/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_core/include')
BAKED_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+/include/python3\.\d+')


def main(venv):
    """Rewrite every baked path under VENV/share; print how many files changed."""
    numpy_include = numpy.get_include()
    python_include = sysconfig.get_paths()['include']
    changed = 0
    for path in sorted(Path(venv, 'share').rglob('*.cmake')):
        text = path.read_text()
        if '/opt/python/' not in text:
            continue
        fixed = BAKED_INCLUDE.sub(python_include, BAKED_NUMPY.sub(numpy_include, text))
        if fixed != text:
            path.write_text(fixed)
            changed += 1
    print(f'fix_wheel_cmake: rewrote {changed} CMake files to {python_include}, {numpy_include}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1]))
