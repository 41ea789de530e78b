"""Reading parameters from a ROS 2 parameters file (``config/*.yaml``) without ROS.

The default file is looked up, in this order: the ament share directory (a colcon install),
``<prefix>/share/lmpc_walking_ros/config`` (a pip install), and the source tree's ``config/``
next to ``src/`` (an editable install or a checkout).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import yaml

from .errors import InputError
from .params import WalkingParams

PACKAGE = 'lmpc_walking_ros'
DEFAULT_FILE = 'hrp2.yaml'


def config_dirs() -> list[Path]:
    """Candidate ``config/`` directories, best first (existing ones only)."""
    found: list[Path] = []
    if os.environ.get('AMENT_PREFIX_PATH'):
        try:
            from ament_index_python.packages import get_package_share_directory
            found.append(Path(get_package_share_directory(PACKAGE)) / 'config')
        except (ImportError, LookupError, ValueError):
            pass
    found.append(Path(sys.prefix) / 'share' / PACKAGE / 'config')
    found.append(Path(__file__).resolve().parents[3] / 'config')
    return [d for d in found if d.is_dir()]


def default_params_file(name: str = DEFAULT_FILE) -> Path:
    for d in config_dirs():
        if (d / name).is_file():
            return d / name
    raise FileNotFoundError(f'{name} not found in any of {config_dirs()}')


def read_ros_parameters(path: str | os.PathLike) -> dict[str, Any]:
    """The ``ros__parameters`` mapping of the first node entry of a parameters file."""
    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, dict):
        raise InputError(f'{path}: not a ROS 2 parameters file')
    for entry in doc.values():
        if isinstance(entry, dict) and isinstance(entry.get('ros__parameters'), dict):
            return dict(entry['ros__parameters'])
    raise InputError(f'{path}: no ros__parameters section')


def load_walking_params(path: str | os.PathLike | None = None) -> WalkingParams:
    """WalkingParams from a parameters file (the default file if ``path`` is None).

    Keys that are not walking parameters (the node's own) are ignored.
    """
    values = read_ros_parameters(path or default_params_file())
    known = WalkingParams().flat()
    chosen = {}
    for k, v in values.items():
        if k in known:
            chosen[k] = tuple(v) if isinstance(v, list) else v
    return WalkingParams().with_values(**chosen)
