"""Where the project's data lives: config/ and scenarios/.

In a checkout (a colcon --symlink-install keeps this file inside it) they are at the repository
root. In a full install (`colcon build` without symlinks) they are installed under
`share/fwca_core/`, found through the ament index's layout: `<prefix>/share/fwca_core` of the
prefix this package is installed in, else of each prefix on AMENT_PREFIX_PATH (read as a path
list, so the core imports nothing of ROS). `FWCA_ROOT` overrides both.
"""

import os
from pathlib import Path

PACKAGE = 'fwca_core'


def _is_data_root(folder: Path) -> bool:
    return (folder / 'config' / 'algorithm.yaml').is_file()


def _installed_share() -> Path | None:
    """Return the share/fwca_core folder of an install that holds the data, or None."""
    here = Path(__file__).resolve()
    # <prefix>/lib/pythonX.Y/site-packages/fwca_core/paths.py
    candidates = [here.parents[4] / 'share' / PACKAGE] if len(here.parents) > 4 else []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'share' / PACKAGE)
    return next((c for c in candidates if _is_data_root(c)), None)


def project_root() -> Path:
    """Return the folder holding config/ and scenarios/.

    A checkout's root, or an install's share/fwca_core.
    """
    override = os.environ.get('FWCA_ROOT')
    if override:
        return Path(override)
    checkout = Path(__file__).resolve().parents[4]
    if _is_data_root(checkout):
        return checkout
    return _installed_share() or checkout


def config_dir() -> Path:
    """Return the project's config/ directory."""
    return project_root() / 'config'


def scenarios_dir() -> Path:
    """Return the project's scenarios/ directory."""
    return project_root() / 'scenarios'
