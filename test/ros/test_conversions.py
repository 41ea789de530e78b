"""Messages <-> core types and the CDR writers against rclpy's own messages, without a running
node."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Quaternion

from core.problems import schedule_of
from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.errors import InputError, PlanError
from lmpc_walking_ros.core.params import WalkingParams
from lmpc_walking_ros.core.plans import default_plan, walking_plan
from lmpc_walking_ros.core.simulation import initial_state
from lmpc_walking_ros.core.solvers import make_solver
from lmpc_walking_ros.loop import settings
from lmpc_walking_ros.loop.inout import active_edges
from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros import messages as oracle
from lmpc_walking_ros.ros import parameters

EPOCH = 1_700_000_000 * cv.NS + 123_456_789


def test_plan_round_trip_keeps_poses_and_times():
    from rclpy.serialization import serialize_message

    plan = default_plan()
    msg = cv.path_from_plan(plan, EPOCH, 'world')
    for stamped in (cv.stamped_plan(msg), cv.stamped_plan_cdr(serialize_message(msg))):
        back = stamped.on_axis(EPOCH, 0.1)
        assert stamped.frame_id == 'world' and stamped.stamp_ns == EPOCH
        for a, b in zip(plan.footsteps, back.footsteps, strict=True):
            assert (a.x, a.y) == (b.x, b.y)
            assert b.yaw == pytest.approx(a.yaw, abs=1e-12)
            assert b.time == pytest.approx(a.time, abs=1e-9)


@pytest.mark.parametrize('n', [0, 1, 2, 3, 40])
def test_raw_path_reader_agrees_with_rclpy(n):
    """``cdr.read_path`` against rclpy's deserialiser: frame ids of every length modulo 8 (the
    poses' doubles move), the same in every pose (one numpy block) or not (one by one)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from lmpc_walking_ros.ros.cdr import read_path
    r = np.random.default_rng(n)
    for frame in ('', 'w', 'map', 'world', 'odom_12', 'a_longer_frame'):
        msg = cv.path_from_plan(walking_plan(max(n - 3, 1)), EPOCH, frame)
        msg.poses = msg.poses[:n] if n < 4 else msg.poses
        for p in msg.poses:
            p.pose.position.z = float(r.normal())
            p.pose.orientation.x = float(r.normal())
            p.header.stamp.nanosec = int(r.integers(0, cv.NS))
        for mixed in (False, True):
            if mixed and len(msg.poses) > 2:
                msg.poses[2].header.frame_id = frame + 'xyz'
            data = serialize_message(msg)
            ref = deserialize_message(data, type(msg))
            stamp, frame_id, stamps, poses = read_path(data)
            assert (stamp, frame_id) == (cv.stamp_ns(ref.header.stamp), frame)
            assert stamps.tolist() == [cv.stamp_ns(p.header.stamp) for p in ref.poses]
            assert poses.tolist() == [[p.pose.position.x, p.pose.position.y,
                                       p.pose.position.z, p.pose.orientation.x,
                                       p.pose.orientation.y, p.pose.orientation.z,
                                       p.pose.orientation.w] for p in ref.poses]
            if n:
                with pytest.raises(PlanError, match='malformed|cannot fit|bad string'):
                    cv.stamped_plan_cdr(data[:-9])


def test_orientations_normalised_or_refused():
    from rclpy.serialization import serialize_message

    plan = walking_plan(3, turn=0.4)
    msg = cv.path_from_plan(plan, EPOCH, 'world')
    for p in msg.poses:  # not unit: the same yaw
        q = p.pose.orientation
        q.z, q.w = 3.0 * q.z, 3.0 * q.w
    back = cv.stamped_plan_cdr(serialize_message(msg)).poses[:, 2]
    assert np.allclose(back, plan.array[:, 2], atol=1e-12)
    for i, (field, value, why) in enumerate((('z', float('nan'), 'zero or not finite'),
                                             ('x', 0.3, 'tilted by'))):
        bad = cv.path_from_plan(plan, EPOCH, 'world')
        setattr(bad.poses[i + 1].pose.orientation, field, value)
        with pytest.raises(PlanError, match=f'footstep {i + 1}: .*{why}'):
            cv.stamped_plan(bad)
    bad.poses[1].pose.orientation = Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)
    with pytest.raises(PlanError, match='footstep 1: .*zero'):
        cv.stamped_plan(bad)


def test_bad_plans_raise_plan_errors():
    msg = cv.path_from_plan(walking_plan(3), EPOCH, 'world')
    msg.poses[2].header.stamp = msg.poses[1].header.stamp
    with pytest.raises(PlanError, match='leave no single support'):
        cv.stamped_plan(msg).on_axis(EPOCH, 0.1)
    msg = cv.path_from_plan(walking_plan(3), EPOCH, 'world')
    msg.poses[1].pose.position.x = float('nan')
    with pytest.raises(PlanError, match='footstep 1'):
        cv.stamped_plan(msg).on_axis(EPOCH, 0.1)
    msg.poses = msg.poses[:1]
    with pytest.raises(PlanError, match='at least 2'):
        cv.stamped_plan(msg).on_axis(EPOCH, 0.1)


def test_state_and_reference_messages():
    state = np.array([[0.1, -0.2], [0.3, 0.4], [-0.5, 0.6]])
    msg = oracle.trajectory_msg(EPOCH, 'world', 'com', 0.814, [(20_000_000, state),
                                                               (40_000_000, 2 * state)])
    assert cv.reference_from_msg(msg)[1] == 20_000_000
    with pytest.raises(InputError, match='one point, got 2'):
        cv.state_from_msg(msg)
    msg.points = msg.points[:1]
    stamp, back, height, has_acceleration = cv.state_from_msg(msg)
    assert stamp == EPOCH and np.array_equal(back, state) and height == 0.814
    assert has_acceleration
    msg.points[0].accelerations[0].linear.x = float('inf')
    with pytest.raises(InputError, match='non-finite'):
        cv.state_from_msg(msg)
    # an estimator without accelerations: taken, and said so
    msg.points[0].accelerations = []
    stamp, back, height, has_acceleration = cv.state_from_msg(msg)
    assert not has_acceleration and np.array_equal(back[:2], state[:2]) and not back[2].any()
    msg.points[0].velocities = []
    with pytest.raises(InputError, match='needs a transform, a velocity'):
        cv.state_from_msg(msg)


def test_a_state_without_accelerations_is_written_as_its_message():
    """``trajectory_cdr(..., accelerations=False)`` (the soak's estimator without
    accelerations) deserializes with rclpy into the message it stands for, for one point and
    several (their alignment alternates)."""
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    states = [np.array([[0.1, -0.2], [0.3, 0.4], [0.0, 0.0]]) * (k + 1) for k in range(3)]
    for n in (1, 3):
        points = [(5_000_000 * (k + 1), states[k]) for k in range(n)]
        data = cv.trajectory_cdr(EPOCH + 7, 'world', 'com', 0.814, points, accelerations=False)
        msg = deserialize_message(data, MultiDOFJointTrajectory)
        assert cv.stamp_ns(msg.header.stamp) == EPOCH + 7 and msg.joint_names == ['com']
        for k, p in enumerate(msg.points):
            assert not p.accelerations and cv.duration_ns(p.time_from_start) == points[k][0]
            assert p.transforms[0].translation.z == 0.814 and p.transforms[0].rotation.w == 1
            assert p.velocities[0].linear.y == states[k][1, 1]
            assert p.transforms[0].translation.x == states[k][0, 0]
        if n == 1:
            assert not cv.state_from_msg(msg)[3]


def test_record_layout_is_labelled():
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from lmpc_walking_ros.loop.record import LoopMode, TickRecord, wire_values

    tick = TickRecord(t=1.5, period=0.005, mode=LoopMode.NO_STATE, state_age=None, status=None,
                      zmp_margin=0.01)  # before any ZMP reference, no guess: -1
    tick.timing.compute = 2e-4
    msg = deserialize_message(cv.record_cdr(wire_values(tick)), Float64MultiArray)
    assert msg.layout.dim[0].label.split(',') == list(cv.RECORD_FIELDS)
    assert msg.layout.dim[0].size == len(msg.data) == len(cv.RECORD_FIELDS)
    rec = cv.record_from_msg(msg)
    assert rec['t'] == 1.5 and rec['zmp_margin'] == 0.01 and rec['compute'] == 2e-4
    assert rec['guess_exact'] == rec['zmp_x'] == rec['status'] == rec['state_age'] == -1.0


def test_active_edges_lie_on_their_polygons():
    params = WalkingParams()
    plan = walking_plan(4, turn=0.2)
    c = RecedingHorizonController(params, plan, make_solver('proxsuite'))
    step = c.step(0.8, initial_state(c.schedule))
    assert len(step.solution.active) > 0
    edges = active_edges(step)
    for r, (a, b) in zip(step.solution.active, edges, strict=True):
        k = step.qp.rows.sample[r]
        n = np.array([step.qp.rows.nx[r], step.qp.rows.ny[r]])
        assert n @ a + step.qp.rows.e[r] == pytest.approx(0.0, abs=1e-12)
        assert n @ b + step.qp.rows.e[r] == pytest.approx(0.0, abs=1e-12)
        assert step.qp.rows.phases[k].polygon.contains((a + b) / 2, tol=1e-12)
    markers = cv.support_markers(c.schedule, EPOCH, 'world', edges).markers
    assert markers[0].action == markers[0].DELETEALL
    assert {m.ns for m in markers[1:]} == {'footprints', 'double_support', 'active_edges'}
    assert sum(m.ns == 'footprints' for m in markers) == len(plan)


def test_every_numeric_parameter_has_a_range_and_a_description():
    for name, spec in settings.SPECS.items():
        d = parameters.descriptor(name)
        assert d.description
        if spec.type in (float, int):
            assert d.floating_point_range or d.integer_range, name


@pytest.mark.parametrize('frame, joint', [('world', 'com'), ('', 'c'), ('odom_x', 'centre')])
@pytest.mark.parametrize('n', [0, 1, 2, 5])
def test_trajectory_cdr_deserialises_to_the_message(frame, joint, n):
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    rng = np.random.default_rng(n)
    points = [(k * 20_000_000 + 7, rng.standard_normal((3, 2))) for k in range(1, n + 1)]
    msg = oracle.trajectory_msg(EPOCH, frame, joint, 0.814, points)
    raw = cv.trajectory_cdr(EPOCH, frame, joint, 0.814, points)
    assert deserialize_message(raw, MultiDOFJointTrajectory) == msg


@pytest.mark.parametrize('frame, joints', [('world', ('left_foot', 'right_foot')),
                                           ('', ('l', 'r')), ('odom_x', ('ab', 'cde'))])
@pytest.mark.parametrize('n', [0, 1, 3])
def test_feet_cdr_deserialises_to_the_message(frame, joints, n):
    from diagnostic_msgs.msg import KeyValue
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    rng = np.random.default_rng(n)
    feet = rng.standard_normal((n, 3, 2, 4))
    offsets = np.arange(1, n + 1, dtype=np.int64) * 20_000_000 + 7
    raw = cv.feet_cdr(EPOCH, frame, joints, offsets, feet)
    msg = deserialize_message(raw, MultiDOFJointTrajectory)
    assert msg == oracle.feet_msg(EPOCH, frame, joints, offsets, feet)
    back_offsets, back = cv.feet_from_msg(msg)
    assert back_offsets == offsets.tolist()
    back[:, 0, :, 3] -= feet[:, 0, :, 3]
    feet[:, 0, :, 3] = 0.0
    back[:, 0, :, 3] = (back[:, 0, :, 3] + math.pi) % (2 * math.pi) - math.pi
    assert np.allclose(back, feet, atol=1e-12)
    raw = cv.support_cdr('left', 0.25)
    assert deserialize_message(raw, KeyValue) == oracle.support_msg('left', 0.25)
    assert cv.support_from_msg(deserialize_message(cv.support_cdr('double', math.inf),
                                                   KeyValue)) == ('double', math.inf)


@pytest.mark.parametrize('frame', ['world', '', 'map_frame'])
def test_path_cdr_deserialises_to_the_message(frame):
    from nav_msgs.msg import Path
    from rclpy.serialization import deserialize_message

    xy = np.random.default_rng(1).standard_normal((7, 2))
    stamps = [EPOCH + k * 20_000_001 for k in range(7)]
    raw = cv.path_cdr(stamps, xy, 0.814, frame)
    assert deserialize_message(raw, Path) == oracle.preview_path(stamps, xy, 0.814, frame)


def test_markers_of_a_span_keep_the_window():
    plan = default_plan()
    schedule = schedule_of(plan, WalkingParams())
    markers = cv.support_markers(schedule, EPOCH, 'world', span=(1.0, 2.5)).markers
    feet = sorted(m.id for m in markers if m.ns == 'footprints')
    assert feet == [1, 2, 3]  # SS1 at 1.0 s ... DS2-3 on [2.4, 2.5)
    hulls = sorted(m.id for m in markers if m.ns == 'double_support')
    assert hulls == [2, 3]
    # 5000 footsteps: only the span's phases are built
    long = schedule_of(walking_plan(4997), WalkingParams())
    markers = cv.support_markers(long, EPOCH, 'world', span=(1.0, 2.5)).markers
    assert sorted(m.id for m in markers if m.ns == 'footprints') == [1, 2, 3]
    assert len(long._built) <= 5


def test_small_messages_cdr_deserialise_to_the_messages():
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    for frame in ('world', 'ab', ''):
        raw = cv.zmp_cdr(np.array([0.1, -0.2]), EPOCH, frame)
        assert deserialize_message(raw, PointStamped) == oracle.zmp_msg(np.array([0.1, -0.2]),
                                                                        EPOCH, frame)
    values = {name: float(i) + 0.5 for i, name in enumerate(cv.RECORD_FIELDS)}
    raw = cv.record_cdr(list(values.values()))
    assert deserialize_message(raw, Float64MultiArray) == oracle.record_msg(
        list(values.values()))


