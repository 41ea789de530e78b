"""The node's ROS interface, written once: every topic (name, message type, QoS, direction,
content) and the QoS profiles. The node, the simulated robot, the plan publisher, the demo's
bag, the test harness and the docs' topic table are all built from :data:`TOPICS`."""

from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray, KeyValue
from geometry_msgs.msg import PointStamped, Twist
from nav_msgs.msg import Path
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray


def _qos(depth: int, reliable: bool = True, latched: bool = False) -> QoSProfile:
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


PLAN_QOS = _qos(1, latched=True)  # a generator started later still gets the plan
# the generator's own subscription to footstep_plan: a queue, so that one publisher's flood
# cannot overwrite another's newer plan in the reader's cache (depth 1 keeps the last
# sample to arrive, whoever sent it); the node keeps the newest by stamp
PLAN_INBOX_QOS = _qos(10, latched=True)
STATE_QOS = _qos(1, reliable=False)  # only the newest state matters
REFERENCE_QOS = _qos(1)
RECORD_QOS = _qos(50)  # a recorder keeps every tick
DIAGNOSTICS_QOS = _qos(10)

# no default QoS-event handler: each one costs every executor wait (about 20 us here); the
# node's inputs keep theirs (a mismatch there is the user's)
QUIET_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
QUIET_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)


@dataclass(frozen=True)
class Topic:
    """One topic of the node: relative to its namespace unless ``name`` starts with '/'."""

    name: str
    type: type
    qos: QoSProfile
    direction: str  # 'in' or 'out', seen from the node
    content: str

    @property
    def absolute(self) -> str:
        """The name in the root namespace (how the demo's bag records it)."""
        return self.name if self.name.startswith('/') else '/' + self.name

    def listener_qos(self, depth: int) -> QoSProfile:
        """A QoS that receives this topic with a deeper queue (a recorder, a test probe)."""
        q = self.qos
        return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                          reliability=q.reliability, durability=q.durability)


FOOTSTEP_PLAN = Topic(
    'footstep_plan', Path, PLAN_QOS, 'in',
    '`header.frame_id`: the world frame; `header.stamp`: when the plan was made (a plan '
    'stamped before the one in use is stale); `poses[i].pose`: sole centre of footstep i (x, '
    'y; yaw from the quaternion; z ignored); `poses[i].header.stamp`: its touchdown time t_i')
COM_STATE = Topic(
    'com_state', MultiDOFJointTrajectory, STATE_QOS, 'in',
    'one point: `transforms[0].translation` CoM position, `velocities[0].linear` velocity, '
    '`accelerations[0].linear` acceleration (may be empty: used only with '
    '`measured_acceleration`); `header.stamp` the estimation time')
COM_REFERENCE = Topic(
    'com_reference', MultiDOFJointTrajectory, REFERENCE_QOS, 'out',
    '`header.stamp`: the control instant t_k; point 0: CoM position (z = `com_height`), '
    'velocity, acceleration at t_k + control period (`time_from_start`); then up to '
    '`reference_preview_points` previewed samples with their `time_from_start`; '
    '`joint_names = [com_joint_name]`')
ZMP_REFERENCE = Topic(
    'zmp_reference', PointStamped, REFERENCE_QOS, 'out',
    'the ZMP of point 0 of `com_reference`, stamped t_k + control period')
SOLVER_RECORD = Topic(
    'solver_record', Float64MultiArray, RECORD_QOS, 'out',
    'one per tick: the per-tick record (fields below), `layout.dim[0].label` their names')
COM_PATH = Topic(
    'preview/com_path', Path, REFERENCE_QOS, 'out',
    'the previewed CoM (at `com_height`) of the last window, one pose per sample, at '
    '`visualization_rate`')
ZMP_PATH = Topic(
    'preview/zmp_path', Path, REFERENCE_QOS, 'out',
    'the previewed ZMP of the last window, one pose per sample, at `visualization_rate`')
SUPPORT_POLYGONS = Topic(
    'support_polygons', MarkerArray, REFERENCE_QOS, 'out',
    'a `DELETEALL`, then namespaces `footprints` (one closed line strip per footstep), '
    '`double_support` (the hulls), `active_edges` (a red line list: the polygon edge of every '
    'active constraint of the last window), at `visualization_rate`')
# -- the feet (issue 10) ---------------------------------------------------------------------
FOOT_REFERENCES = Topic(
    'foot_references', MultiDOFJointTrajectory, REFERENCE_QOS, 'out',
    'every tick, with `com_reference`: the same `header` and points (point 0 at t_k + control '
    'period, then the same previewed samples, same `time_from_start`); `joint_names = '
    '[left_foot_frame, right_foot_frame]`; per point, per foot: `transforms` the sole centre '
    '(z above the ground, yaw as a quaternion about z), `velocities` and `accelerations` '
    '(linear, and the yaw rate as `angular.z`)')
SUPPORT_STATE = Topic(
    'support_state', KeyValue, REFERENCE_QOS, 'out',
    'every tick, with `com_reference`: the support at its point 0; `key`: `double`, `left` or '
    '`right` (the foot of a single support); `value`: the time left in that phase [s], a '
    'decimal (`inf` after the last touchdown)')
REFERENCE_MARKERS = Topic(
    'reference_markers', MarkerArray, REFERENCE_QOS, 'out',
    'point 0 of the latest references for RViz, at `visualization_rate`: namespaces `com` (a '
    'sphere at the CoM), `zmp` (a disc at the ZMP), `feet` (the two soles, left blue, right '
    'green, id 0 and 1)')

DIAGNOSTICS = Topic(
    '/diagnostics', DiagnosticArray, DIAGNOSTICS_QOS, 'out',
    'one `DiagnosticStatus` at `diagnostics_rate` (also when inactive)')

TOPICS: tuple[Topic, ...] = (FOOTSTEP_PLAN, COM_STATE, COM_REFERENCE, ZMP_REFERENCE,
                             SOLVER_RECORD, COM_PATH, ZMP_PATH, SUPPORT_POLYGONS, DIAGNOSTICS,
                             FOOT_REFERENCES, SUPPORT_STATE, REFERENCE_MARKERS)
# published only when active (lifecycle publishers); /diagnostics is published in any state
LIFECYCLE_OUTPUTS: tuple[Topic, ...] = (COM_REFERENCE, ZMP_REFERENCE, SOLVER_RECORD, COM_PATH,
                                        ZMP_PATH, SUPPORT_POLYGONS, FOOT_REFERENCES,
                                        SUPPORT_STATE, REFERENCE_MARKERS)


# -- the velocity footstep planner (a node of its own) ---------------------------------------
CMD_VEL_QOS = _qos(1, reliable=False)  # the newest command; best effort takes any publisher
CMD_VEL = Topic(
    'cmd_vel', Twist, CMD_VEL_QOS, 'in',
    '`linear.x` forward, `linear.y` lateral [m/s], `angular.z` yaw rate [rad/s], in the walking '
    'frame (the other fields are ignored); older than `cmd_timeout`: zero (the robot stops)')
PLANNER_PLAN = Topic(
    'footstep_plan', Path, PLAN_QOS, 'out',
    'the plan for the newest command (the `footstep_plan` above): the two footsteps on the '
    'ground, those whose swing has begun, `steps_ahead` steps, and a closing step; a new one at '
    'every touchdown while walking, and when a command starts a walk from a stop')
PLANNER_DIAGNOSTICS = Topic(
    '/diagnostics', DiagnosticArray, DIAGNOSTICS_QOS, 'out',
    'one `DiagnosticStatus` at `diagnostics_rate`: standing or walking, the command and the '
    'command applied; WARN when a command was clamped (the reason names the limit)')
PLANNER_TOPICS: tuple[Topic, ...] = (CMD_VEL, PLANNER_PLAN, PLANNER_DIAGNOSTICS)


def type_name(msg_type: type) -> str:
    """'pkg/msg/Name' of a generated message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


def qos_text(qos: QoSProfile) -> str:
    """'reliable, transient local, depth 1' and the like."""
    rel = 'reliable' if qos.reliability == ReliabilityPolicy.RELIABLE else 'best effort'
    dur = ('transient local' if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
           else 'volatile')
    return f'{rel}, {dur}, depth {qos.depth}'


def markdown_table(brief: bool = False, topics: tuple[Topic, ...] = TOPICS) -> str:
    """The docs' topic table (``brief``: the README's, without QoS and content)."""
    if brief:
        lines = ['| topic | type | direction |', '|---|---|---|']
        lines += [f'| `{t.name}` | `{type_name(t.type)}` | {t.direction} |' for t in topics]
    else:
        lines = ['| topic | type | QoS | direction | content |', '|---|---|---|---|---|']
        lines += [f'| `{t.name}` | `{type_name(t.type)}` | {qos_text(t.qos)} | {t.direction} '
                  f'| {t.content} |' for t in topics]
    return '\n'.join(lines) + '\n'
