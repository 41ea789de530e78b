"""The lifecycle node ``walking_pattern_generator``: footstep plan and CoM state in, CoM and
ZMP references, previews and diagnostics out, one QP per control period.

A thin layer over ``loop.walking_loop.WalkingLoop``: it declares the parameters, creates the
publishers, subscriptions and timers of ``interface.py``, converts messages, calls the loop,
publishes what it returns, and reports (log, ``/diagnostics``). Its parts: the lifecycle's
transitions checked first (``transitions.py``), reports and guarded callbacks
(``reports.py``), parameter changes (``parameter_changes.py``), the plan inbox
(``plan_inbox.py``), timers (``timers.py``), ``/diagnostics`` (``diagnostics.py``),
visualisation (``visualization.py``). ``main.py`` runs it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ..core.controller import ControlStep, RecedingHorizonController
from ..core.errors import InputError, LmpcError
from ..core.lip import Array
from ..loop import realtime
from ..loop.engine import Engine, build_engine
from ..loop.inout import Event, References, TickOutput
from ..loop.record import TickRecord, wire_values
from ..loop.settings import SPECS, Settings
from ..loop.stats import TickStats
from ..loop.walking_loop import WalkingLoop
from . import conversions as cv
from . import interface as io
from . import parameters
from .diagnostics import diagnostic_array, walking_status
from .parameter_changes import ParameterChanges
from .plan_inbox import PlanInbox
from .reports import Reports
from .timers import LoopTimers
from .transitions import GuardedLifecycleNode
from .visualization import publish_visualization

NODE_NAME = 'walking_pattern_generator'
CLOCK_WAIT = 5.0  # [s, steady] with use_sim_time and no /clock by then, a WARN


@dataclass(frozen=True, eq=False)
class FeetMessages:
    """A tick's ``foot_references`` and ``support_state``, encoded (before it, if made from
    the loop's ``feet_prepared``)."""

    feet: Array  # the loop's array they encode (that tick's references carry that very one)
    stamp_ns: int  # their stamp (ROS time)
    foot_references: bytes  # serialized trajectory_msgs/MultiDOFJointTrajectory
    support_state: bytes  # serialized diagnostic_msgs/KeyValue (the support, its time left)


class WalkingPatternGenerator(GuardedLifecycleNode):
    """Managed node: configure builds the QPs, activate starts the loop, deactivate holds,
    cleanup releases. ``autostart`` (read-only) configures and activates from ``main``."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        unknown = parameters.declare(self)  # StartupParameterError: main exits (code 2)
        for name in unknown:
            self.get_logger().error(f'parameter {name!r} given at start-up is not a '
                                    'parameter of this node: ignored')
        self.reports = Reports(self)
        self.guarded, self.callback_failed = self.reports.guarded, self.reports.callback_failed
        self.parameter_changes = ParameterChanges(
            self, lambda: self.loop, self.reports.refused_parameters, self._take_settings)
        self.guard_transitions(lambda reason: self.reports.refused('lifecycle request', reason),
                               self.guarded)
        self.inbox = PlanInbox()
        self.settings: Settings | None = None  # the parameters in force (from configure on)
        self.loop: WalkingLoop | None = None
        self.stats = TickStats()
        self.active = False
        self.received = {io.FOOTSTEP_PLAN.name: 0, io.COM_STATE.name: 0}  # messages taken in
        self.tick_observers: list[Callable[[TickRecord], None]] = []  # e.g. the benchmark
        self._pubs: dict[str, Any] = {}
        self._subs: list[Any] = []
        self.loop_timers = LoopTimers(self, self.guarded, lambda: self.epoch_ns)
        # the real-time set-up (loop/realtime.py), applied by the control thread itself
        self.collector = realtime.Collector()
        self._realtime_due: frozenset[str] = frozenset()  # settings to apply at the next tick
        self.realtime_outcomes: list[realtime.Outcome] = []  # the last ones applied
        self._latest: References | None = None  # the last references out (reference_markers)
        self._feet_cdr: FeetMessages | None = None  # the next tick's, made ahead
        if self.get_parameter('use_sim_time').value:  # silent until /clock: say so once
            self._clock_wait = self.create_timer(
                CLOCK_WAIT, self.guarded('clock wait', self._clock_wait_over),
                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _clock_wait_over(self) -> None:
        self.destroy_timer(self._clock_wait)
        if self.get_clock().now().nanoseconds == 0:
            self.get_logger().warning(
                f'use_sim_time is true and no /clock came in {CLOCK_WAIT:g} s: the control '
                'loop and /diagnostics run on ROS time, and wait for it')

    # -- what the tests and tools read ---------------------------------------------------------

    @property
    def engine(self) -> Engine | None:
        return self.loop.engine if self.loop else None

    @property
    def controller(self) -> RecedingHorizonController | None:
        return self.loop.controller if self.loop else None

    @property
    def epoch_ns(self) -> int | None:
        """ROS time [ns] of t = 0 on the loop's time axis (None before the first plan)."""
        return self.loop.epoch_ns if self.loop else None

    @property
    def last_step(self) -> ControlStep | None:
        """The last window whose references went out."""
        return self.loop.last_step if self.loop else None

    @property
    def last_tick_ns(self) -> int | None:
        """ROS time [ns] of the last control instant ticked."""
        return self.loop.last_tick_ns if self.loop else None

    def rebuild_pending(self) -> bool:
        return bool(self.loop and self.loop.rebuild.pending)

    # -- lifecycle -----------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            settings = Settings.from_values(parameters.values(self))
        except InputError as exc:
            self.get_logger().error(f'configure refused: {exc}')
            return TransitionCallbackReturn.FAILURE
        # BLAS threads before the QPs are built (process-wide; activate applies the rest)
        blas = realtime.limit_blas_threads(settings.blas_threads)
        if not blas.ok:
            self.get_logger().warning(blas.text)
        try:
            engine = build_engine(settings)
        except (LmpcError, NotImplementedError, KeyError, ValueError) as exc:
            self.get_logger().error(f'configure failed building the QP: {exc}')
            return TransitionCallbackReturn.FAILURE
        self.settings = settings
        self.loop = WalkingLoop(engine, settings, on_event=self._on_event)
        self._pubs = {t.name: self.create_lifecycle_publisher(
            t.type, t.name, t.qos, event_callbacks=io.QUIET_PUBLISHER)
            for t in io.LIFECYCLE_OUTPUTS}
        d = io.DIAGNOSTICS
        self._pubs[d.name] = self.create_publisher(d.type, d.name, d.qos,
                                                   event_callbacks=io.QUIET_PUBLISHER)
        self.inbox = PlanInbox()
        self._subs = [
            self.create_subscription(io.FOOTSTEP_PLAN.type, io.FOOTSTEP_PLAN.name,
                                     self.guarded('footstep_plan subscription', self._on_plan),
                                     io.PLAN_INBOX_QOS, raw=True),
            self.create_subscription(io.COM_STATE.type, io.COM_STATE.name,
                                     self.guarded('com_state subscription', self._on_state),
                                     io.COM_STATE.qos),
        ]
        self.loop_timers.make_deferred('diagnostics', 1.0 / settings.diagnostics_rate,
                                       self.publish_diagnostics)
        self.get_logger().info(
            f'configured: {engine.scheme.description}, solver {engine.solver_name}, control '
            f'period {engine.control_period:g} s')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        engine = self.loop.engine
        self.loop_timers.make_control(engine.control_period, engine.control_period_ns,
                                      self._on_control_timer)
        self.loop_timers.make_visualization(self.settings.visualization_rate,
                                            self.publish_visualization)
        self.loop.resume()
        if self.settings.gc_control:  # process-wide: its full collection here, not on a tick
            self.collector.start()
        self._realtime_due = frozenset(realtime.NAMES)
        self.active = True
        self.get_logger().info('active')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        for name in ('control', 'visualization'):
            self.loop_timers.drop(name)
        self._stop_ticking()
        self.get_logger().info('inactive: holding')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().error(f'error in a transition from {state.label}: releasing')
        stats = self.stats
        self._release()
        self.stats = stats  # the error stays counted (callback errors, in /diagnostics)
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        self.loop_timers.drop_all()
        for sub in self._subs:
            self.destroy_subscription(sub)
        diagnostics = self._pubs.pop(io.DIAGNOSTICS.name, None)
        for pub in self._pubs.values():
            self.destroy_lifecycle_publisher(pub)
        if diagnostics is not None:
            self.destroy_publisher(diagnostics)
        self._subs, self._pubs = [], {}
        if self.loop is not None:
            self.loop.close()
        self.loop, self.settings, self.active = None, None, False
        self._latest = self._feet_cdr = None
        self.stats = TickStats()
        self._stop_ticking()

    def destroy_node(self) -> None:
        if self.loop is not None:
            self.loop.close()
        self._stop_ticking()
        super().destroy_node()

    def _stop_ticking(self) -> None:
        """Give back what the process holds only for the ticks: collections between ticks
        (automatic collection again) and the idle latency request (the CPUs may halt)."""
        self.collector.stop()
        realtime.release_cpu_latency()

    def start(self) -> bool:
        """Configure and activate (what ``autostart`` does)."""
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            return False
        return self.trigger_activate() == TransitionCallbackReturn.SUCCESS

    # -- inputs --------------------------------------------------------------------------------

    def _on_plan(self, data: bytes) -> None:
        """Into the inbox (``plan_inbox.py``); a plan dropped unread is counted."""
        self.received[io.FOOTSTEP_PLAN.name] += 1
        if self.inbox.put(data, self.loop is not None and self.loop.walking):
            self.stats.superseded += 1
            if self.inbox.renewed:  # the plan in use re-stamped: newer plans are judged by it
                self.loop.renew_plan_stamp(self.inbox.renewed)

    def _take_in_plan(self, now_ns: int) -> None:
        """The newest plan received, validated and prepared now (off the control path: after
        a tick's references are out, or before the first one); the loop swaps it in at the
        next tick."""
        data = self.inbox.take()
        if data is None:
            return
        try:
            plan = cv.stamped_plan_cdr(data)
        except InputError as exc:
            self.reports.refused(io.FOOTSTEP_PLAN.name, str(exc))
            return
        if self.loop.offer_plan(plan, now_ns) is None:
            self.inbox.offered(data)

    def _on_state(self, msg: MultiDOFJointTrajectory) -> None:
        self.received[io.COM_STATE.name] += 1
        try:
            stamp, state, height, acceleration = cv.state_from_msg(
                msg, self.loop.settings.com_joint_name)
        except InputError as exc:
            self.reports.refused(io.COM_STATE.name, str(exc))
            return
        self.loop.offer_state(state, stamp, msg.header.frame_id, height,
                              self.get_clock().now().nanoseconds, acceleration)

    # -- the loop ------------------------------------------------------------------------------

    def _on_control_timer(self) -> None:
        if self._realtime_due:
            self.apply_realtime()
        self.tick()

    def apply_realtime(self) -> list[realtime.Outcome]:
        """Apply the real-time settings due (all after activate, the changed ones after a
        parameter change) from the calling thread, the control thread: each applied (INFO) or
        refused (WARN, and the node goes on without it)."""
        due, self._realtime_due = self._realtime_due, frozenset()
        if self.settings is None or not due:
            return []
        values = {n: getattr(self.settings, n) for n in realtime.NAMES}
        outcomes = realtime.apply(values, self.collector, due)
        log = self.get_logger()
        for o in outcomes:  # (rclpy: one severity per call site)
            if o.ok:
                log.info(o.text)
            else:
                log.warning(o.text)
        self.realtime_outcomes = outcomes
        return outcomes

    def tick(self, now_ns: int | None = None) -> bool:
        """One control instant: the loop's tick, its references published, then (off the
        control path) the next window prepared, the garbage collected, the record published.
        Returns whether it ticked.

        ``now_ns`` (ROS time) defaults to the node's clock; tests pass it to drive ticks.
        """
        started, cpu = time.perf_counter(), time.thread_time()
        if not self.active or self.loop is None:
            return False
        now = self.get_clock().now().nanoseconds if now_ns is None else now_ns
        if self.loop.controller is None:
            self._take_in_plan(now)  # nothing walks yet: the first plan can start now
        walked = self.loop.controller.plan if self.loop.controller else None
        out = self.loop.tick(now)
        self.inbox.ticked(self.loop.controller is not None
                          and self.loop.controller.plan is not walked)
        self.loop_timers.follow(self.loop.engine.control_period_ns)
        if out is None:
            self._take_in_plan(now)
            return False
        timing = out.timing
        mark = time.perf_counter()
        self._publish_references(out)
        done = time.perf_counter()
        timing.publish = done - mark
        timing.compute = done - started
        timing.started = started
        timing.lateness = (now - out.stamp_ns) * 1e-9
        # off the control path: the references are out
        self.loop.prepare_next()  # what the next tick needs that does not depend on its state
        self._encode_feet_ahead()
        mark = time.perf_counter()
        timing.prepare = mark - done
        timing.gc = self.collector.after_tick()
        self.reports.fallback(out, self.loop.engine.settings.effective_time_budget)
        self.stats.add(out.record)
        timing.cpu = time.thread_time() - cpu
        self._pubs[io.SOLVER_RECORD.name].publish(cv.record_cdr(wire_values(out.record)))
        self._take_in_plan(now)  # a new plan, for the next tick
        if self.reports.diagnostics_due:
            self.reports.diagnostics_due = False
            self.publish_diagnostics(reset=False)
        timing.cpu = time.thread_time() - cpu
        if now_ns is None:  # the timer's tick: keep it on the grid
            self.loop_timers.align()
        for observe in self.tick_observers:
            observe(out.record)
        self.loop_timers.run_due()  # visualisation, diagnostics: with the period ahead
        return True

    def _publish_references(self, out: TickOutput) -> None:
        refs = out.references
        if refs is None:
            return
        cfg = self.settings
        self._pubs[io.COM_REFERENCE.name].publish(cv.trajectory_cdr_arrays(
            refs.stamp_ns, cfg.world_frame, cfg.com_joint_name,
            self.loop.engine.params.lip.com_height, refs.offsets_ns, refs.states))
        self._pubs[io.ZMP_REFERENCE.name].publish(
            cv.zmp_cdr(refs.zmp, refs.zmp_stamp_ns, cfg.world_frame))
        if refs.feet is not None:  # the feet at the same instants, and the support
            msgs, self._feet_cdr = self._feet_cdr, None  # (encoded after the tick before)
            if msgs is None or msgs.feet is not refs.feet or msgs.stamp_ns != refs.stamp_ns:
                msgs = self._feet_messages(refs.stamp_ns, refs.offsets_ns, refs.feet,
                                           refs.support)
            self._pubs[io.FOOT_REFERENCES.name].publish(msgs.foot_references)
            self._pubs[io.SUPPORT_STATE.name].publish(msgs.support_state)
        self._latest = refs

    def _feet_messages(self, stamp_ns: int, offsets, feet: Array, support) -> FeetMessages:
        cfg = self.settings
        return FeetMessages(feet, stamp_ns, cv.feet_cdr(
            stamp_ns, cfg.world_frame, (cfg.left_foot_frame, cfg.right_foot_frame), offsets,
            feet), cv.support_cdr(support.kind, support.time_left))

    def _encode_feet_ahead(self) -> None:
        """The next tick's foot_references and support_state, encoded now from the feet the
        loop made for its points (off the control path; used if that tick takes them)."""
        ahead = self.loop.feet_prepared
        self._feet_cdr = None
        if ahead is not None and self.loop.epoch_ns is not None:
            self._feet_cdr = self._feet_messages(self.loop.epoch_ns + ahead.t_ns,
                                                 ahead.offsets_ns, ahead.feet, ahead.support)

    # -- parameters ----------------------------------------------------------------------------

    def _take_settings(self, settings: Settings, changed: list[str]) -> None:
        """The parameters in force after a change; ``changed``: those a user set."""
        self.settings = settings
        self.loop.apply(settings)
        if 'diagnostics_rate' in changed:
            self.loop_timers.make_deferred('diagnostics', 1.0 / settings.diagnostics_rate,
                                           self.publish_diagnostics)
        if 'visualization_rate' in changed:
            self.loop_timers.make_visualization(settings.visualization_rate,
                                                self.publish_visualization)
        self._realtime_due |= frozenset(changed) & frozenset(realtime.NAMES)
        rebuild = [n for n in changed if SPECS[n].rebuild]
        if rebuild:
            self.loop.request_rebuild(settings, rebuild)

    # -- reports -------------------------------------------------------------------------------

    def _on_event(self, event: Event) -> None:
        """Log and count what the loop reports; a failed rebuild's parameters go back."""
        if self.reports.event(event):
            self.parameter_changes.revert(event.revert)

    # -- visualisation and diagnostics ---------------------------------------------------------

    def publish_visualization(self) -> None:
        """preview/com_path, preview/zmp_path and support_polygons of the last good window."""
        if self.loop is not None and self.active:
            publish_visualization(self._pubs, self.loop, self.settings.world_frame, self._latest)

    def diagnostic_status(self, reset: bool = True) -> DiagnosticStatus:
        """The current ``DiagnosticStatus`` (and, with ``reset``, a new statistics window)."""
        return walking_status(self.loop, self.stats, self.active,
                              self.get_fully_qualified_name(), reset)

    def publish_diagnostics(self, reset: bool = True) -> None:
        """``/diagnostics`` now (the timer's, which starts a new statistics window; or, with
        ``reset`` false, an immediate report of a safety event between two of them)."""
        pub = self._pubs.get(io.DIAGNOSTICS.name)
        if pub is not None:
            pub.publish(diagnostic_array(self.get_clock().now().to_msg(),
                                         self.diagnostic_status(reset)))
