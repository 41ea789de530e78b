"""The lifecycle node ``walking_pattern_generator``: footstep plan and CoM state in, CoM and
ZMP references, previews and diagnostics out, one QP per control period.

Time axis: the core works in float seconds after an epoch, the touchdown stamp of footstep 0
of the first plan accepted after configure; control instants are the multiples of
``control_period`` on that axis (integer nanoseconds, exact).
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.context import Context
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from ..core.controller import ControlStep, RecedingHorizonController
from ..core.errors import InputError, LmpcError
from ..core.footsteps import FootstepPlan, SupportSchedule, initial_state
from ..core.lip import Array, integrate
from . import conversions as cv
from . import parameters
from .diagnostics import TickRecord, TickStats, active_set_delta, diagnostic_array
from .engine import Engine, build_engine
from .handover import handover_error

NODE_NAME = 'walking_pattern_generator'

PLAN_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
REFERENCE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
RECORD_QOS = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
MAX_MODEL_GAP = 50  # [control periods] the open-loop model is not extrapolated further
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)


class WalkingPatternGenerator(LifecycleNode):
    """Managed node: configure builds the QPs, activate starts the loop, deactivate holds,
    cleanup releases. ``autostart`` (read-only) configures and activates from ``main``."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        parameters.declare(self)
        self.add_pre_set_parameters_callback(self._report_descriptor_refusals)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._cfg = {name: self.get_parameter(name).value for name in parameters.SPECS}
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='qp-rebuild')
        self._pubs: dict[str, Any] = {}
        self._subs: list[Any] = []
        self._loop_timers: dict[str, Any] = {}
        self._diag_pub = None
        self.received = {'footstep_plan': 0, 'com_state': 0}  # messages taken in, all told
        self._reset()

    # -- state -------------------------------------------------------------------------------

    def _reset(self) -> None:
        self.stats = TickStats()
        self._engine: Engine | None = None
        self._rebuild: Future | None = None
        self._rebuild_names: list[str] = []
        self._reverting = False
        self._controller: RecedingHorizonController | None = None
        self._plan_stamp: int | None = None
        self._pending_plan: tuple[FootstepPlan, int] | None = None
        self._epoch: int | None = None
        self._measured: tuple[int, Array] | None = None  # (stamp [ns], state)
        self._model: Array | None = None  # own model: state at _model_t
        self._model_t: int | None = None  # [ns] on the node's axis
        self._jerk = np.zeros(2)  # jerk applied since the last control instant
        self._last_t: int | None = None  # last control instant [ns on the axis]
        self._last_good: ControlStep | None = None
        self._last_refs: tuple[int, Array] | None = None
        self._stale_reported = False
        self.active = False

    @property
    def epoch_ns(self) -> int | None:
        """ROS time [ns] of t = 0 on the node's time axis (None before the first plan)."""
        return self._epoch

    @property
    def controller(self) -> RecedingHorizonController | None:
        return self._controller

    @property
    def engine(self) -> Engine | None:
        return self._engine

    @property
    def last_step(self) -> ControlStep | None:
        """The last successful window."""
        return self._last_good

    @property
    def last_tick_ns(self) -> int | None:
        """ROS time [ns] of the last control instant ticked."""
        return None if self._last_t is None or self._epoch is None else self._epoch + self._last_t

    # -- lifecycle ---------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        values = self._values()
        reason = parameters.cross_check(values)
        if reason:
            self.get_logger().error(f'configure refused: {reason}')
            return TransitionCallbackReturn.FAILURE
        try:
            self._engine = build_engine(values)
        except (LmpcError, NotImplementedError, KeyError, ValueError) as exc:
            self.get_logger().error(f'configure failed building the QP: {exc}')
            return TransitionCallbackReturn.FAILURE
        def pub(msg_type: type, topic: str, qos: QoSProfile) -> Any:
            # no default QoS-event handler on the outputs: each costs every executor wait
            # (about 20 us here); the inputs keep theirs (a mismatch there is the user's)
            return self.create_lifecycle_publisher(msg_type, topic, qos,
                                                   event_callbacks=QUIET_PUBLISHER)

        self._pubs = {
            'com_reference': pub(MultiDOFJointTrajectory, 'com_reference', REFERENCE_QOS),
            'zmp_reference': pub(PointStamped, 'zmp_reference', REFERENCE_QOS),
            'solver_record': pub(Float64MultiArray, 'solver_record', RECORD_QOS),
            'com_path': pub(Path, 'preview/com_path', REFERENCE_QOS),
            'zmp_path': pub(Path, 'preview/zmp_path', REFERENCE_QOS),
            'markers': pub(MarkerArray, 'support_polygons', REFERENCE_QOS),
        }
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10,
                                               event_callbacks=QUIET_PUBLISHER)
        self._subs = [
            self.create_subscription(Path, 'footstep_plan', self._on_plan, PLAN_QOS),
            self.create_subscription(MultiDOFJointTrajectory, 'com_state', self._on_state,
                                     STATE_QOS),
        ]
        self._make_timer('diagnostics', 1.0 / self._cfg['diagnostics_rate'],
                         self.publish_diagnostics)
        self.get_logger().info(
            f'configured: {self._engine.scheme.description}, solver '
            f'{self._engine.solver_name}, control period {self._engine.control_period:g} s')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._make_timer('control', self._engine.control_period, self._on_control_timer)
        self._make_viz_timer()
        self._model_t = None  # the held model restarts at the next control instant
        self._last_t = None
        self.active = True
        self.get_logger().info('active')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        for name in ('control', 'visualization'):
            self._drop_timer(name)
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
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        for name in list(self._loop_timers):
            self._drop_timer(name)
        for sub in self._subs:
            self.destroy_subscription(sub)
        for pub in self._pubs.values():
            self.destroy_lifecycle_publisher(pub)
        if self._diag_pub is not None:
            self.destroy_publisher(self._diag_pub)
        self._subs, self._pubs, self._diag_pub = [], {}, None
        if self._rebuild is not None:
            self._rebuild.cancel()
        self._reset()

    def destroy_node(self) -> None:
        self._worker.shutdown(wait=True, cancel_futures=True)
        super().destroy_node()

    def _make_timer(self, name: str, period: float, callback: Callable[[], None]) -> None:
        self._drop_timer(name)
        self._loop_timers[name] = self.create_timer(period, callback)

    def _make_viz_timer(self) -> None:
        rate = self._cfg['visualization_rate']
        if rate > 0.0 and self.active_or_activating():
            self._make_timer('visualization', 1.0 / rate, self.publish_visualization)
        else:
            self._drop_timer('visualization')

    def active_or_activating(self) -> bool:
        return 'control' in self._loop_timers

    def _drop_timer(self, name: str) -> None:
        timer = self._loop_timers.pop(name, None)
        if timer is not None:
            self.destroy_timer(timer)

    # -- parameters --------------------------------------------------------------------------

    def _values(self) -> dict[str, Any]:
        return {name: self.get_parameter(name).value for name in parameters.SPECS}

    def _report_descriptor_refusals(self, params: list[Parameter]) -> list[Parameter]:
        """Log and count what rclpy's descriptor check is about to refuse (it refuses it
        itself, with the same reason, right after this callback)."""
        for p in params:
            reason = parameters.range_error(p.name, p.value)
            if reason and not self._reverting:
                self.get_logger().error(f'parameter change refused: {reason}')
                self.stats.refuse(f'parameters: {reason}')
        return params

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        mine = [p for p in params if p.name in parameters.SPECS]
        if not mine or self._reverting:
            return SetParametersResult(successful=True)
        values = self._values()
        values.update({p.name: p.value for p in mine})
        reason = parameters.cross_check(values)
        if reason:
            self.get_logger().error(f'parameter change refused: {reason}')
            self.stats.refuse(f'parameters: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        mine = [p for p in params if p.name in parameters.SPECS]
        for p in mine:
            self._cfg[p.name] = p.value
        if self._reverting or not mine:
            return
        if any(p.name in ('diagnostics_rate',) for p in mine) and self._diag_pub is not None:
            self._make_timer('diagnostics', 1.0 / self._cfg['diagnostics_rate'],
                             self.publish_diagnostics)
        if any(p.name == 'visualization_rate' for p in mine):
            self._make_viz_timer()
        if self._engine is not None and any(parameters.SPECS[p.name].rebuild for p in mine):
            self._request_rebuild([p.name for p in mine])

    def _request_rebuild(self, names: list[str]) -> None:
        """Build the new engine on the worker thread; the loop swaps it in between ticks."""
        plan = self._controller.plan if self._controller else None
        warm = None
        if plan is not None and self._model is not None and self._model_t is not None:
            warm = (self._model_t * 1e-9, self._model.copy())
        if self._rebuild is not None:
            self._rebuild.cancel()
        names = sorted(set(names) | set(self._rebuild_names if self._rebuild else []))
        self._rebuild_names = names
        self._rebuild = self._worker.submit(build_engine, self._values(), plan, warm)
        self.get_logger().info(f'rebuilding the QP for {", ".join(names)} off the loop')

    def rebuild_pending(self) -> bool:
        return self._rebuild is not None

    def _swap_engine(self, t_ns: int) -> None:
        """Between ticks: take a finished rebuild (at a control instant on its grid)."""
        fut = self._rebuild
        if fut is None or not fut.done():
            return
        try:
            engine = fut.result()
            if self._controller is not None:
                controller = engine.controller(self._controller.plan)
            else:
                controller = None
        except Exception as exc:  # noqa: BLE001 - any failure keeps the old engine
            self._rebuild = None
            reason = f'rebuild for {", ".join(self._rebuild_names)} failed: {exc}'
            self.get_logger().error(f'{reason}; keeping the previous QP and reverting')
            self.stats.refuse(f'parameters: {reason}')
            self.stats.error(reason)
            self._revert(self._rebuild_names)
            return
        if t_ns % engine.window_period_ns:
            return  # wait for the start of a window (T_1) on the new grid
        old = self._engine
        self._rebuild = None
        self._engine = engine
        if controller is not None:
            self._controller = controller
        if old is not None and engine.control_period_ns != old.control_period_ns:
            timer = self._loop_timers.get('control')
            if timer is not None:
                timer.timer_period_ns = engine.control_period_ns
        self.get_logger().info(f'QP rebuilt ({", ".join(self._rebuild_names)}), swapped in '
                               f'at t = {t_ns * 1e-9:.3f} s')

    def _revert(self, names: list[str]) -> None:
        old = self._engine.values
        self._reverting = True
        try:
            self.set_parameters([Parameter(n, value=old[n]) for n in names])
        finally:
            self._reverting = False

    # -- inputs ------------------------------------------------------------------------------

    def _refuse(self, what: str, reason: str) -> None:
        self.get_logger().error(f'{what} refused: {reason}')
        self.stats.refuse(f'{what}: {reason}')

    def _frame_ok(self, what: str, frame_id: str) -> bool:
        if frame_id and frame_id != self._cfg['world_frame']:
            self._refuse(what, f'frame {frame_id!r}, expected {self._cfg["world_frame"]!r}')
            return False
        return True

    def _on_plan(self, msg: Path) -> None:
        """Validate a plan now; it replaces the current one at the next tick."""
        self.received['footstep_plan'] += 1
        if not self._frame_ok('footstep_plan', msg.header.frame_id):
            return
        if not msg.poses:
            self._refuse('footstep_plan', 'empty plan')
            return
        stamp = cv.stamp_ns(msg.header.stamp)
        if self._plan_stamp and stamp and stamp < self._plan_stamp:
            self._refuse('footstep_plan', f'stale: stamped {(self._plan_stamp - stamp) * 1e-9:.3f}'
                         ' s before the plan in use')
            return
        epoch = self._epoch if self._epoch is not None else cv.stamp_ns(msg.poses[0].header.stamp)
        try:
            plan = cv.plan_from_path(msg, epoch,
                                     self._engine.params.timing.double_support_duration)
        except InputError as exc:
            self._refuse('footstep_plan', str(exc))
            return
        self._epoch = epoch
        self._pending_plan = (plan, stamp)

    def _on_state(self, msg: MultiDOFJointTrajectory) -> None:
        self.received['com_state'] += 1
        if not self._frame_ok('com_state', msg.header.frame_id):
            return
        try:
            self._measured = cv.state_from_msg(msg)
        except InputError as exc:
            self._refuse('com_state', str(exc))

    def _take_plan(self, t_ns: int) -> None:
        """Use the pending plan from the control instant t_ns on, if it agrees with the
        support in use."""
        plan, stamp = self._pending_plan
        self._pending_plan = None
        if self._controller is None:
            try:
                self._controller = self._engine.controller(plan)
            except InputError as exc:
                self._refuse('footstep_plan', str(exc))
                return
        else:
            try:
                new = SupportSchedule(plan, self._engine.params.timing.double_support_duration,
                                      self._engine.params.foot)
            except InputError as exc:  # validated with another T_d than the one now in use
                self._refuse('footstep_plan', str(exc))
                return
            reason = handover_error(self._controller.schedule, new, t_ns * 1e-9,
                                    self._cfg['plan_position_tolerance'],
                                    self._cfg['plan_yaw_tolerance'])
            if reason:
                self._refuse('footstep_plan', reason)
                return
            self._controller.set_plan(plan)
        self._plan_stamp = stamp or self._plan_stamp
        self.get_logger().info(f'plan of {len(plan)} footsteps in use from t = '
                               f'{t_ns * 1e-9:.3f} s (last touchdown {plan.last_touchdown:.2f} s)')

    def _state_at(self, t_ns: int) -> tuple[Array, float | None, str]:
        """(state at the control instant, its age [s] or None, mode)."""
        cfg = self._cfg
        if cfg['state_feedback'] and self._measured is not None:
            stamp, state = self._measured
            age_ns = self._epoch + t_ns - stamp
            period = self._engine.control_period_ns
            if age_ns < -period:
                self._refuse('com_state', f'stamped {-age_ns * 1e-9:.4f} s in the future')
                self._measured = None
            elif age_ns <= cfg['state_timeout'] * 1e9:
                self._stale_reported = False
                age = age_ns * 1e-9
                # the estimate is of time stamp: bring it to the control instant with the jerk
                # commanded in between
                return (integrate(state, self._jerk, age) if age_ns else state.copy(), age,
                        'closed loop')
            else:
                if not self._stale_reported:
                    self.get_logger().warning(
                        f'com_state is {age_ns * 1e-9:.3f} s old (state_timeout '
                        f'{cfg["state_timeout"]} s): open loop')
                    self._stale_reported = True
                return self._model_at(t_ns), age_ns * 1e-9, 'open loop (state stale)'
        why = 'state_feedback false' if not cfg['state_feedback'] else 'no state'
        return self._model_at(t_ns), None, f'open loop ({why})'

    def _model_at(self, t_ns: int) -> Array:
        if self._model is None:
            self._model = initial_state(self._controller.schedule)
            self._model_t = t_ns
        if self._model_t is None:
            self._model_t = t_ns
        gap = t_ns - self._model_t
        if gap > MAX_MODEL_GAP * self._engine.control_period_ns or gap < 0:
            # a clock jump (or a long stall): do not extrapolate the jerk over it
            self.get_logger().warning(f'time jumped by {gap * 1e-9:.3f} s: holding the model')
            self._model_t = t_ns
            self._model[1:] = 0.0
            gap = 0
        return integrate(self._model, self._jerk, gap * 1e-9) if gap else self._model.copy()

    # -- the loop ----------------------------------------------------------------------------

    def _on_control_timer(self) -> None:
        try:
            self.tick()
        except Exception:  # noqa: BLE001 - the loop must survive a bug; it is reported
            reason = 'internal error in the tick: ' + traceback.format_exc(limit=3)
            self.get_logger().error(reason, throttle_duration_sec=1.0)
            self.stats.error(reason.splitlines()[-1])

    def tick(self, now_ns: int | None = None) -> bool:
        """One control instant: newest state, solve, publish. Returns whether it ticked.

        ``now_ns`` (ROS time) defaults to the node's clock; tests pass it to drive ticks.
        """
        started = time.perf_counter()
        if not self.active or self._engine is None:
            return False
        now = self.get_clock().now().nanoseconds if now_ns is None else now_ns
        if self._epoch is None:
            return False
        period = self._engine.control_period_ns
        t_ns = (now - self._epoch) // period * period
        self._swap_engine(t_ns)
        period = self._engine.control_period_ns
        t_ns = (now - self._epoch) // period * period
        if self._last_t is not None and t_ns <= self._last_t:
            return False
        if self._pending_plan is not None:
            self._take_plan(t_ns)
        if self._controller is None:
            return False
        state, age, mode = self._state_at(t_ns)
        t = t_ns * 1e-9
        step, reason = self._solve(t, state)
        delta = 0 if step is None else active_set_delta(self._last_good, step)
        if step is None:
            self.get_logger().error(f'solve at t = {t:.3f} s failed: {reason}; following the '
                                    'last good preview', throttle_duration_sec=1.0)
            ok = self._publish_fallback(t_ns, state)
        else:
            if reason:  # the core replaced the solver's jerks by a feasible plan
                self.get_logger().error(f'solve at t = {t:.3f} s: {reason}',
                                        throttle_duration_sec=1.0)
            ok = self._publish(t_ns, state, step)
        compute = time.perf_counter() - started
        self._last_t = t_ns
        if not ok:
            self.stats.error(f'non-finite references at t = {t:.3f} s were not published')
        budget = self._cfg['time_budget'] or self._engine.control_period
        sol = step.solution if step else None
        rec = TickRecord(
            compute=compute, solve_time=sol.solve_time if sol else 0.0,
            iterations=sol.iterations if sol else 0,
            active_set_changes=sol.active_set_changes if sol else 0,
            active_constraints=len(sol.active) if sol else 0, active_set_delta=delta,
            status=sol.status.value if sol else 'not solved',
            guess_exact=step.guess_exact if step else None,
            deadline_miss=compute > self._engine.control_period,
            over_budget=bool(sol and sol.solve_time > budget), fallback=reason, mode=mode,
            state_age=age, sequence=step.sequence if step else 'n/a')
        self.stats.add(rec)
        self._publish_record(t, rec, step)
        self._controller.prepare_next()  # the next window's rows and warm start, off the path
        return True

    def _solve(self, t: float, state: Array) -> tuple[ControlStep | None, str]:
        """(step, '') when the solver's jerks are used; (step, why) when the core replaced
        them by a feasible plan (the shifted previous plan or the point of eq. 14); (None, why)
        when there is nothing usable (the node then follows its last good preview)."""
        try:
            step = self._controller.step(t, state)
        except LmpcError as exc:
            return None, str(exc)
        except Exception as exc:  # noqa: BLE001 - an unexpected core failure: fall back too
            return None, f'{type(exc).__name__} in the core: {exc}'
        if not cv.all_finite(step.U, step.jerk):
            return None, f'{step.solution.solver} gave non-finite jerks'
        # an early-stopped iterate is used by the core only if it is feasible
        return step, step.fallback

    def _publish(self, t_ns: int, state: Array, step: ControlStep) -> bool:
        period = self._engine.control_period_ns
        ref = integrate(state, step.jerk, period * 1e-9)
        n_prev = self._cfg['reference_preview_points']
        offsets = np.rint((step.times - step.t) * 1e9).astype(np.int64)  # from this tick
        keep = np.flatnonzero(offsets > period)[:n_prev]
        previews = step.states_at(keep)  # (k, 3, 2)
        if not cv.all_finite(previews):
            return False
        offs = np.concatenate(([period], offsets[keep]))
        states = np.concatenate((ref[None], previews))
        if not self._send(t_ns, step.jerk, offs, states):
            return False
        self._last_good = step
        return True

    def _publish_fallback(self, t_ns: int, state: Array) -> bool:
        period = self._engine.control_period_ns
        if self._last_good is None:
            # nothing solved yet: hold the current state, zero jerk
            ref = state.copy()
            ref[1:] = 0.0
            return self._send(t_ns, np.zeros(2), np.array([period]), ref[None])
        # the last good window's trajectory: its jerk now, its state a period later
        t = t_ns * 1e-9
        states, jerks = self._last_good.state_at([t, t + period * 1e-9])
        return self._send(t_ns, jerks[0], np.array([period]), states[1:])

    def _send(self, t_ns: int, jerk: Array, offsets: np.ndarray, states: Array) -> bool:
        """Publish com_reference (points at ``offsets`` [ns] after t_ns, ``states`` (k, 3,
        2), point 0 the next control instant) and zmp_reference unless something is
        non-finite; update the node's model to the next control instant."""
        ref = states[0]
        zeta = self._engine.params.lip.zeta
        zmp = ref[0] - zeta * ref[2]
        if not cv.all_finite(jerk, ref):  # (the previews were checked by the caller)
            return False
        stamp = self._epoch + t_ns
        cfg = self._cfg
        self._pubs['com_reference'].publish(cv.trajectory_cdr_arrays(
            stamp, cfg['world_frame'], cfg['com_joint_name'],
            self._engine.params.lip.com_height, offsets, states))
        first = int(offsets[0])
        self._pubs['zmp_reference'].publish(cv.zmp_cdr(zmp, stamp + first, cfg['world_frame']))
        self._jerk = np.asarray(jerk, dtype=float).copy()
        self._model = ref.copy()
        self._model_t = t_ns + first
        self._last_refs = (t_ns + first, zmp)
        return True

    def _publish_record(self, t: float, rec: TickRecord, step: ControlStep | None) -> None:
        codes = cv.SOLVER_STATUS_CODES
        values = {
            't': t, 'compute': rec.compute, 'solve_time': rec.solve_time,
            'iterations': rec.iterations, 'active_set_changes': rec.active_set_changes,
            'active_set_delta': rec.active_set_delta,
            'active_constraints': rec.active_constraints,
            'status': codes.index(rec.status) if rec.status in codes else -1,
            'guess_exact': -1.0 if rec.guess_exact is None else float(rec.guess_exact),
            'deadline_miss': float(rec.deadline_miss),
            'state_age': -1.0 if rec.state_age is None or rec.mode != 'closed loop'
            else rec.state_age,
            'open_loop': float(rec.mode != 'closed loop'), 'fallback': float(bool(rec.fallback)),
            'rows': step.qp.m if step else 0, 'variables': step.qp.n if step else 0,
            'jerk_x': float(self._jerk[0]), 'jerk_y': float(self._jerk[1]),
        }
        if self._last_refs is not None:
            t_ref, zmp = self._last_refs
            values['zmp_x'], values['zmp_y'] = float(zmp[0]), float(zmp[1])
            poly = self._controller.schedule.phase_at(t_ref * 1e-9).polygon
            values['zmp_margin'] = float(poly.margin(zmp))
        self._pubs['solver_record'].publish(cv.record_cdr(values))

    # -- visualisation and diagnostics -------------------------------------------------------

    def publish_visualization(self) -> None:
        """preview/com_path, preview/zmp_path and support_polygons of the last good window."""
        step, ctrl = self._last_good, self._controller
        if step is None or ctrl is None or not self.active:
            return
        frame = self._cfg['world_frame']
        stamps = [self._epoch + int(round(x * 1e9)) for x in step.times]
        z = self._engine.params.lip.com_height
        if cv.all_finite(step.com, step.zmp):
            self._pubs['com_path'].publish(cv.path_cdr(stamps, step.com, z, frame))
            self._pubs['zmp_path'].publish(cv.path_cdr(stamps, step.zmp, 0.0, frame))
        edges = cv.active_edges(step.qp, step.solution.active)
        self._pubs['markers'].publish(cv.support_markers(
            ctrl.schedule, self._epoch + round(step.t0 * 1e9), frame, edges,
            span=(step.t0, float(step.times[-1]))))

    def diagnostic_status(self, reset: bool = True) -> DiagnosticStatus:
        """The current ``DiagnosticStatus`` (and, with ``reset``, a new statistics window)."""
        context: dict[str, str] = {}
        eng, ctrl = self._engine, self._controller
        context['lifecycle'] = 'active' if self.active else 'inactive'
        if eng is not None:
            context['solver'] = eng.solver_name
            context['control period [ms]'] = f'{eng.control_period * 1e3:g}'
        if ctrl is not None:
            p = ctrl.plan
            context['plan'] = (f'{len(p)} footsteps, last touchdown {p.last_touchdown:.3f} s '
                               f'after the epoch')
        else:
            context['plan'] = 'none'
        context['rebuild'] = 'pending' if self._rebuild is not None else 'none'
        if self.active and ctrl is None:
            context['problem'] = 'no footstep plan: not publishing'
        status = self.stats.status(f'{self.get_fully_qualified_name()}: walking pattern '
                                   'generator', self.get_fully_qualified_name(), context, reset)
        if not self.active and status.level == DiagnosticStatus.OK:
            status.message = 'inactive: holding'
        return status

    def publish_diagnostics(self) -> None:
        if self._diag_pub is None:
            return
        self._diag_pub.publish(diagnostic_array(self.get_clock().now().to_msg(),
                                                self.diagnostic_status()))

    def start(self) -> bool:
        """Configure and activate (what ``autostart`` does)."""
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            return False
        return self.trigger_activate() == TransitionCallbackReturn.SUCCESS


def spin(executor: Executor, node: Node, stop: Callable[[], bool] = lambda: False,
         timeout: float = 0.1) -> None:
    """Spin with a timeout per wait (the EventsExecutor busy-loops without one)."""
    while not stop() and node.context.ok():
        executor.spin_once(timeout_sec=timeout)


def make_executor(name: str, context: Context | None = None) -> Executor:
    """``single`` (rclpy SingleThreadedExecutor) or ``events`` (rclpy.experimental)."""
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if name == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {name!r}: single or events')


def main(args: list[str] | None = None) -> int:
    """``ros2 run lmpc_walking_ros walking_pattern_generator [--executor single|events]
    --ros-args --params-file config/hrp2.yaml``"""
    import argparse

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.utilities import remove_ros_args

    parser = argparse.ArgumentParser(prog=NODE_NAME, description=__doc__.splitlines()[0])
    parser.add_argument('--executor', default='single', choices=('single', 'events'),
                        help='rclpy executor (see the README for the measurement)')
    opts = parser.parse_args(remove_ros_args(sys.argv if args is None else args)[1:])
    rclpy.init(args=args)
    node = None
    try:
        node = WalkingPatternGenerator()
        executor = make_executor(opts.executor)
        executor.add_node(node)
        if node.get_parameter('autostart').value and not node.start():
            node.get_logger().error('autostart failed; waiting for lifecycle transitions')
        spin(executor, node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
