"""Shared problems of every layer's tests (fixtures): parameters, plans and the windows of a
real closed-loop walk. The layers' own helpers: ``core/problems.py``, ``ros/harness.py``; the
tests import them from the test root (``pythonpath`` in pyproject.toml)."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')

from lmpc_walking_ros.core.controller import RecedingHorizonController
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
