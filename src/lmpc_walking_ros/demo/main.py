"""The main job: walk the simulated robot on the default plan, with a push, and draw it.

    lmpc-walking-demo --out out          # through the ROS node, on simulated time (ros_walk.py)
    lmpc-walking-demo --core --out out   # the core alone, no ROS
    lmpc-walking-demo --cmd-vel          # a cmd_vel script through velocity_footstep_planner
                                         # and the node (cmd_vel.py), into out/cmd_vel
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..core.config import load_walking_params
from ..core.controller import RecedingHorizonController
from ..core.footsteps import SupportSchedule
from ..core.plans import default_plan
from ..core.simulation import (
    REST_WAIT,
    Push,
    WalkLog,
    at_rest,
    lateral_push,
    rest_summary,
    simulate,
)
from ..core.solvers import make_solver
from ..ros.share import params_file


def _rest(log: WalkLog, schedule: SupportSchedule) -> str:
    t, com = np.array(log.t[-2:]), np.array(log.com[-2:])
    state = np.array([com[-1], (com[-1] - com[-2]) / (t[-1] - t[-2]), [0.0, 0.0]])
    return rest_summary(schedule, float(t[-1]), state)


def summary(log: WalkLog, push: Push | None, schedule: SupportSchedule | None = None) -> str:
    times = np.array([s.solution.solve_time for s in log.steps]) * 1e6
    m = [s.qp.m for s in log.steps]
    active = [len(s.solution.active) for s in log.steps]
    lines = [
        '# lmpc_walking_ros demo walk',
        '',
        f'- ticks: {len(log.steps)} every {log.steps[0].interval * 1e3:g} ms, QP: '
        f'{log.steps[0].qp.n} variables, '
        f'{min(m)}-{max(m)} inequality rows',
        f'- push: {push}' if push else '- push: none',
        *([f'- {_rest(log, schedule)}'] if schedule is not None else []),
        f'- worst ZMP margin over {len(log.t)} simulation steps (1 ms): '
        f'{log.worst_margin * 1e3:.3f} mm (negative = outside)',
        f'- active constraints per window: median {np.median(active):.0f}, max {max(active)}',
        f'- solver {log.steps[0].solution.solver}: solve time median {np.median(times):.0f} us, '
        f'p99 {np.percentile(times, 99):.0f} us, max {times.max():.0f} us',
    ]
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory (default: out, with --cmd-vel out/cmd_vel)')
    parser.add_argument('--params-file', type=Path, default=None,
                        help='ROS 2 parameters file (default: config/hrp2.yaml)')
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument('--core', action='store_true',
                      help='the core alone (no ROS): the closed loop of core.simulation')
    mode.add_argument('--cmd-vel', action='store_true',
                      help='a scripted cmd_vel (forward, clamped, turning, sideways, stop) '
                           'through the velocity_footstep_planner node and the generator')
    parser.add_argument('--solver', default=None,
                        help="QP backend (default: the parameters file's solver; --core: "
                             'proxsuite)')
    parser.add_argument('--push-time', type=float, default=4.7, help='[s], < 0 for no push')
    parser.add_argument('--push-speed', type=float, default=0.1, help='[m/s]')
    parser.add_argument('--duration', type=float, default=None,
                        help='simulated seconds (default: until the robot is at rest on the '
                             'final stance: CoM within 2 cm of its reference, under 1 cm/s)')
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = Path('out') / 'cmd_vel' if args.cmd_vel else Path('out')
    if args.cmd_vel:
        from . import cmd_vel as demo_cmd_vel
        return demo_cmd_vel.main(args.out, args.params_file, args.duration, args.solver)
    if not args.core:
        from . import ros_walk as demo_ros
        return demo_ros.main(args.out, args.params_file, args.push_time, args.push_speed,
                             args.duration, args.solver)
    return run_core(args)


def run_core(args: argparse.Namespace) -> int:
    """The core-only demo: ``core.simulation.simulate`` with the controller every period."""
    from . import plotting

    params = load_walking_params(args.params_file or params_file())
    plan = default_plan(params.timing)
    controller = RecedingHorizonController(params, plan, make_solver(args.solver or 'proxsuite'))
    push = (lateral_push(controller.schedule, args.push_time, args.push_speed)
            if args.push_time >= 0 else None)
    duration = args.duration or plan.last_touchdown + REST_WAIT
    log = simulate(controller, duration, pushes=[push] if push else [],
                   until=None if args.duration else (
                       lambda t, state: at_rest(controller.schedule, t, state)))
    a = log.arrays()
    args.out.mkdir(parents=True, exist_ok=True)
    k = min(range(len(log.steps)), key=lambda i: abs(log.steps[i].t0 - 3.0))
    pushes = []
    if push:
        i = int(np.searchsorted(a['t'], push.time))
        pushes.append((a['com'][i], np.asarray(push.velocity)))
    fig = plotting.top_view(controller.schedule, a['com'], a['zmp'],
                            previews=[(log.steps[k].com, log.steps[k].zmp)], pushes=pushes)
    fig.savefig(args.out / 'top_view.png', dpi=110)
    fig = plotting.zmp_bounds(a['t'], a['zmp'], a['margin'], controller.schedule.phase_at)
    fig.savefig(args.out / 'zmp.png', dpi=110)
    text = summary(log, push, controller.schedule)
    (args.out / 'summary.md').write_text(text)
    print(text, end='')
    print(f'pictures: {args.out / "top_view.png"}, {args.out / "zmp.png"}')
    return 0 if log.worst_margin >= -1e-3 else 1


if __name__ == '__main__':
    raise SystemExit(main())
