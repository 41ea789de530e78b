"""Where the package's installed files are: the ament share directory of a colcon install
(``ament_index_python``), before the pip prefix and the source tree that ``core.config``
looks in."""

from __future__ import annotations

import os
from pathlib import Path

from ..core.config import DEFAULT_FILE, PACKAGE, default_params_file


def ament_config_dirs() -> list[Path]:
    """``share/lmpc_walking_ros/config`` of the ament prefix that has the package, if any."""
    if not os.environ.get('AMENT_PREFIX_PATH'):
        return []
    from ament_index_python.packages import get_package_share_directory
    try:
        return [Path(get_package_share_directory(PACKAGE)) / 'config']
    except (LookupError, ValueError):
        return []


def params_file(name: str = DEFAULT_FILE) -> Path:
    """The shipped parameters file ``name`` (``config/hrp2.yaml`` by default)."""
    return default_params_file(name, first=ament_config_dirs())
