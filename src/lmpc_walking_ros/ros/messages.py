"""The node's outputs as rclpy message objects, built field by field: what each CDR writer of
``conversions.py`` must deserialise into (the tests' oracle) and the encoder benchmark's
baseline (``bench/cdr.py``). Also a way to build a reference by hand (a test harness, a
client)."""

from __future__ import annotations

from collections.abc import Sequence

from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, Transform, Twist
from nav_msgs.msg import Path
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from ..core.lip import Array
from . import conversions as cv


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
