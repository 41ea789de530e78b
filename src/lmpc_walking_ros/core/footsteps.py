"""Footstep plans, the support schedule derived from them (assumptions a1, a4), and the state
at rest on a plan's first stance.

Timing convention: footstep i carries its touchdown time t_i. Footsteps 0 and 1 are on the
ground at the start. The robot is in double support on footsteps i-1 and i from t_i (from the
plan's start for i = 1) until t_i + T_d, then in single support on footstep i until t_{i+1};
after the last touchdown it stays in double support on the last two footsteps.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import PlanError
from .lip import Array
from .params import FootGeometry
from .polygons import Polygon, foot_corners, foot_polygon, hull_polygon


@dataclass(frozen=True)
class Footstep:
    """One foot placement: sole centre in the world frame, yaw and touchdown time."""

    x: float  # [m]
    y: float  # [m]
    yaw: float  # [rad]
    time: float  # touchdown time t_i [s]


@dataclass(frozen=True, eq=False, init=False)
class FootstepPlan:
    """A validated sequence of at least two footsteps."""

    footsteps: tuple[Footstep, ...]

    def __init__(self, footsteps: Iterable[Footstep], double_support: float = 0.0) -> None:
        steps = tuple(footsteps)
        object.__setattr__(self, 'footsteps', steps)
        validate_plan(steps, double_support)

    def __len__(self) -> int:
        return len(self.footsteps)

    def __getitem__(self, i: int) -> Footstep:
        return self.footsteps[i]

    @property
    def last_touchdown(self) -> float:
        return self.footsteps[-1].time


def validate_plan(steps: Sequence[Footstep], double_support: float) -> None:
    """Raise PlanError unless the plan is usable with double-support duration T_d."""
    if len(steps) < 2:
        raise PlanError(f'a footstep plan needs at least 2 footsteps, got {len(steps)}')
    for i, s in enumerate(steps):
        if not all(math.isfinite(v) for v in (s.x, s.y, s.yaw, s.time)):
            raise PlanError(f'footstep {i} has a non-finite value: {s}')
    if steps[1].time < steps[0].time:
        raise PlanError(f'touchdown times decrease: t_0 = {steps[0].time}, '
                        f't_1 = {steps[1].time}')
    for i in range(1, len(steps) - 1):
        gap = steps[i + 1].time - steps[i].time
        if gap <= double_support:
            raise PlanError(f'touchdown times t_{i} = {steps[i].time} and t_{i + 1} = '
                            f'{steps[i + 1].time} leave no single support after the '
                            f'{double_support} s double support (times must increase by '
                            'more than T_d)')


@dataclass(frozen=True, eq=False)
class SupportPhase:
    """A single- or double-support phase [start, end) with its polygon and CoM reference."""

    kind: str  # 'single' or 'double'
    step: int  # footstep index i: single support on i, or double support on i-1 and i
    start: float  # [s], -inf for the first phase
    end: float  # [s], +inf for the last phase
    polygon: Polygon
    reference: Array  # S_ref: sole centre, or midpoint of both soles (Sec. II)

    @cached_property
    def centre(self) -> Array:
        """A point inside the polygon (the mean of its vertices)."""
        return self.polygon.centroid

    @property
    def label(self) -> str:
        return f'SS{self.step}' if self.kind == 'single' else f'DS{self.step - 1}-{self.step}'


class SupportSchedule:
    """The support phases of a plan, with look-up by time (eq. 9, 10).

    Phase boundaries are also kept as integer nanoseconds so that comparing them with sample
    times is exact.
    """

    def __init__(self, plan: FootstepPlan, double_support: float, foot: FootGeometry) -> None:
        validate_plan(plan.footsteps, double_support)
        self.plan = plan
        self.double_support = double_support
        self.foot = foot
        corners = [foot_corners(s.x, s.y, s.yaw, foot) for s in plan.footsteps]
        centres = [np.array([s.x, s.y]) for s in plan.footsteps]
        phases: list[SupportPhase] = []
        n = len(plan)
        for i in range(1, n):
            ds_start = -math.inf if i == 1 else plan[i].time
            ds_end = math.inf if i == n - 1 else plan[i].time + double_support
            phases.append(SupportPhase(
                'double', i, ds_start, ds_end,
                hull_polygon({i - 1: corners[i - 1], i: corners[i]}),
                (centres[i - 1] + centres[i]) / 2.0))
            if i < n - 1:
                phases.append(SupportPhase('single', i, ds_end, plan[i + 1].time,
                                           foot_polygon(i, corners[i]), centres[i]))
        self.phases: tuple[SupportPhase, ...] = tuple(phases)
        self.starts = [p.start for p in phases]
        self.starts_ns = np.array([_ns(p.start) for p in phases], dtype=np.int64)
        # every phase's edges stacked, for gathering a window's rows at once
        self.edge_counts = np.array([len(p.polygon.offsets) for p in phases])
        self.row_start = np.cumsum(self.edge_counts) - self.edge_counts
        self.normals = np.concatenate([p.polygon.normals for p in phases])
        self.offsets = np.concatenate([p.polygon.offsets for p in phases])
        self.centres = np.array([p.centre for p in phases])
        self.edge_ids = tuple(e for p in phases for e in p.polygon.edge_ids)

    def index_at(self, t: float) -> int:
        """Index of the phase holding at time t (phases are half-open [start, end))."""
        return max(bisect_right(self.starts, t) - 1, 0)

    def phase_at(self, t: float) -> SupportPhase:
        return self.phases[self.index_at(t)]

    @property
    def final(self) -> SupportPhase:
        return self.phases[-1]


_NS_LIMIT = np.iinfo(np.int64).max // 2


def _ns(t: float) -> int:
    """Time in integer nanoseconds, infinities clamped."""
    if t == math.inf:
        return _NS_LIMIT
    if t == -math.inf:
        return -_NS_LIMIT
    return round(t * 1e9)


def to_ns(times: Array) -> Array:
    """Integer nanoseconds of an array of finite times [s]."""
    return np.rint(np.asarray(times) * 1e9).astype(np.int64)


def initial_state(schedule: SupportSchedule) -> Array:
    """At rest, CoM over the first support's reference (the middle of the first stance)."""
    state = np.zeros((3, 2))
    state[0] = schedule.phases[0].reference
    return state
