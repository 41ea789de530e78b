"""QP backends. ``SOLVERS`` lists only the backends whose library imports here."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module

from .base import KKTResiduals, QPSolution, QPSolver, SolverOptions, SolverStatus, WarmStart

__all__ = ['KKTResiduals', 'QPSolution', 'QPSolver', 'SOLVERS', 'SolverOptions', 'SolverStatus',
           'WarmStart', 'make_solver', 'prepare_solver']

_BACKENDS = {
    'active-set': ('.active_set_', 'ActiveSetSolver'),
    'proxsuite': ('.proxsuite_', 'ProxsuiteSolver'),
    'quadprog': ('.quadprog_', 'QuadprogSolver'),
    'daqp': ('.daqp_', 'DaqpSolver'),
}

SOLVERS: dict[str, Callable[..., QPSolver]] = {}
for _name, (_module, _cls) in _BACKENDS.items():
    try:
        SOLVERS[_name] = getattr(import_module(_module, __name__), _cls)
    except ImportError:
        pass


def make_solver(name: str, options: SolverOptions | None = None, **backend) -> QPSolver:
    """A backend by name, with the common ``options`` and its own keyword arguments
    (``settings=...``, ``warm_start=...``); KeyError lists the available ones."""
    try:
        factory = SOLVERS[name]
    except KeyError:
        raise KeyError(f'unknown or unavailable QP solver {name!r}; available: '
                       f'{sorted(SOLVERS)}') from None
    return factory(options=options, **backend)


def prepare_solver(solver: QPSolver, scheme) -> None:
    """Let ``solver`` set itself up for every sampling sequence of ``scheme`` ahead of the
    first tick (proxsuite initialises one QP object per size and pin count); a backend
    without a ``prepare(scheme)`` method needs nothing. Idempotent."""
    prepare = getattr(solver, 'prepare', None)
    if prepare is not None:
        prepare(scheme)
