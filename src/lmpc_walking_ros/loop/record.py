"""The per-tick record: what one tick did (:class:`TickRecord`, with its timing breakdown
:class:`TickTiming`, built from what the tick knew, :class:`TickFacts`, when first read), the
loop modes and the solver status codes on the wire, and ONE table of the record's wire fields
(:data:`FIELDS`: name, unit, meaning, and how each is read off a record) from which the
encoder, the readers and the docs' table are built.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..core.controller import ControlMode, ControlStep
from ..core.footsteps import SupportSchedule
from ..core.lip import Array
from ..core.solvers import SolverStatus


class LoopMode(enum.Enum):
    """Where the state of a window came from."""

    CLOSED_LOOP = 'closed loop'  # the measured state (com_state), brought to the instant
    NO_STATE = 'open loop (no state)'  # no state received yet: the loop's own model
    FEEDBACK_OFF = 'open loop (state_feedback false)'
    STATE_STALE = 'open loop (state stale)'  # older than state_timeout: WARN

    @property
    def open_loop(self) -> bool:
        return self is not LoopMode.CLOSED_LOOP


NOT_SOLVED = -1  # the status code when nothing was solved (the loop followed its last preview)


def status_code(status: SolverStatus | None) -> int:
    """The wire code of a solver status: its index in the core's ``SolverStatus``."""
    return NOT_SOLVED if status is None else _CODES[status]


_CODES = {s: i for i, s in enumerate(SolverStatus)}


@dataclass(slots=True)
class TickTiming:
    """Where the time of one tick went [s] (``time.perf_counter`` differences).

    The loop fills ``state_read`` (the state brought to the instant), ``window`` (the core's
    window construction: ``controller.step`` less the solve), ``solve`` (the backend's call)
    and ``loop`` (the rest of the loop's tick); the node adds ``publish`` (the references),
    ``compute`` (from its tick's start to the references published), ``cpu`` (the tick's thread
    CPU time: up to its record's publication when the record is encoded, the whole tick after)
    and ``started`` (``perf_counter`` at the tick's start).

    After the references are out (not in ``compute``): ``prepare`` (what the next tick needs
    that does not depend on its state, the loop's ``prepare_next``) and ``gc`` (the garbage
    collection run between ticks, ``gc_control``); ``lateness`` is how long after its control
    instant the tick started (the timer's and the scheduler's delay).
    """

    state_read: float = 0.0
    window: float = 0.0
    solve: float = 0.0
    loop: float = 0.0
    publish: float = 0.0
    compute: float = 0.0
    cpu: float = 0.0
    started: float = 0.0
    # ---- after the publish, and the tick's start (realtime, issue 8) ----
    prepare: float = 0.0
    gc: float = 0.0
    lateness: float = 0.0


@dataclass(slots=True, eq=False)
class TickRecord:
    """What one tick did; :data:`FIELDS` reads its wire values."""

    t: float  # control instant on the loop's time axis [s]
    period: float  # the control period [s]: the tick's deadline
    mode: LoopMode
    state_age: float | None  # age of the state used [s] (None: no measured state)
    status: SolverStatus | None  # None: not solved (the last good preview followed)
    iterations: int = 0
    active_set_changes: int = 0
    active_constraints: int = 0
    active_set_delta: int = 0  # rows entering or leaving the active set since the last window
    guess_exact: bool | None = None
    over_budget: bool = False  # the solve took longer than the solve budget
    fallback: str = ''  # why the solver's jerks were not used ('' when they were)
    sequence: str = 'n/a'  # label of the sampling sequence
    rows: int = 0  # m
    variables: int = 0  # n
    jerk: Array = field(default_factory=lambda: np.zeros(2))  # over the next control period
    zmp: Array | None = None  # ZMP reference at the next control instant
    zmp_margin: float | None = None  # its distance inside the support polygon [m]
    timing: TickTiming = field(default_factory=TickTiming)
    # ---- safety (issue 7) ----
    safety: int = 0  # 0 walking, 1 holding (loop/safety.py: no reference published)
    capture_margin: float | None = None  # [m] worst capture-point margin checked this tick
    control_mode: int = NOT_SOLVED  # index of the core's ControlMode (hard, recovery, ...)

    @property
    def solve_time(self) -> float:
        return self.timing.solve

    @property
    def compute(self) -> float:
        return self.timing.compute

    @property
    def deadline_miss(self) -> bool:
        return self.timing.compute > self.period


def active_set_delta(prev: ControlStep | None, step: ControlStep) -> int:
    """Rows (by key) entering or leaving the active set between two consecutive windows,
    over the samples both windows have: how far the last active set is from a perfect guess
    of the next (Sec. III-C), whatever the solver."""
    if prev is None:
        return len(step.solution.active)
    times = step.qp.seq.prediction.times  # (step.times without making them: the same floats)
    lo = round((step.qp.t0 + times[0]) * 1e6)
    hi = min(round((prev.qp.t0 + prev.qp.seq.prediction.times[-1]) * 1e6),
             round((step.qp.t0 + times[-1]) * 1e6))
    # the keys (time_us, edge) of both windows' samples in one set and not the other: the
    # difference's keys on those samples (one pass over the few that changed)
    changed = prev.solution.active_keys(prev.qp) ^ step.solution.active_keys(step.qp)
    return sum(1 for k in changed if lo <= k[0] <= hi)


@dataclass(slots=True, eq=False)
class TickFacts:
    """What a tick knew when its references went out: its record is built from them when
    first read (:meth:`record`; its bookkeeping, the active-set delta and the ZMP margin, off
    the control path)."""

    t: float  # the control instant [s on the loop's axis]
    mode: LoopMode
    age: float | None  # of the measured state used [s]
    step: ControlStep | None  # the window solved (None: not solved)
    fallback: str  # why the solver's jerks were not used ('' when they were)
    previous: ControlStep | None  # the last window whose references went out before
    jerk: Array  # applied from the instant
    last_refs: tuple[int, Array] | None  # (time [ns on the axis], ZMP) of the references out
    schedule: SupportSchedule  # the support schedule in use
    timing: TickTiming
    safety: int = 0  # the record's safety code (safety.Safety.code)
    margin: float | None = None  # the worst capture-point margin checked [m]

    def record(self, period: float, time_budget: float) -> TickRecord:
        """The tick's record (``period``: the control period [s], ``time_budget``: of a
        solve [s])."""
        step = self.step
        sol = step.solution if step is not None else None
        rec = TickRecord(
            t=self.t, period=period, mode=self.mode, state_age=self.age,
            status=sol.status if sol else None, iterations=sol.iterations if sol else 0,
            active_set_changes=sol.active_set_changes if sol else 0,
            active_constraints=len(sol.active) if sol else 0,
            active_set_delta=0 if step is None else active_set_delta(self.previous, step),
            guess_exact=step.guess_exact if step else None,
            over_budget=bool(sol and sol.solve_time > time_budget),
            fallback=self.fallback, sequence=step.sequence if step else 'n/a',
            rows=step.qp.m if step else 0, variables=step.qp.n if step else 0,
            jerk=self.jerk.copy(), timing=self.timing, safety=self.safety,
            capture_margin=self.margin,
            control_mode=mode_code(step.mode) if step is not None else NOT_SOLVED)
        if self.last_refs is not None:
            t_ref, zmp = self.last_refs
            rec.zmp = zmp
            rec.zmp_margin = self.schedule.sole_margin(t_ref * 1e-9, zmp)  # (real soles)
        return rec


@dataclass(frozen=True)
class Field:
    """One value of the record on the wire."""

    name: str
    unit: str
    meaning: str
    read: Callable[[TickRecord], float]


def _or(value: float | None, missing: float = -1.0) -> float:
    return missing if value is None else float(value)


def mode_code(mode: ControlMode | None) -> int:
    """The wire code of a control mode: its index in the core's ``ControlMode``."""
    return NOT_SOLVED if mode is None else _MODE_CODES[mode]


_MODE_CODES = {m: i for i, m in enumerate(ControlMode)}


def _modes() -> str:
    return ', '.join(f'{i} {m.value}' for i, m in enumerate(ControlMode))


def _codes() -> str:
    return ', '.join(f'{i} {s.value}' for s, i in _CODES.items())


FIELDS: tuple[Field, ...] = (
    Field('t', 's', "control instant on the node's time axis", lambda r: r.t),
    Field('compute', 's', 'tick compute: state read to references published',
          lambda r: r.timing.compute),
    Field('solve_time', 's', "the backend's solve call", lambda r: r.timing.solve),
    Field('iterations', '', 'solver iterations', lambda r: r.iterations),
    Field('active_set_changes', '', "the solver's own working-set changes (the active-set "
          "solver's additions and removals; 0 for proxsuite)", lambda r: r.active_set_changes),
    Field('active_set_delta', '', 'rows (by key) entering or leaving the active set since the '
          'last window, over the samples both windows share: how far the last active set is '
          'from a perfect guess of the next (Sec. III-C), whatever the solver',
          lambda r: r.active_set_delta),
    Field('active_constraints', '', 'active rows at the solution',
          lambda r: r.active_constraints),
    Field('status', '', f'solver status: {_codes()}; {NOT_SOLVED}: not solved (fallback)',
          lambda r: status_code(r.status)),
    Field('guess_exact', '', '1 or 0 as the core reports it, -1 when it does not',
          lambda r: _or(r.guess_exact)),
    Field('deadline_miss', '', '1 when `compute > control_period`',
          lambda r: float(r.deadline_miss)),
    Field('state_age', 's', 'age of the measured state used; -1 in open loop',
          lambda r: -1.0 if r.mode.open_loop else _or(r.state_age)),
    Field('open_loop', '', '1 when the loop integrated its own model (any mode but closed '
          'loop)', lambda r: float(r.mode.open_loop)),
    Field('fallback', '', "1 when the solver's jerks were not used (the core's feasible plan, "
          "or the loop's last good preview)", lambda r: float(bool(r.fallback))),
    Field('rows', '', 'inequality rows m of the QP', lambda r: r.rows),
    Field('variables', '', 'variables n of the QP', lambda r: r.variables),
    Field('jerk_x', 'm/s^3', 'jerk over the next control period, x', lambda r: r.jerk[0]),
    Field('jerk_y', 'm/s^3', 'the same, y', lambda r: r.jerk[1]),
    Field('zmp_x', 'm', 'ZMP reference at the next control instant, x (-1 before the first)',
          lambda r: -1.0 if r.zmp is None else r.zmp[0]),
    Field('zmp_y', 'm', 'the same, y', lambda r: -1.0 if r.zmp is None else r.zmp[1]),
    Field('zmp_margin', 'm', 'its distance inside the support polygon of the real soles at '
          'its time (zmp_margin or more, where the QP keeps it)',
          lambda r: _or(r.zmp_margin)),
    # ---- safety (issue 7) ----
    Field('safety', '', '0 walking; 1 holding: the reference was not followable, none is '
          'published (see "Safe mode")', lambda r: float(r.safety)),
    Field('capture_margin', 'm', 'worst capture-point margin checked this tick, inside the '
          'region the footsteps can still reach (>= -viability_tolerance when published); -1 '
          'when nothing was checked', lambda r: _or(r.capture_margin)),
    Field('control_mode', '', f'what gave the jerks: {_modes()}; {NOT_SOLVED}: not solved',
          lambda r: float(r.control_mode)),
)

# ---- the tick's timing breakdown (realtime, issue 8): where the time of every tick went, so
# that a bag of a run shows it; ``compute`` = state_read_time + window_time + solve_time +
# loop_time + publish_time + the node's conversions ----
TIMING_FIELDS: tuple[Field, ...] = (
    Field('lateness', 's', 'the tick started this long after its control instant (timer and '
          'scheduler delay)', lambda r: r.timing.lateness),
    Field('state_read_time', 's', 'the state brought to the control instant (measured or '
          'model)', lambda r: r.timing.state_read),
    Field('window_time', 's', "the core's window construction (`controller.step` less the "
          'solve: g, the rows, the warm start)', lambda r: r.timing.window),
    Field('loop_time', 's', "the rest of the loop's tick (references, fallback, checks)",
          lambda r: r.timing.loop),
    Field('publish_time', 's', 'encoding and publishing `com_reference` and `zmp_reference`',
          lambda r: r.timing.publish),
    Field('prepare_time', 's', "after the publish: what the next tick needs that does not "
          "depend on its state (the loop's `prepare_next`: the next tick's QP parts, warm and "
          "hot start, the next window's rows; the points, feet and support values it will "
          'check and publish; their messages encoded)',
          lambda r: r.timing.prepare),
    Field('gc_time', 's', 'after the publish: the garbage collection run between ticks '
          '(`gc_control`; else 0)', lambda r: r.timing.gc),
    Field('cpu_time', 's', "the tick's thread CPU time up to this record's publication",
          lambda r: r.timing.cpu),
)
FIELDS = FIELDS + TIMING_FIELDS
NAMES: tuple[str, ...] = tuple(f.name for f in FIELDS)


def wire_values(record: TickRecord) -> list[float]:
    """The record's values in :data:`NAMES` order (floats, never NaN for a finite tick)."""
    return [float(f.read(record)) for f in FIELDS]


def markdown_table() -> str:
    """The docs' table of the record's fields, in wire order."""
    lines = ['| field | unit | meaning |', '|---|---|---|']
    lines += [f'| `{f.name}` | {f.unit or "-"} | {f.meaning} |' for f in FIELDS]
    return '\n'.join(lines) + '\n'


def modes_table() -> str:
    """The docs' table of the loop modes (the record's ``open_loop``, diagnostics' ``mode``)."""
    lines = ['| mode | open_loop |', '|---|---|']
    lines += [f'| `{m.value}` | {int(m.open_loop)} |' for m in LoopMode]
    return '\n'.join(lines) + '\n'
