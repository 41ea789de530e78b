"""The node end to end, in process: plan and state in, references out (closed and open loop),
new plans mid-walk, bad inputs, solver failures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter

from lmpc_walking_ros.core.footsteps import FootstepPlan
from lmpc_walking_ros.core.plans import default_plan, walking_plan
from lmpc_walking_ros.core.simulation import Push, initial_state
from lmpc_walking_ros.core.solvers import SolverStatus
from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros.messages import trajectory_msg
from lmpc_walking_ros.ros.sim_robot import SimulatedRobot
from ros.harness import EPOCH, Harness, finite_reference, logged_at, reference_state


@pytest.fixture
def harness():
    h = Harness()
    try:
        yield h
    finally:
        h.close()


def assert_ok(status) -> None:
    """OK, or WARN for deadline misses only (a busy machine can delay a tick)."""
    assert status.level == DiagnosticStatus.OK or (
        status.level == DiagnosticStatus.WARN and status.message.endswith('deadline misses')
        and ';' not in status.message), status.message


def zmp_margin(h: Harness, msg) -> float:
    t = (cv.stamp_ns(msg.header.stamp) - EPOCH) * 1e-9
    z = np.array([msg.point.x, msg.point.y])
    return float(h.node.controller.schedule.phase_at(t).polygon.margin(z))


def test_closed_loop_references_inside_support(harness):
    h = harness
    h.send_plan(default_plan())
    schedule = h.node.controller.schedule if h.node.controller else None
    assert schedule is None  # the plan is taken at the next tick
    robot = SimulatedRobot(h.node.engine.params.lip, initial_state(
        h.node.engine.controller(default_plan()).schedule), t0_ns=EPOCH, context=h.ctx)
    h.executor.add_node(robot)
    try:
        steps = h.period_ns // robot.dt_ns
        for k in range(60):  # 1.2 s: initial double support, then single support on foot 1
            h.send_state(robot.state, robot.now_ns)
            n = robot.references
            h.tick(k)
            assert h.spin_until(lambda n=n: robot.references > n)
            for _ in range(steps):
                robot.advance()
    finally:
        h.executor.remove_node(robot)
        robot.destroy_node()
    h.spin()
    recs = h.records()
    assert len(recs) == 60
    assert all(r['open_loop'] == 0.0 and r['state_age'] == 0.0 for r in recs)
    assert all(r['status'] == 0 for r in recs)  # optimal
    assert all(finite_reference(m) for m in h.got['com_reference'])
    margins = [zmp_margin(h, m) for m in h.got['zmp_reference']]
    assert min(margins) >= -1e-4
    # the robot walked: the CoM moved onto foot 1 (single support from t = 0.9 s)
    foot1 = h.node.controller.plan[1]
    com = reference_state(h.got['com_reference'][-1])[0]
    start = initial_state(h.node.controller.schedule)[0]
    assert np.hypot(*(com - [foot1.x, foot1.y])) < np.hypot(*(start - [foot1.x, foot1.y]))
    assert zmp_margin(h, h.got['zmp_reference'][-1]) >= -1e-4
    ref = h.got['com_reference'][-1]
    assert len(ref.points) == 1 + h.node.get_parameter('reference_preview_points').value
    offsets = [cv.duration_ns(p.time_from_start) for p in ref.points]
    assert offsets[0] == h.period_ns and np.all(np.diff(offsets) > 0)


def test_the_5ms_loop_closed_on_a_pushed_robot():
    """The paper's loop: 20 ms sampling, 4 sub-intervals, a tick every 5 ms with the newest
    state; a push at 0.605 s, mid-window, is answered by that tick; the ZMP stays inside.
    (The state as it is, as in the paper: with the shipped filter a 0.1 m/s push is inside
    its gate and answered over its time constants, test_noise.py.)"""
    h = Harness({'sub_intervals': 4, 'control_period': 0.005, 'state_filter': False})
    try:
        assert h.period_ns == 5_000_000
        h.send_plan(default_plan())
        schedule = h.node.engine.controller(default_plan()).schedule
        robot = SimulatedRobot(h.node.engine.params.lip, initial_state(schedule), t0_ns=EPOCH,
                               pushes=[Push(0.605, (0.0, -0.1))], context=h.ctx)
        h.executor.add_node(robot)
        try:
            for k in range(240):  # 1.2 s
                h.send_state(robot.state, robot.now_ns)
                n = robot.references
                h.tick(k)
                assert h.spin_until(lambda n=n: robot.references > n)
                for _ in range(5):
                    robot.advance()
        finally:
            h.executor.remove_node(robot)
            robot.destroy_node()
        recs = h.records()
        assert len(recs) == 240 and all(r['fallback'] == 0.0 for r in recs)
        assert all(r['open_loop'] == 0.0 for r in recs)
        assert min(zmp_margin(h, m) for m in h.got['zmp_reference']) >= -1e-4
        # the tick of the push (t = 0.605 s, sub-interval 1 of a window) pulls the jerk sideways
        jerk_y = {round(r['t'], 3): r['jerk_y'] for r in recs}
        assert abs(jerk_y[0.605] - jerk_y[0.6]) > 1.0
        assert {r['variables'] for r in recs} == {2 * (75 + 3)}  # T_1 split in 4: N = 78
    finally:
        h.close()


def test_open_loop_integrates_its_own_model(harness):
    h = harness
    h.send_plan(default_plan())
    refs = [h.tick(k) for k in range(30)]
    steps = []
    for k in range(30, 33):
        refs.append(h.tick(k))
        steps.append(h.node.last_step)
    # the state each window starts from is the previous tick's point 0
    for ref, step in zip(refs[29:32], steps, strict=True):
        assert np.allclose(step.state, reference_state(ref), atol=1e-12)
    assert all(r['open_loop'] == 1.0 for r in h.records())
    status = h.diagnostics()
    values = {kv.key: kv.value for kv in status.values}
    assert values['mode'] == 'open loop (no state)'
    assert_ok(status)


def test_state_feedback_false_ignores_states():
    h = Harness({'state_feedback': False})
    try:
        h.send_plan(default_plan())
        h.tick(0)
        bogus = np.zeros((3, 2))
        bogus[0] = [0.3, 0.3]
        h.send_state(bogus, EPOCH + h.period_ns)
        h.tick(1)
        assert np.allclose(h.node.last_step.state, reference_state(h.got['com_reference'][0]))
        assert h.records()[-1]['open_loop'] == 1.0
    finally:
        h.close()


def test_stale_state_falls_back_to_open_loop_with_warn(harness):
    h = harness
    h.send_plan(default_plan())
    state = initial_state(h.node.engine.controller(default_plan()).schedule)
    h.send_state(state, EPOCH)
    h.tick(0)
    assert h.records()[-1]['open_loop'] == 0.0
    timeout = h.node.get_parameter('state_timeout').value
    k = int(np.ceil(timeout * 1e9 / h.period_ns)) + 1
    h.tick(k)
    assert h.records()[-1]['open_loop'] == 1.0
    status = h.diagnostics()
    values = {kv.key: kv.value for kv in status.values}
    assert values['mode'] == 'open loop (state stale)'
    assert status.level == DiagnosticStatus.WARN and 'stale' in status.message


def shifted(plan: FootstepPlan, first: int, dx: float = 0.0, dy: float = 0.0,
            dt: float = 0.0) -> FootstepPlan:
    """The plan with footsteps ``first..`` moved by (dx, dy) and delayed by dt."""
    steps = [s if i < first else dataclasses.replace(s, x=s.x + dx, y=s.y + dy, time=s.time + dt)
             for i, s in enumerate(plan.footsteps)]
    return FootstepPlan(steps)


def test_new_plan_mid_walk_accepted_when_support_agrees(harness):
    h = harness
    plan = default_plan()
    h.send_plan(plan)
    for k in range(50):  # t = 1.0 s: single support on footstep 1
        h.tick(k)
    assert h.node.controller.schedule.phase_at(1.0).label == 'SS1'
    new = shifted(plan, 2, dx=0.03)  # the steps still in the air move
    h.send_plan(new)
    h.tick(50)  # taken in (validated, its schedule built) after this tick's references
    assert h.node.controller.plan[2].x == plan[2].x
    h.tick(51)  # swapped in
    assert h.node.controller.plan[2].x == pytest.approx(plan[2].x + 0.03)
    assert h.node.stats.refused == 0
    for k in range(52, 56):
        h.tick(k)
    assert min(zmp_margin(h, m) for m in h.got['zmp_reference']) >= -1e-4


@pytest.mark.parametrize('change', ['moved', 'lifted'])
def test_new_plan_refused_when_support_disagrees(harness, change):
    h = harness
    plan = default_plan()
    h.send_plan(plan)
    for k in range(50):
        h.tick(k)
    if change == 'moved':  # footstep 1, carrying the robot, moves by 5 cm
        new = shifted(plan, 1, dy=0.05)
    else:  # touchdown of footstep 2 brought forward: the plan says double support at t = 1
        steps = list(plan.footsteps)
        steps[2] = dataclasses.replace(steps[2], time=0.95)
        steps[3:] = [dataclasses.replace(s, time=s.time - 0.5) for s in steps[3:]]
        new = FootstepPlan(steps)
    h.send_plan(new)
    h.tick(50)
    ref = h.tick(51)
    assert h.node.controller.plan is not new
    assert h.node.controller.plan[1].y == plan[1].y
    assert h.node.stats.refused == 1
    assert 'footstep_plan' in h.node.stats.last_refusal
    assert finite_reference(ref)
    status = h.diagnostics()
    assert status.level == DiagnosticStatus.WARN and 'refused' in status.message


BAD_PLANS = ['nan', 'inf', 'empty', 'one', 'decreasing', 'frame', 'stale', 'zero_quaternion',
             'tilted', 'long_step', 'wide_step', 'turned_step', 'moves_support']


@pytest.mark.parametrize('bad', BAD_PLANS)
def test_bad_plans_refused_node_keeps_publishing(harness, bad):
    """Each class of bad plan is refused with its reason, counted and shown in diagnostics;
    the plan in use stays and the references go on."""
    h = harness
    plan = walking_plan(4)
    h.send_plan(plan)
    h.tick(0)
    msg = cv.path_from_plan(plan, EPOCH, 'world')
    msg.header.stamp = cv.time_msg(EPOCH + 10)
    h.send_plan(msg=msg)
    h.tick(1)
    h.tick(2)
    assert h.node.stats.refused == 0
    in_use = h.node.controller.plan
    msg = cv.path_from_plan(plan, EPOCH, 'world')
    msg.header.stamp = cv.time_msg(EPOCH + 20)
    p3 = msg.poses[3].pose
    why = {'nan': 'non-finite', 'inf': 'non-finite', 'empty': 'empty plan',
           'one': 'at least 2 footsteps', 'decreasing': 'leave no single support',
           'frame': "frame 'odom'", 'stale': 'stale', 'zero_quaternion': 'zero or not finite',
           'tilted': 'tilted', 'long_step': 'step length', 'wide_step': 'step width',
           'turned_step': 'yaw change', 'moves_support': 'moves a foot on the ground'}[bad]
    if bad == 'nan':
        p3.position.x = float('nan')
    elif bad == 'inf':
        p3.position.y = float('inf')
    elif bad == 'empty':
        msg.poses = []
    elif bad == 'one':
        msg.poses = msg.poses[:1]
    elif bad == 'decreasing':
        msg.poses[3].header.stamp = msg.poses[2].header.stamp
    elif bad == 'frame':
        msg.header.frame_id = 'odom'
    elif bad == 'stale':  # (another plan: the plan in use sent again is dropped unread)
        msg.header.stamp = cv.time_msg(EPOCH)
        p3.position.x += 0.001
    elif bad == 'zero_quaternion':
        p3.orientation.z = p3.orientation.w = 0.0
    elif bad == 'tilted':
        p3.orientation.x = 0.5
    elif bad == 'long_step':  # the probe's 5 m step
        p3.position.x += 5.0
    elif bad == 'wide_step':
        p3.position.y += 0.5 * np.sign(p3.position.y - msg.poses[2].pose.position.y)
    elif bad == 'turned_step':  # the last footstep (no footstep after it to be beside)
        msg.poses[-1].pose.orientation = cv.quaternion_of_yaw(1.0)
    elif bad == 'moves_support':  # footsteps 0 and 1 carry the robot at t = 0.06 s
        msg.poses[0].pose.position.y += 0.05
    h.send_plan(msg=msg)
    for k in range(3, 6):
        assert finite_reference(h.tick(k))
    assert h.node.stats.refused == 1, h.node.stats.last_refusal
    assert h.node.controller.plan is in_use
    values = {kv.key: kv.value for kv in h.diagnostics().values}
    assert values['refused inputs total'] == '1'
    assert values['last refusal'].startswith('footstep_plan') and why in values['last refusal']


BAD_STATES = ['nan', 'no_point', 'two_points', 'no_velocity', 'future', 'stale',
              'out_of_order', 'far', 'height', 'frame', 'joint']


@pytest.mark.parametrize('bad', BAD_STATES)
def test_bad_states_refused_node_keeps_publishing(harness, bad):
    h = harness
    h.send_plan(walking_plan(4))
    state = initial_state(h.node.engine.controller(walking_plan(4)).schedule)
    h.send_state(state, EPOCH + h.period_ns)
    h.tick(1)
    assert h.records()[-1]['open_loop'] == 0.0
    msg = trajectory_msg(EPOCH + 2 * h.period_ns, 'world', 'com', 0.8, [(0, state)])
    point = msg.points[0]
    why = {'nan': 'non-finite', 'no_point': 'no point', 'two_points': 'one point, got 2',
           'no_velocity': 'needs a transform, a velocity', 'future': 'in the future',
           'stale': 'state stale', 'out_of_order': 'out of order',
           'far': 'from the support', 'height': 'com_height', 'frame': "frame 'odom'",
           'joint': "joint_names ['base_link'] is not ['com']"}[bad]
    if bad == 'nan':
        point.velocities[0].linear.y = float('nan')
    elif bad == 'no_point':
        msg.points = []
    elif bad == 'two_points':
        msg.points = [point, point]
    elif bad == 'no_velocity':  # (no acceleration is an estimator's right: taken)
        point.velocities = []
    elif bad == 'future':
        msg.header.stamp = cv.time_msg(EPOCH + 50 * h.period_ns)
    elif bad == 'out_of_order':
        msg.header.stamp = cv.time_msg(EPOCH)
    elif bad == 'far':  # the probe's state 1 m sideways of the support
        point.transforms[0].translation.y += 1.0
    elif bad == 'height':
        point.transforms[0].translation.z = 0.3
    elif bad == 'frame':
        msg.header.frame_id = 'odom'
    elif bad == 'joint':
        msg.joint_names = ['base_link']
    if bad != 'stale':  # stale: no new state, the last one ages past state_timeout
        n = h.node.received['com_state']
        h.state_pub.publish(msg)
        assert h.spin_until(lambda: h.node.received['com_state'] > n)
    for k in range(2, 6):
        assert finite_reference(h.tick(k))
    recs = h.records()
    assert all(np.isfinite(v) for r in recs for v in r.values())
    if bad == 'stale':
        assert recs[-1]['open_loop'] == 1.0 and why in h.diagnostics().message
        return
    assert h.node.stats.refused >= 1
    assert h.node.stats.last_refusal.startswith('com_state') and why in h.node.stats.last_refusal
    if bad != 'future':  # the state in force (1 tick old) went on closing the loop
        assert recs[2]['open_loop'] == 0.0


def test_a_state_without_accelerations_closes_the_loop(harness):
    """Many estimators send no acceleration: such a com_state is taken (not refused), closes
    the loop on its position and velocity, and the model's acceleration stands in."""
    h = harness
    h.send_plan(walking_plan(4))
    state = initial_state(h.node.engine.controller(walking_plan(4)).schedule)
    for k in range(1, 8):
        msg = trajectory_msg(EPOCH + k * h.period_ns, 'world', 'com', 0.8, [(0, state)])
        msg.points[0].accelerations = []
        n = h.node.received['com_state']
        h.state_pub.publish(msg)
        assert h.spin_until(lambda n=n: h.node.received['com_state'] > n)
        assert finite_reference(h.tick(k))
    assert h.node.stats.refused == 0
    assert all(r['open_loop'] == 0.0 for r in h.records()[1:])
    assert h.node.loop.robot.measured.acceleration is False


def test_solver_failures_keep_finite_references_on_the_last_good_plan(harness, monkeypatch):
    h = harness
    h.send_plan(default_plan())
    for k in range(10):
        h.tick(k)
    solver = h.node.engine.solver
    real = solver.solve

    def failing(qp, warm=None):
        sol = real(qp, warm)
        return dataclasses.replace(sol, status=SolverStatus.INFEASIBLE,
                                   U=np.full_like(sol.U, np.nan))

    # an infeasible status: the core replaces the jerks by a feasible plan (the shifted
    # previous one, or the point of eq. 14), which the node publishes and reports
    monkeypatch.setattr(solver, 'solve', failing)
    refs = [h.tick(k) for k in range(10, 15)]
    assert all(finite_reference(r) for r in refs)
    recs = h.records()[-5:]
    assert all(r['fallback'] == 1.0 and r['status'] == 3 for r in recs)  # infeasible
    assert min(zmp_margin(h, m) for m in h.got['zmp_reference'][-5:]) >= -1e-4
    status = h.diagnostics()
    assert status.level == DiagnosticStatus.ERROR and 'solver failed on 5 ticks' in status.message
    assert 'solver infeasible' in status.message

    # an exception in the backend: nothing from the core, the node follows its last preview
    def raising(qp, warm=None):
        raise ZeroDivisionError('a bug in a backend')

    last = h.node.last_step
    monkeypatch.setattr(solver, 'solve', raising)
    ref = h.tick(15)
    assert finite_reference(ref)
    assert h.records()[-1]['fallback'] == 1.0 and h.records()[-1]['status'] == -1
    assert np.allclose(reference_state(ref)[0], last.state_at(16 * h.period_ns * 1e-9)[0][0, 0])
    assert 'ZeroDivisionError' in h.diagnostics().message
    monkeypatch.setattr(solver, 'solve', real)
    h.tick(16)
    assert h.records()[-1]['fallback'] == 0.0
    assert_ok(h.diagnostics())


def test_initial_model_is_the_first_stance(harness):
    h = harness
    h.send_plan(default_plan())
    h.tick(0)
    step = h.node.last_step
    assert np.allclose(step.state, initial_state(h.node.controller.schedule))


def test_plan_publisher_default_plan_reaches_the_node(harness):
    from lmpc_walking_ros.ros.plan_publisher import PlanPublisher

    h = harness
    planner = PlanPublisher(context=h.ctx, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('start_delay', value=0.5)])
    try:
        h.executor.add_node(planner)
        planner.publish_default()
        assert h.spin_until(lambda: h.node.received['footstep_plan'] == 1)
        assert h.node.tick(500_000_000)  # the sim clock is at 0: the plan starts at 0.5 s
        assert h.node.epoch_ns == 500_000_000
        assert len(h.node.controller.plan) == len(default_plan())
    finally:
        h.executor.remove_node(planner)
        planner.destroy_node()


def test_floods_keep_the_newest_and_take_in_one_plan_per_tick(harness):
    """Plans and states arriving far faster than the loop: only the newest of each is taken
    (older plans are dropped by the depth-1 queue or superseded unread in the node), at most
    one plan is taken in per tick (after its references), and every tick still publishes."""
    h = harness
    plan = default_plan()
    h.send_plan(plan)
    h.tick(0)
    state = initial_state(h.node.controller.schedule)
    for k in range(1, 4):
        for i in range(20):
            msg = cv.path_from_plan(shifted(plan, 3, dx=0.001 * (i + 20 * k)), EPOCH, 'world')
            msg.header.stamp = cv.time_msg(EPOCH + 100 * k + i)
            h.plan_pub.publish(msg)
            for j in range(5):
                s = state.copy()
                s[0, 0] += 1e-4 * j
                h.state_pub.publish(trajectory_msg(EPOCH + k * h.period_ns - 5 + j, 'world',
                                                   'com', 0.814, [(0, s)]))
            h.spin(2)
        h.spin(50)
        assert finite_reference(h.tick(k))  # takes in the newest plan, for the next tick
        swapped = 0.001 * (20 * k - 1) if k > 1 else 0.0  # the newest of the previous burst
        assert h.node.controller.plan[3].x == pytest.approx(plan[3].x + swapped)
    assert h.node.stats.refused == 0
    newest = h.node.loop.robot.measured.stamp_ns  # the newest state
    assert newest == EPOCH + 3 * h.period_ns - 1
    assert [r['open_loop'] for r in h.records()[1:]] == [0.0, 0.0, 0.0]
    h.tick(4)
    assert h.node.controller.plan[3].x == pytest.approx(plan[3].x + 0.079)


def test_a_flood_of_an_older_plan_does_not_hide_a_newer_one(harness):
    """The inbox keeps the newest plan by its stamp, not the last to arrive: a newer plan
    followed by copies of the plan in use (the soak's flood repeats a plan at 1 kHz while its
    planner renews) and by an older plan is taken; the plan in use sent again is dropped
    unread (re-taking it resets the warm start: the flood brought the loop to 136 Hz)."""
    h = harness
    plan = default_plan()
    old = cv.path_from_plan(plan, EPOCH, 'world', stamp=EPOCH + 10)
    h.send_plan(msg=old)
    h.tick(0)
    in_use = h.node.controller.plan
    newer = cv.path_from_plan(shifted(plan, 3, dx=0.002), EPOCH, 'world', stamp=EPOCH + 30)
    older = cv.path_from_plan(shifted(plan, 3, dx=0.001), EPOCH, 'world', stamp=EPOCH + 20)
    for _ in range(5):  # the plan in use again: nothing to take in
        h.send_plan(msg=old)
    assert finite_reference(h.tick(1)) and h.node.controller.plan is in_use
    superseded = h.node.stats.superseded
    for msg in (newer, old, old, older, old):
        h.send_plan(msg=msg)
    assert h.node.stats.superseded == superseded + 4
    for k in (2, 3):
        assert finite_reference(h.tick(k))
    assert h.node.controller.plan[3].x == pytest.approx(plan[3].x + 0.002)
    assert h.node.stats.refused == 0


def test_the_plan_in_use_re_stamped_is_not_taken_again(harness):
    """A planner in a loop publishes its unchanged plan with ``header.stamp = now``: not the
    same bytes, but the same plan. Re-taking it at every tick reset the warm start (from
    outside, at 1 kHz: 443 deadline misses and 22 capped iterates replaced in 16 s, one INFO
    line per tick); it is dropped unread like the plan in use sent byte for byte."""
    h = harness
    plan = default_plan()
    h.send_plan(msg=cv.path_from_plan(plan, EPOCH, 'world', stamp=EPOCH + 10))
    h.tick(0)
    in_use, superseded = h.node.controller.plan, h.node.stats.superseded
    for k in range(1, 4):
        h.send_plan(msg=cv.path_from_plan(plan, EPOCH, 'world', stamp=EPOCH + 10 + k))
        assert finite_reference(h.tick(k))
    assert h.node.controller.plan is in_use
    assert h.node.stats.superseded == superseded + 3
    # the re-stamped copies renewed the plan's stamp: one made before the last is stale
    older = cv.path_from_plan(shifted(plan, 3, dx=0.002), EPOCH, 'world', stamp=EPOCH + 12)
    h.send_plan(msg=older)
    h.tick(4)
    assert h.node.stats.refused == 1 and 'stale' in h.node.stats.last_refusal
    moved = cv.path_from_plan(shifted(plan, 3, dx=0.001), EPOCH, 'world', stamp=EPOCH + 20)
    h.send_plan(msg=moved)  # a changed plan is taken
    for k in (5, 6):
        h.tick(k)
    assert h.node.controller.plan[3].x == pytest.approx(plan[3].x + 0.001)
    assert h.node.stats.refused == 1


def test_a_plan_refused_again_for_the_same_reason_is_counted_not_logged_each_time(harness,
                                                                               monkeypatch):
    h = harness
    plan = default_plan()
    h.send_plan(msg=cv.path_from_plan(plan, EPOCH, 'world', stamp=EPOCH + 10))
    h.tick(0)
    logged = logged_at(h.node, monkeypatch, 'error')
    stale = cv.path_from_plan(shifted(plan, 3, dx=0.001), EPOCH, 'world', stamp=EPOCH + 5)
    for k in range(1, 5):
        h.send_plan(msg=stale)
        assert finite_reference(h.tick(k))
    assert h.node.stats.refused == 4  # taken in after each tick
    assert [t for _, t in logged] == [None, 1.0, 1.0, 1.0]
    assert 'stale: stamped' in logged[0][0]


def test_plans_taken_in_a_stream_are_logged_at_most_once_a_second(harness, monkeypatch):
    """A planner changing its plan at every tick: each plan is taken, its INFO line throttled
    to one a second (rclpy's throttle), not one line a tick."""
    h = harness
    plan = default_plan()
    h.send_plan(msg=cv.path_from_plan(plan, EPOCH, 'world', stamp=EPOCH + 10))
    h.tick(0)
    logged = logged_at(h.node, monkeypatch, 'info')
    for k in range(1, 5):
        moved = shifted(plan, 3, dx=0.001 * k)
        h.send_plan(msg=cv.path_from_plan(moved, EPOCH, 'world', stamp=EPOCH + 10 + k))
        assert finite_reference(h.tick(k))
    h.tick(5)
    assert h.node.controller.plan[3].x == pytest.approx(plan[3].x + 0.004)
    taken = [t for text, t in logged if 'footsteps in use' in text]
    assert taken == [1.0] * 4


def test_visualisation_and_diagnostics_run_after_a_tick_while_the_loop_ticks(harness):
    """Their timers only mark the work due while the loop ticks (ros/timers.py): the next
    tick runs it once its references are out; with no tick for two periods, at once."""
    import time

    h, calls = harness, []
    h.send_plan(default_plan())
    h.tick(0)
    h.node.loop_timers.defer('visualization', lambda: calls.append(h.node._latest.stamp_ns))
    assert calls == []  # due: the loop ticks
    h.tick(1)
    assert calls == [EPOCH + h.period_ns]  # after tick 1's references
    h.tick(2)
    assert len(calls) == 1  # once
    time.sleep(3e-9 * h.period_ns)  # no tick for three periods: the timer does it itself
    h.node.loop_timers.defer('visualization', lambda: calls.append(None))
    assert calls[-1] is None
