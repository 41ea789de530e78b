"""The walking loop, without ROS: footstep plans and CoM states in (plain core types with
absolute stamps), one :class:`TickOutput` per control instant out (the references to publish,
the window solved, the per-tick record).

It owns the time axis: the core works in float seconds after an epoch, the touchdown stamp of
footstep 0 of the first plan offered; control instants are the multiples of the control
period on that axis, in integer nanoseconds (exact). It owns the plan in use and the one
offered next (taken at a tick, if the support agrees: ``handover.py``), the measured state or
its own open-loop model, the solve and its fallback, the feet's references on the plan in use
(``core/feet.py``, retargeted without a jump when the plan, T_d or ``step_height`` change),
and the engine (swapped at a window start after a rebuild: ``rebuild.py``). What it refuses,
warns or reports goes to the ``on_event`` sink as an :class:`~.inout.Event`; what it takes and
gives is in ``inout.py``.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..core.controller import ControlStep, RecedingHorizonController, check_state
from ..core.errors import InputError, LmpcError
from ..core.feet import FootTrajectories, SwingTable
from ..core.footsteps import FootstepPlan, SupportSchedule, initial_state
from ..core.kinematics import check_kinematics
from ..core.lip import Array, integrate
from .engine import Engine
from .handover import handover_error, on_ground
from .inout import (
    Event,
    Level,
    Preview,
    References,
    Source,
    StampedPlan,
    TickOutput,
    active_edges,
    all_finite,
)
from .points import FeetAhead, PointsAhead, sample_feet
from .rebuild import Rebuild, RebuildError
from .record import NOT_SOLVED, LoopMode, TickRecord, TickTiming, mode_code
from .safety import Hold, Monitor, Safety, hold_at, same_feet
from .settings import Settings

MAX_MODEL_GAP = 50  # [control periods] the open-loop model is not extrapolated further
JERK_HISTORY = 400  # [control periods] of applied jerks kept (2 s at 5 ms: any state_timeout)
STALE_WARN_EVERY = 1_000_000_000  # [ns] at most one stale-state WARN in this long
CLOCK_RESET = 1_000_000_000  # [ns] ROS time going back further than this forgets the walk


@dataclass(frozen=True, eq=False)
class _Candidate:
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


# -- the loop ----------------------------------------------------------------------------------

class WalkingLoop:
    """The node's work between its messages: plan intake, the time axis, the tick.

    Parameters
    ----------
    engine : Engine
        Built from the settings in force (``build_engine``); its settings give what a rebuild
        changes (the QP, the solver, its budget, the control period).
    settings : Settings, optional
        The settings applied at once (state feedback, timeouts, tolerances, preview points);
        default the engine's. ``apply`` replaces them.
    on_event : callable, optional
        Receives every :class:`Event` (refusals, errors, warnings, news).
    """

    def __init__(self, engine: Engine, settings: Settings | None = None,
                 on_event: Callable[[Event], None] | None = None) -> None:
        self.engine = engine
        self.settings = settings or engine.settings
        self.rebuild = Rebuild()
        self._on_event = on_event or (lambda event: None)
        self._forget_the_walk()

    def _forget_the_walk(self) -> None:
        """No plan, no time axis, no state: as built (and after ROS time went back)."""
        self.controller: RecedingHorizonController | None = None
        self.epoch_ns: int | None = None  # ROS time of t = 0 on the axis
        self._plan_stamp: int | None = None
        self._pending: _Candidate | None = None  # the plan offered, prepared
        self.hold: Hold | None = None  # the safe mode (safety.py): no reference published
        self._resuming: Hold | None = None  # the hold a resume at this tick ends, if it holds
        self.monitor = Monitor(self.engine.params.lip)
        self._rejoin: tuple | None = None  # after a pause: the support it was on
        self._margin: float | None = None  # capture-point margin checked at this tick
        self._measured: tuple[int, Array] | None = None  # (stamp [ns], state)
        self._model: Array | None = None  # own model: state at _model_t
        self._model_t: int | None = None  # [ns] on the axis
        self.jerk = np.zeros(2)  # the jerk applied since the last control instant
        # the jerks applied from each recent control instant [ns on the axis], newest last: a
        # state older than a period is brought to the instant through them
        self._jerks: deque[tuple[int, Array]] = deque(maxlen=JERK_HISTORY)
        self._last_t: int | None = None  # last control instant ticked [ns on the axis]
        self.last_step: ControlStep | None = None  # the last window whose references went out
        self._last_refs: tuple[int, Array] | None = None  # (time [ns on the axis], ZMP)
        self._stale_reported = False
        self._stale_warned: int | None = None  # [ns on the axis] of the last stale WARN
        self._went_back = False  # ROS time is behind the last instant (told once: a WARN)
        self.feet: FootTrajectories | None = None  # the feet's references on the plan in use
        self._feet_ahead = FeetAhead()  # the feet at the next tick's points, made after this one
        self._points_ahead = PointsAhead()  # the next tick's points and check times, likewise

    # -- events, settings, lifecycle -----------------------------------------------------------

    def _report(self, level: Level, source: Source, text: str,
                revert: tuple[str, ...] = ()) -> None:
        self._on_event(Event(level, source, text, revert))

    def _refuse(self, source: Source, reason: str) -> str:
        self._report(Level.REFUSED, source, reason)
        return reason

    def apply(self, settings: Settings) -> None:
        """Settings that apply at once (the engine's own change only through a rebuild)."""
        height = settings.step_height
        if self.feet is not None and height != self.feet.step_height:
            t = self._last_t if self._last_t is not None else 0
            self.feet.retarget(self.feet.schedule, t * 1e-9, height)  # no jump
        self.settings = settings

    def request_rebuild(self, settings: Settings, names: Iterable[str]) -> None:
        """Build the engine for ``settings`` on the worker; the tick swaps it in at a window
        start (``names``: the parameters changed, for the reports)."""
        plan = self.controller.plan if self.controller else None
        warm = None
        if plan is not None and self._model is not None and self._model_t is not None:
            warm = (self._model_t * 1e-9, self._model.copy())
        self.rebuild.request(settings, names, plan, warm)
        self._report(Level.INFO, Source.PARAMETERS,
                     f'rebuilding the QP for {", ".join(self.rebuild.names)} off the loop')

    def resume(self) -> None:
        """After a pause (deactivate): the held model restarts at the next control instant,
        where the loop re-joins the plan only if the robot can follow it (``safety.py``)."""
        if self.controller is not None and self._last_t is not None:
            self._rejoin = on_ground(self.controller.schedule, self._last_t * 1e-9)
        self._model_t = None
        self._last_t = None

    def close(self) -> None:
        self.rebuild.close()

    def plans(self) -> list[FootstepPlan]:
        """The plan in use and the one offered next (what a parameter change must fit)."""
        out = [self.controller.plan] if self.controller is not None else []
        return out + ([self._pending.plan] if self._pending is not None else [])

    @property
    def last_tick_ns(self) -> int | None:
        """ROS time [ns] of the last control instant ticked."""
        return (None if self._last_t is None or self.epoch_ns is None
                else self.epoch_ns + self._last_t)

    # -- inputs --------------------------------------------------------------------------------

    def _frame_error(self, frame_id: str) -> str | None:
        world = self.settings.world_frame
        if frame_id and frame_id != world:
            return f'frame {frame_id!r}, expected {world!r}'
        return None

    def offer_plan(self, plan: StampedPlan, now_ns: int | None = None) -> str | None:
        """Validate and prepare a plan now, off the control path: its frame, stamp, timing
        and kinematic limits, then its support schedule with the phases the preview reaches
        from ``now_ns`` (ROS time; default: the plan's start). The next tick swaps it in if
        the robot can join it then (``_take_plan``). A plan offered before that replaces it.
        Returns the reason it was refused, or None."""
        self._clock_went_back(now_ns)  # (a plan of the time after a reset is judged on it)
        reason = self._frame_error(plan.frame_id)
        if reason:
            return self._refuse(Source.PLAN, reason)
        if len(plan) < 2:
            return self._refuse(Source.PLAN, 'empty plan' if not len(plan) else
                                f'a footstep plan needs at least 2 footsteps, got {len(plan)}')
        stamp = plan.stamp_ns
        if self._plan_stamp and stamp and stamp < self._plan_stamp:
            return self._refuse(Source.PLAN, f'stale: stamped '
                                f'{(self._plan_stamp - stamp) * 1e-9:.3f} s before the plan '
                                'in use')
        start = int(plan.touchdowns_ns[0])
        if (self.settings.retime_late_plans and now_ns is not None and start < now_ns
                and not self.walking):
            plan = plan.shifted(now_ns - start)
            self._report(Level.WARN, Source.PLAN, f'plan of {len(plan)} footsteps started '
                         f'{(now_ns - start) * 1e-9:.3f} s ago: re-timed to start now '
                         '(retime_late_plans)')
            start = now_ns
        epoch = self.epoch_ns if self.epoch_ns is not None else start
        engine = self.engine
        try:
            core_plan = plan.on_axis(epoch, engine.params.timing.double_support_duration)
            check_kinematics(core_plan.array, self.settings.kinematic_limits)
            t = (now_ns - epoch) * 1e-9 if now_ns is not None else core_plan[0].time
            # the next control instant, where the tick taking it will be
            t = max(t // engine.control_period * engine.control_period + engine.control_period,
                    core_plan[0].time)
            candidate = self._prepare(core_plan, engine, t)
            # the capture region's supports for what the next tick checks
            self.monitor.prepare(candidate[0], t)
        except InputError as exc:
            return self._refuse(Source.PLAN, str(exc))
        h = self.settings.step_height
        self._pending = _Candidate(candidate[0], candidate[1], engine, epoch, stamp,
                                   SwingTable.of(candidate[0], h), h)
        return None

    def renew_plan_stamp(self, stamp_ns: int) -> None:
        """The plan in use was received again, unchanged but stamped ``stamp_ns`` (a planner
        re-stamping it in a loop): it is not taken again, but a plan stamped before that is
        stale, as if it had been."""
        if self._plan_stamp is not None and stamp_ns > self._plan_stamp:
            self._plan_stamp = stamp_ns

    @property
    def walking(self) -> bool:
        """Whether a plan is being walked (the node publishes references on it)."""
        return self.controller is not None and self.hold is None

    def _prepare(self, plan: FootstepPlan, engine: Engine, t: float
                 ) -> tuple[SupportSchedule, RecedingHorizonController | None]:
        """The plan's schedule with the phases in reach from t (and, for a first plan, its
        controller): the work a plan costs, done once, off the tick."""
        if self.controller is not None and engine is self.engine:
            return self.controller.prepare_plan(plan, t), None
        controller = engine.controller(plan)
        return controller.prepare_plan(plan, t), controller

    def offer_state(self, state: Array, stamp_ns: int, frame_id: str = '',
                    height: float | None = None, now_ns: int | None = None) -> str | None:
        """The newest CoM state (3, 2) estimated at ``stamp_ns`` (``height``: its CoM height
        z, checked against com_height when given); returns the reason it was refused, or
        None. A state from the future (stamped more than two control periods after both the
        last control instant and ``now_ns``, the caller's clock when it receives it: a tick
        that runs late must not make a state stamped now look early), older than the one in
        force, with the CoM at another height, or further than ``max_com_distance`` from the
        support polygon at its stamp is refused (the last good state stays in force); its age
        is judged at the tick."""
        self._clock_went_back(now_ns)
        reason = self._frame_error(frame_id)
        if reason:
            return self._refuse(Source.STATE, reason)
        try:
            state = check_state(np.array(state, dtype=float))
        except InputError as exc:
            return self._refuse(Source.STATE, str(exc))
        stamp = int(stamp_ns)
        if not stamp:  # (its age would be the ROS time itself: stale, or judged far away)
            return self._refuse(Source.STATE, 'not stamped (header.stamp 0): stamp it with the '
                                'estimation time')
        cfg = self.settings
        last = max(self.last_tick_ns or 0, now_ns or 0) or None  # (0: no clock yet)
        if last is not None and stamp > last + 2 * self.engine.control_period_ns:
            what = ('the last control instant' if last == self.last_tick_ns
                    else "the node's clock")
            return self._refuse(Source.STATE, f'stamped {(stamp - last) * 1e-9:.4f} s after '
                                f'{what}: in the future')
        if self._measured is not None and stamp < self._measured[0]:
            return self._refuse(Source.STATE, f'out of order: stamped '
                                f'{(self._measured[0] - stamp) * 1e-9:.4f} s before the state '
                                'in force')
        h = self.engine.params.lip.com_height
        if height is not None and not abs(height - h) <= cfg.com_height_tolerance:
            return self._refuse(Source.STATE, f'CoM height {height:.3f} m is not com_height '
                                f'{h:g} m (com_height_tolerance {cfg.com_height_tolerance:g}'
                                ' m)')
        if self.controller is not None and self.epoch_ns is not None and self.hold is None:
            # (in hold the robot stands where its own controller caught it, not on the plan's
            # support at the stamp: a resume and a new plan judge the state where they use it)
            support = self.controller.schedule.phase_at((stamp - self.epoch_ns) * 1e-9)
            far = -float(support.polygon.margin(state[0]))
            if not far <= cfg.max_com_distance:
                return self._refuse(Source.STATE, f'CoM ({state[0, 0]:.3f}, {state[0, 1]:.3f})'
                                    f' m is {far:.3f} m from the support {support.label} '
                                    f'(max_com_distance {cfg.max_com_distance:g} m)')
        self._measured = (stamp, state)
        return None

    def _fresh_state(self, t_ns: int, epoch_ns: int | None = None) -> Array | None:
        """The measured state brought to the control instant t_ns, if state feedback is on
        and it is fresh (neither stale nor from the future), else None."""
        cfg = self.settings
        if not cfg.state_feedback or self._measured is None:
            return None
        stamp, state = self._measured
        age_ns = (self._epoch() if epoch_ns is None else epoch_ns) + t_ns - stamp
        if age_ns < -self.engine.control_period_ns or age_ns > cfg.state_timeout * 1e9:
            return None
        return self._bring(state, stamp - (self._epoch() if epoch_ns is None else epoch_ns),
                           t_ns)

    def _epoch(self) -> int:
        if self.epoch_ns is not None:
            return self.epoch_ns
        return self._pending.epoch_ns

    def _take_plan(self, t_ns: int) -> None:
        """Use the pending plan from the control instant t_ns on, if the robot can join it:
        its support agrees with the one in use, and the state (measured, else the loop's own
        model, else at rest on the plan's initial stance) can follow it."""
        cand = self._pending
        self._pending = None
        t = t_ns * 1e-9
        if cand.engine is not self.engine:  # a rebuild came in between: prepare it again
            try:
                cand = _Candidate(*self._prepare(cand.plan, self.engine, t), self.engine,
                                  cand.epoch_ns, cand.stamp_ns)
            except InputError as exc:
                self._refuse(Source.PLAN, str(exc))
                return
        reason, measured = self._join_error(cand, t_ns)
        if reason:
            self._refuse(Source.PLAN, reason)
            return
        if cand.controller is not None:
            self.controller = cand.controller
            self.epoch_ns = cand.epoch_ns
            self._model = None  # at rest on the new plan's initial stance
            self.feet = FootTrajectories(self.controller.schedule, self.settings.step_height,
                                         self._feet_table(cand))
        else:
            self.controller.set_plan(cand.schedule)
            self.feet.retarget(self.controller.schedule, t, table=self._feet_table(cand))
            if self.hold is not None and not measured:
                self._model = None  # at rest on the new plan's initial stance
        self._plan_stamp = cand.stamp_ns or self._plan_stamp
        plan = cand.plan
        self._report(Level.INFO, Source.PLAN, f'plan of {len(plan)} footsteps in use from t = '
                     f'{t:.3f} s (last touchdown {plan.last_touchdown:.2f} s)')
        if self.hold is not None:
            self._resume(t, 'a new plan the robot can join')

    def _feet_table(self, cand: _Candidate) -> SwingTable | None:
        """The candidate's feet table, if made for its schedule and the step height now."""
        ok = (cand.feet is not None and cand.step_height == self.settings.step_height
              and (self.controller is None or self.controller.schedule is cand.schedule))
        return cand.feet if ok else None

    def _join_error(self, cand: _Candidate, t_ns: int) -> tuple[str | None, bool]:
        """(why the robot cannot join the candidate plan at t_ns, or None; whether a
        measured state was used).

        The state judged is the measured one when fresh; without one, the loop's own model
        (a plan taking over from the plan in use) or, when no plan is walked (the first one,
        or in hold), the model at rest on the candidate's initial stance, which the plan must
        still be on. A plan taking over from the one in use must also keep the footsteps on
        the ground where they are (``handover.py``; not in hold: the new plan is the
        supervisor's word on the feet). Then the state's capture point must lie in the
        region the candidate's footsteps can still reach, and its CoM near their support.
        """
        t = t_ns * 1e-9
        schedule = cand.schedule
        measured = self._fresh_state(t_ns, cand.epoch_ns)
        walked = cand.controller is None and self.hold is None  # taking over from a plan
        if walked:
            reason = handover_error(self.controller.schedule, schedule, t,
                                    self.settings.plan_position_tolerance,
                                    self.settings.plan_yaw_tolerance)
            if reason:
                return reason, measured is not None
        if measured is not None:
            state, what = measured, 'the measured state'
        elif walked:
            state, what = self._model_state(t_ns), "the loop's model"
        else:
            if schedule.index_at(t) != 0:
                phase = schedule.phase_at(t)
                return (f'plan already under way: at t = {t:.3f} s it is in {phase.label} '
                        f'(its initial stance ended at {schedule.phases[0].end:.3f} s); no '
                        'measured state to join it (publish com_state, send a plan that '
                        'starts later, or set retime_late_plans)'), False
            state, what = initial_state(schedule), 'at rest on its initial stance, the robot'
        reason, _ = self.monitor.state_error(state, t, schedule, self.settings)
        if reason:
            return (f'the robot cannot follow the plan from t = {t:.3f} s: {what}: '
                    f'{reason}'), measured is not None
        return None, measured is not None

    def _model_state(self, t_ns: int) -> Array:
        """The loop's model at t_ns (without moving it)."""
        if self._model is None:
            return initial_state(self.controller.schedule)
        gap = t_ns - (self._model_t if self._model_t is not None else t_ns)
        return integrate(self._model, self.jerk, gap * 1e-9) if gap > 0 else self._model.copy()

    # -- the safe mode (safety.py) -------------------------------------------------------------

    @property
    def safety(self) -> Safety:
        return Safety.WALKING if self.hold is None else Safety.HOLDING

    def _enter_hold(self, t: float, reason: str) -> None:
        self.jerk = np.zeros(2)  # nothing is applied from here
        self._jerks.append((round(t * 1e9), self.jerk))
        if self._resuming is not None:  # this tick's resume refused by its own references:
            # the hold goes on, as it began (since, support), the refusal kept for diagnostics
            self.hold = dataclasses.replace(
                self._resuming, retried=f'a resume at t = {t:.3f} s was refused: {reason}')
            self._resuming = None
            return
        self.hold = hold_at(self.controller.schedule, t, reason)
        self._report(Level.ERROR, Source.SAFETY, f'holding from t = {t:.3f} s on '
                     f'{self.hold.support}: {reason}. No reference is published until the '
                     'robot can follow one: a measured state that can follow this plan on '
                     'this support, a new plan it can join, or cleanup and configure')

    def _resume(self, t: float, why: str, hold: Hold | None = None) -> None:
        held = t - (hold or self.hold).since
        self.hold = None
        self._report(Level.WARN, Source.SAFETY, f'resumed at t = {t:.3f} s after holding '
                     f'{held:.3f} s: {why}')

    def _may_resume(self, t_ns: int, state: Array, mode: LoopMode) -> bool:
        """In hold, at a window start: whether a fresh measured state can follow the plan in
        use on the support the hold began on. Then the tick solves, and the loop resumes only
        if the references it makes pass the viability check too (``tick``); otherwise the hold
        goes on as it was, without a resume and a new hold in the log at every window start."""
        if mode is not LoopMode.CLOSED_LOOP or t_ns % self.engine.window_period_ns:
            return False
        t = t_ns * 1e-9
        schedule = self.controller.schedule
        _, feet = on_ground(schedule, t)
        cfg = self.settings
        if not same_feet(self.hold.feet, feet, cfg.plan_position_tolerance,
                         cfg.plan_yaw_tolerance):
            return False
        reason, self._margin = self.monitor.state_error(state, t, schedule, cfg)
        if reason:
            return False
        self._resuming, self.hold = self.hold, None
        return True

    def _rejoin_check(self, t: float, state: Array, mode: LoopMode) -> None:
        """After a pause: hold unless the robot can follow the plan from here."""
        label, feet_then = self._rejoin
        self._rejoin = None
        schedule = self.controller.schedule
        cfg = self.settings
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
            self._enter_hold(t, f'cannot rejoin the plan after the pause: {reason}')

    # -- the rebuild ---------------------------------------------------------------------------

    def _swap_engine(self, t_ns: int) -> None:
        """Take a finished rebuild at a window start on its grid (or report its failure)."""
        try:
            engine = self.rebuild.take(t_ns)
            if engine is None:
                return
            controller = self._controller_for(engine) if self.controller else None
        except RebuildError as exc:
            self._report(Level.ERROR, Source.PARAMETERS, str(exc), revert=exc.names)
            return
        except Exception as exc:  # noqa: BLE001 - the plan in use does not fit it: keep the old
            names = self.rebuild.names
            self._report(Level.ERROR, Source.PARAMETERS,
                         f'rebuild for {", ".join(names)} failed: {exc}', revert=names)
            return
        self.engine = engine
        self.monitor = Monitor(engine.params.lip)  # com_height may have changed omega
        if controller is not None:
            self.controller = controller
            self.feet.retarget(controller.schedule, t_ns * 1e-9)  # T_d may have changed
        self._report(Level.INFO, Source.PARAMETERS,
                     f'QP rebuilt ({", ".join(self.rebuild.names)}), swapped in at t = '
                     f'{t_ns * 1e-9:.3f} s')

    def _controller_for(self, engine: Engine) -> RecedingHorizonController:
        """The controller of a new engine on the plan in use, cheap enough for the tick of
        the swap: the support schedule in use when the new parameters keep its T_d and feet
        (else the plan's own, rebuilt), and the warm start of the controller in use (the
        guess works by row keys, whatever the QP), so that the first window after a swap is
        not solved cold."""
        old = self.controller
        timing, foot = engine.params.timing, engine.params.foot
        same_support = (old.schedule.double_support == timing.double_support_duration
                        and old.schedule.foot == foot)
        controller = engine.controller(old.schedule if same_support else old.plan)
        if controller.warm_starter is not None and old.warm_starter is not None:
            controller.warm_starter = old.warm_starter
        return controller

    # -- the state -----------------------------------------------------------------------------

    def _state_at(self, t_ns: int) -> tuple[Array, float | None, LoopMode]:
        """(state at the control instant, its age [s] or None, mode)."""
        cfg = self.settings
        if cfg.state_feedback and self._measured is not None:
            stamp, state = self._measured
            age_ns = self.epoch_ns + t_ns - stamp
            period = self.engine.control_period_ns
            if age_ns < -period:
                self._refuse(Source.STATE, f'stamped {-age_ns * 1e-9:.4f} s in the future')
                self._measured = None
            elif age_ns <= cfg.state_timeout * 1e9:
                self._stale_reported = False
                age = age_ns * 1e-9
                # the estimate is of time stamp: bring it to the control instant with the jerks
                # commanded in between
                state = self._bring(state, stamp - self.epoch_ns, t_ns)
                if not cfg.measured_acceleration and self._model is not None and (
                        self.hold is None):  # the references' own acceleration at t_ns
                    state[2] = self._model_state(t_ns)[2]
                return state, age, LoopMode.CLOSED_LOOP
            else:
                if not self._stale_reported:  # once a stale spell, at most once a second
                    self._stale_reported = True  # (a 10 Hz estimator: one spell per state)
                    if self._stale_warned is None or not (
                            0 <= t_ns - self._stale_warned < STALE_WARN_EVERY):
                        self._stale_warned = t_ns
                        self._report(Level.WARN, Source.STATE,
                                     f'com_state is {age_ns * 1e-9:.3f} s old (state_timeout '
                                     f'{cfg.state_timeout} s): open loop')
                return self._model_at(t_ns), age_ns * 1e-9, LoopMode.STATE_STALE
        mode = LoopMode.NO_STATE if cfg.state_feedback else LoopMode.FEEDBACK_OFF
        return self._model_at(t_ns), None, mode

    def _bring(self, state: Array, since_ns: int, t_ns: int) -> Array:
        """``state`` at ``since_ns`` brought to ``t_ns`` (both on the axis) through the jerks
        applied in between (the newest one before the oldest kept, if older)."""
        if since_ns >= t_ns:
            return state.copy()
        out, t = state, since_ns
        jerks = self._jerks
        i = len(jerks)
        while i > 0 and jerks[i - 1][0] > t:  # the first jerk in force at t
            i -= 1
        jerk = jerks[i - 1][1] if i > 0 else (jerks[0][1] if jerks else self.jerk)
        for j in range(i, len(jerks)):  # (indexed from the near end, not copied)
            start, nxt = jerks[j]
            if start >= t_ns:
                break
            out = integrate(out, jerk, (start - t) * 1e-9)
            t, jerk = start, nxt
        return integrate(out, jerk, (t_ns - t) * 1e-9) if t_ns > t else out.copy()

    def _model_at(self, t_ns: int) -> Array:
        if self._model is None:
            self._model = initial_state(self.controller.schedule)
            self._model_t = t_ns
        if self._model_t is None or self.hold is not None:
            self._model_t = t_ns  # (holding: nothing is applied, the model stays as it was)
        gap = t_ns - self._model_t
        if gap > MAX_MODEL_GAP * self.engine.control_period_ns and self.last_step is not None:
            # a long stall (the process was not run): the robot went on with the last
            # references' preview, so the model follows the last good window's plan to t
            # (stopping it instead leaves it behind the footsteps, for many windows)
            t, end = t_ns * 1e-9, float(self.last_step.times[-1])
            if t > end:  # past its preview (a clock jumping forward): its extrapolation would
                # be no robot's state (from outside, 563 mm of capture point outside)
                self._enter_hold(t, f'no tick for {gap * 1e-9:.3f} s, past the last preview '
                                 f'(it ended at t = {end:.3f} s): nothing says where the robot '
                                 'is')
                self._model_t = t_ns
                return self._model.copy()
            self._report(Level.WARN, Source.LOOP,
                         f'no tick for {gap * 1e-9:.3f} s: the model follows the last plan')
            states, jerks = self.last_step.state_at([t_ns * 1e-9])
            self._model, self._model_t = states[0].copy(), t_ns
            self.jerk = jerks[0].copy()
            return self._model.copy()
        if gap > MAX_MODEL_GAP * self.engine.control_period_ns or gap < 0:
            # a clock jump: do not extrapolate the jerk over it
            self._report(Level.WARN, Source.LOOP,
                         f'time jumped by {gap * 1e-9:.3f} s: holding the model')
            self._model_t = t_ns
            self._model[1:] = 0.0
            gap = 0
        return integrate(self._model, self.jerk, gap * 1e-9) if gap else self._model.copy()

    # -- the tick ------------------------------------------------------------------------------

    def _clock_went_back(self, now_ns: int | None) -> bool:
        """Whether ROS time ``now_ns`` is more than ``CLOCK_RESET`` before the last control
        instant (a simulator reset, a bag played again): then the walk is forgotten (the plan,
        the time axis, the state, whose stamps are of the time before) with an ERROR, and the
        loop waits for a new plan as after configure. Less far back (a step of the system
        clock, which the robot did not make), the loop waits until the clock passes the last
        instant again, told once by a WARN."""
        last = self.last_tick_ns
        if not now_ns or last is None:  # (0: no clock yet)
            return False
        if now_ns >= last - CLOCK_RESET:
            if now_ns < last - self.engine.control_period_ns and not self._went_back:
                self._went_back = True
                self._report(Level.WARN, Source.LOOP, f'ROS time went back by '
                             f'{(last - now_ns) * 1e-9:.3f} s: no reference until it passes '
                             'the last control instant again')
            elif now_ns >= last:
                self._went_back = False
            return False
        self._forget_the_walk()
        back = (last - now_ns) * 1e-9
        self._report(Level.ERROR, Source.LOOP, f'ROS time went back by {back:.3f} s (a '
                     'simulator reset?): the plan, the state and the time axis are '
                     'dropped; no reference until a new plan')
        return True

    def tick(self, now_ns: int) -> TickOutput | None:
        """One control instant at ROS time ``now_ns``: the pending plan or engine taken, the
        newest state, the solve, the references. None when there is nothing to tick (no plan
        yet, the instant was ticked already, or ROS time went back: ``_clock_went_back``)."""
        started = time.perf_counter()
        if self._clock_went_back(now_ns):
            return None
        if self.epoch_ns is None and self._pending is None:
            self._swap_engine(0)  # nothing walks: a finished rebuild is taken at once
            return None
        engine = self.engine
        period = engine.control_period_ns
        t_ns = (now_ns - self._epoch()) // period * period
        self._swap_engine(t_ns)
        if self.engine is not engine:
            period = self.engine.control_period_ns
            t_ns = (now_ns - self._epoch()) // period * period
        if self._last_t is not None and t_ns <= self._last_t:
            return None
        if self._pending is not None:
            self._take_plan(t_ns)
        if self.controller is None:
            return None
        timing = TickTiming()
        mark = time.perf_counter()
        state, age, mode = self._state_at(t_ns)
        timing.state_read = time.perf_counter() - mark
        t = t_ns * 1e-9
        self._margin = None
        if self._rejoin is not None and self.hold is None:
            self._rejoin_check(t, state, mode)
        if self.hold is not None and not self._may_resume(t_ns, state, mode):
            self._last_t = t_ns  # holding: nothing solved, nothing published
            facts = (t, mode, age, None, '', None, np.zeros(2), None,
                     self.controller.schedule, timing, Safety.HOLDING, self._margin)
            timing.loop = time.perf_counter() - started - timing.state_read
            return TickOutput(t_ns=t_ns, stamp_ns=self.epoch_ns + t_ns, references=None,
                              step=None, timing=timing,
                              make_record=lambda: self._record(*facts))
        mark = time.perf_counter()
        step, reason = self._solve(t, state)
        step_time = time.perf_counter() - mark
        sol = step.solution if step is not None else None
        timing.solve = sol.solve_time if sol is not None else 0.0
        timing.window = step_time - timing.solve
        previous = self.last_step
        if step is None:
            refs = self._fallback_references(t_ns, state, reason)
        else:
            refs = self._references(t_ns, state, step)
        self._last_t = t_ns
        if self._resuming is not None:  # a resume this tick tried, not refused by a check
            held, self._resuming = self._resuming, None
            if refs is not None:
                self._resume(t, 'the measured state can follow the plan again', held)
            else:  # (non-finite references: reported below)
                self.hold = held
        if refs is None and self.hold is None:
            self._report(Level.ERROR, Source.LOOP,
                         f'non-finite references at t = {t:.3f} s were not published')
        facts = (t, mode, age, step, reason, previous, self.jerk if refs else np.zeros(2),
                 self._last_refs if refs else None, self.controller.schedule, timing,
                 self.safety, self._margin)
        timing.loop = time.perf_counter() - started - timing.state_read - step_time
        return TickOutput(t_ns=t_ns, stamp_ns=self.epoch_ns + t_ns, references=refs,
                          step=step, timing=timing, make_record=lambda: self._record(*facts))

    def _record(self, t: float, mode: LoopMode, age: float | None, step: ControlStep | None,
                reason: str, previous: ControlStep | None, jerk: Array,
                last_refs: tuple[int, Array] | None, schedule: SupportSchedule,
                timing: TickTiming, safety: Safety = Safety.WALKING,
                margin: float | None = None) -> TickRecord:
        """The record of a tick (built when it is first read, after the references are out:
        its bookkeeping, the active-set delta and the ZMP margin, is off the control path)."""
        sol = step.solution if step is not None else None
        rec = TickRecord(
            t=t, period=self.engine.control_period, mode=mode, state_age=age,
            status=sol.status if sol else None, iterations=sol.iterations if sol else 0,
            active_set_changes=sol.active_set_changes if sol else 0,
            active_constraints=len(sol.active) if sol else 0,
            active_set_delta=0 if step is None else active_set_delta(previous, step),
            guess_exact=step.guess_exact if step else None,
            over_budget=bool(sol and sol.solve_time > self.engine.settings.effective_time_budget),
            fallback=reason, sequence=step.sequence if step else 'n/a',
            rows=step.qp.m if step else 0, variables=step.qp.n if step else 0,
            jerk=jerk.copy(), timing=timing, safety=safety.code, capture_margin=margin,
            control_mode=mode_code(step.mode) if step is not None else NOT_SOLVED)
        if last_refs is not None:
            t_ref, zmp = last_refs
            rec.zmp = zmp
            rec.zmp_margin = float(schedule.phase_at(t_ref * 1e-9).polygon.margin(zmp))
        return rec

    def prepare_next(self) -> None:
        """After the references are out: the next window's rows and warm start (off the
        path of its first tick), the support values the next tick's viability check reads,
        and the feet at the points it will publish."""
        if self.controller is None or self._last_t is None:
            return
        self.controller.prepare_next()
        t_ns = self._last_t + self.engine.control_period_ns
        points = self._next_points()
        self.monitor.warm(self.controller.schedule, t_ns * 1e-9,
                          None if points is None else points[1])
        if points is not None and self.feet is not None and self.settings.publish_feet:
            self._feet_ahead.prepare(self.feet, t_ns, points[0])

    @property
    def feet_prepared(self) -> tuple | None:
        """(instant [ns on the axis], offsets [ns], feet (k, 3, 2, 4), support) made for the
        next tick by ``prepare_next``, or None: a caller may encode them ahead too (the tick
        gives that very ``feet`` array in its references when it takes them)."""
        return self._feet_ahead.prepared

    def _next_points(self) -> tuple[NDArray[np.int64], Array] | None:
        """(offsets [ns], check times [s]) of the points the next tick publishes if it goes
        on as expected (None if this tick published none), kept for that tick
        (``PointsAhead``): the next sub-interval of this tick's window, or the first of the
        next window (at the start the controller gives it; its sequence by the scheme)."""
        step, ctrl = self.last_step, self.controller
        if step is None or step.t != self._last_t * 1e-9:  # (the tick's own t, the same float)
            self._points_ahead.prepared = None
            return None
        period = self.engine.control_period_ns
        if step.tick + 1 < ctrl.sub_intervals:
            t0, seq = step.qp.t0, step.qp.seq
        else:
            t0, seq = ctrl.window_after(step.qp.t0)
        return self._points_ahead.prepare(self._last_t + period, t0, seq, period,
                                          self.settings.reference_preview_points)

    def _solve(self, t: float, state: Array) -> tuple[ControlStep | None, str]:
        """(step, '') when the solver's jerks are used; (step, why) when the core replaced
        them by a feasible plan (the shifted previous plan or the point of eq. 14); (None, why)
        when there is nothing usable (the loop then follows its last good preview)."""
        try:
            step = self.controller.step(t, state)
        except LmpcError as exc:
            return None, str(exc)
        except Exception as exc:  # noqa: BLE001 - an unexpected core failure: fall back too
            return None, f'{type(exc).__name__} in the core: {exc}'
        if not all_finite(step.U, step.jerk):
            return None, f'{step.solution.solver} gave non-finite jerks'
        # an early-stopped iterate is used by the core only if it is feasible
        return step, step.fallback

    def _references(self, t_ns: int, state: Array, step: ControlStep) -> References | None:
        period = self.engine.control_period_ns
        ref = (step.next_state if abs(step.interval - period * 1e-9) < 1e-12  # (the core's)
               else integrate(state, step.jerk, period * 1e-9))
        # the points (made after the tick before, if for this window)
        offs, keep, times = self._points_ahead.take(t_ns, step, period,
                                                    self.settings.reference_preview_points)
        previews = step.states_at(keep)  # (k, 3, 2)
        # what is published must be followable: the state now, point 0, the previews
        checked = np.empty((len(keep) + 2, 3, 2))
        checked[0] = state
        checked[1] = ref
        checked[2:] = previews
        states = checked[1:]
        finite = all_finite(checked)  # (jerk: by _solve) else the previews first, as before
        if not finite and not all_finite(previews):
            return None
        t = t_ns * 1e-9
        reason, self._margin = self.monitor.check(times, checked, self.controller.schedule,
                                                  self.settings, finite=finite)
        if not reason and self._resuming is not None and not (
                self._margin >= self.settings.resume_margin):  # leaving a hold: a hysteresis
            reason = (f'the capture points are only {self._margin * 1e3:.1f} mm inside the '
                      'region the footsteps can still reach (resume_margin '
                      f'{self.settings.resume_margin * 1e3:g} mm)')
        if reason:
            self._enter_hold(t, reason)
            return None
        refs = self._out(t_ns, step.jerk, offs, states, finite=finite)
        if refs is not None:
            self.last_step = step
        return refs

    def _fallback_references(self, t_ns: int, state: Array, why: str) -> References | None:
        period = self.engine.control_period_ns
        t = t_ns * 1e-9
        if self._resuming is not None:  # a resume needs the window from the measured state:
            # the last good window's trajectory is from before the hold
            self._enter_hold(t, f'the window from the measured state was not solved ({why})')
            return None
        if self.last_step is None:
            # nothing solved yet: the current position at rest, zero jerk, if it is viable
            # (at rest, the capture point is the CoM)
            ref = state.copy()
            ref[1:] = 0.0
            reason, self._margin = self.monitor.state_error(
                ref, t + period * 1e-9, self.controller.schedule, self.settings)
            if reason:
                self._enter_hold(t, f'no window solved yet; at rest where it is: {reason}')
                return None
            return self._out(t_ns, np.zeros(2), np.array([period]), ref[None])
        # the last good window's trajectory: its jerk now, its state a period later, if the
        # robot can still follow it from there
        states, jerks = self.last_step.state_at([t, t + period * 1e-9])
        reason, self._margin = self.monitor.state_error(
            states[1], t + period * 1e-9, self.controller.schedule, self.settings)
        if reason:
            self._enter_hold(t, f"the last good window's trajectory: {reason}")
            return None
        return self._out(t_ns, jerks[0], np.array([period]), states[1:])

    def _out(self, t_ns: int, jerk: Array, offsets: NDArray[np.int64],
             states: Array, finite: bool = False) -> References | None:
        """The references (points at ``offsets`` [ns] after t_ns, ``states`` (k, 3, 2), point
        0 the next control instant) unless something is non-finite (``finite``: the caller
        checked them all, and the jerk); the loop's model moves to the next control
        instant."""
        ref = states[0]
        zmp = ref[0] - self.engine.params.lip.zeta * ref[2]
        if not (finite or all_finite(jerk, ref)):  # (the previews were checked by the caller)
            return None
        first = int(offsets[0])
        self.jerk = np.array(jerk, dtype=float)  # (a copy)
        self._jerks.append((t_ns, self.jerk))
        self._model = ref.copy()
        self._model_t = t_ns + first
        self._last_refs = (t_ns + first, zmp)
        feet = support = None
        if self.settings.publish_feet:  # the feet at the same instants (core/feet.py)
            sampled = (self._feet_ahead.take(self.feet, t_ns, offsets)  # made ahead (points.py)
                       or sample_feet(self.feet, t_ns, offsets))
            if sampled is None:  # (a validated plan gives finite feet: a bug, reported)
                self._report(Level.ERROR, Source.LOOP, f'non-finite foot references at t = '
                             f'{t_ns * 1e-9:.3f} s were not published')
            else:
                feet, support = sampled
        return References(stamp_ns=self.epoch_ns + t_ns, offsets_ns=offsets, states=states,
                          jerk=self.jerk, zmp=zmp, feet=feet, support=support)

    # -- visualisation -------------------------------------------------------------------------

    def preview(self) -> Preview | None:
        """The last good window with the supports it saw, or None before the first."""
        step, ctrl = self.last_step, self.controller
        if step is None or ctrl is None:
            return None
        epoch = self.epoch_ns
        return Preview(stamps_ns=[epoch + int(round(x * 1e9)) for x in step.times],
                       com=step.com, zmp=step.zmp, schedule=ctrl.schedule,
                       window_stamp_ns=epoch + round(step.t0 * 1e9),
                       span=(step.t0, float(step.times[-1])), edges=active_edges(step))
