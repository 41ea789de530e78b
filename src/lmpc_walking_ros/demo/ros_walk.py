"""The ROS main job: the real node, a simulated robot and a plan publisher in one process, on
simulated time stepped faster than real time, recorded into an MCAP bag, then drawn.

Each control period: the robot publishes ``com_state`` (its 1 ms LIP at that instant); the
clock steps to the control instant and the node's timer ticks (newest state -> QP ->
``com_reference``); the robot takes the jerk that reaches the reference acceleration and
integrates 1 ms steps (with the push) up to the next instant. The driver spins the executor
until each of these has happened, so the run does not depend on wall-clock timing.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import Twist
from matplotlib.figure import Figure
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from ..core.footsteps import Footstep, SupportSchedule, initial_state
from ..core.plans import default_plan
from ..core.simulation import REST_WAIT, Push, at_rest, lateral_push, rest_summary
from ..core.velocity_planner import Command, Stride
from ..ros import conversions as cv
from ..ros import interface as io
from ..ros.bag import BagRecorder, bag_counts, read_bag
from ..ros.node import WalkingPatternGenerator
from ..ros.plan_publisher import PlanPublisher
from ..ros.share import params_file as shipped_params_file
from ..ros.sim_robot import SimulatedRobot
from ..ros.velocity_planner import SPECS as PLANNER_SPECS
from ..ros.velocity_planner import VelocityFootstepPlanner

START_NS = 1 * cv.NS  # simulated ROS time of the plan's t = 0
COMMAND_PERIOD = 0.1  # [s] between two cmd_vel messages of a commands script
MAX_SPINS = 5000


@dataclass
class Run:
    """What the demo produced."""

    schedule: SupportSchedule
    t: np.ndarray  # every 1 ms [s after the plan start]
    com: np.ndarray
    speed: np.ndarray  # CoM velocity
    zmp: np.ndarray
    margin: np.ndarray
    push: Push | None
    preview: tuple[np.ndarray, np.ndarray] | None
    records: list[dict[str, float]]
    counts: dict[str, int]
    wall: float
    simulated: float
    bag: Path
    walked: list[Footstep] | None = None  # with commands: every footstep of the walk
    strides: list[tuple[float, Stride]] = field(default_factory=list)  # commands as met
    refused: int = 0  # inputs the node refused (plans among them)


CLOCK_QOS = QoSProfile(depth=10)
# the bag: every topic of the node (interface.py), and /clock
TOPICS = tuple((t.absolute, t.type, t.qos) for t in io.TOPICS) + (('/clock', Clock, CLOCK_QOS),)


def run(out: Path, params_file: Path | None = None, duration: float | None = None,
        push_time: float = 4.7, push_speed: float = 0.1, preview_at: float = 3.0,
        solver: str | None = None, commands: Sequence[tuple[float, Command]] | None = None,
        overrides: dict | None = None) -> Run:
    """Walk the default plan through the node (or, with ``commands``, the velocity footstep
    planner's plans); write the bag into ``out/bag``.

    Parameters
    ----------
    out : Path
        Output directory (the bag goes to ``out/bag``, replaced if it exists).
    params_file : Path, optional
        The node's parameters file (default: ``config/hrp2.yaml``).
    duration : float, optional
        Simulated seconds (default: until the robot is at rest on the final stance,
        ``core.simulation.at_rest``, at most ``REST_WAIT`` s after the last touchdown).
    push_time, push_speed : float
        The lateral push [s], [m/s]; ``push_time < 0`` for none.
    preview_at : float
        The first window starting at or after this time [s] is kept for the top view.
    solver : str, optional
        Overrides the file's ``solver``.
    commands : sequence of (time [s], Command), optional
        A cmd_vel script: from each time on, that command, published on ``cmd_vel`` every
        ``COMMAND_PERIOD`` to the ``velocity_footstep_planner`` node (on the same simulated
        time, its update called once per control period), whose plans the node walks; the
        run goes on until the robot is at rest after the last command (or ``duration``).
    overrides : dict, optional
        Parameters of the generator (and the planner) over the file's.
    """
    params_file = params_file or shipped_params_file()
    bag = out / 'bag'
    if bag.exists():
        for f in bag.iterdir():
            f.unlink()
        bag.rmdir()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    sim = [Parameter('use_sim_time', value=True)]
    nodes = []
    try:
        given = dict(overrides or {}) | ({'solver': solver} if solver else {})
        cli = ['--ros-args', '--params-file', str(params_file)]
        node = WalkingPatternGenerator(
            context=ctx, cli_args=cli,
            parameter_overrides=sim + [Parameter(k, value=v) for k, v in given.items()])
        # only the node under test follows /clock; the others are stepped by this driver
        sim_now = [START_NS]
        # (the helpers need no parameter services: fewer entities, cheaper executor waits)
        lean = {'context': ctx, 'start_parameter_services': False}
        driver = rclpy.create_node('sim_clock', **lean)
        topics = TOPICS + ((io.CMD_VEL.absolute, io.CMD_VEL.type, io.CMD_VEL.qos),) * bool(
            commands)
        recorder = BagRecorder(bag, topics, now_ns=lambda: sim_now[0], **lean)
        if commands:  # the planner follows /clock too; its update is called by this driver
            planner = VelocityFootstepPlanner(
                context=ctx, cli_args=cli, start_parameter_services=False,
                parameter_overrides=sim + [Parameter('update_rate', value=0.0)] + [
                    Parameter(k, value=v) for k, v in given.items() if k in PLANNER_SPECS])
            cmd_pub = driver.create_publisher(io.CMD_VEL.type, io.CMD_VEL.name, io.CMD_VEL.qos)
        else:
            planner = PlanPublisher(**lean)
        nodes = [node, planner, driver, recorder]
        clock = driver.create_publisher(Clock, '/clock', CLOCK_QOS,
                                        event_callbacks=io.QUIET_PUBLISHER)
        executor = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            executor.add_node(n)

        def spin_until(cond) -> None:
            for _ in range(MAX_SPINS):
                if cond():
                    return
                executor.spin_once(timeout_sec=0.05)
            raise RuntimeError('the demo stalled (a node did not answer)')

        def set_clock(ns: int) -> None:
            sim_now[0] = ns
            clock.publish(Clock(clock=cv.time_msg(ns)))
            spin_until(lambda: node.get_clock().now().nanoseconds == ns and (
                not commands or planner.get_clock().now().nanoseconds == ns))

        def planner_update() -> None:
            n = planner.published
            planner.update()
            if planner.published > n:  # a plan: the node has it before the next tick
                spin_until(lambda: node.received[io.FOOTSTEP_PLAN.name] >= planner.published)

        set_clock(START_NS)
        if commands:
            planner.update()  # its standing plan (latched)
            plan = planner.planner.plan
        else:
            plan = default_plan(node.engine.params.timing if node.engine else None)
            planner.publish_plan(plan, START_NS, stamp_ns=START_NS)
        if not node.start():
            raise RuntimeError('the node did not start (see its log)')
        spin_until(lambda: node.received[io.FOOTSTEP_PLAN.name] > 0)
        schedule = node.engine.controller(plan).schedule
        push = lateral_push(schedule, push_time, push_speed) if push_time >= 0 else None
        robot = SimulatedRobot(node.engine.params.lip, initial_state(schedule),
                               t0_ns=START_NS, pushes=[push] if push else [], **lean)
        nodes.append(robot)
        executor.add_node(robot)
        period = node.engine.control_period_ns
        steps = period // robot.dt_ns
        end = commands[-1][0] if commands else plan.last_touchdown  # then wait for the rest
        total = duration if duration is not None else end + REST_WAIT
        ticks = round(total * 1e9 / period)
        log_t, log_state = [0.0], [robot.state.copy()]
        preview = None
        schedules: list[tuple[float, SupportSchedule]] = []  # (from [s], the schedule in use)
        strides: list[tuple[float, Stride]] = []
        every = round(COMMAND_PERIOD * 1e9 / period)
        started = time.perf_counter()
        for k in range(1, ticks + 1):
            for _ in range(steps):
                robot.advance()
                log_t.append((robot.now_ns - START_NS) * 1e-9)
                log_state.append(robot.state.copy())
            instant = START_NS + k * period
            n = node.received[io.COM_STATE.name]
            robot.publish_state()
            spin_until(lambda n=n: node.received[io.COM_STATE.name] > n)
            if commands:  # cmd_vel (as a teleop would), then the planner on the last instant
                t_prev = (instant - period - START_NS) * 1e-9
                if (k - 1) % every == 0:
                    cmd = [c for t0, c in commands if t0 <= t_prev]
                    cmd = cmd[-1] if cmd else Command()
                    received = planner.received
                    msg = Twist()
                    msg.linear.x, msg.linear.y, msg.angular.z = cmd.vx, cmd.vy, cmd.wz
                    cmd_pub.publish(msg)
                    spin_until(lambda r=received: planner.received > r)
                planner_update()
                if planner.last_stride is not None:
                    strides.append((t_prev, planner.last_stride))
            set_clock(instant)
            spin_until(lambda i=instant: node.last_tick_ns == i
                       and robot.last_reference_ns == i)
            if not schedules or node.controller.schedule is not schedules[-1][1]:
                schedules.append(((instant - period - START_NS) * 1e-9, node.controller.schedule))
            step = node.last_step
            if preview is None and step is not None and step.t0 >= preview_at:
                preview = (step.com.copy(), step.zmp.copy())
            if duration is None and log_t[-1] > end and at_rest(
                    node.controller.schedule, log_t[-1], robot.state):
                ticks = k
                break
        spin_until(lambda: all(recorder.counts[t.absolute] >= node.stats.ticks for t in (
            io.SOLVER_RECORD, io.COM_REFERENCE, io.FOOT_REFERENCES, io.SUPPORT_STATE)))
        wall = time.perf_counter() - started
        schedule = node.controller.schedule
        zeta = node.engine.params.lip.zeta
        walked = planner.planner.footsteps() if commands else None
        refused = node.stats.refused
    finally:
        for n in nodes:
            if isinstance(n, BagRecorder):
                n.close()
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
    states = np.array(log_state)
    t = np.array(log_t)
    com, zmp = states[:, 0], states[:, 0] - zeta * states[:, 2]
    starts = np.array([t0 for t0, _ in schedules])  # the schedule in use at each robot step
    at = np.maximum(np.searchsorted(starts, t - 1e-9, side='right') - 1, 0)
    margin = np.array([schedules[j][1].sole_margin(ti, z)
                       for j, ti, z in zip(at, t, zmp, strict=True)])
    records = [cv.record_from_msg(m) for _, _, m in
               read_bag(bag, {io.SOLVER_RECORD.absolute: io.SOLVER_RECORD.type})]
    return Run(schedule=schedule, t=t, com=com, speed=states[:, 1], zmp=zmp, margin=margin,
               push=push, preview=preview, records=records, counts=bag_counts(bag), wall=wall,
               simulated=ticks * period * 1e-9, bag=bag, walked=walked, strides=strides,
               refused=refused)


# the record's timing fields in the order a tick spends them (loop/record.TIMING_FIELDS)
TICK_PARTS = (('state_read_time', 'state read'), ('window_time', 'window construction'),
              ('solve_time', 'solve'), ('loop_time', 'loop (references, checks)'),
              ('publish_time', 'publish'), ('prepare_time', "next window's rows, warm start"),
              ('gc_time', 'garbage collection'))


def per_tick_figure(records: list[dict[str, float]], period: float) -> Figure:
    """Solve time and tick compute per tick, against the control period; below, where each
    tick's time went (the record's timing fields, stacked; the last two after the publish)."""
    import matplotlib.pyplot as plt

    t = np.array([r['t'] for r in records])
    fig, (ax, parts) = plt.subplots(2, 1, figsize=(11, 7), sharex=True,
                                    constrained_layout=True)
    ax.plot(t, np.array([r['compute'] for r in records]) * 1e3, lw=0.8, color='0.5',
            label='tick compute (state read -> references published)')
    ax.plot(t, np.array([r['solve_time'] for r in records]) * 1e3, lw=0.9, color='tab:blue',
            label='solve time')
    ax.axhline(period * 1e3, color='tab:red', lw=0.8, label='control period (deadline)')
    ax.set_ylabel('[ms]')
    ax.grid(alpha=0.3)
    ax.legend(loc='upper right', fontsize=8)
    ax.set_title("Solve time and tick compute per tick (from the bag's /solver_record)")
    known = [(k, label) for k, label in TICK_PARTS if records and k in records[0]]
    if known:  # the mean of each part over bins of ticks (single ticks are too many to read)
        size = max(1, len(t) // 300)
        n = len(t) // size * size

        def binned(a: np.ndarray) -> np.ndarray:
            return a[:n].reshape(-1, size).mean(axis=1)

        parts.stackplot(binned(t), *[binned(np.array([r[k] for r in records])) * 1e3
                                     for k, _ in known],
                        labels=[label for _, label in known], lw=0.0)
    parts.set_xlabel('t [s]')
    parts.set_ylabel('[ms]')
    parts.grid(alpha=0.3)
    parts.legend(loc='upper right', fontsize=8, ncols=2)
    parts.set_title("Where the ticks' time went (stacked means over bins of ticks; the last "
                    'two after the publish)')
    return fig


def active_set_figure(records: list[dict[str, float]]) -> Figure:
    """Active-set changes per tick: between consecutive windows, and inside the solver."""
    import matplotlib.pyplot as plt

    t = np.array([r['t'] for r in records])
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True, constrained_layout=True)
    axes[0].step(t, [r['active_set_delta'] for r in records], where='post', lw=0.9,
                 color='tab:purple', label='rows entering or leaving vs the previous window')
    axes[0].step(t, [r['active_set_changes'] for r in records], where='post', lw=0.9,
                 color='tab:orange', label="solver's own working-set changes")
    axes[0].set_ylabel('active-set changes')
    axes[0].legend(loc='upper right', fontsize=8)
    axes[1].step(t, [r['active_constraints'] for r in records], where='post', lw=0.9,
                 color='k')
    axes[1].set_ylabel('active constraints')
    axes[1].set_xlabel('t [s]')
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Active set per tick (from the bag's /solver_record)")
    return fig


def summary(r: Run, period: float) -> str:
    rec = r.records
    solve = np.array([x['solve_time'] for x in rec]) * 1e6
    comp = np.array([x['compute'] for x in rec]) * 1e6
    misses = int(sum(x['deadline_miss'] for x in rec))
    delta = [x['active_set_delta'] for x in rec]
    lines = [
        '# lmpc_walking_ros demo: the node on simulated time',
        '',
        f'- simulated {r.simulated:.2f} s in {r.wall:.1f} s of wall time '
        f'({r.simulated / r.wall:.1f}x real time); {len(rec)} ticks every '
        f'{period * 1e3:g} ms',
        f'- push: {r.push}' if r.push else '- push: none',
        '- ' + rest_summary(r.schedule, float(r.t[-1]),
                            np.array([r.com[-1], r.speed[-1], [0.0, 0.0]])),
        f'- worst ZMP margin over {len(r.t)} robot steps (1 ms): {r.margin.min() * 1e3:.3f} mm '
        '(negative = outside)',
        f'- solver status optimal on {sum(x["status"] == 0 for x in rec)} of {len(rec)} ticks; '
        f'fallback ticks: {int(sum(x["fallback"] for x in rec))}',
        f'- solve time median {np.median(solve):.0f} us, p99 {np.percentile(solve, 99):.0f} us, '
        f'max {solve.max():.0f} us',
        f'- tick compute median {np.median(comp):.0f} us, p99 {np.percentile(comp, 99):.0f} us, '
        f'max {comp.max():.0f} us; deadline misses: {misses}',
        f'- active-set delta per tick: median {np.median(delta):.0f}, max {max(delta):.0f}',
        f'- bag {r.bag}: ' + ', '.join(f'{k} {v}' for k, v in sorted(r.counts.items())),
    ]
    return '\n'.join(lines) + '\n'


def main(out: Path, params_file: Path | None, push_time: float, push_speed: float,
         duration: float | None = None, solver: str | None = None) -> int:
    """Run the ROS demo and write its pictures and summary into ``out``; 0 if the ZMP stayed
    inside the support polygons (within 1 mm)."""
    from . import plotting

    out.mkdir(parents=True, exist_ok=True)
    r = run(out, params_file, duration, push_time, push_speed, solver=solver)
    period = r.records[1]['t'] - r.records[0]['t'] if len(r.records) > 1 else 0.0
    pushes = []
    if r.push:
        i = int(np.searchsorted(r.t, r.push.time))
        pushes.append((r.com[min(i, len(r.com) - 1)], np.asarray(r.push.velocity)))
    figures = {
        'top_view.png': plotting.top_view(r.schedule, r.com, r.zmp,
                                          previews=[r.preview] if r.preview else [],
                                          pushes=pushes,
                                          title='Top view: the node walking the simulated '
                                                'robot (ROS, simulated time)'),
        'zmp.png': plotting.zmp_bounds(r.t, r.zmp, r.margin, r.schedule.phase_at),
        'solve_time.png': per_tick_figure(r.records, period),
        'active_set.png': active_set_figure(r.records),
    }
    for name, fig in figures.items():
        fig.savefig(out / name, dpi=110)
    text = summary(r, period)
    (out / 'summary.md').write_text(text)
    print(text, end='')
    print('pictures: ' + ', '.join(str(out / n) for n in figures))
    return 0 if r.margin.min() >= -1e-3 and len(r.records) > 0 else 1
