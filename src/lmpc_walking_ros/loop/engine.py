"""The engine: everything a change of a rebuild parameter rebuilds (the core's parameters, the
sampling scheme with its prediction matrices, H and its factor, the QP backend), built from
one :class:`~.settings.Settings` and carrying it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

from ..core.controller import RecedingHorizonController
from ..core.footsteps import FootstepPlan, SupportSchedule, initial_state
from ..core.lip import Array
from ..core.params import WalkingParams
from ..core.plans import walking_plan
from ..core.sampling import SamplingScheme, make_scheme
from ..core.solvers import QPSolver, SolverOptions, make_solver
from .settings import Settings


@dataclass(frozen=True, eq=False)
class Engine:
    """The scheme and the backend built for ``settings``; controllers share them."""

    settings: Settings
    scheme: SamplingScheme
    solver: QPSolver

    @property
    def params(self) -> WalkingParams:
        return self.settings.walking

    @property
    def solver_name(self) -> str:
        return self.settings.solver

    @property
    def control_period(self) -> float:
        return self.settings.control_period

    @cached_property  # (read several times a tick; the settings are frozen)
    def control_period_ns(self) -> int:
        return self.settings.control_period_ns

    @cached_property
    def window_period_ns(self) -> int:
        """T_1 [ns]: windows start on its multiples (a swap waits for one)."""
        return round(self.scheme.period * 1e9)

    def controller(self, plan: FootstepPlan | SupportSchedule) -> RecedingHorizonController:
        """A controller on ``plan`` (or a support schedule built for these parameters' T_d and
        feet) sharing this engine's scheme and solver (cheap)."""
        return RecedingHorizonController(self.params, plan, self.solver, self.scheme)


# backends' own arguments in the loop: proxsuite starts from the shifted previous solution and
# the guessed active set's multipliers (the design's warm start), not cold
BACKEND_ARGUMENTS: dict[str, dict] = {'proxsuite': {'warm_start': True}}


def make_backend(settings: Settings) -> QPSolver:
    """The QP backend with the settings' tolerance, iteration cap and time budget (each backend
    takes what it has of them: ``core.solvers.SolverOptions``), warm-started where the backend
    can be (``BACKEND_ARGUMENTS``)."""
    return make_solver(settings.solver, SolverOptions(
        tolerance=settings.solver_tolerance, max_iterations=settings.solver_max_iterations,
        time_budget=settings.effective_time_budget), **BACKEND_ARGUMENTS.get(settings.solver, {}))


def build_engine(settings: Settings, plan: FootstepPlan | None = None,
                 warm_up: tuple[float, Array] | None = None) -> Engine:
    """Build (and factorise) everything for ``settings``.

    Parameters
    ----------
    settings : Settings
        Every parameter (consistent by construction).
    plan : FootstepPlan, optional
        The plan in use: validated against the new parameters (T_d). One window is solved,
        at ``warm_up`` = (t, state) on it, or on a standing stance, so that the backend's
        own set-up (proxsuite factorises H on its first solve) happens here, not on the
        first tick.

    Raises
    ------
    InputError, PlanError, NotImplementedError, KeyError
        The settings cannot be built (e.g. a scheme the core does not have).
    """
    engine = Engine(settings=settings, scheme=make_scheme(settings.walking),
                    solver=make_backend(settings))
    if plan is not None:
        controller = engine.controller(plan)
    else:  # a standing stance, only to set the backend up
        controller = engine.controller(walking_plan(1, timing=settings.walking.timing))
        warm_up = (0.0, initial_state(controller.schedule))
    if warm_up is not None:
        t, state = warm_up
        T1 = engine.scheme.period  # a window start on the new grid, at or before t
        controller.step(math.floor(t / T1 + 1e-9) * T1, state)
    return engine
