"""Where the project's data lives: config/ and scenarios/ at the repository root.

`FWCA_ROOT` overrides the root (for an install that is not a checkout). Otherwise the root is found
from this file's real location, which a colcon --symlink-install keeps inside the checkout.
"""

import os
from pathlib import Path


def project_root() -> Path:
    """Return the repository root (the folder holding config/ and scenarios/)."""
    override = os.environ.get('FWCA_ROOT')
    if override:
        return Path(override)
    return Path(__file__).resolve().parents[4]


def config_dir() -> Path:
    """Return the project's config/ directory."""
    return project_root() / 'config'


def scenarios_dir() -> Path:
    """Return the project's scenarios/ directory."""
    return project_root() / 'scenarios'
