"""Messages <-> core types, pure functions: plans and states in (``StampedPlan``, (3, 2)
states), and the node's outputs as CDR bytes (``cdr.CdrWriter``) or, for the markers, message
objects.

Times: ROS stamps are integer nanoseconds; the loop works in float seconds on its own axis,
``t = (stamp_ns - epoch_ns) * 1e-9`` for an epoch it chooses, so floats stay precise.
States are ``(3, 2)`` arrays: rows position, velocity, acceleration; columns x, y.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import Point, PoseStamped, Quaternion
from nav_msgs.msg import Path
from numpy.typing import NDArray
from std_msgs.msg import ColorRGBA, Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from ..core.controller import check_state
from ..core.errors import InputError, PlanError
from ..core.footsteps import FootstepPlan, SupportSchedule
from ..core.lip import Array
from ..core.params import FootGeometry
from ..core.polygons import foot_corners
from ..loop.inout import StampedPlan
from ..loop.record import NAMES
from .cdr import NS, CdrError, CdrWriter, read_path

# -- time -------------------------------------------------------------------------------------

def stamp_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def time_msg(ns: int) -> Time:
    """Integer nanoseconds as a ``builtin_interfaces/Time`` (ns >= 0)."""
    sec, nanosec = divmod(int(ns), NS)
    return Time(sec=sec, nanosec=nanosec)


def duration_msg(ns: int) -> Duration:
    sec, nanosec = divmod(int(ns), NS)
    return Duration(sec=sec, nanosec=nanosec)


def duration_ns(d: Duration) -> int:
    return int(d.sec) * NS + int(d.nanosec)


# -- orientation -----------------------------------------------------------------------------

def quaternion_of_yaw(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


# -- footstep plan ---------------------------------------------------------------------------

MAX_TILT = 0.1  # [rad] a footstep's sole tilted more than this is refused (flat feet, a2)


def plan_from_arrays(stamps: NDArray[np.int64], poses: Array, frame_id: str = '',
                     stamp: int = 0) -> StampedPlan:
    """The plan of touchdown stamps (n,) [ns] and poses (n, 7) [x, y, z, qx, qy, qz, qw] of
    the sole centres (z ignored).

    A quaternion need not be of unit norm (the yaw does not depend on it); one that is zero
    or not finite, or tilts the sole by more than ``MAX_TILT`` (the model's feet are flat on
    horizontal ground, assumption a2: its yaw would be misread), is refused.

    Raises
    ------
    PlanError
        The first footstep whose orientation cannot be read (the loop validates the rest:
        ``StampedPlan.on_axis``).
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 7)
    qx, qy, qz, qw = poses[:, 3:7].T
    norm2 = qx * qx + qy * qy + qz * qz + qw * qw
    bad = ~(np.isfinite(norm2) & (norm2 > 1e-12))
    if bad.any():
        i = int(bad.argmax())
        raise PlanError(f'footstep {i}: orientation quaternion is zero or not finite: '
                        f'{tuple(poses[i, 3:7].tolist())}')
    with np.errstate(invalid='ignore', divide='ignore'):
        cos_tilt = (norm2 - 2.0 * (qx * qx + qy * qy)) / norm2  # z axis of the sole, up
    tilted = ~(cos_tilt >= math.cos(MAX_TILT))
    if tilted.any():
        i = int(tilted.argmax())
        angle = math.degrees(math.acos(max(-1.0, min(1.0, float(cos_tilt[i])))))
        raise PlanError(f'footstep {i}: the sole is tilted by {angle:.1f} deg (at most '
                        f'{math.degrees(MAX_TILT):.1f}: feet lie flat on the ground)')
    yaw = np.arctan2(2.0 * (qw * qz + qx * qy), norm2 - 2.0 * (qy * qy + qz * qz))
    out = np.empty((len(poses), 3))
    out[:, :2] = poses[:, :2]
    out[:, 2] = yaw
    return StampedPlan(out, np.asarray(stamps, dtype=np.int64), frame_id, int(stamp))


def stamped_plan(msg: Path) -> StampedPlan:
    """The footstep plan of a ``nav_msgs/Path``: ``poses[i].pose`` is the sole centre of
    footstep i (x, y, yaw; z ignored) and ``poses[i].header.stamp`` its touchdown time
    (PlanError as :func:`plan_from_arrays`)."""
    poses = np.array([(p.pose.position.x, p.pose.position.y, p.pose.position.z,
                       p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                       p.pose.orientation.w) for p in msg.poses], dtype=float).reshape(-1, 7)
    stamps = np.array([stamp_ns(p.header.stamp) for p in msg.poses], dtype=np.int64)
    return plan_from_arrays(stamps, poses, msg.header.frame_id, stamp_ns(msg.header.stamp))


def stamped_plan_cdr(data: bytes) -> StampedPlan:
    """:func:`stamped_plan` of a serialized ``nav_msgs/Path`` (the node takes plans raw:
    ``cdr.read_path``, numpy whatever the plan's length)."""
    try:
        stamp, frame, stamps, poses = read_path(data)
    except CdrError as exc:
        raise PlanError(str(exc)) from None
    return plan_from_arrays(stamps, poses, frame, stamp)


def path_from_plan(plan: FootstepPlan, epoch_ns: int, frame_id: str,
                   stamp: int | None = None) -> Path:
    """The ``nav_msgs/Path`` of a plan whose times are seconds after ``epoch_ns``."""
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = time_msg(epoch_ns if stamp is None else stamp)
    for s in plan.footsteps:
        p = PoseStamped()
        p.header.frame_id = frame_id
        p.header.stamp = time_msg(epoch_ns + round(s.time * NS))
        p.pose.position.x = float(s.x)
        p.pose.position.y = float(s.y)
        p.pose.orientation = quaternion_of_yaw(s.yaw)
        msg.poses.append(p)
    return msg


# -- CoM state and references ----------------------------------------------------------------

def _point_state(msg: MultiDOFJointTrajectory, what: str,
                 optional_acceleration: bool = False) -> tuple[Array, float]:
    """(state (3, 2), CoM height z) of point 0 (InputError if a field is missing or not
    finite; with ``optional_acceleration``, a point without one has zeros there)."""
    if not msg.points:
        raise InputError(f'{what} has no point')
    p = msg.points[0]
    if not (p.transforms and p.velocities and (p.accelerations or optional_acceleration)):
        raise InputError(f'{what} point 0 needs a transform, a velocity and an '
                         f'acceleration, got {len(p.transforms)}, {len(p.velocities)}, '
                         f'{len(p.accelerations)}')
    pos, vel = p.transforms[0].translation, p.velocities[0].linear
    acc = (p.accelerations[0].linear.x, p.accelerations[0].linear.y) if p.accelerations \
        else (0.0, 0.0)
    state = check_state([[pos.x, pos.y], [vel.x, vel.y], list(acc)])  # finite (3, 2)
    if not math.isfinite(pos.z):
        raise InputError(f'{what} has a non-finite CoM height: {pos.z}')
    return state, float(pos.z)


def state_from_msg(msg: MultiDOFJointTrajectory, joint: str | None = None
                   ) -> tuple[int, Array, float, bool]:
    """(stamp [ns], state (3, 2), CoM height z [m], whether it has an acceleration) of a
    ``com_state`` message (one point). An empty ``accelerations`` is an estimator that has
    none (the state's acceleration row is then zeros, not to be used). With ``joint``, the
    message's ``joint_names`` must be empty or ``[joint]`` (another joint's state is not the
    CoM's).

    Raises
    ------
    InputError
        No point or several, another joint, a missing transform or velocity, or a non-finite
        value.
    """
    if joint is not None and msg.joint_names and list(msg.joint_names) != [joint]:
        raise InputError(f'joint_names {list(msg.joint_names)} is not [{joint!r}] '
                         '(com_joint_name): not the CoM')
    if len(msg.points) > 1:
        raise InputError(f'com_state must have one point, got {len(msg.points)}')
    state, z = _point_state(msg, 'com_state', optional_acceleration=True)
    return stamp_ns(msg.header.stamp), state, z, bool(msg.points[0].accelerations)


# A trajectory point in CDR: 1 transform (translation, rotation: 7 doubles), 1 velocity twist
# and 1 acceleration twist (6 doubles each), time_from_start (int32, uint32). A point that
# starts on 8 bytes is this numpy record (padding after each sequence length); any point ends
# on 8 bytes, so after the first one every point is one.
_POINT_DTYPE = np.dtype([
    ('n_tr', '<u4'), ('pad_tr', 'V4'), ('tr', '<f8', (7,)),
    ('n_vel', '<u4'), ('pad_vel', 'V4'), ('vel', '<f8', (6,)),
    ('n_acc', '<u4'), ('pad_acc', 'V4'), ('acc', '<f8', (6,)),
    ('sec', '<i4'), ('nanosec', '<u4')])


@lru_cache(maxsize=16)
def _head(frame_id: str) -> bytes:
    """A ``std_msgs/Header`` in ``frame_id`` (stamp 0, set by ``CdrWriter.stamp``)."""
    return CdrWriter().header(0, frame_id).bytes()


@lru_cache(maxsize=16)
def _trajectory_head(frame_id: str, joint: str) -> bytes:
    """A ``MultiDOFJointTrajectory`` up to its points: header, ``joint_names = [joint]``."""
    return CdrWriter(_head(frame_id)).u32(1).string(joint).bytes()


def trajectory_cdr(stamp: int, frame_id: str, joint: str, height: float,
                   points: Sequence[tuple[int, Array]], accelerations: bool = True) -> bytes:
    """A serialized ``MultiDOFJointTrajectory`` of one joint from (time_from_start [ns],
    state (3, 2)) pairs: CoM position (z = ``height``), velocity, acceleration per point
    (without ``accelerations``: an empty acceleration sequence, as many estimators send)."""
    offsets = np.array([int(o) for o, _ in points], dtype=np.int64)
    states = np.array([s for _, s in points], dtype=float).reshape(-1, 3, 2)
    if accelerations:
        return trajectory_cdr_arrays(stamp, frame_id, joint, height, offsets, states)
    w = CdrWriter(_trajectory_head(frame_id, joint)).stamp(stamp).u32(len(offsets))
    for offset, state in zip(offsets.tolist(), states, strict=True):
        w.u32(1).f64([state[0, 0], state[0, 1], height, 0.0, 0.0, 0.0, 1.0])
        w.u32(1).f64([state[1, 0], state[1, 1], 0.0, 0.0, 0.0, 0.0]).u32(0).time(offset)
    return w.bytes()


def trajectory_cdr_arrays(stamp: int, frame_id: str, joint: str, height: float,
                          offsets: NDArray[np.int64], states: Array) -> bytes:
    """:func:`trajectory_cdr` from arrays: ``offsets`` (k,) time_from_start [ns] and
    ``states`` (k, 3, 2); the points are written as one numpy block."""
    w = CdrWriter(_trajectory_head(frame_id, joint)).stamp(stamp).u32(len(offsets))
    block = np.zeros(len(offsets), dtype=_POINT_DTYPE)
    block['n_tr'] = block['n_vel'] = block['n_acc'] = 1
    tr = block['tr']
    tr[:, 0:2] = states[:, 0]
    tr[:, 2] = height
    tr[:, 6] = 1.0
    block['vel'][:, 0:2] = states[:, 1]
    block['acc'][:, 0:2] = states[:, 2]
    block['sec'], block['nanosec'] = np.divmod(offsets, NS)
    data = block.tobytes()
    if len(offsets) and w.offset % 8:  # the first point starts 4 bytes off: no first padding
        data = data[:4] + data[8:]
    w.buf += data
    return w.bytes()


def reference_from_msg(msg: MultiDOFJointTrajectory) -> tuple[int, int, Array]:
    """(stamp [ns], time_from_start of point 0 [ns], state (3, 2) of point 0) of a
    ``com_reference``; InputError as :func:`state_from_msg`."""
    state, _ = _point_state(msg, 'com_reference')
    return stamp_ns(msg.header.stamp), duration_ns(msg.points[0].time_from_start), state


def zmp_cdr(zmp: Array, stamp: int, frame_id: str) -> bytes:
    """A serialized ``geometry_msgs/PointStamped`` of the ZMP (z = 0)."""
    return CdrWriter(_head(frame_id)).stamp(stamp).f64(
        (float(zmp[0]), float(zmp[1]), 0.0)).bytes()


# -- the feet (foot_references, support_state) -----------------------------------------------

# A point of the feet's trajectory in CDR that starts on 8 bytes: 2 transforms, 2 velocity and
# 2 acceleration twists, time_from_start (see _POINT_DTYPE); a point that starts 4 bytes off
# lacks the first padding, and every point ends on 8 bytes.
_FEET_DTYPE = np.dtype([
    ('n_tr', '<u4'), ('pad_tr', 'V4'), ('tr', '<f8', (2, 7)),
    ('n_vel', '<u4'), ('pad_vel', 'V4'), ('vel', '<f8', (2, 6)),
    ('n_acc', '<u4'), ('pad_acc', 'V4'), ('acc', '<f8', (2, 6)),
    ('sec', '<i4'), ('nanosec', '<u4')])


@lru_cache(maxsize=16)
def _feet_head(frame_id: str, left: str, right: str) -> bytes:
    """A ``MultiDOFJointTrajectory`` up to its points: header, ``joint_names = [left, right]``."""
    return CdrWriter(_head(frame_id)).u32(2).string(left).string(right).bytes()


def feet_cdr(stamp: int, frame_id: str, joints: tuple[str, str], offsets: NDArray[np.int64],
             feet: Array) -> bytes:
    """A serialized ``MultiDOFJointTrajectory`` of both feet: ``offsets`` (k,) time_from_start
    [ns], ``feet`` (k, 3, 2, 4) pose, velocity, acceleration of [left, right] as [x, y, z, yaw]
    (``core.feet``); the yaw goes into the rotation (about z) and the angular ``z``."""
    w = CdrWriter(_feet_head(frame_id, *joints)).stamp(stamp).u32(len(offsets))
    block = np.zeros(len(offsets), dtype=_FEET_DTYPE)
    block['n_tr'] = block['n_vel'] = block['n_acc'] = 2
    pose, vel, acc = feet[:, 0], feet[:, 1], feet[:, 2]
    tr = block['tr']
    tr[..., :3] = pose[..., :3]
    half = 0.5 * pose[..., 3]
    tr[..., 5], tr[..., 6] = np.sin(half), np.cos(half)
    block['vel'][..., :3], block['vel'][..., 5] = vel[..., :3], vel[..., 3]
    block['acc'][..., :3], block['acc'][..., 5] = acc[..., :3], acc[..., 3]
    block['sec'], block['nanosec'] = np.divmod(offsets, NS)
    data = block.tobytes()
    if w.offset % 8:  # the first point starts 4 bytes off: its first count needs no padding
        data = data[:4] + data[8:]
    w.buf += data
    return w.bytes()


def support_cdr(kind: str, time_left: float) -> bytes:
    """A serialized ``diagnostic_msgs/KeyValue``: the support (``double``, ``left``, ``right``)
    and the time left in its phase [s] as a decimal."""
    return CdrWriter().string(kind).string(f'{time_left:.6f}').bytes()


def support_from_msg(msg: KeyValue) -> tuple[str, float]:
    """(support, time left [s]) of a ``support_state``."""
    return msg.key, float(msg.value)


def feet_from_msg(msg: MultiDOFJointTrajectory) -> tuple[list[int], Array]:
    """(time_from_start [ns] of each point, (k, 3, 2, 4) feet) of a ``foot_references``."""
    offsets, out = [], np.zeros((len(msg.points), 3, 2, 4))
    for k, p in enumerate(msg.points):
        offsets.append(duration_ns(p.time_from_start))
        for f in (0, 1):
            tr, v, a = p.transforms[f], p.velocities[f], p.accelerations[f]
            q = tr.rotation
            yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
            out[k, 0, f] = (tr.translation.x, tr.translation.y, tr.translation.z, yaw)
            out[k, 1, f] = (v.linear.x, v.linear.y, v.linear.z, v.angular.z)
            out[k, 2, f] = (a.linear.x, a.linear.y, a.linear.z, a.angular.z)
    return offsets, out


# -- visualisation ---------------------------------------------------------------------------

def path_cdr(stamps: Sequence[int], xy: Array, z: float, frame_id: str) -> bytes:
    """A serialized ``nav_msgs/Path`` through the points ``xy`` (k, 2) at height z, one stamp
    each (the path's header carries the first)."""
    w = CdrWriter(_head(frame_id)).stamp(stamps[0]).u32(len(stamps))
    frame = _head(frame_id)[12:]  # the same frame id string in every pose
    zf = float(z)
    for ns, (x, y) in zip(stamps, xy.tolist(), strict=True):
        w.time(ns).raw(frame, 4).f64((x, y, zf, 0.0, 0.0, 0.0, 1.0))
    return w.bytes()


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _strip(ns: str, i: int, pts: Array, closed: bool, width: float, color: ColorRGBA,
           stamp: int, frame_id: str, kind: int = Marker.LINE_STRIP) -> Marker:
    m = Marker()
    m.header.stamp = time_msg(stamp)
    m.header.frame_id = frame_id
    m.ns, m.id, m.type, m.action = ns, i, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = width
    m.color = color
    seq = list(pts) + ([pts[0]] if closed else [])
    m.points = [Point(x=float(p[0]), y=float(p[1]), z=0.0) for p in seq]
    return m


def support_markers(schedule: SupportSchedule, stamp: int, frame_id: str,
                    edges: Sequence[tuple[Array, Array]] = (),
                    span: tuple[float, float] | None = None) -> MarkerArray:
    """Footprints (ns ``footprints``, id = footstep index), double-support hulls
    (``double_support``, id = index of the later footstep) and the active constraint edges
    (``active_edges``, red, wide), after a DELETEALL.

    ``span`` = (t0, t1) keeps the phases that overlap it and their footsteps (the preview
    window: a long plan then costs no more than a short one); None draws the whole plan.
    """
    clear = Marker()
    clear.header.frame_id = frame_id
    clear.action = Marker.DELETEALL
    out = [clear]
    blue, grey = _color(0.2, 0.4, 0.8), _color(0.55, 0.55, 0.55, 0.8)
    # the phases of the span only (phases_between: a search; each phase is built when first
    # read, so going through every phase would build all of a long plan's polygons)
    phases = (list(schedule.phases) if span is None else
              [p for p in schedule.phases_between(*span)
               if p.end > span[0] and p.start < span[1]])
    steps = sorted({i for p in phases for i in (
        (p.step,) if p.kind == 'single' else (p.step - 1, p.step))})
    for i in steps:
        s = schedule.plan[i]
        c = foot_corners(s.x, s.y, s.yaw, schedule.foot)
        out.append(_strip('footprints', i, c, True, 0.006, blue, stamp, frame_id))
    for p in phases:
        if p.kind == 'double':
            out.append(_strip('double_support', p.step, p.polygon.vertices, True, 0.003, grey,
                              stamp, frame_id))
    if edges:
        pts = np.array([q for seg in edges for q in seg])
        out.append(_strip('active_edges', 0, pts, False, 0.012, _color(0.9, 0.1, 0.1),
                          stamp, frame_id, kind=Marker.LINE_LIST))
    return MarkerArray(markers=out)


def reference_markers(stamp: int, frame_id: str, com: Array, height: float, zmp: Array,
                      feet: Array | None, foot: FootGeometry) -> MarkerArray:
    """The CoM (ns ``com``, a sphere at ``height``), the ZMP (``zmp``, a flat disc) and, if
    given, the feet ``(2, 4)`` [x, y, z, yaw] of [left, right] (``feet``, the soles as thin
    boxes, left blue, right green) of one instant."""
    def marker(ns: str, i: int, kind: int, xyz, scale, color, yaw: float = 0.0) -> Marker:
        m = Marker()
        m.header.stamp = time_msg(stamp)
        m.header.frame_id = frame_id
        m.ns, m.id, m.type, m.action = ns, i, kind, Marker.ADD
        m.pose.position = Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))
        m.pose.orientation = quaternion_of_yaw(yaw)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
        m.color = color
        return m

    out = [marker('com', 0, Marker.SPHERE, (com[0], com[1], height), (0.06,) * 3,
                  _color(0.1, 0.1, 0.1)),
           marker('zmp', 0, Marker.CYLINDER, (zmp[0], zmp[1], 0.002), (0.04, 0.04, 0.004),
                  _color(0.9, 0.1, 0.1))]
    if feet is not None:
        for f, color in enumerate((_color(0.2, 0.4, 0.9, 0.8), _color(0.2, 0.7, 0.3, 0.8))):
            x, y, z, yaw = feet[f]
            out.append(marker('feet', f, Marker.CUBE, (x, y, z + 0.005),
                              (foot.foot_length, foot.foot_width, 0.01), color, yaw))
    return MarkerArray(markers=out)


# -- per-tick solver record ------------------------------------------------------------------

RECORD_FIELDS: tuple[str, ...] = NAMES  # the record's wire fields (loop/record.py)
# one labelled dimension (size = stride = the number of fields, data_offset 0), then the data
_RECORD_HEAD = (CdrWriter().u32(1).string(','.join(NAMES)).u32(len(NAMES)).u32(len(NAMES))
                .u32(0).u32(len(NAMES)).align(8).bytes())


def record_cdr(values: Sequence[float]) -> bytes:
    """A serialized ``std_msgs/Float64MultiArray`` of the per-tick record, from its values in
    ``RECORD_FIELDS`` order (``loop.record.wire_values``)."""
    return _RECORD_HEAD + np.asarray(values, dtype='<f8').tobytes()


def record_from_msg(msg: Float64MultiArray) -> dict[str, float]:
    """Field name -> value of a record (reads the labels, so a reordered layout still works)."""
    names = msg.layout.dim[0].label.split(',') if msg.layout.dim else list(RECORD_FIELDS)
    return dict(zip(names, msg.data, strict=False))
