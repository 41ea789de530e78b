"""What the walking loop takes in and gives out, as plain core types: a footstep plan with
absolute stamps (:class:`StampedPlan`), the events it reports (:class:`Event`), and what one
tick produces (:class:`TickOutput`: :class:`References`, the window, the record) or the
visualisation reads (:class:`Preview`)."""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..core.controller import ControlStep
from ..core.feet import SupportState
from ..core.footsteps import Footstep, FootstepPlan, SupportSchedule
from ..core.lip import Array
from .record import TickRecord, TickTiming

NS = 1_000_000_000


# -- inputs and events -------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class StampedPlan:
    """A footstep plan as it arrives: sole centres and yaws, absolute touchdown stamps, its
    frame and stamp, as arrays (a plan of any length is taken in with numpy)."""

    poses: Array  # (n, 3) x [m], y [m], yaw [rad] of each sole centre
    touchdowns_ns: NDArray[np.int64]  # (n,) absolute time (ROS time) of each touchdown t_i
    frame_id: str = ''  # '' counts as the world frame
    stamp_ns: int = 0  # when it was made: a plan stamped before the one in use is stale

    def __len__(self) -> int:
        return len(self.touchdowns_ns)

    def on_axis(self, epoch_ns: int, double_support: float) -> FootstepPlan:
        """The core's plan, touchdowns in seconds after ``epoch_ns`` (PlanError if invalid
        with double support T_d)."""
        times = ((self.touchdowns_ns - epoch_ns) * 1e-9).tolist()
        return FootstepPlan([Footstep(x, y, yaw, t) for (x, y, yaw), t in
                             zip(self.poses.tolist(), times, strict=True)], double_support)

    def shifted(self, delta_ns: int) -> StampedPlan:
        """The same plan with every touchdown ``delta_ns`` later (re-timed)."""
        return replace(self, touchdowns_ns=self.touchdowns_ns + np.int64(delta_ns))

    @classmethod
    def of(cls, plan: FootstepPlan, start_ns: int, frame_id: str = '',
           stamp_ns: int = 0) -> StampedPlan:
        """A core plan whose times are seconds after ``start_ns``, stamped."""
        a = plan.array
        return cls(np.array(a[:, :3]), start_ns + np.rint(a[:, 3] * NS).astype(np.int64),
                   frame_id, stamp_ns)


class Source(enum.Enum):
    """What an event is about."""

    PLAN = 'plan'
    STATE = 'state'
    PARAMETERS = 'parameters'
    LOOP = 'loop'
    SAFETY = 'safety'  # the safe mode (safety.py): hold and resume


class Level(enum.Enum):
    INFO = 'info'
    WARN = 'warn'
    REFUSED = 'refused'  # an input refused: the loop goes on with what it had
    ERROR = 'error'


@dataclass(frozen=True)
class Event:
    """Something the loop refused, warns of or reports; ``revert`` names the parameters to set
    back (a failed rebuild)."""

    level: Level
    source: Source
    text: str
    revert: tuple[str, ...] = ()


# -- outputs -----------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class References:
    """The CoM and ZMP references of one control instant (finite, checked)."""

    stamp_ns: int  # ROS time of the control instant t_k
    offsets_ns: NDArray[np.int64]  # (k,) after t_k: [0] the control period, then previews
    states: Array  # (k, 3, 2) CoM position, velocity, acceleration at those offsets
    jerk: Array  # (2,) the jerk applied from t_k over the control period
    zmp: Array  # (2,) the ZMP of point 0
    # the feet at the same offsets (core/feet.py): (k, 3, 2, 4) pose, velocity, acceleration
    # of [left, right] as [x, y, z, yaw], and the support at point 0; None: not computed
    feet: Array | None = None
    support: SupportState | None = None

    @property
    def zmp_stamp_ns(self) -> int:
        return self.stamp_ns + int(self.offsets_ns[0])


@dataclass(frozen=True, eq=False)
class TickOutput:
    """What one control instant produced."""

    t_ns: int  # the control instant on the loop's axis [ns]
    stamp_ns: int  # the same in ROS time
    references: References | None  # None: non-finite, not to be published (ERROR reported)
    step: ControlStep | None  # the window solved; None: the last good preview was followed
    timing: TickTiming  # the loop's parts; the caller adds its own (publish, compute, cpu)
    make_record: Callable[[], TickRecord] = field(repr=False)

    @cached_property
    def record(self) -> TickRecord:
        """Mode, solver figures, timing: built when first read, so that a caller publishes the
        references first (it completes ``record.timing`` with its own figures)."""
        return self.make_record()


@dataclass(frozen=True, eq=False)
class Preview:
    """The last good window, for visualisation: its samples, the supports, the active edges."""

    stamps_ns: list[int]  # ROS time of each sample
    com: Array  # (N, 2)
    zmp: Array  # (N, 2)
    schedule: SupportSchedule
    window_stamp_ns: int  # ROS time of the window start
    span: tuple[float, float]  # (first, last) time of the window on the loop's axis [s]
    edges: list[tuple[Array, Array]]  # end points of the edge of every active row

    @property
    def finite(self) -> bool:
        return all_finite(self.com, self.zmp)


def all_finite(*arrays: Array) -> bool:
    """Whether every value of every array is finite (two numpy calls an array, a tick's few
    small arrays: no wrapper, no generator)."""
    for a in arrays:
        if not _ALL(np.isfinite(a), None):
            return False
    return True


_ALL = np.logical_and.reduce  # (ndarray.all without its Python wrapper)


def active_edges(step: ControlStep) -> list[tuple[Array, Array]]:
    """End points of the polygon edge of every active row of a window."""
    rows = step.qp.rows
    segments = []
    for r in step.solution.active.tolist():
        v = rows.phases[int(rows.sample[r])].polygon.vertices
        e = int(rows.edge[r])
        segments.append((v[e], v[(e + 1) % len(v)]))
    return segments
