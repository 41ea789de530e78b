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
  the window solved from it passes the check too, with ``resume_margin`` to spare, after it
  has passed at every window start for ``resume_delay`` (a hysteresis in space and in time:
  hold and resume cannot flap on a noisy state; a window
  not solved does not resume: the last good one's trajectory is from before the hold);
- a new plan, with a fresh measured state that is viable on it (its footsteps on the ground
  are the supervisor's word: the feet check of a handover is not applied), or, without a
  measured state, a plan still on its initial stance (the loop's model restarts at rest on
  it, as after ``configure``; ``retime_late_plans`` re-times a late one);
- ``cleanup`` then ``configure`` (everything is reset).

``deactivate`` / ``activate`` does not leave it; after a pause the loop re-joins the plan only
if the state (measured, else its model) is viable on it and, without a measured state, the
plan's support is the one of the pause (the robot does not walk while the node is inactive).

:class:`SafeMode` holds the loop's side of it: the hold, the resume a tick tries, the support
a pause left, the margin checked at the tick, and the monitor; its methods return the reason
or the text to report, and the walking loop (``walking_loop.py``) reports it.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

import numpy as np

from ..core.footsteps import Footstep, SupportSchedule
from ..core.lip import Array
from ..core.params import LipParams
from ..core.polygons import Polygon
from ..core.viability import CaptureRegion, capture_point, distance_to_polygon
from .handover import on_ground
from .record import LoopMode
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
        # the schedule's polygons are the soles shrunk by zmp_margin: the region of the real
        # soles holds the shrunk one's grown by it (a Minkowski sum, weights summing to 1)
        inset = schedule.foot.zmp_margin
        worst = float(m[k]) + inset
        reasons = []
        if not worst >= -settings.viability_tolerance:
            what = 'the state at the tick' if k == 0 else f'the reference at t = {times[k]:.3f} s'
            reasons.append(f'the capture point of {what} is {-worst * 1e3:.1f} mm outside the '
                           'region the footsteps can still reach (viability_tolerance '
                           f'{settings.viability_tolerance * 1e3:g} mm)')
        if polygon is None:
            polygon = schedule.phase_at(span[0]).polygon
        far = self._com_distance(states[0, 0], polygon, settings.max_com_distance + inset)
        if far is not None and not far - inset <= settings.max_com_distance:
            reasons.append(f'the CoM is {far - inset:.3f} m from the support polygon '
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


class SafeMode:
    """The loop's hold (None: walking), the hold a resume at this tick ends if its references
    pass (``resuming``), the support a pause left the plan on (``rejoin``), the capture-point
    margin checked at this tick, and the :class:`Monitor` that checks."""

    def __init__(self, lip: LipParams) -> None:
        self.monitor = Monitor(lip)
        self.hold: Hold | None = None  # no reference published
        self.resuming: Hold | None = None  # the hold a resume at this tick ends, if it holds
        self.rejoin: tuple[str, list[Footstep]] | None = None  # after a pause: its support
        self.margin: float | None = None  # capture-point margin checked at this tick [m]
        # [s] in hold: the window start from which the measured state has passed the resume
        # check at every window start (``resume_delay`` later the loop tries to resume)
        self.passing_since: float | None = None

    @property
    def safety(self) -> Safety:
        return Safety.WALKING if self.hold is None else Safety.HOLDING

    def enter(self, schedule: SupportSchedule, t: float, reason: str) -> str | None:
        """Hold from t on ``schedule``'s support for ``reason``; returns the ERROR to report
        (None when it is this tick's resume that was refused: the hold goes on as it was)."""
        if self.resuming is not None:  # this tick's resume refused by its own references:
            # the hold goes on, as it began (since, support), the refusal kept for diagnostics
            self.hold = dataclasses.replace(
                self.resuming, retried=f'a resume at t = {t:.3f} s was refused: {reason}')
            self.resuming = None
            return None
        self.hold = hold_at(schedule, t, reason)
        self.passing_since = None
        return (f'holding from t = {t:.3f} s on {self.hold.support}: {reason}. No reference is '
                'published until the robot can follow one: a measured state that can follow '
                'this plan on this support, a new plan it can join, or cleanup and configure')

    def resume(self, t: float, why: str, hold: Hold | None = None) -> str:
        """Leave the hold (or ``hold``) at t; returns the WARN to report."""
        held = t - (hold or self.hold).since
        self.hold = None
        return f'resumed at t = {t:.3f} s after holding {held:.3f} s: {why}'

    def resumed(self, t: float, published: bool) -> str | None:
        """The end of a tick that tried a resume: it resumes if its references were
        ``published`` (the WARN to report), else the hold goes on; None if none was tried."""
        held, self.resuming = self.resuming, None
        if held is None:
            return None
        if published:
            return self.resume(t, 'the measured state can follow the plan again', held)
        self.hold = held  # (non-finite references: reported by the loop)
        return None

    def state_error(self, state: Array, t: float, schedule: SupportSchedule,
                    settings: Settings) -> str | None:
        """Why the state (3, 2) at t cannot follow ``schedule`` (its margin kept), or None."""
        reason, self.margin = self.monitor.state_error(state, t, schedule, settings)
        return reason

    def references_error(self, times: Array, states: Array, schedule: SupportSchedule,
                         settings: Settings, finite: bool = False) -> str | None:
        """Why the states a tick publishes cannot be followed (``Monitor.check``; the margin
        kept), or None; a tick leaving a hold also needs ``resume_margin`` (a hysteresis)."""
        reason, self.margin = self.monitor.check(times, states, schedule, settings,
                                                 finite=finite)
        if not reason and self.resuming is not None and not (
                self.margin >= settings.resume_margin):  # leaving a hold: a hysteresis
            reason = (f'the capture points are only {self.margin * 1e3:.1f} mm inside the '
                      'region the footsteps can still reach (resume_margin '
                      f'{settings.resume_margin * 1e3:g} mm)')
        return reason

    def may_resume(self, t_ns: int, state: Array, mode: LoopMode, schedule: SupportSchedule,
                   settings: Settings, window_period_ns: int) -> bool:
        """In hold, at a window start: whether a fresh measured state can follow the plan in
        use on the support the hold began on. Then the tick solves, and the loop resumes only
        if the references it makes pass the viability check too (``resumed``); otherwise the
        hold goes on as it was, without a resume and a new hold in the log at every window
        start. The state must have passed at every window start for ``resume_delay``: a noisy
        state that passes now and then does not resume."""
        if t_ns % window_period_ns:
            return False
        if mode is not LoopMode.CLOSED_LOOP:
            self.passing_since = None
            return False
        t = t_ns * 1e-9
        _, feet = on_ground(schedule, t)
        cfg = settings
        if not same_feet(self.hold.feet, feet, cfg.plan_position_tolerance,
                         cfg.plan_yaw_tolerance):
            self.passing_since = None
            return False
        if self.state_error(state, t, schedule, cfg):
            self.passing_since = None
            return False
        if self.passing_since is None:
            self.passing_since = t
        if t - self.passing_since < cfg.resume_delay - 1e-9:  # (a hysteresis in time)
            return False
        self.resuming, self.hold = self.hold, None
        return True

    def paused(self, schedule: SupportSchedule, t: float) -> None:
        """The node paused at t (deactivate): the support to re-join."""
        self.rejoin = on_ground(schedule, t)

    def rejoin_error(self, t: float, state: Array, mode: LoopMode, schedule: SupportSchedule,
                     settings: Settings) -> str | None:
        """After a pause (not in hold): why the robot cannot follow the plan from here (the
        loop holds), or None."""
        if self.rejoin is None or self.hold is not None:
            return None
        label, feet_then = self.rejoin
        self.rejoin = None
        cfg = settings
        reason = None
        if mode is not LoopMode.CLOSED_LOOP:
            now_label, feet = on_ground(schedule, t)
            if not same_feet(tuple(feet_then), feet, cfg.plan_position_tolerance,
                             cfg.plan_yaw_tolerance):
                reason = (f'the plan went on while the node was inactive ({label} then, '
                          f'{now_label} now) and no measured state says where the robot is')
        if reason is None:
            reason, _ = self.monitor.state_error(state, t, schedule, cfg)
        if reason:
            return f'cannot rejoin the plan after the pause: {reason}'
        return None
