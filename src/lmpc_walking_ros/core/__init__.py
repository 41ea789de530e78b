"""The numerical core: numpy/scipy only, no ROS.

The public names most users need are re-exported here; the modules hold the rest.
"""

from .controller import ControlMode, ControlStep, RecedingHorizonController
from .errors import InputError, LmpcError, PlanError, SolverError
from .footsteps import Footstep, FootstepPlan, SupportSchedule
from .params import WalkingParams
from .recovery import RecoveryQP
from .simulation import Push, StateNoise, simulate
from .solvers import QPSolution, SolverStatus, make_solver
from .viability import CaptureRegion, ViabilityReport, check_step

__all__ = [
    'CaptureRegion', 'ControlMode', 'ControlStep', 'Footstep', 'FootstepPlan', 'InputError',
    'LmpcError', 'PlanError', 'Push', 'QPSolution', 'RecedingHorizonController', 'RecoveryQP',
    'SolverError', 'SolverStatus', 'StateNoise', 'SupportSchedule', 'ViabilityReport',
    'WalkingParams', 'check_step', 'make_solver', 'simulate',
]
