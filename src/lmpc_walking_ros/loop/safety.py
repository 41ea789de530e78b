"""The loop's safe mode: no reference leaves that the robot cannot follow.

Every reference is checked before it is published (:class:`Monitor`): the capture point
(divergent component of motion, xi = c + c_dot / omega) of the state at the control instant
and of the previewed states published with it must lie in the region the plan's footsteps can
still bring to rest (``core.viability.CaptureRegion``, exact for the LIP on fixed footsteps),
within ``viability_tolerance``, and the CoM within ``max_com_distance`` of the support polygon.

A reference that fails is not published and the loop *holds* (:class:`Hold`): it stops
publishing motion references (``com_reference``, ``zmp_reference``) and stops walking on the
plan; the per-tick record (``safety`` = 1) and ``/diagnostics`` (ERROR, at once) say why.
It publishes nothing rather than the last viable reference held: a whole-body controller
tracks a reference as a consistent CoM trajectory; a held one is not (a frozen position with
the momentum the robot has, or a standing CoM outside the foot it stands on), and published at
200 Hz it would look alive to the controller's watchdog. Silence lets the controller's own
reference timeout hand the robot to its balance controller, which knows the robot's true
state; the record still comes every tick, as a heartbeat with the reason.

The loop leaves the hold when the robot can follow again:

- a fresh measured state (``com_state``) that is viable on the plan in use at the current
  instant, while the plan's support at that instant is still the one the hold began on, and
  the window solved from it passes the check too, with ``resume_margin`` to spare (a window
  not solved does not resume: the last good one's trajectory is from before the hold);
- a new plan, with a fresh measured state that is viable on it (its footsteps on the ground
  are the supervisor's word: the feet check of a handover is not applied), or, without a
  measured state, a plan still on its initial stance (the loop's model restarts at rest on
  it, as after ``configure``; ``retime_late_plans`` re-times a late one);
- ``cleanup`` then ``configure`` (everything is reset).

``deactivate`` / ``activate`` does not leave it; after a pause the loop re-joins the plan only
if the state (measured, else its model) is viable on it and, without a measured state, the
plan's support is the one of the pause (the robot does not walk while the node is inactive).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ..core.footsteps import SupportSchedule
from ..core.lip import Array
from ..core.params import LipParams
from ..core.polygons import Polygon
from ..core.viability import CaptureRegion, capture_point, distance_to_polygon
from .handover import on_ground
from .settings import Settings

SPAN = 0.2  # [s] the span of phases a check reads (the node's previews: 0.12 s shipped)
_SQRT2 = math.sqrt(2.0)


class Safety(enum.Enum):
    """What the loop does with its references (the record's ``safety`` field: the index)."""

    WALKING = 'walking'  # every published reference passed the check
    HOLDING = 'holding'  # not viable: no motion reference is published

    @property
    def code(self) -> int:
        return 0 if self is Safety.WALKING else 1


@dataclass(frozen=True)
class Hold:
    """The safe mode: since when (on the loop's axis), why, and the support it began on."""

    since: float  # [s]
    reason: str
    support: str  # the phase's label (e.g. SS3)
    feet: tuple  # the footsteps on the ground then (core Footsteps, oldest first)
    retried: str = ''  # the last resume its own references refused: when, and why


class Monitor:
    """Viability checks on the schedules the loop uses (one capture region per schedule,
    kept for the schedule in use and the one offered next)."""

    def __init__(self, lip: LipParams) -> None:
        self.lip = lip
        self._omega = lip.omega  # (LipParams is frozen)
        self._length = SPAN  # [s] the longest span of times a check has read
        self._regions: dict[int, tuple[SupportSchedule, CaptureRegion]] = {}
        # (schedule, times, u, hv, polygon): the next check's support values made ahead
        self._ahead: tuple | None = None

    @property
    def omega(self) -> float:
        return self._omega

    def region(self, schedule: SupportSchedule) -> CaptureRegion:
        """The capture region of ``schedule`` (made once; cheap: its phases are read as the
        checks reach them)."""
        entry = self._regions.get(id(schedule))
        if entry is None or entry[0] is not schedule:
            if len(self._regions) >= 3:  # the schedule in use, a candidate, a rebuilt one
                self._regions.pop(next(iter(self._regions)))
            entry = self._regions[id(schedule)] = (schedule, CaptureRegion(schedule,
                                                                           self.omega))
        return entry[1]

    def prepare(self, schedule: SupportSchedule, t: float) -> None:
        """Make the region's support values for a check at t now (off the tick)."""
        self.check(np.array([t]), np.zeros((1, 3, 2)), schedule, None)

    def warm(self, schedule: SupportSchedule, t: float, times: Array | None = None) -> None:
        """After a tick, make the support values the check at t (the next tick) reads: at a
        phase change the check would otherwise pay for the new span's on the tick (its p99).
        With the ``times`` it is expected to check (ascending, from t), their h_V and the
        support polygon at t as well: a check of those very times then only takes the
        capture points' margins."""
        region = self.region(schedule)
        self._ahead = None
        if times is None:
            region.prepare(t, t + self._length)
            return
        u, hv = region.support_values(times, self._span(times))
        self._ahead = (schedule, times, u, hv, schedule.phase_at(float(times[0])).polygon)

    def _span(self, times: Array) -> tuple[float, float]:
        """The span of phases a check of ``times`` (ascending) reads: [t, t + L], L the
        longest span of times a check has read (at least SPAN). A region caches its support
        values by span, so the ones made off the tick (``prepare`` with a new plan, ``warm``
        after the tick before) are the ones the check uses."""
        first = float(times[0])
        self._length = max(self._length, float(times[-1]) - first)
        return first, first + self._length

    def check(self, times: Array, states: Array, schedule: SupportSchedule,
              settings: Settings | None, finite: bool = False) -> tuple[str | None, float]:
        """(why the states (k, 3, 2) at ``times`` (k,) cannot be followed on ``schedule``, or
        None; the worst capture-point margin [m]). State 0 is the one at the control instant:
        its CoM must also be within ``max_com_distance`` of the support polygon. The states
        are those the loop publishes (its point 0 and previews), checked as one batch
        (``finite``: the caller found them all finite)."""
        if not (finite or np.isfinite(states).all()):
            return 'a state is not finite', -math.inf
        xi = capture_point(states, self._omega)
        ahead, self._ahead = self._ahead, None
        if (ahead is not None and ahead[0] is schedule
                and (ahead[1] is times or np.array_equal(ahead[1], times))):
            u, hv, polygon = ahead[2:]  # made by ``warm`` (which took these times' span)
        else:
            span = self._span(times)
            u, hv = self.region(schedule).support_values(times, span)
            polygon = None
        m = np.minimum.reduce(hv - xi @ u.T, axis=1)  # (np.min)
        if settings is None:  # (prepare)
            return None, 0.0
        k = int(m.argmin())
        worst = float(m[k])
        reasons = []
        if not worst >= -settings.viability_tolerance:
            what = 'the state at the tick' if k == 0 else f'the reference at t = {times[k]:.3f} s'
            reasons.append(f'the capture point of {what} is {-worst * 1e3:.1f} mm outside the '
                           'region the footsteps can still reach (viability_tolerance '
                           f'{settings.viability_tolerance * 1e3:g} mm)')
        if polygon is None:
            polygon = schedule.phase_at(span[0]).polygon
        far = self._com_distance(states[0, 0], polygon, settings.max_com_distance)
        if far is not None and not far <= settings.max_com_distance:
            reasons.append(f'the CoM is {far:.3f} m from the support polygon '
                           f'{schedule.phase_at(float(times[0])).label} (max_com_distance '
                           f'{settings.max_com_distance:g} m)')
        return ('; '.join(reasons) or None), worst

    @staticmethod
    def _com_distance(com: Array, polygon: Polygon, limit: float) -> float | None:
        """The CoM's distance to the support ``polygon``, or None when it is surely within
        ``limit``: the largest edge violation v bounds the distance d (v <= d <= sqrt(2) v,
        every corner of a sole or of a hull of soles being at least a right angle), so the
        Euclidean distance is computed only when that does not decide."""
        v = -float(polygon.margin(com))
        if not math.isfinite(v):
            return math.inf
        if v * _SQRT2 <= limit:
            return None
        return float(distance_to_polygon(polygon, com))

    def state_error(self, state: Array, t: float, schedule: SupportSchedule,
                    settings: Settings) -> tuple[str | None, float]:
        """(why the state (3, 2) at time t cannot follow ``schedule``, or None; its
        capture-point margin [m])."""
        reason, margin = self.check(np.array([t]), np.asarray(state)[None], schedule,
                                    settings)
        if reason:
            reason = reason.replace('of the state at the tick ', '')
        return reason, margin


def hold_at(schedule: SupportSchedule, t: float, reason: str) -> Hold:
    """The hold beginning at t on ``schedule``'s support."""
    label, feet = on_ground(schedule, t)
    return Hold(since=t, reason=reason, support=label, feet=tuple(feet))


def same_feet(a: tuple, b: list, position_tolerance: float, yaw_tolerance: float) -> bool:
    """Whether two lists of footsteps on the ground are the same feet (within tolerances)."""
    if len(a) != len(b):
        return False
    for p, q in zip(a, b, strict=True):
        dyaw = abs((p.yaw - q.yaw + math.pi) % (2.0 * math.pi) - math.pi)
        if math.hypot(p.x - q.x, p.y - q.y) > position_tolerance or dyaw > yaw_tolerance:
            return False
    return True
