"""Closed-loop pushes on the shipped parameters (issue 11, "Tests"): the default walk pushed
sideways at eight phases of a step cycle, solved with caps of 1, 2 and 3 iterations and a
deterministic time cap, stays viable and ends at rest over the final stance whenever the
uncapped solver does. ROS-free and deterministic; the full grid (both directions, every size,
every cap) is ``lmpc-walking-bench --pushes``."""

import math

import pytest

from core.problems import TickingClock
from lmpc_walking_ros.bench.push_trials import lateral, push_trial
from lmpc_walking_ros.core.config import load_walking_params
from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.core.sampling import make_scheme
from lmpc_walking_ros.core.simulation import Push
from lmpc_walking_ros.core.solvers import SolverOptions, make_solver
from lmpc_walking_ros.core.solvers.active_set_ import ActiveSetSettings

# the paper's constraints (zmp_margin 0): the cases were sized at the limit of what its fixed
# footsteps absorb; the shipped 1 cm margin lowers that limit (docs/safety.md)
PARAMS = load_walking_params().with_values(zmp_margin=0.0)
SCHEME = make_scheme(PARAMS)  # shared by every trial's controller
PLAN = default_plan()
STEP = 5  # the pushes land in the step cycle of footstep 5 (touchdown 4.0 s, right foot)
# phase i: 0.1 i s after the touchdown (0: double support, then single support); the size,
# direction and cap rotate so that every one meets every phase kind
CASES = [(i * 0.1, (0.05, 0.10, 0.15)[i % 3], 1 if i % 2 == 0 else -1,
          ('1 iteration', '2 iterations', '3 iterations', 'time cap')[i % 4])
         for i in range(8)]


def controller(cap: str | None) -> RecedingHorizonController:
    options, settings = SolverOptions(), None
    if cap == 'time cap':
        options = SolverOptions(time_budget=2.5e-4)
        settings = ActiveSetSettings(clock=TickingClock(1e-4))
    elif cap is not None:
        options = SolverOptions(max_iterations=int(cap[0]))
    return RecedingHorizonController(PARAMS, PLAN, make_solver('active-set', options,
                                                               settings=settings),
                                     scheme=SCHEME)


@pytest.fixture(scope='module')
def starts():
    """The uncapped walk's state at every window start, to begin the trials just before
    their push."""
    c = controller(None)
    states = {}
    push_trial(c, None, on_tick=lambda s: s.tick or states.setdefault(round(s.t / 0.02),
                                                                      s.state))
    return states


def start_before(t: float, starts) -> tuple[float, object]:
    k = math.floor((t - 0.1) / 0.02 + 1e-6)
    return k * 0.02, starts[k].copy()


@pytest.mark.parametrize('phase, speed, side, cap', CASES,
                         ids=[f'{p:.1f}s-{v}-{"left" if s > 0 else "right"}-{c}'
                              for p, v, s, c in CASES])
def test_a_capped_solver_keeps_the_walks_the_optimal_one_keeps(phase, speed, side, cap,
                                                               starts):
    t = PLAN[STEP].time + phase
    push = Push(t, lateral(PLAN, STEP, side * speed))
    start = start_before(t, starts)
    optimal = push_trial(controller(None), push, start=start)
    capped = push_trial(controller(cap), push, start=start)
    if optimal.lost:  # beyond what the footsteps allow: lost by physics, not by the solver
        assert 'capture point' in optimal.reason and optimal.t_end < t + 0.6
        return
    assert not capped.lost, capped.reason
    assert capped.stopped_early > 0  # the cap did bind
    assert abs(capped.final_com[0] - optimal.final_com[0]) < 0.01
    assert abs(capped.final_com[1] - optimal.final_com[1]) < 0.01
