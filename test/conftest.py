"""Shared problems: parameters, plans and the windows of a real closed-loop walk."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')

from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.footsteps import SupportSchedule
from lmpc_walking_ros.core.params import WalkingParams
from lmpc_walking_ros.core.plans import walking_plan
from lmpc_walking_ros.core.simulation import Push, simulate
from lmpc_walking_ros.core.solvers import make_solver


@pytest.fixture(scope='session')
def params() -> WalkingParams:
    return WalkingParams()


@pytest.fixture(scope='session')
def straight_plan():
    return walking_plan(10)


@pytest.fixture(scope='session')
def turning_plan():
    return walking_plan(10, turn=0.15)


def schedule_of(plan, params: WalkingParams) -> SupportSchedule:
    return SupportSchedule(plan, params.timing.double_support_duration, params.foot)


@pytest.fixture(scope='session')
def oracle_walk(params):
    """Every window of a turning walk with a lateral push, solved by quadprog (the oracle)."""
    plan = walking_plan(6, turn=0.2, start_time=0.013)
    controller = RecedingHorizonController(params, plan, make_solver('quadprog'),
                                           warm_start=False)
    log = simulate(controller, plan.last_touchdown + 1.0,
                   pushes=[Push(2.8, (0.0, 0.12))])
    return log


@pytest.fixture(scope='session')
def variable_oracle_walk(params):
    """The same with variable sampling and the 5 ms pinned sub-intervals (oracle: quadprog)."""
    p = params.with_values(sampling_scheme='variable', sub_intervals=4)
    plan = walking_plan(5, turn=0.2, start_time=0.013)
    controller = RecedingHorizonController(p, plan, make_solver('quadprog'), warm_start=False)
    return simulate(controller, plan.last_touchdown + 1.0, pushes=[Push(2.81, (0.0, 0.12))])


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
