"""Receding-horizon LMPC (Sec. II): each window, build g and the constraints, solve, apply the
first jerk."""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .constraints import WindowConstraints, frozen_instance, window_constraints
from .errors import InputError, SolverError
from .feasible import feasible_point, shifted_feasible
from .footsteps import FootstepPlan, SupportSchedule
from .lip import Array, integrate
from .params import WalkingParams
from .qp import SequenceQP, WindowQP
from .recovery import RecoveryQP
from .sampling import SamplingScheme, make_scheme
from .solvers import prepare_solver
from .solvers.base import QPSolution, QPSolver, SolverStatus
from .viability import CaptureRegion
from .warm import WarmStarter, shift_jerks


class ControlMode(enum.Enum):
    """Which problem gave a tick's jerks."""

    HARD = 'hard'  # the hard QP: its optimum, or a capped iterate no worse than the shifted plan
    RECOVERY = 'recovery'  # the soft QP (recovery.py), after the hard one failed
    FALLBACK = 'fallback'  # neither: the shifted previous plan made feasible, or eq. 14's point


@dataclass(frozen=True, eq=False)
class ControlStep:
    """The outcome of one tick: the jerk to apply now and the whole preview."""

    t: float  # time of the tick [s]
    t0: float  # start of the window [s] (t0 <= t < t0 + T_1)
    tick: int  # sub-interval j of the window: jerks U_0..U_{j-1} were pinned (eq. 16c)
    state: Array  # (3, 2) state used at t, columns x and y
    window_state: Array  # (3, 2) state at t0: ``state``, or S~0 back-estimated (eq. 16)
    jerk: Array  # (2,) jerk [m/s^3] to apply over ``interval``
    interval: float  # [s]
    next_state: Array  # (3, 2) state it leads to at t + interval
    solution: QPSolution
    qp: WindowQP
    U: Array  # (2N,) the jerks used: the solution's, or the fallback's
    guess_exact: bool | None = None  # the window's guessed active set was the optimal one
    fallback: str = ''  # why the hard solver's U was not used ('' when it was)
    sequence: str = ''  # label of the sampling sequence
    mode: ControlMode = ControlMode.HARD
    # [s] wall time of this tick's window construction (its QP: g, the rows, or the rows
    # prepared by ``prepare_next``; and its warm start); the solve's is solution.solve_time
    window_time: float = 0.0

    def __repr__(self) -> str:
        return (f'ControlStep(t={self.t:.4f}, tick={self.tick}, jerk={self.jerk.tolist()}, '
                f'{self.solution!r})')

    # the previews, from the window start (eq. 7, 8), computed when first read
    @cached_property
    def times(self) -> Array:
        """(N,) absolute sample times [s] of the window."""
        return self.qp.t0 + self.qp.seq.prediction.times

    def _preview(self, Ps: Array, Pu: Array) -> Array:
        N = self.qp.seq.N
        return Ps @ self.window_state + Pu @ self.U.reshape(2, N).T

    def states_at(self, samples: Array) -> Array:
        """(k, 3, 2): previewed CoM position, velocity and acceleration at the window's
        ``samples`` (indices), eq. 6-8 restricted to those rows."""
        samples = np.asarray(samples, dtype=np.intp)
        seq = self.qp.seq
        Ps, Pu = seq.state_rows(samples)  # the three blocks of rows stacked
        out = np.dot(Ps, self.window_state)
        out += np.dot(Pu, self.U.reshape(2, seq.N).T)
        return out.reshape(3, len(samples), 2).swapaxes(0, 1)

    def state_at(self, t: Array) -> tuple[Array, Array]:
        """The planned trajectory at absolute times t (k,): states (k, 3, 2) and the jerks
        in force (k, 2) (eq. 3 inside each interval); past the window, at rest at its last
        position with zero jerk."""
        N = self.qp.seq.N
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ends = self.times
        j = np.minimum(np.searchsorted(ends, t - 1e-12), N - 1)
        start = np.concatenate(([self.qp.t0], ends[:-1]))[j]
        first = np.concatenate((self.window_state[None],
                                np.stack((self.com, self.com_velocity,
                                          self.com_acceleration), axis=1)[:-1]))[j]
        jerk = self.U.reshape(2, N).T[j]
        dt = (t - start)[:, None]
        x, v, a = first[:, 0], first[:, 1], first[:, 2]
        states = np.stack((x + v * dt + a * dt ** 2 / 2 + jerk * dt ** 3 / 6,
                           v + a * dt + jerk * dt ** 2 / 2, a + jerk * dt), axis=1)
        beyond = t > ends[-1]
        if beyond.any():
            states[beyond] = 0.0
            states[beyond, 0] = self.com[-1]
            jerk = jerk.copy()
            jerk[beyond] = 0.0
        return states, jerk

    def zmp_at(self, t: Array) -> Array:
        """(k, 2): the planned ZMP at absolute times t (see ``state_at``)."""
        states, _ = self.state_at(t)
        return states[:, 0] - self.qp.seq.zeta * states[:, 2]

    @cached_property
    def com(self) -> Array:
        """(N, 2) previewed CoM position."""
        p = self.qp.seq.prediction
        return self._preview(p.Pps, p.Ppu)

    @cached_property
    def com_velocity(self) -> Array:
        """(N, 2) previewed CoM velocity."""
        p = self.qp.seq.prediction
        return self._preview(p.Pvs, p.Pvu)

    @cached_property
    def com_acceleration(self) -> Array:
        """(N, 2) previewed CoM acceleration."""
        p = self.qp.seq.prediction
        return self._preview(p.Pas, p.Pau)

    @cached_property
    def zmp(self) -> Array:
        """(N, 2) previewed ZMP."""
        p = self.qp.seq.prediction
        return self._preview(p.Ps, p.Pu)


def check_state(state: object) -> Array:
    """A finite (3, 2) state [position, velocity, acceleration] x [x, y], or InputError."""
    arr = np.asarray(state, dtype=float)
    if arr.shape != (3, 2):
        raise InputError(f'state must have shape (3, 2) [pos, vel, acc] x [x, y], '
                         f'got {arr.shape}')
    if not np.isfinite(arr).all():
        raise InputError(f'state has a non-finite value: {arr.tolist()}')
    return arr


class RecedingHorizonController:
    """The LMPC of Sec. II with the paper's speed-ups (Sec. III).

    Windows start on multiples of T_1 = ``scheme.period``. With ``sub_intervals`` S > 1,
    ``step`` is called every T_1 / S (the 5 ms loop of Sec. III-E-1): the first tick of a
    window solves (15) from the measured state; tick j > 0 back-estimates the window's start
    state S~0 from the measured one with the j jerks already applied, and solves (16) with
    them pinned, H and N unchanged. The rows of the samples those pins fix (the past, and
    the present instant) are left out: they cannot change, and after a push they could make
    the QP infeasible.

    With ``warm_start`` (default), each solve gets the guessed active set and the shifted
    previous solution (``WarmStarter``); backends use what they can.

    Every tick solves the hard QP first; ``ControlStep.mode`` tells what was used (see
    ``_usable``): the hard solution, the ``recovery`` QP (default: ``RecoveryQP()``; None
    or False: none) when the hard solve failed, or a fallback. A failed tick does not
    change what the next one tries: the hard QP again.
    """

    def __init__(self, params: WalkingParams, plan: FootstepPlan, solver: QPSolver,
                 scheme: SamplingScheme | None = None, warm_start: bool = True,
                 recovery: RecoveryQP | None | bool = True) -> None:
        self.params = params
        self.solver = solver
        self.recovery = RecoveryQP() if recovery is True else (recovery or None)
        self.scheme = scheme or make_scheme(params)
        self.sub_intervals = self.scheme.sub_intervals
        prepare_solver(solver, self.scheme)  # once per solver and scheme (configure pays)
        self._schedule = self.schedule_of(plan)
        self._region = CaptureRegion(self._schedule, params.lip.omega)
        self.warm_starter = WarmStarter() if warm_start else None
        self._window_t0: float | None = None
        self._applied: list[Array] = []  # jerks in force over the sub-intervals so far
        self._last: ControlStep | None = None
        # what the last window's ticks share; the same for a schedule set_plan will take, and
        # built ahead for the next window
        self._rows: WindowData | None = None
        self._prepared_rows: WindowData | None = None
        self._next_rows: WindowData | None = None
        self.prepare_time = 0.0  # [s] wall time of the last prepare_next that did something
        # the solver's hot start made ahead (``ActiveSetSolver.hot_start``; None: none)
        self.hot_start = getattr(solver, 'hot_start', None) if warm_start else None
        # the next tick's pins and back-estimate, made by prepare_next
        self._pins_ahead: PinsAhead | None = None
        self._back: dict[int, tuple] = {}  # (A^j, [B, A B, ..]) of the back-estimate, per j
        # (t0, schedule, its sequence) of the last two looked up: a window's ticks and the
        # next window's preparation, which alternate
        self._sequences: list[tuple] = []

    def schedule_of(self, plan: FootstepPlan | SupportSchedule) -> SupportSchedule:
        """The support schedule of ``plan`` for these parameters (a schedule is checked to be
        for the same T_d and feet, and used as it is)."""
        T_d, foot = self.params.timing.double_support_duration, self.params.foot
        if isinstance(plan, SupportSchedule):
            if plan.double_support != T_d or plan.foot != foot:
                raise InputError('the schedule was built for another double-support duration '
                                 "or foot geometry than the controller's")
            return plan
        return SupportSchedule(plan, T_d, foot)

    @property
    def schedule(self) -> SupportSchedule:
        return self._schedule

    @schedule.setter
    def schedule(self, schedule: SupportSchedule) -> None:
        self._schedule = schedule
        self._region = CaptureRegion(schedule, self.params.lip.omega)  # arrays only: cheap

    @property
    def plan(self) -> FootstepPlan:
        return self.schedule.plan

    @property
    def control_period(self) -> float:
        """Time between two calls of ``step`` [s]: T_1 / sub_intervals (Sec. III-E-1)."""
        return self.scheme.period / self.sub_intervals

    @property
    def guess_stats(self):
        return self.warm_starter.guesser.stats if self.warm_starter else None

    def prepare_plan(self, plan: FootstepPlan, t: float) -> SupportSchedule:
        """Validate ``plan`` and build its schedule with the phases the preview reaches from
        time t, for ``set_plan`` at a later tick (call it off the control path: the tick that
        takes the schedule then only swaps it in)."""
        schedule = self.schedule_of(plan)
        schedule.prepare(t, t + self.params.preview.preview_duration + 2 * self.scheme.period)
        # the rows of the window holding t, which the tick taking the schedule at t reads
        t0 = self._clock_start(t)
        seq = self.scheme.sequence_at(t0, schedule)
        rows = window_constraints(schedule, t0, seq.prediction.times)
        rows.index  # noqa: B018 (built now, read by that tick)
        target = self._capture_target(t0, seq, CaptureRegion(schedule, self.params.lip.omega))
        self._prepared_rows = WindowData.make(t0, seq, schedule, rows, target)
        return schedule

    def set_plan(self, plan: FootstepPlan | SupportSchedule) -> None:
        """Use a new plan from the next window on: a plan, or its schedule built beforehand
        (off the control path; building one costs only arrays of the plan's length, its
        phases are made as the preview reaches them; ``prepare_plan`` also makes the rows of
        the window it is taken in)."""
        self.schedule = self.schedule_of(plan)
        prepared, self._prepared_rows = self._prepared_rows, None
        if prepared is not None and prepared.schedule is self.schedule:
            self._rows = prepared
        if self.warm_starter:
            self.warm_starter.new_plan()  # carried by row key (warm.py)

    def window(self, t0: float, state: Array, pins: Array | None = None) -> WindowQP:
        """The QP of the window starting at t0 from ``state`` (3, 2), with the first
        ``len(pins)`` jerks pinned (eq. 16c)."""
        seq = self._sequence_at(t0)
        cached, ahead, schedule = self._rows, self._next_rows, self._schedule
        if cached is not None and cached.fits(t0, seq, schedule):
            data = cached  # a later tick of the same window
        elif ahead is not None and ahead.fits(t0, seq, schedule):
            data = ahead  # built ahead (the last tick was skipped)
            self._rows, self._next_rows = ahead, None
        else:
            rows = window_constraints(self.schedule, t0, seq.prediction.times)
            data = self._rows = WindowData.make(t0, seq, self.schedule, rows,
                                                self._capture_target(t0, seq))
        state = np.array(state, dtype=float)  # the window's own copy
        pins = _NO_PINS if pins is None else np.asarray(pins, dtype=float)
        return frozen_instance(WindowQP, {
            'seq': seq, 't0': t0, 'state': state, 's_ref': data.s_ref,
            'rows': data.rows.after(len(pins)), 'pins': pins,
            'capture_target': data.capture_target, 'g_parts': data.g_parts})

    def _sequence_at(self, t0: float) -> SequenceQP:
        """The sampling sequence of the window starting at t0 on the schedule in use (the
        ticks of a window and the next window's preparation ask for the same two: kept)."""
        schedule = self._schedule
        for known in self._sequences:
            if known[0] == t0 and known[1] is schedule:
                return known[2]
        seq = self.scheme.sequence_at(t0, schedule)
        self._sequences = [(t0, schedule, seq), *self._sequences[:1]]
        return seq

    def _capture_target(self, t0: float, seq: SequenceQP,
                        region: CaptureRegion | None = None) -> Array | None:
        """xi_ref at the window's last sample, the target of the terminal capture-point cost
        (None without one), in ``region`` (default: the plan in use's)."""
        if not seq.capture_gain:
            return None
        target = (region or self._region).reference(t0 + float(seq.prediction.times[-1]))
        target.setflags(write=False)
        return target

    def prepare_next(self) -> None:
        """After a tick, build what the next tick needs that does not depend on its measured
        state: within a window, the next tick's pins, back-estimate map (eq. 16), warm start
        and the solver's hot start (``ActiveSetSolver.hot_start``: the minimiser on the
        guessed working set as an affine map of the state); the next window's rows after
        the tick before a window's last one (they depend only on the plan and the next
        window's start), its warm start (the sliding guess, Sec. III-C) and hot start after
        the last one (with one tick per window, both after it). The next tick then only
        assembles the QP and solves it (one small product when the guess is right). Call it
        once the references are out."""
        last = self._last
        S = self.sub_intervals
        if last is None or last.t0 != self._window_t0:
            return
        started = time.perf_counter()
        if last.tick < S - 1:  # the next tick of this window: its warm (and hot) start
            self._prepare_tick(last)
        if last.tick >= S - 2:
            t0, seq = self.window_after(last.t0)
            ahead = self._next_rows
            if ahead is None or not ahead.fits(t0, seq, self.schedule):
                rows = window_constraints(self.schedule, t0, seq.prediction.times)
                rows.index  # noqa: B018 (built now, used by the first tick)
                ahead = self._next_rows = WindowData.make(t0, seq, self.schedule, rows,
                                                          self._capture_target(t0, seq))
            if last.tick == S - 1:  # the window's last tick: the next one's warm start
                self._rows, self._next_rows = ahead, None
                if self.warm_starter:
                    self.warm_starter.prepare(t0, seq, ahead.rows, self._hot(ahead, _NO_PINS))
        self.prepare_time = time.perf_counter() - started

    def _prepare_tick(self, last: ControlStep) -> None:
        """The warm start of the tick after ``last`` in its window, and the solver's hot
        start from it (the rows of that tick and its pins: the jerks applied so far)."""
        data, j = self._rows, last.tick + 1
        if (not self.warm_starter or data is None
                or not data.fits(last.t0, last.qp.seq, self.schedule)
                or len(self._applied) != j):
            return
        pins = np.array(self._applied)
        # S~0 = f(S_j, -U*) (eq. 16) is affine in S_j: A^j S_j + sum_i A^i B U*_i, with
        # A, B of eq. 3 over -tau
        back = self._back.get(j)
        if back is None:
            A, B = integrate(np.eye(3), np.zeros(3), -self.control_period), np.zeros((3, j))
            B[:, 0] = integrate(np.zeros(3), 1.0, -self.control_period)
            for i in range(1, j):
                B[:, i] = A @ B[:, i - 1]
            back = self._back[j] = (np.linalg.matrix_power(A, j), B)
        self._pins_ahead = PinsAhead(last.t0, j, tuple(self._applied), pins,
                                     (back[0], np.dot(back[1], pins)))
        rows = data.rows.after(j)
        self.warm_starter.prepare_tick(rows, pins, self._hot(data, pins, rows))

    def _hot(self, data: WindowData, pins: Array, rows: WindowConstraints | None = None):
        """What makes the solver's hot start of a warm start for the window of ``data``
        with ``pins`` and its rows after them, ``rows`` (None: no solver hot start)."""
        make = self.hot_start
        if make is None:
            return None
        seq, parts = data.seq, data.g_parts
        rows = data.rows if rows is None else rows
        return lambda warm: make(seq, rows, pins, parts, warm)

    def window_after(self, t0: float) -> tuple[float, SequenceQP]:
        """(start, sampling sequence) of the window after the one starting at t0 on the grid,
        on the schedule in use (the start the same float as ``_clock`` gives)."""
        T1 = self.scheme.period
        t0 = (round(t0 / T1) + 1) * T1
        return t0, self._sequence_at(t0)

    def _clock_start(self, t: float) -> float:
        """The start of the window holding time t (the float ``_clock`` gives)."""
        return math.floor(t / self.scheme.period + 1e-6) * self.scheme.period

    def _clock(self, t: float) -> tuple[float, int]:
        """(window start, sub-interval index) of a tick at t."""
        tau = self.control_period
        t0 = self._clock_start(t)
        j = round((t - t0) / tau)
        if abs(t - t0 - j * tau) > 1e-6 * self.scheme.period or j >= self.sub_intervals:
            raise InputError(f'time {t} s is not on the control grid of period {tau} s')
        return t0, j

    def step(self, t: float, state: object) -> ControlStep:
        """Solve at time t (a multiple of ``control_period``) from the measured ``state``."""
        if not math.isfinite(t):
            raise InputError(f'time must be finite, got {t}')
        state = check_state(state)
        t0, j = self._clock(t)
        tau = self.control_period
        if self._window_t0 is None or abs(t0 - self._window_t0) > 1e-9 or j == 0:
            self._window_t0, self._applied = t0, []
        # sub-intervals skipped since the last tick ran with the last plan's jerks
        last = self._last
        while len(self._applied) < j:
            i = len(self._applied)
            if last is None or abs(last.t0 - t0) > 1e-9:
                break
            N = last.qp.seq.N
            self._applied.append(np.array([last.U[i], last.U[N + i]]))
        window_state = state
        if len(self._applied) < j:  # no earlier tick in this window: solve (15) from here
            t0, j, pins = t, 0, None
            self._window_t0, self._applied = None, []
        elif j:
            pins, back = self._pins(t0, j)
            if back is not None:  # S~0 = Phi S_j + b (made by prepare_next)
                window_state = np.dot(back[0], state)
                window_state += back[1]
            else:
                for jerk in reversed(self._applied[:j]):  # S~0 = f(S_j, -U*), eq. 16
                    window_state = integrate(window_state, jerk, -tau)
        else:
            pins = None
        t_build = time.perf_counter()
        qp = self.window(t0, window_state, pins)
        warm = self.warm_starter.warm(qp) if self.warm_starter else None
        window_time = time.perf_counter() - t_build
        try:
            sol = self.solver.solve(qp, warm)
        except SolverError as exc:  # a backend's own failure: a status here, like the rest
            sol = QPSolution(U=np.full(qp.n, np.nan), multipliers=np.zeros(qp.m),
                             active=np.zeros(0, dtype=np.intp),
                             status=SolverStatus.NUMERICAL_ERROR, iterations=0,
                             solve_time=0.0, solver=f'{self.solver.name} ({exc})')
        U, mode, fallback, carried = self._usable(qp, sol)
        exact = None
        if self.warm_starter:
            if carried is None:  # the working set carried on: the used jerks' tight rows
                carried = replace(sol, U=U, multipliers=np.zeros(qp.m),
                                  active=np.flatnonzero(qp.constraint_values(U) <= 1e-9))
            exact = self.warm_starter.update(qp, carried, U)
        out = self._outcome(t, j, qp, sol, U, state, window_state, exact, fallback, mode,
                            window_time)
        if self._window_t0 is not None:
            self._applied = self._applied[:j] + [out.jerk]
        self._last = out
        return out

    def _pins(self, t0: float, j: int) -> tuple[Array, tuple[Array, Array] | None]:
        """(j, 2): the jerks applied over the window's first j sub-intervals (eq. 16c), and
        (Phi, b) of the back-estimate S~0 = Phi S_j + b (eq. 16): those prepare_next made if
        they are of these jerks (else None)."""
        ahead, applied = self._pins_ahead, self._applied
        if ahead is not None and ahead.fits(t0, j, applied):
            return ahead.pins, ahead.back
        return np.array(applied[:j]), None

    def _usable(self, qp: WindowQP, sol: QPSolution
                ) -> tuple[Array, ControlMode, str, QPSolution | None]:
        """The jerks to use, the mode, why the hard solution was not used ('' when it was),
        and the solution the warm start carries on (None: the jerks' tight rows).

        HARD: the hard solver's U when it is optimal, or when it stopped at a cap with a
        feasible iterate no worse than the shifted previous plan (the active-set solver
        guarantees it; other backends are checked here). RECOVERY: when the hard solve
        failed (infeasible, numerical error, non-finite or infeasible iterate), the soft
        QP of ``recovery.py``. FALLBACK: when that fails too, or the iterate is worse
        than the shifted previous plan, that plan made feasible (``shifted_feasible``: the
        previous jerks, which keep the CoM on the previous plan's course, not only its
        ZMP), else the feasible point of eq. 14.
        """
        tol = 1e-6
        finite = bool(np.isfinite(sol.U).all())
        if finite and sol.ok:
            return sol.U, ControlMode.HARD, '', sol
        shifted = self._shifted(qp)
        if finite and sol.status.stopped_early and _feasible(qp, sol.U, tol):
            if shifted is None or qp.objective(sol.U) <= _objective_bound(qp, shifted):
                return sol.U, ControlMode.HARD, '', sol
            return shifted, ControlMode.FALLBACK, (f'solver {sol.status.value} above the '
                                                   'shifted previous plan: shifted plan'), None
        reason = f'solver {sol.status.value}'
        if self.recovery is not None:
            try:
                rec = self.recovery.solve(qp)
            except SolverError as exc:
                reason += f', recovery QP failed ({exc})'
            else:
                r = rec.solution
                usable = r.ok and bool(np.isfinite(r.U).all())
                if usable and (rec.violation <= tol or shifted is None
                               or not _feasible(qp, shifted, tol)):
                    what = ('hard solution' if rec.violation <= tol else
                            f'ZMP up to {rec.violation * 1e3:.1f} mm outside')
                    return r.U, ControlMode.RECOVERY, f'{reason}: recovery QP ({what})', r
                reason += f', recovery QP {r.status.value}'
        if shifted is not None and _feasible(qp, shifted, tol):
            return shifted, ControlMode.FALLBACK, reason + ': shifted previous plan', None
        U0, _ = feasible_point(qp)
        return U0, ControlMode.FALLBACK, reason + ': feasible point (eq. 14)', None

    def _shifted(self, qp: WindowQP) -> Array | None:
        """The previous tick's jerks resampled on this window and made feasible from its
        state (None before the first tick)."""
        last = self._last
        if last is None:
            return None
        U = shift_jerks(last.U, last.qp.t0, last.qp.seq.intervals, qp.t0, qp.seq)
        return shifted_feasible(qp, U)[0]

    def _outcome(self, t: float, j: int, qp: WindowQP, sol: QPSolution, U: Array,
                 state: Array, window_state: Array, exact: bool | None,
                 fallback: str, mode: ControlMode, window_time: float = 0.0) -> ControlStep:
        seq, N = qp.seq, qp.seq.N
        jerk = U[j::N].copy()  # U^x_j, U^y_j
        tau = seq.intervals[j]
        return ControlStep(
            t=t, t0=qp.t0, tick=j, state=state, window_state=window_state, jerk=jerk,
            interval=tau, next_state=integrate(state, jerk, tau), solution=sol, qp=qp, U=U,
            guess_exact=exact, fallback=fallback, sequence=seq.label, mode=mode,
            window_time=window_time)


_NO_PINS = np.zeros((0, 2))
_NO_PINS.setflags(write=False)


@dataclass(frozen=True, eq=False)
class WindowData:
    """What a window's ticks share, built once per window (``make``)."""

    t0: float  # the window's start [s]
    seq: SequenceQP  # its sampling sequence
    schedule: SupportSchedule  # the schedule it was built on
    rows: WindowConstraints  # its ZMP rows (eq. 9), before any pins
    capture_target: Array | None  # xi_ref at the last sample (None: no capture-point cost)
    s_ref: Array  # S_ref of eq. 11 at the samples
    g_parts: tuple[Array, Array | None]  # the terms of g that do not depend on the state

    @classmethod
    def make(cls, t0: float, seq: SequenceQP, schedule: SupportSchedule,
             rows: WindowConstraints, target: Array | None) -> WindowData:
        s_ref = rows.references
        if s_ref is None:
            s_ref = np.array([p.reference for p in rows.phases])
        return cls(t0, seq, schedule, rows, target, s_ref, seq.gradient_parts(s_ref, target))

    def fits(self, t0: float, seq: SequenceQP, schedule: SupportSchedule) -> bool:
        """Built for the window starting at t0 with ``seq`` on ``schedule`` (by identity)."""
        return self.t0 == t0 and self.seq is seq and self.schedule is schedule


@dataclass(frozen=True, eq=False)
class PinsAhead:
    """The pins of a window's next tick and its back-estimate map, made by ``prepare_next``:
    that tick's QP takes ``pins``, the array its hot start was made for."""

    t0: float  # the window's start [s]
    tick: int  # the tick j: jerks U_0..U_{j-1} pinned (eq. 16c)
    applied: tuple[Array, ...]  # the jerks applied before it (compared by identity)
    pins: Array  # (j, 2) the same, as one array
    back: tuple[Array, Array]  # (Phi, b) of the back-estimate S~0 = Phi S_j + b (eq. 16)

    def fits(self, t0: float, j: int, applied: list[Array]) -> bool:
        """Made for tick j of the window starting at t0 after these very jerks."""
        return (self.t0 == t0 and self.tick == j
                and all(a is b for a, b in zip(self.applied, applied, strict=False)))


def _objective_bound(qp: WindowQP, U: Array) -> float:
    """The objective of U (eq. 12) with a relative rounding allowance."""
    q = qp.objective(U)
    return q + 1e-9 * max(1.0, abs(q))


def _feasible(qp: WindowQP, U: Array, tol: float) -> bool:
    if not np.isfinite(U).all():
        return False
    ok = bool(np.min(qp.constraint_values(U), initial=0.0) >= -tol)
    return ok and (not qp.n_eq or bool(np.max(np.abs(U[qp.pinned_vars] - qp.b_eq)) <= tol))
