"""The references a tick gives out: those of the window solved (point 0 a control period
ahead, then the window's samples, ``points.py``) or, when nothing usable was solved, the
fallback's (the last good window's trajectory, else at rest where the robot is), each checked
by the safe mode before it goes out (``safety.py``), with the feet at the same instants
(``core/feet.py``); the last window whose references went out (the fallback's trajectory, the
preview), and the next tick's points and feet, made after this one.

Its methods return the references, or the reason the loop must hold instead, and never
report or hold themselves: the walking loop (``walking_loop.py``) does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..core.controller import ControlStep, RecedingHorizonController
from ..core.feet import FootTrajectories
from ..core.footsteps import SupportSchedule
from ..core.lip import Array, integrate
from .engine import Engine
from .inout import Preview, References, active_edges, all_finite
from .points import FeetAhead, PointsAhead, sample_feet
from .safety import SafeMode
from .settings import Settings
from .state import RobotState


@dataclass(slots=True, eq=False)
class Walk:
    """What a tick's references are made with: the engine and settings in force, the plan in
    use (its schedule, the feet's references on it, the epoch of the time axis), the safe mode
    that checks them and the robot's state they move."""

    engine: Engine
    settings: Settings
    schedule: SupportSchedule
    feet: FootTrajectories | None
    epoch_ns: int
    safe: SafeMode
    robot: RobotState


@dataclass(frozen=True, eq=False)
class Made:
    """The references of a tick (None: none to publish), and what the loop must do about it."""

    references: References | None
    hold: str | None = None  # they cannot be followed: the loop holds, for this reason
    feet_error: str | None = None  # an ERROR: the feet were not finite, not published


class Outputs:
    """The last window whose references went out, the last references' ZMP, and the points
    and feet made a tick ahead."""

    def __init__(self) -> None:
        self.last_step: ControlStep | None = None  # the last window whose references went out
        self.last_refs: tuple[int, Array] | None = None  # (time [ns on the axis], ZMP)
        self.feet_ahead = FeetAhead()  # the feet at the next tick's points, made after this one
        self.points_ahead = PointsAhead()  # the next tick's points and check times, likewise

    def of_window(self, t_ns: int, state: Array, step: ControlStep, walk: Walk) -> Made:
        """The references of the window ``step`` solved from ``state`` at the instant t_ns,
        if the robot can follow them (the state now, point 0 and the previews)."""
        period = walk.engine.control_period_ns
        ref = (step.next_state if abs(step.interval - period * 1e-9) < 1e-12  # (the core's)
               else integrate(state, step.jerk, period * 1e-9))
        # the points (made after the tick before, if for this window)
        offs, keep, times = self.points_ahead.take(t_ns, step, period,
                                                   walk.settings.reference_preview_points)
        previews = step.states_at(keep)  # (k, 3, 2)
        # what is published must be followable: the state now, point 0, the previews
        checked = np.empty((len(keep) + 2, 3, 2))
        checked[0] = state
        checked[1] = ref
        checked[2:] = previews
        states = checked[1:]
        finite = all_finite(checked)  # (jerk: by the solve) else the previews first, as before
        if not finite and not all_finite(previews):
            return Made(None)
        reason = walk.safe.references_error(times, checked, walk.schedule, walk.settings,
                                            finite=finite)
        if reason:
            return Made(None, hold=reason)
        made = self._out(t_ns, step.jerk, offs, states, walk, finite=finite)
        if made.references is not None:
            self.last_step = step
        return made

    def of_fallback(self, t_ns: int, state: Array, why: str, walk: Walk) -> Made:
        """The references when nothing usable was solved (``why``): the last good window's
        trajectory, or before the first, at rest where the robot is, if it can follow them;
        never while leaving a hold (its trajectory is from before the hold)."""
        period = walk.engine.control_period_ns
        t = t_ns * 1e-9
        if walk.safe.resuming is not None:  # a resume needs the window from the measured state:
            # the last good window's trajectory is from before the hold
            return Made(None, hold=f'the window from the measured state was not solved ({why})')
        if self.last_step is None:
            # nothing solved yet: the current position at rest, zero jerk, if it is viable
            # (at rest, the capture point is the CoM)
            ref = state.copy()
            ref[1:] = 0.0
            reason = walk.safe.state_error(ref, t + period * 1e-9, walk.schedule, walk.settings)
            if reason:
                return Made(None, hold=f'no window solved yet; at rest where it is: {reason}')
            return self._out(t_ns, np.zeros(2), np.array([period]), ref[None], walk)
        # the last good window's trajectory: its jerk now, its state a period later, if the
        # robot can still follow it from there
        states, jerks = self.last_step.state_at([t, t + period * 1e-9])
        reason = walk.safe.state_error(states[1], t + period * 1e-9, walk.schedule,
                                       walk.settings)
        if reason:
            return Made(None, hold=f"the last good window's trajectory: {reason}")
        return self._out(t_ns, jerks[0], np.array([period]), states[1:], walk)

    def _out(self, t_ns: int, jerk: Array, offsets: NDArray[np.int64], states: Array,
             walk: Walk, finite: bool = False) -> Made:
        """The references (points at ``offsets`` [ns] after t_ns, ``states`` (k, 3, 2), point
        0 the next control instant) unless something is non-finite (``finite``: the caller
        checked them all, and the jerk); the loop's model moves to the next control
        instant."""
        ref = states[0]
        zmp = ref[0] - walk.engine.params.lip.zeta * ref[2]
        if not (finite or all_finite(jerk, ref)):  # (the previews were checked by the caller)
            return Made(None)
        first = int(offsets[0])
        walk.robot.applied(t_ns, jerk, ref, t_ns + first)
        self.last_refs = (t_ns + first, zmp)
        feet = support = error = None
        if walk.settings.publish_feet:  # the feet at the same instants (core/feet.py)
            sampled = (self.feet_ahead.take(walk.feet, t_ns, offsets)  # made ahead (points.py)
                       or sample_feet(walk.feet, t_ns, offsets))
            if sampled is None:  # (a validated plan gives finite feet: a bug, reported)
                error = (f'non-finite foot references at t = {t_ns * 1e-9:.3f} s were not '
                         'published')
            else:
                feet, support = sampled
        return Made(References(stamp_ns=walk.epoch_ns + t_ns, offsets_ns=offsets,
                               states=states, jerk=walk.robot.jerk, zmp=zmp, feet=feet,
                               support=support), feet_error=error)

    def prepare(self, controller: RecedingHorizonController, t_ns: int, walk: Walk) -> None:
        """After the tick at t_ns: the points the next tick publishes if it goes on as
        expected (``PointsAhead.after``), the support values its viability check reads, and
        the feet at its points."""
        period = walk.engine.control_period_ns
        nxt = t_ns + period
        points = self.points_ahead.after(self.last_step, controller, t_ns, period,
                                         walk.settings.reference_preview_points)
        walk.safe.monitor.warm(walk.schedule, nxt * 1e-9, None if points is None else points[1])
        if points is not None and walk.feet is not None and walk.settings.publish_feet:
            self.feet_ahead.prepare(walk.feet, nxt, points[0])

    def preview(self, schedule: SupportSchedule, epoch_ns: int) -> Preview | None:
        """The last good window with the supports it saw (``schedule``), or None before the
        first."""
        step = self.last_step
        if step is None:
            return None
        return Preview(stamps_ns=[epoch_ns + int(round(x * 1e9)) for x in step.times],
                       com=step.com, zmp=step.zmp, schedule=schedule,
                       window_stamp_ns=epoch_ns + round(step.t0 * 1e9),
                       span=(step.t0, float(step.times[-1])), edges=active_edges(step))
