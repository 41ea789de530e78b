"""Benchmark of the node's CDR encoders (``ros/conversions.py`` on ``ros/cdr.py``) against the
same messages as rclpy message objects, both published on a real publisher (a script, not a
test): the figure of each is the median thread CPU time of one publication.

The message-object builders here are the benchmark's baseline and the tests' oracles (each
CDR encoder must deserialise into the message they build).

    lmpc-walking-bench-node --encoders
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, Transform, Twist
from nav_msgs.msg import Path
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from .core.lip import Array
from .ros import conversions as cv

# -- the same messages as message objects ---------------------------------------------------


def point_msg(state: Array, offset_ns: int, height: float) -> MultiDOFJointTrajectoryPoint:
    """One trajectory point: CoM position (z = ``height``), velocity, acceleration."""
    p = MultiDOFJointTrajectoryPoint()
    tr = Transform()
    tr.translation.x, tr.translation.y, tr.translation.z = (
        float(state[0, 0]), float(state[0, 1]), float(height))
    vel, acc = Twist(), Twist()
    vel.linear.x, vel.linear.y = float(state[1, 0]), float(state[1, 1])
    acc.linear.x, acc.linear.y = float(state[2, 0]), float(state[2, 1])
    p.transforms = [tr]
    p.velocities = [vel]
    p.accelerations = [acc]
    p.time_from_start = cv.duration_msg(offset_ns)
    return p


def trajectory_msg(stamp: int, frame_id: str, joint: str, height: float,
                   points: Sequence[tuple[int, Array]]) -> MultiDOFJointTrajectory:
    """``cv.trajectory_cdr`` as a message object."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = cv.time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.joint_names = [joint]
    msg.points = [point_msg(s, off, height) for off, s in points]
    return msg


def zmp_msg(zmp: Array, stamp: int, frame_id: str) -> PointStamped:
    """``cv.zmp_cdr`` as a message object."""
    msg = PointStamped()
    msg.header.stamp = cv.time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.point.x, msg.point.y = float(zmp[0]), float(zmp[1])
    return msg


def preview_path(stamps: Sequence[int], xy: Array, z: float, frame_id: str) -> Path:
    """``cv.path_cdr`` as a message object."""
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = cv.time_msg(stamps[0])
    poses = []
    for ns, (x, y) in zip(stamps, xy, strict=True):
        p = PoseStamped()
        p.header.frame_id = frame_id
        p.header.stamp = cv.time_msg(ns)
        p.pose.position.x, p.pose.position.y, p.pose.position.z = float(x), float(y), z
        p.pose.orientation.w = 1.0
        poses.append(p)
    msg.poses = poses
    return msg


def record_msg(values: Sequence[float]) -> Float64MultiArray:
    """``cv.record_cdr`` as a message object."""
    msg = Float64MultiArray()
    n = len(cv.RECORD_FIELDS)
    msg.layout.dim = [MultiArrayDimension(label=','.join(cv.RECORD_FIELDS), size=n, stride=n)]
    msg.layout.data_offset = 0
    msg.data = [float(v) for v in values]
    return msg


def feet_msg(stamp: int, frame_id: str, joints: tuple[str, str], offsets: Sequence[int],
             feet: Array) -> MultiDOFJointTrajectory:
    """``cv.feet_cdr`` as a message object."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = cv.time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.joint_names = list(joints)
    for offset, (pose, vel, acc) in zip(offsets, feet, strict=True):
        p = MultiDOFJointTrajectoryPoint()
        for f in (0, 1):
            tr = Transform()
            tr.translation.x, tr.translation.y, tr.translation.z = (float(v) for v in
                                                                    pose[f, :3])
            tr.rotation = cv.quaternion_of_yaw(float(pose[f, 3]))
            v, a = Twist(), Twist()
            v.linear.x, v.linear.y, v.linear.z = (float(x) for x in vel[f, :3])
            v.angular.z = float(vel[f, 3])
            a.linear.x, a.linear.y, a.linear.z = (float(x) for x in acc[f, :3])
            a.angular.z = float(acc[f, 3])
            p.transforms.append(tr)
            p.velocities.append(v)
            p.accelerations.append(a)
        p.time_from_start = cv.duration_msg(int(offset))
        msg.points.append(p)
    return msg


def support_msg(kind: str, time_left: float) -> KeyValue:
    """``cv.support_cdr`` as a message object."""
    return KeyValue(key=kind, value=f'{time_left:.6f}')


# -- the benchmark -----------------------------------------------------------------------------

def _cpu_us(publish: Callable[[], None], repeat: int) -> float:
    """Median thread CPU time [us] of one call."""
    publish()
    times = []
    for _ in range(repeat):
        t = time.thread_time_ns()
        publish()
        times.append(time.thread_time_ns() - t)
    return float(np.median(times)) * 1e-3


def measure(repeat: int = 2000) -> list[dict]:
    """Each output of the node, encoded as the node does (the 5 ms loop's shapes: 8 preview
    points, 35-sample preview paths) and as a message object, published on a publisher with
    no subscriber (the cost the node pays: encoding, and rclpy's conversion of an object)."""
    import rclpy

    from .ros import interface as io

    rng = np.random.default_rng(0)
    stamp = 1_700_000_000 * cv.NS + 123
    states = rng.standard_normal((9, 3, 2))
    offsets = np.arange(1, 10, dtype=np.int64) * 5_000_000
    points = list(zip(offsets.tolist(), states, strict=True))
    zmp = rng.standard_normal(2)
    record = rng.standard_normal(len(cv.RECORD_FIELDS)).tolist()
    stamps = [stamp + k * 20_000_000 for k in range(35)]
    xy = rng.standard_normal((35, 2))
    feet = rng.standard_normal((9, 3, 2, 4))
    joints = ('left_foot', 'right_foot')
    cases = (
        ('com_reference', io.COM_REFERENCE,
         lambda: cv.trajectory_cdr_arrays(stamp, 'world', 'com', 0.814, offsets, states),
         lambda: trajectory_msg(stamp, 'world', 'com', 0.814, points)),
        ('zmp_reference', io.ZMP_REFERENCE, lambda: cv.zmp_cdr(zmp, stamp, 'world'),
         lambda: zmp_msg(zmp, stamp, 'world')),
        ('solver_record', io.SOLVER_RECORD, lambda: cv.record_cdr(record),
         lambda: record_msg(record)),
        ('preview/com_path', io.COM_PATH, lambda: cv.path_cdr(stamps, xy, 0.814, 'world'),
         lambda: preview_path(stamps, xy, 0.814, 'world')),
        ('foot_references', io.FOOT_REFERENCES,
         lambda: cv.feet_cdr(stamp, 'world', joints, offsets, feet),
         lambda: feet_msg(stamp, 'world', joints, offsets, feet)),
        ('support_state', io.SUPPORT_STATE, lambda: cv.support_cdr('left', 0.3125),
         lambda: support_msg('left', 0.3125)),
    )
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    rows = []
    try:
        node = rclpy.create_node('bench_encoders', context=ctx)
        for name, topic, as_cdr, as_object in cases:
            pub = node.create_publisher(topic.type, f'bench/{topic.name}', topic.qos)
            cdr = _cpu_us(lambda pub=pub, f=as_cdr: pub.publish(f()), repeat)
            obj = _cpu_us(lambda pub=pub, f=as_object: pub.publish(f()), repeat)
            rows.append({'topic': name, 'cdr_us': cdr, 'object_us': obj})
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ['| topic | CDR bytes [us] | message object [us] | saved per publication [us] |',
             '|---|---|---|---|']
    lines += [f'| `{r["topic"]}` | {r["cdr_us"]:.1f} | {r["object_us"]:.1f} | '
              f'{r["object_us"] - r["cdr_us"]:.1f} |' for r in rows]
    return '\n'.join(lines) + '\n'
