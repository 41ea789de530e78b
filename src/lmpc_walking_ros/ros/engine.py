"""What a parameter change rebuilds: the core's parameters, the sampling scheme (prediction
matrices, H and its factor), and the QP backend. Built off the control path, swapped in
between ticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..core.controller import RecedingHorizonController
from ..core.footsteps import FootstepPlan, initial_state
from ..core.lip import Array
from ..core.params import WalkingParams
from ..core.plans import walking_plan
from ..core.sampling import SamplingScheme, make_scheme
from ..core.solvers import QPSolver, SolverOptions, make_solver
from .parameters import walking_params


@dataclass(frozen=True, eq=False)
class Engine:
    """Everything the loop needs that depends on the rebuild parameters."""

    params: WalkingParams
    scheme: SamplingScheme
    solver: QPSolver
    solver_name: str
    control_period_ns: int
    values: dict[str, Any] = field(default_factory=dict)  # the values it was built from

    @property
    def control_period(self) -> float:
        return self.control_period_ns * 1e-9

    @property
    def window_period_ns(self) -> int:
        """T_1 [ns]: windows start on its multiples (a swap waits for one)."""
        return round(self.scheme.period * 1e9)

    def controller(self, plan: FootstepPlan) -> RecedingHorizonController:
        """A controller on ``plan`` sharing this engine's scheme and solver (cheap)."""
        return RecedingHorizonController(self.params, plan, self.solver, self.scheme)


def make_backend(name: str, tolerance: float, max_iterations: int,
                 time_limit: float) -> QPSolver:
    """A QP backend with the node's tolerance, iteration cap and time limit (each backend
    takes what it has of them: ``core.solvers.SolverOptions``)."""
    return make_solver(name, SolverOptions(tolerance=tolerance, max_iterations=max_iterations,
                                           time_limit=time_limit))


def build_engine(values: dict[str, Any], plan: FootstepPlan | None = None,
                 warm_up: tuple[float, Array] | None = None) -> Engine:
    """Build (and factorise) everything for ``values``.

    Parameters
    ----------
    values : dict
        Every node parameter by name (already cross-checked).
    plan : FootstepPlan, optional
        The plan in use: validated against the new parameters (T_d). One window is solved,
        at ``warm_up`` = (t, state) on it, or on a standing stance, so that the backend's
        own set-up (proxsuite factorises H on its first solve) happens here, not on the
        first tick.

    Raises
    ------
    InputError, PlanError, NotImplementedError, KeyError
        The values cannot be built (e.g. a scheme the core does not have).
    """
    params = walking_params(values)
    scheme = make_scheme(params)
    solver = make_backend(values['solver'], values['solver_tolerance'],
                          values['solver_max_iterations'],
                          values['time_budget'] or values['control_period'])
    engine = Engine(params=params, scheme=scheme, solver=solver, solver_name=values['solver'],
                    control_period_ns=round(values['control_period'] * 1e9),
                    values=dict(values))
    if plan is not None:
        controller = engine.controller(plan)
    else:  # a standing stance, only to set the backend up
        controller = engine.controller(walking_plan(1, timing=params.timing))
        warm_up = (0.0, initial_state(controller.schedule))
    if warm_up is not None:
        t, state = warm_up
        T1 = engine.scheme.period  # a window start on the new grid, at or before t
        controller.step(math.floor(t / T1 + 1e-9) * T1, state)
    return engine
