"""The window construction on the shipped configuration (``lmpc-walking-bench --window``):
config/hrp2.yaml (variable sampling, 5 ms ticks, 70 variables, active-set) walked in closed
loop as the node runs it, the rows, keys, warm starts and the solver's hot starts made after
each tick for the next one (``prepare_next``, off the tick) and the tick's own share (the QP,
the warm start: ``ControlStep.window_time``).

    lmpc-walking-bench --window [--quick] [--json PATH]
"""

from __future__ import annotations

import time

from ..core.config import load_walking_params
from ..core.controller import RecedingHorizonController
from ..core.simulation import initial_state
from ..core.solvers import make_solver
from .solvers import plan_for
from .timing import stats, timed


def window_figures(quick: bool = False) -> dict:
    """Window construction on the shipped configuration, in a closed-loop walk as the node
    runs it (``step`` every tick, ``prepare_next`` after it). Figures in us."""
    params = load_walking_params()
    plan = plan_for(quick)
    controller = RecedingHorizonController(params, plan, make_solver('active-set'))
    state = initial_state(controller.schedule)
    prepare, first, later, solve, whole, bare = [], [], [], [], [], []
    by_tick: dict[str, list[float]] = {'within': [], 'before_last': [], 'after_last': []}
    S = controller.sub_intervals
    period = controller.control_period
    ahead = 0.0  # what prepare_next built for the next window (over the ticks before it)
    hot = [0.0, 0.0]  # the hot starts' time in this prepare_next, and over the window
    make_hot = controller.hot_start
    if make_hot is not None:  # timed apart: the window's construction without them
        controller.hot_start = timed(make_hot, hot, time.perf_counter)
    for k in range(round((plan.last_touchdown + 1.0) / period)):
        step = controller.step(k * period, state)
        (first if step.tick == 0 else later).append(step.window_time)
        solve.append(step.solution.solve_time)
        if step.tick == 0 and k > 0:  # the window built ahead, and its first tick
            whole.append(ahead + step.window_time)
            bare.append(ahead - hot[1] + step.window_time)
            ahead = hot[1] = 0.0
        controller.prepare_time = hot[0] = 0.0
        controller.prepare_next()
        if controller.prepare_time:
            prepare.append(controller.prepare_time)
            part = ('after_last' if step.tick == S - 1 else
                    'before_last' if step.tick == S - 2 else 'within')
            by_tick[part].append(controller.prepare_time)
            ahead += controller.prepare_time
            hot[1] += hot[0]
        state = step.next_state
    seq = controller.scheme.sequences[0]
    return {'scheme': controller.scheme.description, 'n': seq.n,
            'control_period_ms': period * 1e3,
            'construction_per_window_us': stats(whole),
            'construction_less_hot_starts_us': stats(bare),
            'prepare_next_us': stats(prepare),
            **{f'prepare_{k}_us': stats(v) for k, v in by_tick.items() if v},
            'tick_window_first_us': stats(first), 'tick_window_later_us': stats(later),
            'solve_us': stats(solve)}


def table(fig: dict) -> str:
    lines = [f'{fig["scheme"]}, {fig["n"]} variables, a tick every '
             f'{fig["control_period_ms"]:g} ms (config/hrp2.yaml, active-set)', '',
             '| part | p50 [us] | p90 | p99 | max | count |', '|---|---|---|---|---|---|']
    names = {'construction_per_window_us': 'construction per window (rows, keys, guess, '
                                           "the hot starts of its ticks, the ticks' QPs)",
             'construction_less_hot_starts_us': '... less the hot starts (rows, keys, g, '
                                                "guess, the ticks' QPs)",
             'prepare_next_us': "prepare_next, each call: the next tick's warm and hot start; "
                                'rows and keys (after the tick before the last)',
             'prepare_within_us': "... after an earlier tick: the next tick's warm start, "
                                  'pins and hot start (ActiveSetSolver.hot_start)',
             'prepare_before_last_us': '... after the tick before the last: the same, and the '
                                       "next window's rows, keys, row index, E, capture "
                                       'target',
             'prepare_after_last_us': "... after the last: the next window's warm start (the "
                                      'guess from the last solution, shifted jerks) and hot '
                                      'start',
             'tick_window_first_us': "first tick's window: QP, prepared warm start",
             'tick_window_later_us': 'later ticks: QP (pins), prepared warm start',
             'solve_us': 'solve (every tick)'}
    for key, name in names.items():
        if key not in fig:  # one tick per window: both parts after it
            continue
        v = fig[key]
        lines.append(f'| {name} | {v["p50"]:.0f} | {v["p90"]:.0f} | {v["p99"]:.0f} '
                     f'| {v["max"]:.0f} | {v["count"]} |')
    return '\n'.join(lines) + '\n'
