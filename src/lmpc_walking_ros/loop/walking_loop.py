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

import time
from collections.abc import Callable, Iterable

import numpy as np
from numpy.typing import NDArray

from ..core.controller import ControlStep, RecedingHorizonController
from ..core.errors import LmpcError
from ..core.feet import FootTrajectories
from ..core.footsteps import FootstepPlan, SupportSchedule
from ..core.lip import Array, integrate
from .engine import Engine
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
from .intake import Intake, frame_error
from .points import FeetAhead, PointsAhead, sample_feet
from .rebuild import Rebuild, RebuildError
from .record import NOT_SOLVED, LoopMode, TickRecord, TickTiming, mode_code
from .safety import Hold, Monitor, SafeMode, Safety
from .settings import Settings
from .state import RobotState

CLOCK_RESET = 1_000_000_000  # [ns] ROS time going back further than this forgets the walk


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
        self.intake = Intake()  # the plan offered next, the stamp of the one in use (intake.py)
        self.safe = SafeMode(self.engine.params.lip)  # the hold, resumes, checks (safety.py)
        self.robot = RobotState()  # the measured state, the model, the jerks (state.py)
        self._last_t: int | None = None  # last control instant ticked [ns on the axis]
        self.last_step: ControlStep | None = None  # the last window whose references went out
        self._last_refs: tuple[int, Array] | None = None  # (time [ns on the axis], ZMP)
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
        warm = self.robot.warm_start() if plan is not None else None
        self.rebuild.request(settings, names, plan, warm)
        self._report(Level.INFO, Source.PARAMETERS,
                     f'rebuilding the QP for {", ".join(self.rebuild.names)} off the loop')

    def resume(self) -> None:
        """After a pause (deactivate): the held model restarts at the next control instant,
        where the loop re-joins the plan only if the robot can follow it (``safety.py``)."""
        if self.controller is not None and self._last_t is not None:
            self.safe.paused(self.controller.schedule, self._last_t * 1e-9)
        self.robot.model_t = None
        self._last_t = None

    def close(self) -> None:
        self.rebuild.close()

    def plans(self) -> list[FootstepPlan]:
        """The plan in use and the one offered next (what a parameter change must fit)."""
        out = [self.controller.plan] if self.controller is not None else []
        pending = self.intake.pending
        return out + ([pending.plan] if pending is not None else [])

    @property
    def jerk(self) -> Array:
        """The jerk applied since the last control instant."""
        return self.robot.jerk

    @property
    def last_tick_ns(self) -> int | None:
        """ROS time [ns] of the last control instant ticked."""
        return (None if self._last_t is None or self.epoch_ns is None
                else self.epoch_ns + self._last_t)

    # -- inputs --------------------------------------------------------------------------------

    def offer_plan(self, plan: StampedPlan, now_ns: int | None = None) -> str | None:
        """Validate and prepare a plan now, off the control path: its frame, stamp, timing
        and kinematic limits, then its support schedule with the phases the preview reaches
        from ``now_ns`` (ROS time; default: the plan's start). The next tick swaps it in if
        the robot can join it then (``_take_plan``). A plan offered before that replaces it.
        Returns the reason it was refused, or None."""
        self._clock_went_back(now_ns)  # (a plan of the time after a reset is judged on it)
        offered = self.intake.offer(plan, now_ns, self.walking, self.epoch_ns, self.engine,
                                    self.controller, self.monitor, self.settings)
        if offered.retimed is not None:
            self._report(Level.WARN, Source.PLAN, offered.retimed)
        if offered.refused is not None:
            return self._refuse(Source.PLAN, offered.refused)
        return None

    def renew_plan_stamp(self, stamp_ns: int) -> None:
        """The plan in use was received again, unchanged but stamped ``stamp_ns`` (a planner
        re-stamping it in a loop): it is not taken again, but a plan stamped before that is
        stale, as if it had been."""
        self.intake.renew(stamp_ns)

    @property
    def walking(self) -> bool:
        """Whether a plan is being walked (the node publishes references on it)."""
        return self.controller is not None and self.hold is None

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
        walked = self.controller is not None and self.hold is None
        # (in hold the robot stands where its own controller caught it, not on the plan's
        # support at the stamp: a resume and a new plan judge the state where they use it)
        reason = frame_error(frame_id, self.settings.world_frame) or self.robot.offer(
            state, stamp_ns, height, now_ns, self.last_tick_ns, self.settings,
            self.engine.params.lip.com_height, self.engine.control_period_ns,
            self.controller.schedule if walked else None, self.epoch_ns)
        if reason is not None:
            return self._refuse(Source.STATE, reason)
        return None

    def _epoch(self) -> int:
        if self.epoch_ns is not None:
            return self.epoch_ns
        return self.intake.pending.epoch_ns

    def _take_plan(self, t_ns: int) -> None:
        """Use the pending plan from the control instant t_ns on, if the robot can join it:
        its support agrees with the one in use, and the state (measured, else the loop's own
        model, else at rest on the plan's initial stance) can follow it."""
        t = t_ns * 1e-9
        joined = self.intake.take(t_ns, self.engine, self.controller, self.hold is not None,
                                  self.robot, self.monitor, self.settings)
        cand = joined.candidate
        if cand is None:
            self._refuse(Source.PLAN, joined.refused)
            return
        h = self.settings.step_height
        if cand.controller is not None:
            self.controller = cand.controller
            self.epoch_ns = cand.epoch_ns
            self.robot.model = None  # at rest on the new plan's initial stance
            self.feet = FootTrajectories(self.controller.schedule, h,
                                         cand.feet_table(h, self.controller.schedule))
        else:
            self.controller.set_plan(cand.schedule)
            self.feet.retarget(self.controller.schedule, t,
                               table=cand.feet_table(h, self.controller.schedule))
            if self.hold is not None and not joined.measured:
                self.robot.model = None  # at rest on the new plan's initial stance
        self.intake.in_use(cand)
        plan = cand.plan
        self._report(Level.INFO, Source.PLAN, f'plan of {len(plan)} footsteps in use from t = '
                     f'{t:.3f} s (last touchdown {plan.last_touchdown:.2f} s)')
        if self.hold is not None:
            self._resume(t, 'a new plan the robot can join')

    # -- the safe mode (safety.py) -------------------------------------------------------------

    @property
    def hold(self) -> Hold | None:
        """The hold the loop is in (no reference published), or None while walking."""
        return self.safe.hold

    @property
    def safety(self) -> Safety:
        return self.safe.safety

    @property
    def monitor(self) -> Monitor:
        return self.safe.monitor

    def _enter_hold(self, t: float, reason: str) -> None:
        self.robot.stop(round(t * 1e9))  # nothing is applied from here
        text = self.safe.enter(self.controller.schedule, t, reason)
        if text is not None:
            self._report(Level.ERROR, Source.SAFETY, text)

    def _resume(self, t: float, why: str) -> None:
        self._report(Level.WARN, Source.SAFETY, self.safe.resume(t, why))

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
        self.safe.monitor = Monitor(engine.params.lip)  # com_height may have changed omega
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
        """(state at the control instant, its age [s] or None, mode), with what its read
        says reported (``state.py``) and the hold it asks for entered."""
        read = self.robot.read(t_ns, self.epoch_ns, self.settings, self.engine.control_period_ns,
                               self.controller.schedule, self.hold is not None, self.last_step)
        if read.refused is not None:
            self._refuse(Source.STATE, read.refused)
        if read.stale is not None:
            self._report(Level.WARN, Source.STATE, read.stale)
        if read.jumped is not None:
            self._report(Level.WARN, Source.LOOP, read.jumped)
        if read.hold is not None:
            self._enter_hold(t_ns * 1e-9, read.hold)
        return read.state, read.age, read.mode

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
        if self.epoch_ns is None and self.intake.pending is None:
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
        if self.intake.pending is not None:
            self._take_plan(t_ns)
        if self.controller is None:
            return None
        timing = TickTiming()
        mark = time.perf_counter()
        state, age, mode = self._state_at(t_ns)
        timing.state_read = time.perf_counter() - mark
        t = t_ns * 1e-9
        safe, schedule, cfg = self.safe, self.controller.schedule, self.settings
        safe.margin = None
        reason = safe.rejoin_error(t, state, mode, schedule, cfg)
        if reason:
            self._enter_hold(t, reason)
        if safe.hold is not None and not safe.may_resume(t_ns, state, mode, schedule, cfg,
                                                         self.engine.window_period_ns):
            self._last_t = t_ns  # holding: nothing solved, nothing published
            facts = (t, mode, age, None, '', None, np.zeros(2), None,
                     self.controller.schedule, timing, Safety.HOLDING, safe.margin)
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
        resumed = safe.resumed(t, refs is not None)  # a resume this tick tried, if not refused
        if resumed is not None:
            self._report(Level.WARN, Source.SAFETY, resumed)
        if refs is None and self.hold is None:
            self._report(Level.ERROR, Source.LOOP,
                         f'non-finite references at t = {t:.3f} s were not published')
        facts = (t, mode, age, step, reason, previous, self.jerk if refs else np.zeros(2),
                 self._last_refs if refs else None, self.controller.schedule, timing,
                 self.safety, safe.margin)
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
            over_budget=bool(sol and sol.solve_time > self.engine.settings.solve_budget),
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
        reason = self.safe.references_error(times, checked, self.controller.schedule,
                                            self.settings, finite=finite)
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
        if self.safe.resuming is not None:  # a resume needs the window from the measured state:
            # the last good window's trajectory is from before the hold
            self._enter_hold(t, f'the window from the measured state was not solved ({why})')
            return None
        if self.last_step is None:
            # nothing solved yet: the current position at rest, zero jerk, if it is viable
            # (at rest, the capture point is the CoM)
            ref = state.copy()
            ref[1:] = 0.0
            reason = self.safe.state_error(
                ref, t + period * 1e-9, self.controller.schedule, self.settings)
            if reason:
                self._enter_hold(t, f'no window solved yet; at rest where it is: {reason}')
                return None
            return self._out(t_ns, np.zeros(2), np.array([period]), ref[None])
        # the last good window's trajectory: its jerk now, its state a period later, if the
        # robot can still follow it from there
        states, jerks = self.last_step.state_at([t, t + period * 1e-9])
        reason = self.safe.state_error(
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
        self.robot.applied(t_ns, jerk, ref, t_ns + first)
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
                          jerk=self.robot.jerk, zmp=zmp, feet=feet, support=support)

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
