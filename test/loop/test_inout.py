"""What the walking loop takes in and gives out (``loop/inout.py``)."""

from __future__ import annotations

import numpy as np

from lmpc_walking_ros.loop.inout import all_finite


def test_all_finite():
    assert all_finite(np.zeros(3), np.ones((2, 2)))
    assert not all_finite(np.zeros(3), np.array([1.0, np.nan]))
    assert not all_finite(np.array([np.inf, -np.inf]))
