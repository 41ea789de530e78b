"""What a new plan costs, by plan length (``lmpc-walking-bench --intake``): in the core (the
plan's array and validation, the support schedule, the tick that takes it: ``set_plan`` and
its window construction) and through the walking loop, the node's path (the serialized Path
read, ``offer_plan``, the tick that swaps it in).

    lmpc-walking-bench --intake [--quick] [--json PATH]
"""

from __future__ import annotations

import time

import numpy as np

from ..core.config import load_walking_params
from ..core.controller import RecedingHorizonController
from ..core.footsteps import FootstepPlan, SupportSchedule
from ..core.plans import walking_plan
from ..core.simulation import initial_state
from ..core.solvers import make_solver
from .timing import timed


def intake_figures(lengths: tuple[int, ...] = (15, 35, 500, 5000), repeats: int = 20) -> list:
    """What a new plan of each length costs (medians over ``repeats`` takes, us): the plan
    (array, numpy validation), its support schedule, and on the control path the tick that
    takes it (``set_plan`` of the plan, or of a schedule prepared beforehand by
    ``prepare_plan``, plus that tick's window construction) beside the next tick's window
    construction without a new plan."""
    params = load_walking_params()
    T_d, foot = params.timing.double_support_duration, params.foot
    out = []
    for n in lengths:
        plan = walking_plan(n - 3)
        steps = plan.footsteps
        controller = RecedingHorizonController(params, plan, make_solver('active-set'))
        period = controller.control_period
        state = initial_state(controller.schedule)
        k = 0
        for k in range(round(3.0 / period)):  # walk into the plan
            state = controller.step(k * period, state).next_state
        figures: dict[str, list[float]] = {key: [] for key in (
            'plan', 'schedule', 'prepare_plan', 'take_plan', 'take_schedule',
            'tick_window_plain')}
        for r in range(repeats):
            t = (k + 1 + r) * period
            a = time.perf_counter()
            new = FootstepPlan(steps, T_d)
            b = time.perf_counter()
            SupportSchedule(new, T_d, foot)  # the schedule alone
            c = time.perf_counter()
            ready = controller.prepare_plan(new, t)  # what a plan callback would do
            d = time.perf_counter()
            figures['prepare_plan'].append(d - c)
            figures['plan'].append(b - a)
            figures['schedule'].append(c - b)
            a = time.perf_counter()
            controller.set_plan(new if r % 2 == 0 else ready)
            b = time.perf_counter()
            step = controller.step(t, state)
            figures['take_plan' if r % 2 == 0 else 'take_schedule'].append(
                b - a + step.window_time)
            state = step.next_state
            plain = controller.step(t + period, state)  # the next tick, same plan
            figures['tick_window_plain'].append(plain.window_time)
            state = plain.next_state
            controller.step(t + 2 * period, state)
        out.append({'footsteps': n, **{key: float(np.median(v) * 1e6)
                                       for key, v in figures.items()}})
    return out


def loop_intake_figures(lengths: tuple[int, ...] = (15, 35, 500, 5000),
                        repeats: int = 10) -> list:
    """A new plan through the node's path, on the shipped 5 ms loop (medians over
    ``repeats``, us): off the tick, the serialized Path read (``stamped_plan_cdr``) and the
    loop's intake (``offer_plan``: validation, kinematic limits, the schedule with the phases
    in reach); on it, the tick that swaps it in against the next tick on the same plan, both
    less their solve (thread CPU time, so the figures hold on a loaded machine). Their
    difference is the tick's cost of a new plan."""
    from rclpy.serialization import serialize_message

    from ..loop.engine import build_engine
    from ..loop.inout import StampedPlan
    from ..loop.settings import Settings, default_values
    from ..loop.walking_loop import WalkingLoop
    from ..ros import conversions as cv

    settings = Settings.from_values(default_values())
    loop = WalkingLoop(build_engine(settings))
    period = settings.control_period_ns
    solver, real = loop.engine.solver, loop.engine.solver.solve
    solve_cpu = [0.0]
    solver.solve = timed(real, solve_cpu, time.thread_time)  # its own time, to leave it out
    epoch = 10 * cv.NS
    loop.offer_plan(StampedPlan.of(walking_plan(max(lengths) - 3), epoch), epoch)
    k = 0
    for k in range(round(3e9 / period)):  # walk into the plan (single support on step 3)
        loop.tick(epoch + k * period)
    out = []
    try:
        for n in lengths:
            data = serialize_message(cv.path_from_plan(walking_plan(n - 3), epoch, 'world'))
            figures: dict[str, list[float]] = {key: [] for key in (
                'read', 'offer', 'take', 'plain', 'take_solve', 'plain_solve')}
            for _ in range(repeats):
                now = epoch + (k + 1) * period
                a = time.thread_time()
                plan = cv.stamped_plan_cdr(data)
                b = time.thread_time()
                assert loop.offer_plan(plan, now) is None
                c = time.thread_time()
                solve_cpu[0] = 0.0
                taking = loop.tick(now)
                d, take_solve = time.thread_time(), solve_cpu[0]
                solve_cpu[0] = 0.0
                plain = loop.tick(now + period)
                e, plain_solve = time.thread_time(), solve_cpu[0]
                loop.prepare_next()
                assert len(loop.controller.plan) == n and taking.step and plain.step
                k += 2
                figures['read'].append(b - a)
                figures['offer'].append(c - b)
                figures['take'].append(d - c - take_solve)
                figures['plain'].append(e - d - plain_solve)
                figures['take_solve'].append(take_solve)
                figures['plain_solve'].append(plain_solve)
            row = {key: float(np.median(v) * 1e6) for key, v in figures.items()}
            row['new_plan_on_tick'] = row['take'] - row['plain']
            out.append({'footsteps': n, **row})
    finally:
        loop.close()
    return out


def loop_table(rows: list) -> str:
    lines = ['| footsteps | off the tick: read the Path [us] | offer_plan: validate, limits, '
             'prepare [us] | tick taking it, less its solve [us] | next tick, less its solve '
             "[us] | the tick's cost of a new plan [us] | solve: taking / next tick [us] |",
             '|' + '---|' * 7]
    for r in rows:
        lines.append(f'| {r["footsteps"]} | {r["read"]:.0f} | {r["offer"]:.0f} '
                     f'| {r["take"]:.0f} | {r["plain"]:.0f} | {r["new_plan_on_tick"]:.0f} '
                     f'| {r["take_solve"]:.0f} / {r["plain_solve"]:.0f} |')
    return '\n'.join(lines) + '\n'


def table(rows: list) -> str:
    lines = ['| footsteps | off the tick: plan (array, validation) [us] | schedule [us] '
             '| prepare_plan (schedule + phases in reach) [us] | tick taking the plan: '
             'set_plan + window [us] | ... of a prepared schedule [us] | window of the next '
             'tick [us] |',
             '|' + '---|' * 7]
    for r in rows:
        lines.append(f'| {r["footsteps"]} | {r["plan"]:.0f} | {r["schedule"]:.0f} '
                     f'| {r["prepare_plan"]:.0f} '
                     f'| {r["take_plan"]:.0f} | {r["take_schedule"]:.0f} '
                     f'| {r["tick_window_plain"]:.0f} |')
    return '\n'.join(lines) + '\n'
