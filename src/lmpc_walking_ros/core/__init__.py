"""The numerical core: numpy/scipy only, no ROS.

The public names most users need are re-exported here; the modules hold the rest.
"""

from .controller import ControlStep, RecedingHorizonController
from .errors import InputError, LmpcError, PlanError, SolverError
from .footsteps import Footstep, FootstepPlan, SupportSchedule
from .params import WalkingParams
from .simulation import Push, StateNoise, simulate
from .solvers import QPSolution, SolverStatus, make_solver

__all__ = [
    'ControlStep', 'Footstep', 'FootstepPlan', 'InputError', 'LmpcError', 'PlanError', 'Push',
    'QPSolution', 'RecedingHorizonController', 'SolverError', 'SolverStatus', 'StateNoise',
    'SupportSchedule', 'WalkingParams', 'make_solver', 'simulate',
]
