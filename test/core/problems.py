"""The core tests' shared helpers (``from core.problems import ...``): a plan's support
schedule for some parameters, a clock that ticks by a fixed step per reading, a seeded random
generator. The shared problems themselves (parameters, plans, oracle walks) are fixtures of
``test/conftest.py``."""

from __future__ import annotations

import numpy as np

from lmpc_walking_ros.core.footsteps import SupportSchedule
from lmpc_walking_ros.core.params import WalkingParams


def schedule_of(plan, params: WalkingParams) -> SupportSchedule:
    return SupportSchedule(plan, params.timing.double_support_duration, params.foot)


class TickingClock:
    """A clock that advances by ``step`` [s] each time it is read: a solver's time cap of
    k.5 steps then stops a solve after the same work on every machine."""

    def __init__(self, step: float = 1e-4) -> None:
        self.step = step
        self.now = 0.0

    def __call__(self) -> float:
        self.now += self.step
        return self.now


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)
