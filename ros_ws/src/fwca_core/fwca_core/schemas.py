"""ROS 2 message schemas for MCAP, assembled from the `.msg` files of the install.

rosbag2 stores each channel's schema as `ros2msg` text: the top-level definition, then every
type it depends on once, each block headed by a line of 80 '=' and `MSG: pkg/Type`. The RIHS01
type hash comes from the `.json` rosidl writes beside each `.msg`.
"""

import json
import os
from pathlib import Path

PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring',
}
SEPARATOR = '=' * 80


def _share_dirs():
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            yield Path(prefix) / 'share'


def _find(type_name, suffix):
    package, _, name = type_name.split('/')
    for share in _share_dirs():
        candidate = share / package / 'msg' / f'{name}{suffix}'
        if candidate.is_file():
            return candidate
    raise LookupError(f'no {suffix} file for {type_name} under AMENT_PREFIX_PATH')


def _field_types(text, package):
    """Yield the non-primitive `pkg/msg/Type` names a .msg text uses, in order."""
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        type_token, _, rest = line.partition(' ')
        if '=' in rest.split(' ', 1)[0] or '=' in type_token:
            continue  # a constant
        base = type_token.split('[', 1)[0].split('<=', 1)[0]
        if base in PRIMITIVES:
            continue
        if '/' in base:
            dep_package, dep_name = base.split('/')
        elif base == 'Header':
            dep_package, dep_name = 'std_msgs', 'Header'
        else:
            dep_package, dep_name = package, base
        yield f'{dep_package}/msg/{dep_name}'


def schema_text(type_name: str) -> str:
    """Return the full ros2msg schema text of `pkg/msg/Type` with its dependencies."""
    top = _find(type_name, '.msg').read_text()
    blocks, seen, pending = [], {type_name}, list(_field_types(top, type_name.split('/')[0]))
    while pending:
        dependency = pending.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        text = _find(dependency, '.msg').read_text()
        package, _, name = dependency.split('/')
        blocks.append(f'{SEPARATOR}\nMSG: {package}/{name}\n{text}')
        # Depth first, like rosbag2: this type's own dependencies come right after it.
        pending[0:0] = list(_field_types(text, package))
    return '\n'.join([top] + blocks)


def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash string of `pkg/msg/Type`."""
    document = json.loads(_find(type_name, '.json').read_text())
    for entry in document['type_hashes']:
        if entry['type_name'] == type_name:
            return entry['hash_string']
    raise LookupError(f'no type hash for {type_name}')
