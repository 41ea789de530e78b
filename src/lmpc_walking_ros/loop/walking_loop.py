"""The walking loop, without ROS: footstep plans and CoM states in (plain core types with
absolute stamps), one :class:`TickOutput` per control instant out (the references to publish,
the window solved, the per-tick record).

It owns the time axis: the core works in float seconds after an epoch, the touchdown stamp of
footstep 0 of the first plan offered; control instants are the multiples of the control
period on that axis, in integer nanoseconds (exact). It owns the tick, the plan in use (its
controller, and the feet's references on it: ``core/feet.py``, retargeted without a jump when
the plan, T_d or ``step_height`` change), the solve, and the engine (swapped at a window start
after a rebuild: ``rebuild.py``). Its parts do the rest and return what the loop reports:
the plan offered next and the checks of a plan (``intake.py``, the handover's in
``handover.py``), the robot's state, measured or the loop's model (``state.py``), the hold and
its resume (``safety.py``), the references and their fallback (``references.py``, their
points and feet made ahead in ``points.py``) and the record's facts (``record.py``). What it
refuses, warns or reports goes to the ``on_event`` sink as an :class:`~.inout.Event`; what it
takes and gives is in ``inout.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from ..core.controller import ControlStep, RecedingHorizonController
from ..core.errors import LmpcError
from ..core.feet import FootTrajectories
from ..core.footsteps import FootstepPlan
from ..core.lip import Array
from .engine import Engine
from .inout import (
    Event,
    Level,
    Preview,
    Source,
    StampedPlan,
    TickOutput,
    all_finite,
)
from .intake import Intake, frame_error
from .points import FeetPrepared
from .rebuild import Rebuild
from .record import LoopMode, TickFacts, TickRecord, TickTiming
from .references import Outputs, Walk
from .safety import Hold, Monitor, SafeMode, Safety
from .settings import Settings
from .state import RobotState

CLOCK_RESET = 1_000_000_000  # [ns] ROS time going back further than this forgets the walk


# -- the loop ----------------------------------------------------------------------------------

class WalkingLoop:
    """The node's work between its messages: the time axis and the tick, over its parts (plan
    intake, the robot's state, the safe mode, the references: one object each).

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
        self.out = Outputs()  # the last window out, the points and feet ahead (references.py)
        self._last_t: int | None = None  # last control instant ticked [ns on the axis]
        self._went_back = False  # ROS time is behind the last instant (told once: a WARN)
        self.feet: FootTrajectories | None = None  # the feet's references on the plan in use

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
                    height: float | None = None, now_ns: int | None = None,
                    acceleration: bool = True) -> str | None:
        """The newest CoM state (3, 2) estimated at ``stamp_ns`` (``height``: its CoM height
        z, checked against com_height when given; without ``acceleration`` its row 2 is not
        used); returns the reason it was refused, or None. A state from the future (stamped
        more than two control periods after both the last control instant and ``now_ns``,
        the caller's clock when it receives it: a tick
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
            self.controller.schedule if walked else None, self.epoch_ns, acceleration)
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
        swap = self.rebuild.swap(t_ns, self.controller)
        if swap is None:
            return
        if swap.engine is None:
            self._report(Level.ERROR, Source.PARAMETERS, swap.error, revert=swap.names)
            return
        self.engine = engine = swap.engine
        self.safe.monitor = Monitor(engine.params.lip)  # com_height may have changed omega
        if swap.controller is not None:
            self.controller = swap.controller
            self.feet.retarget(swap.controller.schedule, t_ns * 1e-9)  # T_d may have changed
        self._report(Level.INFO, Source.PARAMETERS,
                     f'QP rebuilt ({", ".join(self.rebuild.names)}), swapped in at t = '
                     f'{t_ns * 1e-9:.3f} s')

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
            facts = TickFacts(t, mode, age, None, '', None, np.zeros(2), None,
                              self.controller.schedule, timing, Safety.HOLDING.code,
                              safe.margin)
            timing.loop = time.perf_counter() - started - timing.state_read
            return TickOutput(t_ns=t_ns, stamp_ns=self.epoch_ns + t_ns, references=None,
                              step=None, timing=timing,
                              make_record=lambda: self._record(facts))
        mark = time.perf_counter()
        step, reason = self._solve(t, state)
        step_time = time.perf_counter() - mark
        sol = step.solution if step is not None else None
        timing.solve = sol.solve_time if sol is not None else 0.0
        timing.window = step_time - timing.solve
        previous = self.last_step
        walk = self._walk()
        made = (self.out.of_fallback(t_ns, state, reason, walk) if step is None
                else self.out.of_window(t_ns, state, step, walk))
        if made.feet_error is not None:
            self._report(Level.ERROR, Source.LOOP, made.feet_error)
        if made.hold is not None:
            self._enter_hold(t, made.hold)
        refs = made.references
        self._last_t = t_ns
        resumed = safe.resumed(t, refs is not None)  # a resume this tick tried, if not refused
        if resumed is not None:
            self._report(Level.WARN, Source.SAFETY, resumed)
        if refs is None and self.hold is None:
            self._report(Level.ERROR, Source.LOOP,
                         f'non-finite references at t = {t:.3f} s were not published')
        facts = TickFacts(t, mode, age, step, reason, previous,
                          self.jerk if refs else np.zeros(2), self.out.last_refs if refs else None,
                          self.controller.schedule, timing, self.safety.code, safe.margin)
        timing.loop = time.perf_counter() - started - timing.state_read - step_time
        return TickOutput(t_ns=t_ns, stamp_ns=self.epoch_ns + t_ns, references=refs,
                          step=step, timing=timing, make_record=lambda: self._record(facts))

    def _record(self, facts: TickFacts) -> TickRecord:
        """The record of a tick, built when it is first read (after the references are out)."""
        return facts.record(self.engine.control_period, self.engine.settings.effective_time_budget)

    def _walk(self) -> Walk:
        return Walk(self.engine, self.settings, self.controller.schedule, self.feet,
                    self.epoch_ns, self.safe, self.robot)

    def prepare_next(self) -> None:
        """After the references are out: the next window's rows and warm start (off the
        path of its first tick), the support values the next tick's viability check reads,
        and the feet at the points it will publish (``references.py``)."""
        if self.controller is None or self._last_t is None:
            return
        self.controller.prepare_next()
        self.out.prepare(self.controller, self._last_t, self._walk())

    @property
    def feet_prepared(self) -> FeetPrepared | None:
        """The feet made for the next tick by ``prepare_next`` (its instant, points, feet and
        support), or None: a caller may encode them ahead too (the tick gives that very
        ``feet`` array in its references when it takes them)."""
        return self.out.feet_ahead.prepared

    @property
    def last_step(self) -> ControlStep | None:
        """The last window whose references went out."""
        return self.out.last_step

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

    # -- visualisation -------------------------------------------------------------------------

    def preview(self) -> Preview | None:
        """The last good window with the supports it saw, or None before the first."""
        ctrl = self.controller
        return None if ctrl is None else self.out.preview(ctrl.schedule, self.epoch_ns)
