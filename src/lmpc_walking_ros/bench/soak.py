"""Soak benchmark of the node (a script, not a test): ``walking_pattern_generator`` as a
separate process at its shipped 5 ms rate on wall-clock time, for ``--duration`` seconds,
driven from this process as a robot and its operators would:

- a simulated robot closes the loop: the LIP (``core.simulation.LipSimulator``, 1 ms steps)
  follows the last ``com_reference`` as a trajectory controller follows its points: from point
  to point, the jerk that takes its acceleration to the next point's at that point's time
  (saturated at 500 m/s^3), through point 0 and the previewed points, and holds its
  acceleration past the last one. It publishes ``com_state`` at each reference's instant and,
  when references are late, every 10 ms on its own. Its ZMP is checked against its own
  polygons while it follows a reference it could reach (point 0 unsaturated) within that
  reference's points, the references' own ZMP always; when no reference has come for 0.1 s
  (the node inactive or holding), the robot's own balance controller is assumed to catch it
  at rest where it is, and it goes on publishing its state;
- the plan is an endless straight walk, renewed every ``--renew`` seconds (the footsteps from
  two steps back to 8 s ahead, a valid continuation) and random lateral pushes (``--push-max``
  m/s, every 4-12 s) hit the robot;
- ``--bad-share`` of the plans and states are bad (NaN, wrong frame, several points, a 5 m
  step, a zero quaternion, a state 1 m off the support or at another height, stale or future
  stamps, a plan moving the support foot, ...);
- every 5-15 s a random parameter change (valid or invalid) goes through the parameter
  service; every 45-75 s the node is deactivated and activated again;
- when the node holds (its record's ``safety`` field) for 0.3 s, a supervisor takes over as
  an operator would: the robot is caught at rest in double support on its feet, and a plan
  re-timed from that stance is sent (the node resumes when the robot's state can follow it);
- ``--busy`` keeps the other core busy (a busy-loop process; ``--busy 2``: two, both cores
  overloaded, the node and this driver starved in turn); ``--flood S`` sends, for S
  seconds after the warm-up, the plan at 1 kHz (valid continuations) and states in a wrong
  frame at 5 kHz (refused), and reports the node's tick rate meanwhile.

It reports the ticks (from the records), deadline misses, refused inputs (the node's count
beside the bad messages sent), recovery-mode and holding ticks, callback errors, non-finite
outputs (must be 0), viability violations published (each reference's capture point checked
here against the region of the footsteps the robot stands on: must be 0), the simulated
robot's worst ZMP margin while walking (its own polygons), and the node's resident memory,
read every 10 s from the first ``--warmup`` seconds on: after the warm-up, half-way, at the
end, and its growth over the second half (a leak grows there; the steps of a high-water mark,
the first rebuilds and lifecycle cycles, come early).

    lmpc-walking-soak [--duration 600] [--busy [N]] [--flood 10] [--push-max 0.1] [--seed 0]
                      [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import platform
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .follower import Follower
from .machine_load import BusyLoops, load_name

NODE = 'walking_pattern_generator'
STEP_PERIOD = 0.8  # [s] T_s + T_d of the shipped parameters
STRIDE, WIDTH = 0.2, 0.19  # [m] the walk's step length and stance width
AHEAD = 8.0  # [s] a plan reaches this far ahead
ROBOT_STATE_EVERY = 0.01  # [s] the robot's own state rate when references are late


RSS_EVERY = 10.0  # [s] between two readings of the node's resident memory


def rss_kb(pid: int) -> int:
    """Resident memory [kB] of a process (VmRSS)."""
    with open(f'/proc/{pid}/status', encoding='ascii') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return 0


@dataclass
class Figures:
    """What the soak counts."""

    ticks: int = 0
    deadline_misses: int = 0
    hold_ticks: int = 0
    recovery_ticks: int = 0
    capped_ticks: int = 0  # solves stopped by their iteration or time cap
    fallback_ticks: int = 0
    references: int = 0
    non_finite_outputs: int = 0
    viability_violations: int = 0
    worst_capture_margin: float = math.inf
    worst_zmp_margin: float = math.inf
    worst_zmp_at: str = ''
    worst_reference_zmp_margin: float = math.inf
    worst_reference_at: str = ''
    largest_reference_acceleration: float = 0.0
    jerk_limited: int = 0  # references the robot's saturated tracking could not follow exactly
    references_on_time: int = 0  # reached unsaturated
    flood_seconds: float = 0.0
    flood_ticks: int = 0  # the node's ticks in its reports during the flood
    flood_reports: int = 0  # its reports (one a second) during the flood
    flood_deadline_misses: int = 0
    bad_plans_sent: int = 0
    bad_states_sent: int = 0
    plans_sent: int = 0
    states_sent: int = 0
    pushes: int = 0
    largest_push: float = 0.0
    parameter_changes: int = 0
    parameter_refused: int = 0
    invalid_changes_sent: int = 0
    lifecycle_cycles: int = 0
    supervisor_resets: int = 0
    robot_held_ms: int = 0
    diagnostics: dict = field(default_factory=dict)


def walk_from(stance: tuple, t0: float, steps: int):
    """A straight walk from a stance (two footsteps (x, y, yaw), the first to swing first),
    footstep 0 on the ground at t0, footstep 1's touchdown t0 + 0.8 s, then one every 0.8 s,
    each a stride ahead of the previous one and on the side of the one before it: (n, 4) rows
    [x, y, yaw, time]."""
    (x0, y0, yaw), (x1, y1, _) = stance
    c, s = math.cos(yaw), math.sin(yaw)
    rows = [(x0, y0, yaw, t0), (x1, y1, yaw, t0 + STEP_PERIOD)]
    for k in range(2, steps):
        along = c * rows[k - 1][0] + s * rows[k - 1][1] + STRIDE
        across = -s * rows[k - 2][0] + c * rows[k - 2][1]
        rows.append((c * along - s * across, s * along + c * across, yaw,
                     rows[k - 1][3] + STEP_PERIOD))
    return np.array(rows)


class Driver:
    """The robot, the planner, the operators (parameters, lifecycle, supervisor), and the
    probes, in one rclpy node of this process."""

    def __init__(self, args: argparse.Namespace, ctx) -> None:
        import rclpy
        from lifecycle_msgs.srv import ChangeState
        from rcl_interfaces.srv import SetParameters

        from ..core.params import FootGeometry, LipParams
        from ..ros import interface as io

        self.args = args
        self.rng = random.Random(args.seed)
        self.noise_rng = np.random.default_rng(args.seed)
        self.noise = (None if not args.state_noise else
                      np.array([float(x) for x in args.state_noise.split(',')])[:, None])
        self.node = rclpy.create_node('soak_driver', context=ctx)
        self.clock = self.node.get_clock()
        self.fig = Figures()
        self.lip = LipParams()
        self.foot = FootGeometry()
        self.T_d = 0.1
        self.epoch_ns = self.clock.now().nanoseconds
        n = self.node
        n.create_subscription(io.COM_REFERENCE.type, io.COM_REFERENCE.name, self.on_reference,
                              io.COM_REFERENCE.qos)
        n.create_subscription(io.ZMP_REFERENCE.type, io.ZMP_REFERENCE.name, self.on_zmp,
                              io.ZMP_REFERENCE.qos)
        n.create_subscription(io.SOLVER_RECORD.type, io.SOLVER_RECORD.name, self.on_record,
                              io.SOLVER_RECORD.listener_qos(200))
        n.create_subscription(io.DIAGNOSTICS.type, io.DIAGNOSTICS.name, self.on_diagnostics,
                              io.DIAGNOSTICS.qos)
        self.plan_pub = n.create_publisher(io.FOOTSTEP_PLAN.type, io.FOOTSTEP_PLAN.name,
                                           io.FOOTSTEP_PLAN.qos)
        self.state_pub = n.create_publisher(io.COM_STATE.type, io.COM_STATE.name,
                                            io.COM_STATE.qos)
        self.params = n.create_client(SetParameters, f'/{NODE}/set_parameters')
        self.lifecycle = n.create_client(ChangeState, f'/{NODE}/change_state')
        self.ChangeState = ChangeState
        self.SetParameters = SetParameters
        self.events: list[tuple[float, str]] = []
        self.started = False
        self.previous = None  # (the region before a supervisor's reset, until when)
        self.last_plan = None  # the last valid plan sent (the flood repeats it)
        self.flooding = None  # a multiprocessing.Event set while the flood runs

    def start(self) -> None:
        """The node is up: the robot stands on the first stance, the walk starts in 0.5 s."""
        from ..core.simulation import LipSimulator
        args, n = self.args, self.node
        now = self.now()
        self.plan = walk_from(((0.0, WIDTH / 2, 0.0), (0.0, -WIDTH / 2, 0.0)), now + 0.5,
                              int(args.duration / STEP_PERIOD) + 40)
        self._schedule()
        state = np.zeros((3, 2))
        state[0] = self.schedule.phases[0].reference
        self.sim = LipSimulator(self.lip, state, t0=now)
        self.robot = Follower(self.sim)
        self.last_ref = None  # monotonic time [s] of the last reference
        self.on_time = False  # the last reference could be reached unsaturated
        self.held = True  # no reference yet: the robot stands
        self.holding_since = None
        self.plan_stamp = 0
        self.next_push = now + self.rng.uniform(4.0, 12.0)
        self.next_param = now + self.rng.uniform(5.0, 15.0)
        self.next_cycle = now + self.rng.uniform(45.0, 75.0)
        self.reactivate_at = None
        self.started = True
        self.renew(bad=False)
        n.create_timer(ROBOT_STATE_EVERY, self.on_robot_timer)
        n.create_timer(args.renew, self.renew)
        n.create_timer(0.25, self.operators)

    def now(self) -> float:
        """[s] on the driver's axis (ROS time less its start: floats stay precise)."""
        return (self.clock.now().nanoseconds - self.epoch_ns) * 1e-9

    def stamp(self, t: float) -> int:
        """ROS time [ns] of time t on the driver's axis."""
        return self.epoch_ns + round(t * 1e9)

    # -- the plan -----------------------------------------------------------------------------

    def _schedule(self) -> None:
        from ..core.footsteps import Footstep, FootstepPlan, SupportSchedule
        from ..core.viability import CaptureRegion
        plan = FootstepPlan([Footstep(*r) for r in self.plan.tolist()], self.T_d)
        self.schedule = SupportSchedule(plan, self.T_d, self.foot)
        self.region = CaptureRegion(self.schedule, self.lip.omega)

    def renew(self, bad: bool | None = None) -> None:
        """Publish the footsteps from two steps back to AHEAD s ahead (2% bad)."""
        from ..ros import conversions as cv
        now = self.now()
        phase = self.schedule.phase_at(now)
        lo = max(0, phase.step - 2)
        hi = int(np.searchsorted(self.plan[:, 3], now + AHEAD)) + 1
        rows = self.plan[lo:max(hi, lo + 3)]
        stamp = self.clock.now().nanoseconds
        bad = self.rng.random() < self.args.bad_share if bad is None else bad
        msg = _path(rows, 'world', stamp, self.epoch_ns)
        if bad:
            kind = self.rng.choice(['nan', 'long_step', 'zero_quaternion', 'frame', 'stale',
                                    'same_time', 'moves_support', 'empty'])
            self._spoil_plan(msg, kind, cv)
            self.fig.bad_plans_sent += 1
        else:
            self.plan_stamp = stamp
            self.last_plan = msg
        self.plan_pub.publish(msg)
        self.fig.plans_sent += 1
        self.events.append((now, f'plan renewed ({len(msg.poses)} footsteps'
                                 f'{", bad" if bad else ""})'))

    def _spoil_plan(self, msg, kind: str, cv) -> None:
        p = msg.poses
        if kind == 'nan':
            p[-1].pose.position.x = float('nan')
        elif kind == 'long_step':
            for q in p[-2:]:
                q.pose.position.x += 5.0
        elif kind == 'zero_quaternion':
            p[2].pose.orientation.z = p[2].pose.orientation.w = 0.0
        elif kind == 'frame':
            msg.header.frame_id = 'odom'
        elif kind == 'stale':
            msg.header.stamp = cv.time_msg(max(self.plan_stamp - 10**9, 0))
        elif kind == 'same_time':
            p[-1].header.stamp = p[-2].header.stamp
        elif kind == 'moves_support':
            for q in p:
                q.pose.position.y += 0.05
        elif kind == 'empty':
            msg.poses = []

    # -- the robot ----------------------------------------------------------------------------

    def advance_to(self, t: float, tracking: bool = True) -> None:
        """Integrate the robot to time t along the last reference's points (pushes due on
        the way); while it is ``tracking`` and within those points, its ZMP is checked against
        its own polygons at every step (not past the last point, where it holds its
        acceleration: that is its own controller's part)."""
        dt = t - self.sim.t
        if dt <= 0.0:
            return
        if self.held:  # its own controller holds it at rest
            self.sim.t = t
            self.fig.robot_held_ms += round(dt * 1e3)
            return

        def check(ts: float, state: np.ndarray) -> None:
            z = state[0] - self.lip.zeta * state[2]
            phase = self.schedule.phase_at(ts)
            m = float(phase.polygon.margin(z))
            if m < self.fig.worst_zmp_margin:
                self.fig.worst_zmp_margin = m
                self.fig.worst_zmp_at = (f'{ts:.3f} s on {phase.label}, ZMP '
                                         f'({z[0]:.3f}, {z[1]:.3f}), jerk '
                                         f'{self.robot.jerk.round(1)}')

        self.robot.advance(t, on_step=check if tracking else None)

    def on_reference(self, msg) -> None:
        from ..core.viability import capture_point
        from ..ros import conversions as cv
        if not self.started:
            return
        self.fig.references += 1
        pts = msg.points
        values = [v for p in pts for v in (p.transforms[0].translation.x,
                                           p.transforms[0].translation.y,
                                           p.velocities[0].linear.x, p.velocities[0].linear.y)]
        if not all(math.isfinite(v) for v in values):
            self.fig.non_finite_outputs += 1
            return
        stamp, offset, ref = cv.reference_from_msg(msg)
        t = (stamp - self.epoch_ns) * 1e-9
        if self.held:  # references again: the robot follows them from where it stands
            self.advance_to(t)
            self.held = False
            self.on_time = False
        # its ZMP is judged while it follows a reference it could reach (not while its
        # saturated tracking catches up)
        self.advance_to(t, tracking=self.on_time)
        # the points from now on: a late reference is followed from where the robot is
        saturated = self.robot.take(
            t + 1e-9 * np.array([cv.duration_ns(p.time_from_start) for p in pts]),
            np.array([(p.accelerations[0].linear.x, p.accelerations[0].linear.y)
                      for p in pts]))
        self.fig.jerk_limited += saturated
        self.on_time = not saturated
        self.fig.references_on_time += self.on_time
        self.last_ref = time.monotonic()
        # the reference's capture point at its time, in the region of the robot's footsteps
        h = pts[0].transforms[0].translation.z
        omega = math.sqrt(self.lip.gravity / h) if h > 0 else self.lip.omega
        tr = t + offset * 1e-9
        xi = capture_point(ref, omega)[None]
        m = float(self.region.margins(np.array([tr]), xi)[0])
        if self.previous is not None and time.monotonic() < self.previous[1]:
            # just after a supervisor's reset the node may still be on the plan before it
            m = max(m, float(self.previous[0].margins(np.array([tr]), xi)[0]))
        self.fig.worst_capture_margin = min(self.fig.worst_capture_margin, m)
        if m < -self.args.viability_tolerance:
            self.fig.viability_violations += 1
            self.events.append((t, f'published capture point {-m * 1e3:.1f} mm outside'))
        z = ref[0] - (h / self.lip.gravity) * ref[2]  # the reference's own ZMP
        zm = float(self.schedule.phase_at(tr).polygon.margin(z))
        if zm < self.fig.worst_reference_zmp_margin:
            self.fig.worst_reference_zmp_margin = zm
            self.fig.worst_reference_at = (f'{tr:.3f} s, acceleration {ref[2].round(2)}, '
                                           f'plant acceleration {self.sim.state[2].round(2)}')
        self.fig.largest_reference_acceleration = max(
            self.fig.largest_reference_acceleration, float(np.abs(ref[2]).max()))
        self.publish_state(stamp)
        self.maybe_push(t)

    def on_zmp(self, msg) -> None:
        if not (math.isfinite(msg.point.x) and math.isfinite(msg.point.y)):
            self.fig.non_finite_outputs += 1

    def on_robot_timer(self) -> None:
        """References late by two periods or more: the robot goes on along the last one's
        points and reports its state, as its estimator would. No reference for 0.1 s: the
        robot's own controller holds it at rest, and it goes on reporting its state (the
        node needs one to resume)."""
        now = self.now()
        if self.last_ref is not None and time.monotonic() - self.last_ref < 0.1:
            if not self.held and now - self.sim.t >= ROBOT_STATE_EVERY:
                self.advance_to(now, tracking=self.on_time)
                self.publish_state(self.stamp(now))
            return
        self.advance_to(now, tracking=False)
        if not self.held:
            self.held = True
            self.sim.state[1:] = 0.0
        self.publish_state(self.stamp(now))

    def publish_state(self, stamp_ns: int) -> None:
        from ..ros import conversions as cv
        state = self.sim.measure()
        if self.noise is not None:  # an estimator's white noise (--state-noise)
            state = state + self.noise_rng.standard_normal((3, 2)) * self.noise
        height, frame, points = self.lip.com_height, 'world', 1
        bad = self.rng.random() < self.args.bad_share
        if bad:
            kind = self.rng.choice(['nan', 'two_points', 'frame', 'far', 'height', 'future'])
            if kind == 'nan':
                state = state.copy()
                state[1, 0] = float('nan')
            elif kind == 'two_points':
                points = 2
            elif kind == 'frame':
                frame = 'odom'
            elif kind == 'far':
                state = state.copy()
                state[0, 1] += 1.0
            elif kind == 'height':
                height = 0.3
            elif kind == 'future':
                stamp_ns += 10**9
            self.fig.bad_states_sent += 1
        self.state_pub.publish(cv.trajectory_cdr(
            stamp_ns, frame, 'com', height, [(0, state)] * points,
            accelerations=not self.args.no_acceleration))
        self.fig.states_sent += 1

    def maybe_push(self, t: float) -> None:
        if t < self.next_push or self.held:
            return
        v = self.rng.uniform(0.02, self.args.push_max) * self.rng.choice((-1.0, 1.0))
        self.sim.state[1, 1] += v
        self.fig.pushes += 1
        self.fig.largest_push = max(self.fig.largest_push, abs(v))
        self.events.append((t, f'push {v:+.3f} m/s'))
        self.next_push = t + self.rng.uniform(4.0, 12.0)

    # -- the node's outputs ---------------------------------------------------------------------

    def on_record(self, msg) -> None:
        from ..ros import conversions as cv
        r = cv.record_from_msg(msg)
        f = self.fig
        f.ticks += 1
        if self.flooding is not None and self.flooding.is_set():
            f.flood_deadline_misses += r.get('deadline_miss', 0.0) == 1.0
        f.deadline_misses += r.get('deadline_miss', 0.0) == 1.0
        f.fallback_ticks += r.get('fallback', 0.0) == 1.0
        f.capped_ticks += r.get('status', 0.0) in (1.0, 2.0)
        f.recovery_ticks += r.get('control_mode', 0.0) == 1.0
        holding = r.get('safety', 0.0) == 1.0
        f.hold_ticks += holding
        now = time.monotonic()
        if holding and self.holding_since is None:
            self.holding_since = now
            self.events.append((self.now(), 'the node holds'))
        elif not holding:
            self.holding_since = None

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name.startswith(f'/{NODE}'):
                values = {kv.key: kv.value for kv in status.values}
                if self.flooding is not None and self.flooding.is_set() and values.get(
                        'ticks', 'n/a').isdigit():  # the node's own count, per report
                    self.fig.flood_ticks += int(values['ticks'])
                    self.fig.flood_reports += 1
                self.fig.diagnostics = values
                self.fig.diagnostics['level'] = int.from_bytes(status.level, 'little') if \
                    isinstance(status.level, bytes) else int(status.level)
                self.fig.diagnostics['message'] = status.message

    # -- the operators --------------------------------------------------------------------------

    def operators(self) -> None:
        now = self.now()
        if self.args.no_operators:  # only the supervisor
            if self.holding_since is not None and time.monotonic() - self.holding_since > 0.3:
                self.supervise()
            return
        if now >= self.next_param:
            self.change_parameter()
            self.next_param = now + self.rng.uniform(5.0, 15.0)
        if self.reactivate_at is not None and now >= self.reactivate_at:
            self.transition('activate')
            self.reactivate_at = None
        elif now >= self.next_cycle:
            self.transition('deactivate')
            self.fig.lifecycle_cycles += 1
            self.reactivate_at = now + self.rng.uniform(0.2, 1.0)
            self.next_cycle = now + self.rng.uniform(45.0, 75.0)
        if self.holding_since is not None and time.monotonic() - self.holding_since > 0.3:
            self.supervise()

    def change_parameter(self) -> None:
        from rclpy.parameter import Parameter
        valid = [('alpha', 8.0), ('alpha', 10.0), ('alpha', 12), ('beta', 1.5), ('beta', 2.0),
                 ('reference_preview_points', 6), ('reference_preview_points', 8),
                 ('state_timeout', 0.04), ('state_timeout', 0.05), ('com_height', 0.82),
                 ('com_height', 0.814), ('time_budget', 0.004), ('time_budget', 0.0)]
        invalid = [('alpha', -1.0), ('variable_horizon', 2), ('com_height', 9.0),
                   ('double_support_duration', 0.9), ('solver', 'cplex'),
                   ('sub_intervals', 3)]
        is_valid = self.rng.random() < 0.6
        name, value = self.rng.choice(valid if is_valid else invalid)
        self.fig.parameter_changes += 1
        self.fig.invalid_changes_sent += not is_valid
        request = self.SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg()])
        future = self.params.call_async(request)

        def done(fut) -> None:
            res = fut.result()
            if res is not None and not res.results[0].successful:
                self.fig.parameter_refused += 1

        future.add_done_callback(done)

    def transition(self, label: str) -> None:
        from lifecycle_msgs.msg import Transition
        self.lifecycle.call_async(self.ChangeState.Request(transition=Transition(label=label)))
        self.events.append((self.now(), label))

    def supervise(self) -> None:
        """The node has held for 0.3 s: catch the robot at rest in double support on its
        feet, and send a plan re-timed from that stance."""
        now = self.now()
        phase = self.schedule.phase_at(now)
        i = max(phase.step, 1)
        stance = (tuple(self.plan[i - 1, :3]), tuple(self.plan[i, :3]))
        rest = int(len(self.plan) - i) + 2
        self.previous = (self.region, time.monotonic() + 2.0)
        self.plan = walk_from(stance, now, max(rest, 20))
        self._schedule()
        self.sim.state[:] = 0.0
        self.sim.state[0] = self.schedule.phases[0].reference
        self.sim.t = now
        self.held = True
        self.fig.supervisor_resets += 1
        self.holding_since = None
        self.events.append((now, 'supervisor: robot caught at rest, plan re-timed'))
        self.renew(bad=False)


def flood(plan: bytes, seconds: float, active, plan_rate: float = 1000.0,
          state_rate: float = 5000.0) -> None:  # pragma: no cover - runs in its own process
    """From a process of its own: publish, for ``seconds``, a valid plan (``plan``, serialized:
    a continuation the node takes in, one per tick) at ``plan_rate`` and states in a wrong
    frame (refused) at ``state_rate``; ``active`` is set while it does."""
    import rclpy

    from ..ros import conversions as cv
    from ..ros import interface as io
    rclpy.init()
    node = rclpy.create_node('soak_flood')
    plans = node.create_publisher(io.FOOTSTEP_PLAN.type, io.FOOTSTEP_PLAN.name,
                                  io.FOOTSTEP_PLAN.qos)
    states = node.create_publisher(io.COM_STATE.type, io.COM_STATE.name, io.COM_STATE.qos)
    state = cv.trajectory_cdr(node.get_clock().now().nanoseconds, 'flood', 'com', 0.814,
                              [(0, np.zeros((3, 2)))])
    time.sleep(2.0)  # discovery
    per = max(1, round(state_rate / plan_rate))
    active.set()
    start, n = time.monotonic(), 0
    while time.monotonic() - start < seconds:
        plans.publish(plan)
        for _ in range(per):
            states.publish(state)
        n += 1
        lag = start + n / plan_rate - time.monotonic()
        if lag > 0:
            time.sleep(lag)
    active.clear()
    print(f'flood: {n} plans, {n * per} states in {time.monotonic() - start:.1f} s')
    node.destroy_node()
    rclpy.try_shutdown()


def _path(rows: np.ndarray, frame: str, stamp: int, epoch_ns: int):
    """The Path of rows [x, y, yaw, t] whose times are seconds after ``epoch_ns``."""
    from ..core.footsteps import Footstep, FootstepPlan
    from ..ros import conversions as cv
    return cv.path_from_plan(FootstepPlan([Footstep(*r) for r in rows.tolist()]), epoch_ns,
                             frame, stamp)


def _node_in_process(ctx):
    """The node in this process (``--in-process``), configured and active."""
    from ..ros.node import WalkingPatternGenerator
    node = WalkingPatternGenerator(context=ctx)
    if not node.start():
        raise RuntimeError('the node did not start')
    return node


def run(args: argparse.Namespace) -> dict:
    """Start the node, drive it for ``args.duration`` s, stop it; the figures."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(args.domain))
    os.environ.update({k: env[k] for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                           'ROS_DOMAIN_ID')})
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from ..core.config import default_params_file

    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    busy = BusyLoops(args.busy).start()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    log = open(out / 'node.log', 'w', encoding='utf-8')
    if args.in_process:  # the smoke test's way: one process, one context (no discovery)
        proc, node = None, _node_in_process(ctx)
    else:
        script = Path(sys.executable).parent / NODE
        cmd = [str(script), '--ros-args', '--params-file',
               str(args.params_file or default_params_file())]
        proc, node = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env), None
    pid = proc.pid if proc is not None else os.getpid()

    def running() -> bool:
        return proc.poll() is None if proc is not None else ctx.ok()

    started = time.monotonic()
    rss = {}
    samples: list[tuple[float, int]] = []  # (s since the start, VmRSS [kB])
    next_rss = started + args.warmup
    rc = 0
    try:
        driver = Driver(args, ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(driver.node)
        if node is not None:
            executor.add_node(node)
        while running() and not driver.fig.diagnostics:  # the node is up
            executor.spin_once(timeout_sec=0.05)
        driver.start()
        end = started + args.duration
        flood_at = started + args.warmup if args.flood else math.inf
        flooder = None
        while time.monotonic() < end and running():
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() >= flood_at and driver.last_plan is not None:
                from rclpy.serialization import serialize_message
                flood_at = math.inf
                driver.flooding = multiprocessing.Event()
                flooder = multiprocessing.Process(target=flood, args=(
                    serialize_message(driver.last_plan), args.flood, driver.flooding))
                flooder.start()
            if time.monotonic() >= next_rss:  # every 10 s from the warm-up on
                samples.append((time.monotonic() - started, rss_kb(pid)))
                next_rss += RSS_EVERY
        if flooder is not None:
            flooder.join(timeout=30)
            driver.fig.flood_seconds = args.flood
        rss['end'] = rss_kb(pid) if running() else 0
        if samples:
            rss['start'] = samples[0][1]
            rss['half'] = min(samples, key=lambda s: abs(s[0] - (args.warmup + end - started)
                                                         / 2.0))
        alive = running()
        fig = driver.fig
        events = driver.events
        executor.shutdown()
        driver.node.destroy_node()
        if node is not None:
            log.write(f'callback errors: {node.stats.callback_errors}\n')
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        busy.stop()
        if proc is not None:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                rc = proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                rc = proc.wait()
        log.close()
    text = (out / 'node.log').read_text(encoding='utf-8', errors='replace')
    d = fig.diagnostics
    return {
        'duration_s': args.duration, 'busy': args.busy, 'seed': args.seed,
        'machine': f'{platform.machine()}, {os.cpu_count()} cores, Python '
                   f'{platform.python_version()}',
        'node_alive_at_end': alive, 'node_exit_code': rc,
        'ticks': fig.ticks, 'expected_ticks': round(args.duration * 200),
        'ticks_node': d.get('ticks total', 'n/a'),
        'deadline_misses_node': d.get('deadline misses total', 'n/a'),
        'deadline_misses': fig.deadline_misses,
        'references': fig.references, 'non_finite_outputs': fig.non_finite_outputs,
        'published_share': fig.references / max(round(args.duration * 200), 1),
        'state_noise': args.state_noise or 'none', 'accelerations': not args.no_acceleration,
        'operators': not args.no_operators,
        'viability_violations_published': fig.viability_violations,
        'worst_capture_margin_mm': fig.worst_capture_margin * 1e3,
        'worst_zmp_margin_mm': fig.worst_zmp_margin * 1e3, 'worst_zmp_at': fig.worst_zmp_at,
        'worst_reference_zmp_margin_mm': fig.worst_reference_zmp_margin * 1e3,
        'worst_reference_at': fig.worst_reference_at,
        'largest_reference_acceleration': fig.largest_reference_acceleration,
        'robot_jerk_limited': fig.jerk_limited,
        'references_on_time': fig.references_on_time,
        'flood': {'seconds': fig.flood_seconds, 'ticks': fig.flood_ticks,
                  'tick_rate_hz': fig.flood_ticks / fig.flood_reports if fig.flood_reports
                  else 0.0, 'deadline_misses': fig.flood_deadline_misses},
        'hold_ticks': fig.hold_ticks, 'recovery_ticks': fig.recovery_ticks,
        'fallback_ticks': fig.fallback_ticks, 'capped_ticks': fig.capped_ticks,
        'supervisor_resets': fig.supervisor_resets,
        'robot_held_s': fig.robot_held_ms * 1e-3,
        'plans_sent': fig.plans_sent, 'bad_plans_sent': fig.bad_plans_sent,
        'states_sent': fig.states_sent, 'bad_states_sent': fig.bad_states_sent,
        'parameter_changes': fig.parameter_changes,
        'invalid_changes_sent': fig.invalid_changes_sent,
        'parameter_refused': fig.parameter_refused,
        'refused_inputs_node': d.get('refused inputs total', 'n/a'),
        'callback_errors_node': d.get('callback errors total', 'n/a'),
        'pushes': fig.pushes, 'largest_push_m_s': fig.largest_push,
        'lifecycle_cycles': fig.lifecycle_cycles,
        'rss_start_mib': rss.get('start', 0) / 1024, 'rss_end_mib': rss.get('end', 0) / 1024,
        'rss_half_s': rss['half'][0] if 'half' in rss else 0.0,
        'rss_half_mib': rss['half'][1] / 1024 if 'half' in rss else 0.0,
        'rss_samples_mib': [(round(t, 1), kb / 1024) for t, kb in samples],
        'tracebacks_in_log': text.count('Traceback'),
        'events': [f'{t:.3f} {e}' for t, e in events],
    }


def summary(r: dict) -> str:
    rows = [
        ('run', f'{r["duration_s"]:g} s, {load_name(r["busy"])}, seed {r["seed"]}; '
                f'{r["machine"]}'),
        ('node', f'alive at the end: {r["node_alive_at_end"]}, exit code {r["node_exit_code"]}'
                 f', tracebacks in its log: {r["tracebacks_in_log"]}'),
        ('ticks', f'{r["ticks_node"]} by the node\'s count ({r["ticks"]} records received '
                  f'here) of {r["expected_ticks"]} control instants; deadline misses '
                  f'{r["deadline_misses_node"]}'),
        ('state sent', f'noise sigma {r["state_noise"]}, '
                       f'{"with" if r["accelerations"] else "without"} accelerations; '
                       f'operators {"on" if r["operators"] else "off"}'),
        ('references published', f'{r["references"]} ({100 * r["published_share"]:.1f}% of the '
                                 'control instants)'),
        ('non-finite outputs', str(r['non_finite_outputs'])),
        ('viability violations published', f'{r["viability_violations_published"]} (worst '
         f'capture-point margin {r["worst_capture_margin_mm"]:.1f} mm)'),
        ('worst ZMP margin of the robot', f'{r["worst_zmp_margin_mm"]:.2f} mm while it tracked '
         f'references on time ({r["references_on_time"]} of {r["references"]}); of the '
         f'published references themselves: {r["worst_reference_zmp_margin_mm"]:.2f} mm; '
         f'largest reference acceleration {r["largest_reference_acceleration"]:.2f} m/s^2; '
         f'robot jerk saturated on {r["robot_jerk_limited"]} references'),
        ('holding / recovery / fallback / capped ticks', f'{r["hold_ticks"]} / '
         f'{r["recovery_ticks"]} / {r["fallback_ticks"]} / {r["capped_ticks"]}; supervisor '
         f'resets {r["supervisor_resets"]}'),
        ('inputs', f'{r["plans_sent"]} plans ({r["bad_plans_sent"]} bad), {r["states_sent"]} '
                   f'states ({r["bad_states_sent"]} bad); refused by the node: '
                   f'{r["refused_inputs_node"]}'),
        ('parameters', f'{r["parameter_changes"]} changes ({r["invalid_changes_sent"]} '
                       f'invalid), {r["parameter_refused"]} refused'),
        ('pushes', f'{r["pushes"]}, largest {r["largest_push_m_s"]:.3f} m/s'),
        ('lifecycle', f'{r["lifecycle_cycles"]} deactivate/activate'),
        ('flood', (f'{r["flood"]["seconds"]:g} s of plans at 1 kHz and bad states at 5 kHz: '
                   f'the node ticked at {r["flood"]["tick_rate_hz"]:.1f} Hz (its own reports), '
                   f'{r["flood"]["deadline_misses"]} deadline misses')
         if r['flood']['seconds'] else 'none'),
        ('callback errors', str(r['callback_errors_node'])),
        ('resident memory', f'{r["rss_start_mib"]:.1f} MiB after warm-up, '
                            f'{r["rss_half_mib"]:.1f} MiB at {r["rss_half_s"]:.0f} s, '
                            f'{r["rss_end_mib"]:.1f} MiB at the end (the second half: '
                            f'{r["rss_end_mib"] - r["rss_half_mib"]:+.1f} MiB)'),
    ]
    return '\n'.join(['| figure | value |', '|---|---|'] +
                     [f'| {a} | {b} |' for a, b in rows]) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='lmpc-walking-soak', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--duration', type=float, default=600.0, help='[s] (default 600)')
    parser.add_argument('--warmup', type=float, default=10.0,
                        help='[s] memory is first read after this')
    parser.add_argument('--renew', type=float, default=3.0, help='[s] plan renewal period')
    parser.add_argument('--push-max', type=float, default=0.1, help='[m/s] largest push')
    parser.add_argument('--bad-share', type=float, default=0.02,
                        help='share of bad plans and states')
    parser.add_argument('--viability-tolerance', type=float, default=2e-3,
                        help="[m] a published capture point this far outside counts (the "
                             "node's own check allows 1 mm)")
    parser.add_argument('--busy', type=int, nargs='?', const=1, default=0, metavar='N',
                        help='busy-loop processes beside the node (no N: 1, the other core '
                             'busy; 2: both cores overloaded)')
    parser.add_argument('--flood', type=float, default=0.0,
                        help='[s] of plans at 1 kHz and bad states at 5 kHz, after the warm-up')
    parser.add_argument('--state-noise', default='', metavar='SP,SV,SA',
                        help='white noise on the state sent: sigma of position [m], velocity '
                        '[m/s], acceleration [m/s^2] (issue 20: 0.003,0.02,0.3)')
    parser.add_argument('--no-acceleration', action='store_true',
                        help='send com_state without accelerations (many estimators do)')
    parser.add_argument('--no-operators', action='store_true',
                        help='no parameter changes and no lifecycle cycles (the supervisor '
                        'stays)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--domain', type=int, default=42,
                        help='ROS_DOMAIN_ID when the environment sets none')
    parser.add_argument('--params-file', type=Path, default=None)
    parser.add_argument('--in-process', action='store_true',
                        help='the node in this process (the smoke test: no discovery needed)')
    parser.add_argument('--out', type=Path, default=Path('out/soak'))
    parser.add_argument('--json', type=Path, default=None)
    args = parser.parse_args(argv)
    result = run(args)
    print(summary(result), end='')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
    ok = (result['non_finite_outputs'] == 0 and result['viability_violations_published'] == 0
          and result['node_alive_at_end'] and result['tracebacks_in_log'] == 0)
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
