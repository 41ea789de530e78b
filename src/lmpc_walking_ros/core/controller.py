"""Receding-horizon LMPC (Sec. II): each window, build g and the constraints, solve, apply the
first jerk."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constraints import window_constraints
from .errors import InputError
from .footsteps import FootstepPlan, SupportSchedule
from .lip import Array, integrate
from .params import WalkingParams
from .qp import WindowQP
from .sampling import SamplingScheme, make_scheme
from .solvers.base import QPSolution, QPSolver, WarmStart


@dataclass(frozen=True, eq=False)
class ControlStep:
    """The outcome of one window: the jerk to apply now and the whole preview."""

    t0: float  # window start [s]
    state: Array  # (3, 2) state used, columns x and y
    jerk: Array  # (2,) first jerk [m/s^3], to apply over intervals[0]
    next_state: Array  # (3, 2) state it leads to at t0 + intervals[0]
    times: Array  # (N,) absolute sample times [s]
    com: Array  # (N, 2) previewed CoM position
    com_velocity: Array  # (N, 2)
    com_acceleration: Array  # (N, 2)
    zmp: Array  # (N, 2) previewed ZMP
    solution: QPSolution
    qp: WindowQP
    guess_exact: bool | None = None  # the active-set guess equalled the optimal active set
    sequence: str = ''  # label of the sampling sequence used

    def __repr__(self) -> str:
        return f'ControlStep(t0={self.t0:.4f}, jerk={self.jerk.tolist()}, {self.solution!r})'

    @property
    def interval(self) -> float:
        return self.qp.seq.intervals[0]


def check_state(state: object) -> Array:
    """A finite (3, 2) state [position, velocity, acceleration] x [x, y], or InputError."""
    arr = np.asarray(state, dtype=float)
    if arr.shape != (3, 2):
        raise InputError(f'state must have shape (3, 2) [pos, vel, acc] x [x, y], '
                         f'got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise InputError(f'state has a non-finite value: {arr.tolist()}')
    return arr


class RecedingHorizonController:
    """The plain LMPC of Sec. II with a pluggable solver and sampling scheme."""

    def __init__(self, params: WalkingParams, plan: FootstepPlan, solver: QPSolver,
                 scheme: SamplingScheme | None = None) -> None:
        self.params = params
        self.solver = solver
        self.scheme = scheme or make_scheme(params)
        self.schedule = SupportSchedule(plan, params.timing.double_support_duration, params.foot)

    @property
    def plan(self) -> FootstepPlan:
        return self.schedule.plan

    @property
    def control_period(self) -> float:
        """Time between two calls of ``step`` [s]: T_1, or T_1 / sub_intervals (Sec. III-E-1)."""
        return self.scheme.period / self.params.preview.sub_intervals

    def set_plan(self, plan: FootstepPlan) -> None:
        """Use a new plan from the next window on."""
        self.schedule = SupportSchedule(plan, self.params.timing.double_support_duration,
                                        self.params.foot)

    def window(self, t0: float, state: Array) -> WindowQP:
        """The QP of the window starting at t0 from ``state`` (3, 2)."""
        seq = self.scheme.sequence_at(t0, self.schedule)
        rows = window_constraints(self.schedule, t0, seq.prediction.times)
        s_ref = np.array([p.reference for p in rows.phases])
        x_hat, y_hat = state[:, 0].copy(), state[:, 1].copy()
        g = seq.gradient(x_hat, y_hat, s_ref)
        return WindowQP(seq=seq, t0=t0, x_hat=x_hat, y_hat=y_hat, s_ref=s_ref, g=g, rows=rows)

    def step(self, t0: float, state: object, warm: WarmStart | None = None) -> ControlStep:
        """Solve the window starting at t0 (a multiple of the scheme's period)."""
        if not math.isfinite(t0):
            raise InputError(f'time must be finite, got {t0}')
        state = check_state(state)
        qp = self.window(t0, state)
        sol = self.solver.solve(qp, warm)
        return self._outcome(qp, sol, state)

    def _outcome(self, qp: WindowQP, sol: QPSolution, state: Array) -> ControlStep:
        seq, N = qp.seq, qp.seq.N
        p = seq.prediction
        Ux, Uy = sol.U[:N], sol.U[N:]
        jerk = np.array([Ux[0], Uy[0]])

        def both(Ps: Array, Pu: Array) -> Array:
            return np.stack((Ps @ qp.x_hat + Pu @ Ux, Ps @ qp.y_hat + Pu @ Uy), axis=1)

        return ControlStep(
            t0=qp.t0, state=state, jerk=jerk,
            next_state=integrate(state, jerk, seq.intervals[0]),
            times=qp.t0 + p.times, com=both(p.Pps, p.Ppu), com_velocity=both(p.Pvs, p.Pvu),
            com_acceleration=both(p.Pas, p.Pau), zmp=both(p.Ps, p.Pu), solution=sol, qp=qp,
            sequence=seq.label)
