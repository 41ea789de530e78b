"""Footsteps from a velocity command (forward, lateral, yaw rate), a few steps ahead, re-planned
every step so that the pattern generator takes each new plan (the footsteps on the ground at
the handover do not move; ``loop/handover.py``).

The walking frame (midway between the feet, along their heading) moves every step: forward by
``vx T`` (T = T_s + T_d, one step), sideways by ``2 vy T`` and turning by ``2 wz T`` on the steps
of the foot on that side (the leading foot; the other foot follows without moving the frame
sideways or turning it, so the feet never come closer than ``step_width``); a footstep is the
frame shifted by half the width to its side. Feet alternate (``footsteps.footstep_sides``). A
command beyond the stride limits is clamped, and said so (:class:`Stride`). Every plan ends
with a closing step (the feet side by side), so that if no new plan comes the robot stops in
double support; a zero command gives only that closing step.

Times are seconds on the planner's own axis (the caller maps them to stamps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import InputError
from .footsteps import LEFT, Footstep, FootstepPlan
from .params import GaitTiming

COMMIT_MARGIN = 0.05  # [s] a footstep whose lift-off is this close is kept as it was planned
# [s] a touchdown is re-planned this long after it: the generator takes a plan at its next tick,
# whose instant (on its own control grid) must be past the touchdown, where both plans agree
REPLAN_DELAY = 0.02


@dataclass(frozen=True)
class StrideLimits:
    """How far one step may go, and the feet's nominal distance."""

    step_width: float = 0.19  # [m] between the feet, across the walking frame
    max_step_forward: float = 0.25  # [m] the frame's advance per step
    max_step_backward: float = 0.10  # [m]
    max_step_lateral: float = 0.10  # [m] the leading foot's sideways step beyond step_width
    max_step_yaw: float = 0.40  # [rad] the leading foot's turn per step

    def __post_init__(self) -> None:
        for name in ('step_width', 'max_step_forward', 'max_step_backward', 'max_step_lateral',
                     'max_step_yaw'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f'{name} = {value!r} must be finite and >= 0')
        if self.step_width <= 0.0:
            raise InputError(f'step_width = {self.step_width} must be > 0')


@dataclass(frozen=True)
class Command:
    """A velocity command in the walking frame: forward, lateral [m/s], yaw rate [rad/s]."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    @property
    def is_zero(self) -> bool:
        return self.vx == 0.0 and self.vy == 0.0 and self.wz == 0.0


@dataclass(frozen=True)
class Stride:
    """A command as the steps meet it: the command applied (clamped to the stride limits) and
    the names of what was clamped, with the reason in words."""

    commanded: Command
    applied: Command
    clamped: tuple[str, ...] = ()
    reason: str = ''


def stride_of(command: Command, limits: StrideLimits, step_period: float) -> Stride:
    """The command clamped to the stride limits over steps of ``step_period`` [s].

    Raises
    ------
    InputError
        A non-finite command.
    """
    values = (command.vx, command.vy, command.wz)
    if not all(math.isfinite(v) for v in values):
        raise InputError(f'cmd_vel has a non-finite value: {values}')
    T = step_period
    # (per-step factor, low, high, name, unit, limit parameter): the frame moves factor * v
    spans = ((T, -limits.max_step_backward, limits.max_step_forward, 'vx', 'm/s',
              'max_step_forward' if command.vx > 0 else 'max_step_backward'),
             (2.0 * T, -limits.max_step_lateral, limits.max_step_lateral, 'vy', 'm/s',
              'max_step_lateral'),
             (2.0 * T, -limits.max_step_yaw, limits.max_step_yaw, 'wz', 'rad/s',
              'max_step_yaw'))
    applied, names, why = [], [], []
    for (factor, low, high, name, unit, limit), given in zip(spans, values, strict=True):
        per_step = factor * given
        kept = min(max(per_step, low), high)
        value = given if kept == per_step else kept / factor
        applied.append(value)
        if kept != per_step:
            names.append(name)
            why.append(f'{name} {given:.3f} -> {value:.3f} {unit} ({limit} '
                       f'{high if per_step > 0 else -low:g} per step of {T:g} s)')
    return Stride(command, Command(*applied), tuple(names), '; '.join(why))


@dataclass(frozen=True)
class _Frame:
    x: float
    y: float
    yaw: float

    def foot(self, side: int, half_width: float, t: float) -> Footstep:
        return Footstep(self.x - side * half_width * math.sin(self.yaw),
                        self.y + side * half_width * math.cos(self.yaw), self.yaw, t)


def _frame_of(step: Footstep, side: int, half_width: float) -> _Frame:
    """The walking frame a footstep of ``side`` was placed from."""
    return _Frame(step.x + side * half_width * math.sin(step.yaw),
                  step.y - side * half_width * math.cos(step.yaw), step.yaw)


@dataclass
class VelocityPlanner:
    """Plans that follow a velocity command, one re-plan per step.

    Parameters
    ----------
    timing : GaitTiming
        The generator's T_s and T_d.
    limits : StrideLimits
        The stride limits and the feet's width.
    steps_ahead : int
        Steps planned with the command beyond those kept (then the closing step).
    start_duration : float
        From a stop, the first touchdown of the new plan comes this long [s] after the command
        (the initial double support, in which the CoM shifts over the stance foot).
    start : (x, y, yaw)
        The standing stance's centre and heading; footstep 0 of the standing plan is the left
        foot.
    """

    timing: GaitTiming = field(default_factory=GaitTiming)
    limits: StrideLimits = field(default_factory=StrideLimits)
    steps_ahead: int = 4
    start_duration: float = 0.8
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self.tune(self.limits, self.steps_ahead, self.start_duration)
        frame, half = _Frame(*self.start), self.limits.step_width / 2.0
        self.plan = FootstepPlan([frame.foot(LEFT, half, 0.0), frame.foot(-LEFT, half, 0.0)])
        self._replanned = 1  # the touchdown the plan in use was made at
        self.behind: list[Footstep] = []  # footsteps dropped from the plans: walked already

    def footsteps(self) -> list[Footstep]:
        """Every footstep of the walk so far: those walked, then the plan in use."""
        return self.behind + list(self.plan.footsteps)

    def tune(self, limits: StrideLimits, steps_ahead: int, start_duration: float) -> None:
        """New limits, steps ahead and start duration from the next plan on (InputError if
        out of range; the walk in progress goes on)."""
        if steps_ahead < 1:
            raise InputError(f'steps_ahead = {steps_ahead} must be >= 1')
        if not start_duration > 0.0:
            raise InputError(f'start_duration = {start_duration} must be > 0')
        self.limits, self.steps_ahead, self.start_duration = limits, steps_ahead, start_duration

    @property
    def step_period(self) -> float:
        return self.timing.step_period

    def walking(self, t: float) -> bool:
        """Whether the plan in use still has a touchdown after t."""
        return self.plan.last_touchdown > t

    def update(self, t: float, command: Command) -> tuple[FootstepPlan | None, Stride]:
        """The plan to publish at time t for ``command`` (None: keep the plan in use), and how
        the command was met.

        A new plan is made once per touchdown (``REPLAN_DELAY`` after it, in the double
        support before the next lift-off), or at once from a stop when the command is not
        zero.
        """
        stride = stride_of(command, self.limits, self.step_period)
        plan, t_d = self.plan, self.timing.double_support_duration
        times = plan.array[:, 3]
        i = max(int((times <= t).sum()) - 1, 0)  # the latest footstep down (0: 1 is to come)
        last = len(plan) - 1
        if i >= last:  # stopped, in the final double support
            if stride.applied.is_zero:
                return None, stride
            keep = [plan[last - 1], _moved(plan[last], t + self.start_duration)]
            first_side = int(plan.sides[last - 1])
            start, replanned = last - 1, 0  # re-planned again at footstep 1's touchdown
        elif i > self._replanned and t >= times[i] + REPLAN_DELAY:  # re-plan this step
            # footsteps whose swing has started (or is about to) stay as planned
            committed = i + 1 if times[i] + t_d <= t + COMMIT_MARGIN else i
            keep = list(plan.footsteps[i - 1:committed + 1])
            first_side = int(plan.sides[i - 1])
            start, replanned = i - 1, 1  # footstep i, now 1, is down
        else:
            return None, stride
        new = FootstepPlan(keep + self._steps(keep, first_side, stride.applied))
        self._replanned = replanned
        self.behind += plan.footsteps[:start]
        same = new.footsteps == plan.footsteps[start:]
        self.plan = new
        return (None if same else new), stride  # the same footsteps: nothing to publish

    def _steps(self, keep: list[Footstep], first_side: int, cmd: Command) -> list[Footstep]:
        """The footsteps after ``keep`` for ``cmd``: ``steps_ahead`` steps, then the closing
        one (only the closing one for a zero command: a step in place if the feet are side
        by side already, for the plan in use has a lift-off coming, which a plan taken after
        it must keep)."""
        half, T = self.limits.step_width / 2.0, self.step_period
        side = first_side * (1 if len(keep) % 2 == 1 else -1)  # the side of keep[-1]
        frame = _frame_of(keep[-1], side, half)
        t = keep[-1].time
        out: list[Footstep] = []
        for _ in range(0 if cmd.is_zero else self.steps_ahead):
            side = -side  # this step's foot
            turn = 2.0 * cmd.wz * T if cmd.wz * side > 0 else 0.0  # the leading foot turns
            lateral = 2.0 * cmd.vy * T if cmd.vy * side > 0 else 0.0
            yaw = frame.yaw + turn
            dx, dy = cmd.vx * T, lateral
            frame = _Frame(frame.x + dx * math.cos(yaw) - dy * math.sin(yaw),
                           frame.y + dx * math.sin(yaw) + dy * math.cos(yaw), yaw)
            t += T
            out.append(frame.foot(side, half, t))
        return [*out, frame.foot(-side, half, t + T)]


def _moved(step: Footstep, t: float) -> Footstep:
    return Footstep(step.x, step.y, step.yaw, t)
