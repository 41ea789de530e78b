"""Lifecycle transitions (direct and through the lifecycle services), diagnostics content,
and ticks driven by a simulated /clock (use_sim_time)."""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.lifecycle import TransitionCallbackReturn
from rosgraph_msgs.msg import Clock

from lmpc_walking_ros.core.footsteps import initial_state
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros.diagnostics import values_of
from ros.harness import EPOCH, Harness, finite_reference

SUCCESS = TransitionCallbackReturn.SUCCESS


def call(h: Harness, client, request):
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(request)
    assert h.spin_until(fut.done)
    return fut.result()


def test_transitions_configure_activate_deactivate_cleanup():
    h = Harness(start=False)
    try:
        node = h.node
        assert node.engine is None and not node.tick(EPOCH)
        assert node.trigger_configure() == SUCCESS
        assert node.engine is not None  # configure built the QP
        h.send_plan(default_plan())
        assert not node.tick(EPOCH)  # inactive: no loop
        h.spin()
        assert h.got['com_reference'] == []
        assert node.trigger_activate() == SUCCESS
        assert finite_reference(h.tick(0))
        assert node.trigger_deactivate() == SUCCESS
        assert not node.tick(EPOCH + h.period_ns)  # holds, publishes nothing
        h.spin()
        assert len(h.got['com_reference']) == 1
        assert node.trigger_activate() == SUCCESS
        h.tick(1)
        assert node.trigger_deactivate() == SUCCESS
        assert node.trigger_cleanup() == SUCCESS
        assert node.engine is None and node.controller is None and node.epoch_ns is None
        assert node.trigger_configure() == SUCCESS  # and again from scratch
        assert node.trigger_activate() == SUCCESS
        h.send_plan(default_plan(), start_ns=EPOCH)
        assert finite_reference(h.tick(0))
    finally:
        h.close()


def test_transitions_through_the_lifecycle_services():
    h = Harness(start=False)
    try:
        name = h.node.get_fully_qualified_name()
        change = h.probe.create_client(ChangeState, f'{name}/change_state')
        get = h.probe.create_client(GetState, f'{name}/get_state')
        for transition, state in ((Transition.TRANSITION_CONFIGURE, State.PRIMARY_STATE_INACTIVE),
                                  (Transition.TRANSITION_ACTIVATE, State.PRIMARY_STATE_ACTIVE)):
            res = call(h, change, ChangeState.Request(transition=Transition(id=transition)))
            assert res.success
            assert call(h, get, GetState.Request()).current_state.id == state
        h.send_plan(default_plan())
        assert finite_reference(h.tick(0))
    finally:
        h.close()


def test_configure_refuses_inconsistent_parameters():
    h = Harness({'sub_intervals': 2}, start=False)  # control_period stays 0.02
    try:
        assert h.node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert h.node.engine is None
    finally:
        h.close()


KEYS = ('solve time last [us]', 'solve time mean [us]', 'solve time p99 [us]',
        'solve time max [us]', 'iterations mean', 'active-set changes mean',
        'active constraints', 'guess exact share', 'deadline misses', 'refused inputs',
        'state age [ms]', 'solver status', 'sampling sequence', 'mode', 'lifecycle', 'plan',
        'tick compute p99 [us]')


def test_diagnostics_content_and_levels():
    h = Harness()
    try:
        status = h.diagnostics()  # waiting for a plan is no error
        assert status.level == DiagnosticStatus.OK
        assert status.message.startswith('waiting for a footstep plan')
        h.send_plan(default_plan())
        for k in range(20):
            h.tick(k)
        status = h.diagnostics()
        values = values_of(status)
        for key in KEYS:
            assert key in values, key
        assert values['ticks'] == '20' and values['solver status'] == 'optimal'
        assert values['sampling sequence'] == 'constant 20 ms x 75'
        assert float(values['solve time max [us]']) >= float(values['solve time mean [us]']) > 0
        assert values['lifecycle'] == 'active' and values['plan'].startswith('15 footsteps')
        assert status.hardware_id == h.node.get_fully_qualified_name()
        values = values_of(h.diagnostics())  # a new window
        assert values['ticks'] == '0' and values['ticks total'] == '20'
    finally:
        h.close()


def test_deadline_miss_counted_not_fatal(monkeypatch):
    h = Harness()
    try:
        h.send_plan(default_plan())
        h.tick(0)
        solver = h.node.engine.solver
        real = solver.solve

        def slow(qp, warm=None):
            import time
            time.sleep(0.03)  # longer than the 20 ms control period
            return real(qp, warm)

        monkeypatch.setattr(solver, 'solve', slow)
        assert finite_reference(h.tick(1))
        monkeypatch.setattr(solver, 'solve', real)
        h.tick(2)
        recs = h.records()
        assert recs[1]['deadline_miss'] == 1.0 and recs[1]['compute'] > 0.02
        status = h.diagnostics()
        assert status.level == DiagnosticStatus.WARN and 'deadline' in status.message
        assert int(values_of(status)['deadline misses total']) >= 1
    finally:
        h.close()


@pytest.mark.parametrize('executor', ['single', 'events'])
def test_ticks_follow_a_simulated_clock(executor):
    """use_sim_time: the control timer fires as /clock advances (no explicit tick), with
    either executor (the feet off: the probe's two spins per clock message are the CoM's)."""
    h = Harness({'visualization_rate': 10.0, 'publish_feet': False}, executor=executor)
    try:
        clock = h.probe.create_publisher(Clock, '/clock', 10)
        start = 1 * cv.NS
        h.send_plan(default_plan(), start_ns=start)
        for ms in range(0, 500, 5):
            clock.publish(Clock(clock=cv.time_msg(start + ms * 1_000_000)))
            h.spin(2)
        # single: every instant 0, 20, ... 480 ms; the EventsExecutor skips some instants
        # on simulated time (one reason the node defaults to the SingleThreadedExecutor)
        expected = 25 if executor == 'single' else 12
        assert h.spin_until(lambda: len(h.got['com_reference']) >= expected)
        stamps = [cv.stamp_ns(m.header.stamp) for m in h.got['com_reference']]
        assert all(s % h.period_ns == start % h.period_ns for s in stamps)  # on the grid
        assert stamps == sorted(set(stamps))
        if executor == 'single':
            assert stamps == [start + k * h.period_ns for k in range(25)]
        assert h.got['com_path'] and h.got['zmp_path'] and h.got['markers']
        assert len(h.got['com_path'][-1].poses) == 75
    finally:
        h.close()


@pytest.mark.parametrize('executor', ['single', 'events'])
def test_executors_build(executor):
    import rclpy

    from lmpc_walking_ros.ros.main import make_executor
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        ex = make_executor(executor, ctx)
        ex.shutdown()
    finally:
        rclpy.shutdown(context=ctx)


def test_params_file_loads_into_the_node(tmp_path):
    import rclpy

    from lmpc_walking_ros.core.config import default_params_file
    from lmpc_walking_ros.loop.settings import default_values
    from lmpc_walking_ros.ros.node import WalkingPatternGenerator

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    f = tmp_path / 'robot.yaml'
    f.write_text(default_params_file().read_text().replace('alpha: 10.0', 'alpha: 4.5'))
    try:
        node = WalkingPatternGenerator(context=ctx, cli_args=['--ros-args', '--params-file',
                                                              str(f)])
        try:
            values = {n: node.get_parameter(n).value for n in default_values()}
            assert values | {'alpha': 10.0} == default_values()
            assert values['alpha'] == 4.5
            assert node.start()
            assert node.engine.params.weights.alpha == 4.5
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_invalid_transitions_are_answered_not_fatal():
    """rclpy 7.1.6 raises out of ``~/change_state`` for a transition the current state lacks
    (``configure`` or ``activate`` while active): the node answers success=False and goes on."""
    h = Harness()
    try:
        name = h.node.get_fully_qualified_name()
        change = h.probe.create_client(ChangeState, f'{name}/change_state')
        h.send_plan(default_plan())
        h.tick(0)
        for transition in (Transition(id=Transition.TRANSITION_CONFIGURE),
                           Transition(label='activate'), Transition(label='cleanup'),
                           Transition(id=99), Transition(label='no such')):
            res = call(h, change, ChangeState.Request(transition=transition))
            assert not res.success, transition
        assert h.node.lifecycle_state == 'active'
        assert finite_reference(h.tick(1))
        assert h.node.trigger_configure() == TransitionCallbackReturn.FAILURE  # no exception
        assert h.node.trigger_activate() == TransitionCallbackReturn.FAILURE
        # refused requests: logged (ERROR), counted and shown like any refused input
        assert h.node.stats.refused == 7
        assert h.node.stats.last_refusal == ("lifecycle request: transition 'activate' is not "
                                             "available from state 'active' (available: "
                                             "deactivate, shutdown)")
        status = h.diagnostics()
        assert status.level == DiagnosticStatus.WARN and values_of(status)[
            'refused inputs total'] == '7'
        assert call(h, change, ChangeState.Request(
            transition=Transition(label='deactivate'))).success
        assert h.node.trigger_deactivate() == TransitionCallbackReturn.FAILURE
        assert h.node.trigger_cleanup() == SUCCESS
        assert h.node.trigger_activate() == TransitionCallbackReturn.FAILURE
        assert h.node.lifecycle_state == 'unconfigured'
        assert h.node.stats.callback_errors == 0
    finally:
        h.close()


def test_callback_exceptions_are_reported_and_the_node_goes_on(monkeypatch):
    from lmpc_walking_ros.ros.main import spin

    h = Harness()
    try:
        h.send_plan(default_plan())
        h.tick(0)

        def broken(*args, **kwargs):
            raise RuntimeError('a bug in the state intake')

        monkeypatch.setattr(h.node.loop, 'offer_state', broken)
        for _ in range(3):
            h.send_state(initial_state(h.node.controller.schedule), EPOCH)
        assert h.node.stats.callback_errors == 3
        assert finite_reference(h.tick(1))  # the node goes on
        status = h.diagnostics()
        assert status.level == DiagnosticStatus.ERROR
        assert 'exception in com_state subscription: RuntimeError: a bug in the state ' \
               'intake (x3)' in status.message
        assert values_of(status)['callback errors total'] == '3'
        # rclpy's own callbacks (a service of the node) are caught by the spin loop
        get = h.probe.create_client(GetState, f'{h.node.get_fully_qualified_name()}/get_state')
        assert get.wait_for_service(timeout_sec=5.0)
        h.node._service_get_state.callback = broken
        fut = get.call_async(GetState.Request())
        spin(h.executor, h.node, stop=lambda: h.node.stats.callback_errors > 3, timeout=0.01)
        assert 'executor: RuntimeError' in h.node.stats.last_callback_error
        assert finite_reference(h.tick(2))
        fut.cancel()
    finally:
        h.close()


def test_cleanup_configure_with_the_old_latched_plan_does_not_diverge():
    """The ros2cli tester's sequence: walking, then deactivate -> cleanup -> configure ->
    activate while the old plan is still latched. It was taken again from the start and
    com_reference diverged to 2e68 m; now the plan, under way, is refused with the reason
    and nothing is published until a plan the robot can join comes."""
    h = Harness()
    try:
        h.send_plan(default_plan())
        for k in range(100):  # 2 s
            h.tick(k)
        node = h.node
        for step in (node.trigger_deactivate, node.trigger_cleanup, node.trigger_configure,
                     node.trigger_activate):
            assert step() == SUCCESS
        n = len(h.got['com_reference'])
        assert h.spin_until(lambda: node.received['footstep_plan'] == 2)  # the latched one
        for k in range(250, 260):  # 5 s after the plan's start
            node.tick(EPOCH + k * h.period_ns)
        h.spin()
        assert len(h.got['com_reference']) == n and node.controller is None
        assert 'plan already under way: at t = 5.000 s' in node.stats.last_refusal
        status = h.diagnostics()  # the refusal warned; waiting for a plan
        assert status.level == DiagnosticStatus.WARN
        assert 'waiting for a footstep plan' in status.message
        assert 'plan already under way' in status.message
        h.send_plan(default_plan(), start_ns=EPOCH + 260 * h.period_ns)  # a new plan: walks
        assert finite_reference(h.tick(260)) and node.controller is not None
    finally:
        h.close()


def test_hold_is_told_at_once_and_nothing_is_published():
    """A reference the robot cannot follow (a measured state pushed sideways at 0.5 m/s):
    no com_reference or zmp_reference from that tick on; the record says holding every tick,
    and /diagnostics is published at once with the reason (not only at its 1 Hz)."""
    import numpy as np

    from lmpc_walking_ros.ros.messages import trajectory_msg

    h = Harness()
    try:
        h.send_plan(default_plan())
        for k in range(60):  # 1.2 s: single support on footstep 1
            h.tick(k)
        state = initial_state(h.node.controller.schedule)
        ref = h.got['com_reference'][-1].points[0]
        state[0] = [ref.transforms[0].translation.x, ref.transforms[0].translation.y]
        state[1] = [ref.velocities[0].linear.x, ref.velocities[0].linear.y + 0.5]
        h.state_pub.publish(trajectory_msg(EPOCH + 60 * h.period_ns, 'world', 'com', 0.814,
                                           [(0, state)]))
        assert h.spin_until(lambda: h.node.received['com_state'] == 1)
        refs, zmps, diags = (len(h.got[k]) for k in ('com_reference', 'zmp_reference',
                                                     'diagnostics'))
        for k in range(60, 65):
            assert h.node.tick(EPOCH + k * h.period_ns)
        assert h.spin_until(lambda: len(h.got['solver_record']) >= 65)
        h.spin()
        assert len(h.got['com_reference']) == refs and len(h.got['zmp_reference']) == zmps
        recs = h.records()[-5:]
        assert [r['safety'] for r in recs] == [1.0] * 5 and recs[0]['capture_margin'] < -1e-3
        assert len(h.got['diagnostics']) == diags + 1  # at once
        status = h.got['diagnostics'][-1].status[0]
        assert status.level == DiagnosticStatus.ERROR and 'holding' in status.message
        assert values_of(status)['safety'].startswith('holding since t = 1.200 s on SS1')
        assert np.all(np.isfinite([v for r in h.records() for v in r.values()]))
    finally:
        h.close()
