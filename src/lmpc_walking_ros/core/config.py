"""Reading parameters from a ROS 2 parameters file (``config/*.yaml``) without ROS.

The default file is looked up in the directories a caller gives first (the ROS layer passes
the ament share directory of a colcon install), then ``<prefix>/share/lmpc_walking_ros/config``
(a pip install), then the source tree's ``config/`` next to ``src/`` (an editable install or
a checkout).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from .errors import InputError
from .params import WalkingParams

PACKAGE = 'lmpc_walking_ros'
DEFAULT_FILE = 'hrp2.yaml'


def config_dirs(first: Sequence[Path] = ()) -> list[Path]:
    """Candidate ``config/`` directories, best first (existing ones only): ``first``, the pip
    prefix's, the source tree's."""
    found = [*first, Path(sys.prefix) / 'share' / PACKAGE / 'config',
             Path(__file__).resolve().parents[3] / 'config']
    return [d for d in found if d.is_dir()]


def default_params_file(name: str = DEFAULT_FILE, first: Sequence[Path] = ()) -> Path:
    """The parameters file ``name`` in the first of :func:`config_dirs` that has it."""
    dirs = config_dirs(first)
    for d in dirs:
        if (d / name).is_file():
            return d / name
    raise FileNotFoundError(f'{name} not found in any of {dirs}')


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
