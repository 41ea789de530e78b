"""Plan intake: a footstep plan offered is validated and prepared off the control path (its
frame, length, stamp, timing and kinematic limits, then its support schedule with the phases
in reach), kept as the :class:`Candidate` the next tick takes if the robot can join it there
(:meth:`Intake.take`: its support agrees with the one in use, ``handover.py``, and the state
can follow it, ``safety.py``); and the stamp of the plan in use, by which a plan offered is
stale.

Its checks return the reason a plan is refused and never report: the walking loop
(``walking_loop.py``) reports them, and applies the plan taken.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core.controller import RecedingHorizonController
from ..core.errors import InputError
from ..core.feet import SwingTable
from ..core.footsteps import FootstepPlan, SupportSchedule, initial_state
from ..core.kinematics import check_kinematics
from .engine import Engine
from .handover import handover_error
from .inout import StampedPlan
from .safety import Monitor
from .settings import Settings
from .state import RobotState


def frame_error(frame_id: str, world: str) -> str | None:
    """Why an input in ``frame_id`` is refused ('' counts as the ``world`` frame), or None."""
    if frame_id and frame_id != world:
        return f'frame {frame_id!r}, expected {world!r}'
    return None


@dataclass(frozen=True, eq=False)
class Candidate:
    """A plan offered, validated and prepared, waiting for the next tick."""

    schedule: SupportSchedule  # with the phases in reach built
    controller: RecedingHorizonController | None  # a first plan's own controller
    engine: Engine  # it was prepared for
    epoch_ns: int  # the time axis it is on
    stamp_ns: int
    feet: SwingTable | None = None  # the feet's table of its schedule (core/feet.py)
    step_height: float = 0.0  # the table's

    @property
    def plan(self) -> FootstepPlan:
        return self.schedule.plan

    def feet_table(self, step_height: float, schedule: SupportSchedule) -> SwingTable | None:
        """Its feet table, if made for ``schedule`` (the one in use once it is taken) and
        ``step_height`` (the one now)."""
        ok = (self.feet is not None and self.step_height == step_height
              and schedule is self.schedule)
        return self.feet if ok else None


@dataclass(frozen=True, eq=False)
class Offered:
    """What became of a plan offered: refused (why), else pending; re-timed if late."""

    refused: str | None = None
    retimed: str | None = None  # the WARN of a late plan re-timed to start now


@dataclass(frozen=True, eq=False)
class Joined:
    """What a tick makes of the plan offered: the candidate to use from its instant, or why
    it is refused."""

    candidate: Candidate | None
    refused: str | None = None
    measured: bool = False  # a fresh measured state was judged (else the model, or at rest)


def prepare(plan: FootstepPlan, engine: Engine, controller: RecedingHorizonController | None,
            t: float) -> tuple[SupportSchedule, RecedingHorizonController | None]:
    """The plan's schedule with the phases in reach from t (on the ``controller`` in use,
    else, for a first plan, on its own controller of ``engine``): the work a plan costs, done
    once, off the tick."""
    if controller is not None:
        return controller.prepare_plan(plan, t), None
    controller = engine.controller(plan)
    return controller.prepare_plan(plan, t), controller


class Intake:
    """The plan offered next (``pending``) and the stamp of the plan in use."""

    def __init__(self) -> None:
        self.pending: Candidate | None = None  # the plan offered, prepared
        self.plan_stamp: int | None = None

    def offer(self, plan: StampedPlan, now_ns: int | None, walking: bool,
              epoch_ns: int | None, engine: Engine,
              controller: RecedingHorizonController | None, monitor: Monitor,
              settings: Settings) -> Offered:
        """Validate and prepare ``plan`` at ROS time ``now_ns`` (None: at its start) on the
        axis of ``epoch_ns`` (None: its own start's), replacing the one pending; a late plan
        is re-timed to start now (``retime_late_plans``) when no plan is ``walking``."""
        reason = frame_error(plan.frame_id, settings.world_frame)
        if reason:
            return Offered(reason)
        if len(plan) < 2:
            return Offered('empty plan' if not len(plan) else
                           f'a footstep plan needs at least 2 footsteps, got {len(plan)}')
        stamp = plan.stamp_ns
        if self.plan_stamp and stamp and stamp < self.plan_stamp:
            return Offered(f'stale: stamped {(self.plan_stamp - stamp) * 1e-9:.3f} s before '
                           'the plan in use')
        start = int(plan.touchdowns_ns[0])
        retimed = None
        if (settings.retime_late_plans and now_ns is not None and start < now_ns
                and not walking):
            plan = plan.shifted(now_ns - start)
            retimed = (f'plan of {len(plan)} footsteps started {(now_ns - start) * 1e-9:.3f} s '
                       'ago: re-timed to start now (retime_late_plans)')
            start = now_ns
        epoch = epoch_ns if epoch_ns is not None else start
        try:
            core_plan = plan.on_axis(epoch, engine.params.timing.double_support_duration)
            check_kinematics(core_plan.array, settings.kinematic_limits)
            t = (now_ns - epoch) * 1e-9 if now_ns is not None else core_plan[0].time
            # the next control instant, where the tick taking it will be
            t = max(t // engine.control_period * engine.control_period + engine.control_period,
                    core_plan[0].time)
            schedule, own = prepare(core_plan, engine, controller, t)
            # the capture region's supports for what the next tick checks
            monitor.prepare(schedule, t)
        except InputError as exc:
            return Offered(str(exc), retimed)
        h = settings.step_height
        self.pending = Candidate(schedule, own, engine, epoch, stamp, SwingTable.of(schedule, h),
                                 h)
        return Offered(None, retimed)

    def renew(self, stamp_ns: int) -> None:
        """The plan in use was received again, stamped ``stamp_ns``: a plan stamped before
        that is stale."""
        if self.plan_stamp is not None and stamp_ns > self.plan_stamp:
            self.plan_stamp = stamp_ns

    def in_use(self, cand: Candidate) -> None:
        """``cand`` was taken: plans are judged stale by its stamp from now on."""
        self.plan_stamp = cand.stamp_ns or self.plan_stamp

    def take(self, t_ns: int, engine: Engine, controller: RecedingHorizonController | None,
             holding: bool, robot: RobotState, monitor: Monitor,
             settings: Settings) -> Joined:
        """The pending plan, if the robot can join it at the control instant t_ns (prepared
        again on ``engine`` if a rebuild came in between): ``join_error``."""
        cand, self.pending = self.pending, None
        if cand.engine is not engine:  # a rebuild came in between: prepare it again
            try:
                cand = Candidate(*prepare(cand.plan, engine, controller, t_ns * 1e-9), engine,
                                 cand.epoch_ns, cand.stamp_ns)
            except InputError as exc:
                return Joined(None, str(exc))
        walked = controller.schedule if cand.controller is None and not holding else None
        reason, measured = join_error(cand, t_ns, robot, walked, monitor, settings,
                                      engine.control_period_ns)
        if reason:
            return Joined(None, reason, measured)
        return Joined(cand, None, measured)


def join_error(cand: Candidate, t_ns: int, robot: RobotState,
               walked: SupportSchedule | None, monitor: Monitor, settings: Settings,
               period_ns: int) -> tuple[str | None, bool]:
    """(why the robot cannot join the candidate plan at t_ns, or None; whether a measured
    state was used).

    The state judged is the measured one when fresh; without one, the loop's own model (a
    plan taking over from the plan ``walked``, the schedule in use) or, when no plan is walked
    (the first one, or in hold), the model at rest on the candidate's initial stance, which
    the plan must still be on. A plan taking over from the one in use must also keep the
    footsteps on the ground where they are (``handover.py``; not in hold: the new plan is the
    supervisor's word on the feet). Then the state's capture point must lie in the region the
    candidate's footsteps can still reach, and its CoM near their support.
    """
    t = t_ns * 1e-9
    schedule = cand.schedule
    measured = robot.fresh(t_ns, cand.epoch_ns, settings, period_ns)
    if walked is not None:  # taking over from a plan
        reason = handover_error(walked, schedule, t, settings.plan_position_tolerance,
                                settings.plan_yaw_tolerance)
        if reason:
            return reason, measured is not None
    if measured is not None:
        state, what = measured, 'the measured state'
    elif walked is not None:
        state = robot.model_state(t_ns, walked)
        what = "the loop's model"
    else:
        if schedule.index_at(t) != 0:
            phase = schedule.phase_at(t)
            return (f'plan already under way: at t = {t:.3f} s it is in {phase.label} '
                    f'(its initial stance ended at {schedule.phases[0].end:.3f} s); no '
                    'measured state to join it (publish com_state, send a plan that '
                    'starts later, or set retime_late_plans)'), False
        state, what = initial_state(schedule), 'at rest on its initial stance, the robot'
    reason, _ = monitor.state_error(state, t, schedule, settings)
    if reason:
        return (f'the robot cannot follow the plan from t = {t:.3f} s: {what}: '
                f'{reason}'), measured is not None
    return None, measured is not None
