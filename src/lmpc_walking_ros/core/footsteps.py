"""Footstep plans, the support schedule derived from them (assumptions a1, a4), and the state
at rest on a plan's first stance.

Timing convention: footstep i carries its touchdown time t_i. Footsteps 0 and 1 are on the
ground at the start. The robot is in double support on footsteps i-1 and i from t_i (from the
plan's start for i = 1) until t_i + T_d, then in single support on footstep i until t_{i+1};
after the last touchdown it stays in double support on the last two footsteps.

Sides: footsteps alternate feet, and footstep 0's side is given by geometry (a plan carries no
side): footstep 0 is the LEFT foot if footstep 1 lies to its right (a negative lateral offset
in footstep 0's frame), else the right one; every consecutive pair's lateral offset must then
alternate in sign accordingly (``footstep_sides``), or the plan is refused.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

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
    """A validated sequence of at least two footsteps.

    ``array`` holds them as one read-only (n, 4) array of [x, y, yaw, time] rows, made once
    here, so that validation and the support schedule work on arrays whatever the length;
    ``double_support`` is the T_d it was validated for (touchdowns more than T_d apart);
    ``sides`` the side of each footstep, ``LEFT`` (+1) or ``RIGHT`` (-1) (``footstep_sides``).
    """

    footsteps: tuple[Footstep, ...]

    def __init__(self, footsteps: Iterable[Footstep], double_support: float = 0.0) -> None:
        steps = tuple(footsteps)
        object.__setattr__(self, 'footsteps', steps)
        if len(steps) < 2:
            raise PlanError(f'a footstep plan needs at least 2 footsteps, got {len(steps)}')
        array = np.array([(s.x, s.y, s.yaw, s.time) for s in steps], dtype=float)
        array.setflags(write=False)
        object.__setattr__(self, 'array', array)
        validate_plan(steps, double_support, array)
        object.__setattr__(self, 'double_support', double_support)
        object.__setattr__(self, 'sides', footstep_sides(array))

    def __len__(self) -> int:
        return len(self.footsteps)

    def __getitem__(self, i: int) -> Footstep:
        return self.footsteps[i]

    @property
    def last_touchdown(self) -> float:
        return self.footsteps[-1].time


def validate_plan(steps: Sequence[Footstep], double_support: float,
                  array: Array | None = None) -> None:
    """Raise PlanError unless the plan is usable with double-support duration T_d.

    ``array``: the steps as (n, 4) rows [x, y, yaw, time] (``FootstepPlan.array``), checked
    with numpy; the message names the first offending footstep.
    """
    if len(steps) < 2:
        raise PlanError(f'a footstep plan needs at least 2 footsteps, got {len(steps)}')
    a = np.array([(s.x, s.y, s.yaw, s.time) for s in steps], dtype=float) if (
        array is None) else array
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        i = int(bad.argmax())
        raise PlanError(f'footstep {i} has a non-finite value: {steps[i]}')
    t = a[:, 3]
    if t[1] < t[0]:
        raise PlanError(f'touchdown times decrease: t_0 = {steps[0].time}, '
                        f't_1 = {steps[1].time}')
    short = np.diff(t[1:]) <= double_support
    if short.any():
        i = int(short.argmax()) + 1
        raise PlanError(f'touchdown times t_{i} = {steps[i].time} and t_{i + 1} = '
                        f'{steps[i + 1].time} leave no single support after the '
                        f'{double_support} s double support (times must increase by '
                        'more than T_d)')


# -- sides: left and right, derived from the plan's geometry -----------------------------------

LEFT, RIGHT = 1, -1
SIDE_NAMES = {LEFT: 'left', RIGHT: 'right'}


def lateral_offsets(array: Array) -> Array:
    """(n - 1,): how far footstep i + 1 lies to the left of footstep i, in footstep i's frame
    [m] (negative: to its right). ``array``: (n, >= 3) rows [x, y, yaw, ...]."""
    d = np.diff(array[:, :2], axis=0)
    yaw = array[:-1, 2]
    return -np.sin(yaw) * d[:, 0] + np.cos(yaw) * d[:, 1]


def footstep_sides(array: Array) -> NDArray[np.int8]:
    """The side of every footstep of a plan, ``LEFT`` (+1) or ``RIGHT`` (-1), read-only.

    Feet alternate; footstep 0 is the left foot if footstep 1 lies to its right (negative
    lateral offset in footstep 0's frame), else the right foot.

    Raises
    ------
    PlanError
        A pair of consecutive footsteps whose lateral offset does not alternate with the sides
        (the message names them: "footsteps 4 and 5 are on the same side").
    """
    lat = lateral_offsets(array)
    n = len(array)
    first = LEFT if lat[0] < 0.0 else RIGHT
    sides = np.where(np.arange(n) % 2 == 0, first, -first).astype(np.int8)
    # footstep i on the left needs footstep i + 1 to its right (lat < 0), and vice versa
    bad = lat * sides[:-1] >= 0.0
    if bad.any():
        i = int(bad.argmax())
        side = SIDE_NAMES[int(sides[i])]
        where = ('straight ahead of or behind it' if lat[i] == 0.0 else
                 f'{abs(lat[i]):.3f} m to its {"left" if lat[i] > 0 else "right"}')
        raise PlanError(f'footsteps {i} and {i + 1} are on the same side: footstep {i} is the '
                        f'{side} foot (feet alternate from footstep 0, the '
                        f'{SIDE_NAMES[first]} one) and footstep {i + 1} lies {where}, where '
                        f'the {SIDE_NAMES[-int(sides[i])]} foot cannot be')
    sides.setflags(write=False)
    return sides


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


@dataclass(frozen=True, eq=False)
class PhaseStack:
    """The edges of phases ``lo`` .. ``hi - 1`` stacked, for gathering a window's rows at
    once: phase p (lo <= p < hi) has ``edge_counts[p - lo]`` rows from ``row_start[p - lo]``."""

    lo: int
    hi: int
    phases: tuple[SupportPhase, ...]
    edge_counts: NDArray[np.intp]
    row_start: NDArray[np.intp]
    normals: Array  # (rows, 2)
    offsets: Array  # (rows,)
    centres: Array  # (hi - lo, 2)
    references: Array  # (hi - lo, 2) S_ref
    edge_ids: NDArray[np.object_]  # (rows,) the EdgeIds, for gathering a window's at once

    @classmethod
    def of(cls, phases: Sequence[SupportPhase], lo: int) -> PhaseStack:
        counts = np.array([len(p.polygon.offsets) for p in phases])
        edge_ids = tuple(e for p in phases for e in p.polygon.edge_ids)
        edges = np.empty(len(edge_ids), dtype=object)
        edges[:] = edge_ids
        edges.setflags(write=False)
        return cls(lo=lo, hi=lo + len(phases), phases=tuple(phases), edge_counts=counts,
                   row_start=np.cumsum(counts) - counts,
                   normals=np.concatenate([p.polygon.normals for p in phases]),
                   offsets=np.concatenate([p.polygon.offsets for p in phases]),
                   centres=np.array([p.centre for p in phases]),
                   references=np.array([p.reference for p in phases]),
                   edge_ids=edges)


class _Phases(Sequence):
    """The schedule's phases as a sequence, each built (and kept) when first read."""

    def __init__(self, schedule: SupportSchedule) -> None:
        self._schedule = schedule
        self._n = len(schedule.starts)

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, j):
        if isinstance(j, slice):
            return tuple(self[i] for i in range(*j.indices(self._n)))
        if j < 0:
            j += self._n
        if not 0 <= j < self._n:
            raise IndexError(f'phase {j} of {self._n}')
        return self._schedule.phase(j)

    def __iter__(self):
        return (self._schedule.phase(j) for j in range(self._n))


class SupportSchedule:
    """The support phases of a plan, with look-up by time (eq. 9, 10).

    Phase 2(i - 1) is the double support on footsteps i-1 and i, phase 2(i - 1) + 1 the
    single support on footstep i. Their boundaries (``starts``, ``ends``, and ``starts_ns``
    in integer nanoseconds, so that comparing them with sample times is exact) and kinds
    (``single``) are arrays made at once from the plan's array; a phase's polygon and
    reference are built when the phase is first read (``phases[j]``, ``phase_at``) and then
    kept while they can still be read: those more than BEHIND phases before the span a window
    stacks last are dropped (built again, the same, if read again), so a plan of any length
    costs only the phases the preview reaches, however far it is walked. ``stacked``
    gives the edges of a span of phases as arrays for the window's rows (constraints.py),
    built for a few steps ahead and rebuilt as time advances.
    """

    AHEAD = 4  # phases stacked beyond those a window asks for (2 steps)
    BEHIND = 8  # phases kept before the span stacked last (4 steps: the window before, ...)

    def __init__(self, plan: FootstepPlan, double_support: float, foot: FootGeometry) -> None:
        arr = plan.array
        if not double_support <= plan.double_support:  # else valid for T_d already
            validate_plan(plan.footsteps, double_support, arr)
        self.plan = plan
        self.double_support = double_support
        self.foot = foot
        t = arr[:, 3]
        n = len(t)
        self.touchdowns = t  # t_i [s]
        starts = np.empty(2 * n - 3)
        ends = np.empty(2 * n - 3)
        starts[0::2] = t[1:]  # double support on i-1, i from t_i
        starts[0] = -math.inf
        ends[0::2] = t[1:] + double_support  # ... to t_i + T_d
        ends[-1] = math.inf
        starts[1::2] = ends[0:-1:2]  # single support on i from t_i + T_d to t_{i+1}
        ends[1::2] = t[2:]
        for a in (starts, ends):
            a.setflags(write=False)
        self.starts, self.ends = starts, ends
        self.starts_ns = _ns_array(starts)
        self.single = np.zeros(len(starts), dtype=bool)
        self.single[1::2] = True
        self.single.setflags(write=False)
        self._built: dict[int, SupportPhase] = {}
        self._corners: dict[int, Array] = {}
        self._stack: PhaseStack | None = None
        self.phases: Sequence[SupportPhase] = _Phases(self)

    @cached_property
    def references(self) -> Array:
        """(phases, 2) S_ref of every phase (each phase's ``reference``) from the plan's
        array, without building the phases: the midpoint of both soles in double support,
        the sole centre in single support."""
        xy = self.plan.array[:, :2]
        out = np.empty((len(self.starts), 2))
        out[0::2] = (xy[:-1] + xy[1:]) / 2.0
        out[1::2] = xy[1:-1]
        out.setflags(write=False)
        return out

    def _corners_of(self, i: int) -> Array:
        c = self._corners.get(i)
        if c is None:
            s = self.plan.footsteps[i]
            # the polygons the ZMP is kept in: the soles shrunk by zmp_margin (eq. 5)
            c = self._corners[i] = foot_corners(s.x, s.y, s.yaw, self.foot,
                                                self.foot.zmp_margin)
        return c

    def phase(self, j: int) -> SupportPhase:
        """Phase j (0 <= j < len(phases)), built on first use."""
        p = self._built.get(j)
        if p is not None:
            return p
        i = j // 2 + 1
        xy = self.plan.array[:, :2]
        if j % 2 == 0:
            poly = hull_polygon({i - 1: self._corners_of(i - 1), i: self._corners_of(i)})
            p = SupportPhase('double', i, float(self.starts[j]), float(self.ends[j]), poly,
                             (xy[i - 1] + xy[i]) / 2.0)
        else:
            p = SupportPhase('single', i, float(self.starts[j]), float(self.ends[j]),
                             foot_polygon(i, self._corners_of(i)), xy[i].copy())
        self._built[j] = p
        return p

    def stacked(self, lo: int, hi: int) -> PhaseStack:
        """The edges of at least phases lo .. hi - 1, stacked (kept until a window needs
        phases outside them)."""
        s = self._stack
        if s is None or lo < s.lo or hi > s.hi:
            hi = min(len(self.starts), max(hi, lo + self.AHEAD))
            self._forget_before(lo - self.BEHIND)
            s = self._stack = PhaseStack.of([self.phase(j) for j in range(lo, hi)], lo)
        return s

    def _forget_before(self, j0: int) -> None:
        """Drop the built phases before j0 and the soles only they use (phase j stands on
        footsteps j // 2 and j // 2 + 1)."""
        if j0 <= 0 or not self._built or min(self._built) >= j0:
            return
        for j in [j for j in self._built if j < j0]:
            del self._built[j]
        for i in [i for i in self._corners if i < j0 // 2]:
            del self._corners[i]

    def prepare(self, t0: float, t1: float) -> None:
        """Build the phases that overlap [t0, t1] and stack their edges now (off the control
        path), so that the windows of that span find them ready."""
        lo, hi = self.index_at(t0), self.index_at(t1) + 1
        self.stacked(lo, hi)

    def index_at(self, t: float) -> int:
        """Index of the phase holding at time t (phases are half-open [start, end))."""
        return max(int(self.starts.searchsorted(t, side='right')) - 1, 0)

    def phase_at(self, t: float) -> SupportPhase:
        return self.phase(self.index_at(t))

    def sole_margin(self, t: float, z: Array) -> float:
        """[m] the distance of the ZMP z inside the support at t on the real soles: its
        polygon's margin (the soles shrunk by ``zmp_margin``) plus ``zmp_margin`` (exact on a
        sole's edges, a lower bound on a hull's)."""
        return float(self.phase_at(t).polygon.margin(z)) + self.foot.zmp_margin

    def phases_between(self, t0: float, t1: float) -> list[SupportPhase]:
        """The phases that overlap [t0, t1] (a preview's span: cheap for any plan length)."""
        lo, hi = self.index_at(t0), self.index_at(t1)
        return [self.phase(j) for j in range(lo, hi + 1)]

    @property
    def final(self) -> SupportPhase:
        return self.phase(len(self.starts) - 1)


_NS_LIMIT = np.iinfo(np.int64).max // 2


def _ns(t: float) -> int:
    """Time in integer nanoseconds, infinities clamped."""
    if t == math.inf:
        return _NS_LIMIT
    if t == -math.inf:
        return -_NS_LIMIT
    return round(t * 1e9)


def _ns_array(times: Array) -> Array:
    """``_ns`` of every time of an array (read-only int64)."""
    t = np.asarray(times, dtype=float)
    out = np.empty(len(t), dtype=np.int64)
    finite = np.isfinite(t)
    out[finite] = np.rint(t[finite] * 1e9).astype(np.int64)
    out[~finite] = np.where(t[~finite] > 0, _NS_LIMIT, -_NS_LIMIT)
    out.setflags(write=False)
    return out


def to_ns(times: Array) -> Array:
    """Integer nanoseconds of an array of finite times [s]."""
    return np.rint(np.asarray(times) * 1e9).astype(np.int64)


def initial_state(schedule: SupportSchedule) -> Array:
    """At rest, CoM over the first support's reference (the middle of the first stance)."""
    state = np.zeros((3, 2))
    state[0] = schedule.phases[0].reference
    return state
