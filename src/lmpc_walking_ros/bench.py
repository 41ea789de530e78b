"""Benchmark of the QP solvers on closed-loop walks (a script, not a test).

For each sampling scheme (constant 20 ms, 150 variables; variable, 64 variables) and scenario
(nominal, a lateral push), the default plan is walked in closed loop. Every window is built
once and solved by every solver mode, in an order rotated from one window to the next, in
one process; each mode keeps its own warm-start state across windows, and the walk follows
the oracle (quadprog), so every mode sees the same windows. Writes a markdown table, plots
(the paper's Fig. 2, 3 and 4) and, with --json, the summary.

The default mode (``active-set-guess``) solves each window from the sliding guess alone;
``active-set-node`` as the node does: the window's hot start made ahead
(``ActiveSetSolver.hot_start``, which the node runs after each tick for the next one), timed
apart and reported beside its solve (``hot_start_us``, and a line of the targets).

``--settle`` measures how long the demo's walk (the default plan, the demo's push) and the
unpushed one take to come to rest after the last touchdown, on the shipped parameters:
the CoM within 2 cm of the final stance's reference and slower than 1 cm/s from then on.

``--capture-sweep W,W,...`` measures, for each terminal capture-point weight
(``capture_weight``, 0: the paper's QP), what its choice rests on (docs/safety.md): the walk
the property tests found creeping out of reach (``plans.CREEPING``) kept or lost, the default
walk's worst capture-point margin unpushed, the guess's exact share on both schemes (the
default walk, ``test_guess``'s measure), and the settling times of ``--settle``.

``--cpu-time`` times each backend call by the thread's CPU time instead of the backends' own
wall-clock figures: on a shared machine another process's turn on the core is not counted.

``--set name=value`` (repeatable) changes a core parameter of the walks (e.g.
``capture_weight=0``: the paper's QP).

``--window`` measures instead the window construction on the shipped configuration
(config/hrp2.yaml: variable sampling, 5 ms ticks, 70 variables, active-set): the rows, keys,
warm starts and the solver's hot starts made after each tick for the next one
(``prepare_next``, off the tick) and the tick's own share (the QP, the warm start:
``ControlStep.window_time``). ``--intake``
measures what a new plan costs, by plan length: the plan's array and validation, the support
schedule, and the tick that takes it (``set_plan`` and its window construction).

    lmpc-walking-bench [--quick] [--cpu-time] [--set NAME=VALUE ...] [--json PATH] [--out DIR]
    lmpc-walking-bench --settle [--set NAME=VALUE ...] [--json PATH]
    lmpc-walking-bench --capture-sweep 0,3,10,30,100 [--json PATH]
    lmpc-walking-bench --window [--json PATH]
    lmpc-walking-bench --intake [--json PATH]
    lmpc-walking-bench --pushes [...]      the push benchmark (bench_pushes.py)
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .core.config import load_walking_params
from .core.controller import RecedingHorizonController
from .core.footsteps import FootstepPlan, SupportSchedule
from .core.lip import integrate
from .core.plans import default_plan, walking_plan
from .core.qp import WindowQP
from .core.simulation import (
    REST_DISTANCE,
    REST_SPEED,
    Push,
    initial_state,
    lateral_push,
    simulate,
)
from .core.solvers import QPSolution, QPSolver, make_solver, prepare_solver
from .core.solvers.proxsuite_ import ProxsuiteSettings
from .core.warm import WarmStarter

ORACLE = 'quadprog'
DEFAULT_MODE = 'active-set-guess'  # the node's default solver, on the guess alone
NODE_MODE = 'active-set-node'  # the same as the node runs it, with the hot start made ahead


@dataclass
class Mode:
    """A solver mode: a backend and, for the hot-started ones, its own warm-start state.

    ``hot``: the node's path (active set): the warm start is prepared with the solver's hot
    start made ahead (``WarmStarter.prepare`` with ``ActiveSetSolver.hot_start``, which the
    node runs after each tick for the next one), timed apart (``hot_us``, ``hot_cpu_us``),
    and the solve is handed it."""

    name: str
    solver: QPSolver
    warm: WarmStarter | None = None
    hot: bool = False
    hot_us: list[float] = field(default_factory=list)  # per window (wall clock)
    hot_cpu_us: list[float] = field(default_factory=list)  # per window (thread CPU time)

    def solve(self, qp: WindowQP) -> tuple[QPSolution, frozenset | None, float]:
        """The solution, the guessed keys, and the thread CPU time of the backend's call."""
        if self.hot and self.warm:
            self._prepare(qp)
        start = self.warm.warm(qp) if self.warm else None
        cpu = time.thread_time()
        sol = self.solver.solve(qp, start)
        cpu = time.thread_time() - cpu
        if self.warm:
            self.warm.update(qp, sol)
        return sol, (start.active_keys if start else None), cpu

    def _prepare(self, qp: WindowQP) -> None:
        """The window's warm start and hot start, as ``prepare_next`` makes them (it reads
        the rows, pins and g's state-free terms, not the state); only the hot start timed."""
        wall, cpu = [0.0], [0.0]

        def hot(warm):
            return self.solver.hot_start(qp.seq, qp.rows, qp.pins, qp.g_parts, warm)

        made = self.warm.prepare(qp.t0, qp.seq, qp.rows,
                                 hot=_timed(_timed(hot, cpu, time.thread_time), wall,
                                            time.perf_counter))
        if made is not None:  # (none before the first solve)
            self.hot_us.append(wall[0] * 1e6)
            self.hot_cpu_us.append(cpu[0] * 1e6)


def make_modes() -> list[Mode]:
    return [
        Mode('proxsuite-cold', make_solver('proxsuite')),
        Mode('proxsuite-shifted', make_solver('proxsuite', warm_start=True), WarmStarter()),
        Mode('active-set-guess', make_solver('active-set'), WarmStarter()),
        Mode('active-set-cold', make_solver('active-set')),
        # the node's path: the hot start made ahead (timed apart), then the solve
        Mode(NODE_MODE, make_solver('active-set'), WarmStarter(), hot=True),
        Mode('daqp', make_solver('daqp')),
        # proxsuite stopped on residuals alone, to show why the backend checks the gap
        Mode('proxsuite-no-gap', make_solver(
            'proxsuite', settings=ProxsuiteSettings(check_duality_gap=False))),
    ]


@dataclass
class Record:
    """Per window figures of one mode."""

    solve_us: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    changes: list[int] = field(default_factory=list)
    active: list[int] = field(default_factory=list)
    du: list[float] = field(default_factory=list)
    guess_exact: list[bool] = field(default_factory=list)
    hot_us: list[float] = field(default_factory=list)  # the hot starts made ahead, if any


@dataclass
class Run:
    scheme: str
    scenario: str
    n: int
    records: dict[str, Record]
    oracle: Record
    active_rows: list[list[int]]  # the oracle's active row indices per window (Fig. 2)
    push_window: int | None
    max_multiplier: float  # the largest multiplier at the optimum over the walk


def plan_for(quick: bool):
    return walking_plan(4, turn=0.1) if quick else default_plan()


def push_for(scenario: str, plan) -> list[Push]:
    """A lateral push late in the single support on footstep 5 (a right foot), outwards, to
    the right of its heading: 0.1 m/s, as in the demo (t = 4.7 s on the default plan)."""
    if scenario == 'nominal':
        return []
    t = plan[5].time + 0.7
    yaw = plan[5].yaw
    return [Push(t, (0.1 * math.sin(yaw), -0.1 * math.cos(yaw)))]


def run(scheme: str, scenario: str, quick: bool, overrides: tuple = (),
        cpu_time: bool = False) -> Run:
    """The walk of one scheme and scenario on the shipped parameters (config/hrp2.yaml: its
    weights), one QP per T_1 (no sub-intervals), with ``overrides`` ((name, value) pairs).
    Solve times are the backends' own (wall-clock) figures, or with ``cpu_time`` the thread
    CPU time of their calls (steadier on a shared machine: another process's turn on the core
    is not counted)."""
    params = load_walking_params().with_values(sampling_scheme=scheme, sub_intervals=1,
                                               **dict(overrides))
    plan = plan_for(quick)
    oracle = make_solver(ORACLE)
    controller = RecedingHorizonController(params, plan, oracle, warm_start=False)
    modes = make_modes()
    for mode in modes:  # as the node does at configure (proxsuite: one QP per sequence)
        prepare_solver(mode.solver, controller.scheme)
    records = {m.name: Record() for m in modes}
    ref_record = Record()
    period = controller.scheme.period
    pushes = push_for(scenario, plan)
    state = initial_state(controller.schedule)
    windows = round((plan.last_touchdown + 1.0) / period)
    active_rows: list[list[int]] = []
    push_window = None
    max_multiplier = 0.0
    for k in range(windows):
        t0 = k * period
        for p in pushes:  # the push lands between two windows
            if t0 - period < p.time <= t0:
                state[1] += np.asarray(p.velocity)
                push_window = k
        qp = controller.window(t0, state)
        cpu = time.thread_time()
        ref = oracle.solve(qp)
        cpu = time.thread_time() - cpu
        ref_keys = ref.active_keys(qp)
        shift = k % len(modes)
        for mode in modes[shift:] + modes[:shift]:
            sol, guess, mode_cpu = mode.solve(qp)
            rec = records[mode.name]
            rec.solve_us.append((mode_cpu if cpu_time else sol.solve_time) * 1e6)
            rec.iterations.append(sol.iterations)
            rec.changes.append(sol.active_set_changes)
            rec.active.append(len(sol.active))
            rec.du.append(float(np.max(np.abs(sol.U - ref.U))))
            if guess is not None:
                rec.guess_exact.append(guess == ref_keys)
        ref_record.solve_us.append((cpu if cpu_time else ref.solve_time) * 1e6)
        ref_record.iterations.append(ref.iterations)
        ref_record.active.append(len(ref.active))
        ref_record.du.append(0.0)
        active_rows.append(ref.active.tolist())
        max_multiplier = max(max_multiplier, float(ref.multipliers.max(initial=0.0)))
        N = qp.seq.N
        state = integrate(state, np.array([ref.U[0], ref.U[N]]), qp.seq.intervals[0])
    for mode in modes:
        records[mode.name].hot_us = mode.hot_cpu_us if cpu_time else mode.hot_us
    return Run(scheme, scenario, qp.n, records, ref_record, active_rows, push_window,
               max_multiplier)


def summarise(run_: Run, name: str, rec: Record) -> dict:
    t = np.array(rec.solve_us)
    changes = np.array(rec.changes) if rec.changes else np.zeros(0)
    extra = {}
    if rec.hot_us:  # the node's path: the hot starts made ahead, timed apart
        h = np.array(rec.hot_us)
        extra['hot_start_us'] = {'p50': float(np.percentile(h, 50)),
                                 'p99': float(np.percentile(h, 99)), 'count': len(h)}
    return extra | {
        'scheme': run_.scheme, 'scenario': run_.scenario, 'solver': name,
        'default': name == DEFAULT_MODE, 'n': run_.n, 'windows': len(t),
        'solve_us': {'p50': float(np.percentile(t, 50)), 'p95': float(np.percentile(t, 95)),
                     'p99': float(np.percentile(t, 99)), 'max': float(t.max())},
        'iterations_p50': float(np.median(rec.iterations)),
        'active_set_changes_p50': float(np.median(changes)) if len(changes) else 0.0,
        'active_set_changes_p99': float(np.percentile(changes, 99)) if len(changes) else 0.0,
        'at_most_one_change_share': float(np.mean(changes <= 1)) if len(changes) else 1.0,
        'active_constraints_p50': float(np.median(rec.active)),
        'active_constraints_max': int(max(rec.active)),
        'guess_exact_share': float(np.mean(rec.guess_exact)) if rec.guess_exact else None,
        'max_abs_dU': float(max(rec.du)),
    }


def markdown(rows: list[dict]) -> str:
    head = ('| scheme | scenario | solver | n | windows | solve p50 [us] | p95 | p99 | max '
            '| iterations p50 | changes p50 / p99 | <= 1 change | active p50 / max '
            '| guess exact | max abs dU |')
    lines = [head, '|' + '---|' * 15]
    for r in rows:
        s = r['solve_us']
        g = '-' if r['guess_exact_share'] is None else f'{100 * r["guess_exact_share"]:.1f}%'
        lines.append(
            f'| {r["scheme"]} | {r["scenario"]} | {r["solver"]}{" (default)" * r["default"]} '
            f'| {r["n"]} | {r["windows"]} | {s["p50"]:.0f} | {s["p95"]:.0f} | {s["p99"]:.0f} '
            f'| {s["max"]:.0f} | {r["iterations_p50"]:.0f} '
            f'| {r["active_set_changes_p50"]:.0f} / {r["active_set_changes_p99"]:.0f} '
            f'| {100 * r["at_most_one_change_share"]:.1f}% '
            f'| {r["active_constraints_p50"]:.0f} / {r["active_constraints_max"]} | {g} '
            f'| {r["max_abs_dU"]:.1e} |')
    return '\n'.join(lines) + '\n'


def targets(rows: list[dict]) -> str:
    """The issue's targets, checked on this run's figures."""
    def get(scheme, scenario, solver):
        return next(r for r in rows if (r['scheme'], r['scenario'], r['solver'])
                    == (scheme, scenario, solver))

    lines = []
    for scheme in ('constant', 'variable'):
        d = get(scheme, 'nominal', DEFAULT_MODE)
        lines.append(f'- {scheme}: guess exact in {100 * d["guess_exact_share"]:.1f}% of '
                     'unperturbed windows (target >= 97%); at most one active-set change in '
                     f'{100 * d["at_most_one_change_share"]:.1f}% (target >= 99%)')
    for solver in ('proxsuite-cold', 'proxsuite-shifted', DEFAULT_MODE, 'daqp'):
        c = get('constant', 'nominal', solver)['solve_us']['p50']
        v = get('variable', 'nominal', solver)['solve_us']['p50']
        lines.append(f'- {solver}: variable sampling {c / v:.1f}x faster than constant '
                     '(median; target >= 3x)')
    for scheme in ('constant', 'variable'):
        w = get(scheme, 'nominal', 'proxsuite-shifted')
        c = get(scheme, 'nominal', 'proxsuite-cold')
        lines.append(f'- {scheme}: proxsuite-shifted median {w["solve_us"]["p50"]:.0f} us '
                     f'({w["iterations_p50"]:.0f} iterations) = '
                     f'{w["solve_us"]["p50"] / c["solve_us"]["p50"]:.2f}x proxsuite-cold '
                     f'({c["solve_us"]["p50"]:.0f} us, {c["iterations_p50"]:.0f} iterations; '
                     'target <= 0.25x)')
    d = get('variable', 'nominal', DEFAULT_MODE)['solve_us']['p50']
    p = get('variable', 'nominal', 'proxsuite-cold')['solve_us']['p50']
    q = get('variable', 'nominal', 'daqp')['solve_us']['p50']
    lines.append(f'- default ({DEFAULT_MODE}) median on the 64-variable scheme: {d:.0f} us = '
                 f'{d / p:.2f}x proxsuite cold (target <= 0.25x), {d / q:.2f}x daqp '
                 '(target <= 1x)')
    node = [get(scheme, 'nominal', NODE_MODE) for scheme in ('constant', 'variable')]
    for r in node:
        lines.append(f'- the node\'s path ({NODE_MODE}), {r["scheme"]}: the solve handed the '
                     f'hot start p50 {r["solve_us"]["p50"]:.0f} us, p99 '
                     f'{r["solve_us"]["p99"]:.0f} us; the hot start made ahead (timed apart) '
                     f'p50 {r["hot_start_us"]["p50"]:.0f} us, p99 '
                     f'{r["hot_start_us"]["p99"]:.0f} us')
    c, v = node
    lines.append(f"- the node's path, variable sampling against constant (median): the solve "
                 f'{c["solve_us"]["p50"] / v["solve_us"]["p50"]:.1f}x faster, the hot start '
                 f'{c["hot_start_us"]["p50"] / v["hot_start_us"]["p50"]:.1f}x faster')
    worst = max(r['max_abs_dU'] for r in rows if r['solver'] != 'proxsuite-no-gap')
    lines.append(f'- largest |dU| against quadprog over every mode and window: {worst:.1e} '
                 '(target <= 1e-6; proxsuite-no-gap, which stops on residuals alone, excluded: '
                 f'{max(r["max_abs_dU"] for r in rows if r["solver"] == "proxsuite-no-gap"):.1e})')
    return '\n'.join(lines) + '\n'


def write_windows(runs: list[Run], path: Path) -> None:
    """Every window's figures, one line per scheme, scenario, solver and window."""
    lines = ['scheme,scenario,solver,window,solve_us,iterations,active_set_changes,'
             'active_constraints,guess_exact,max_abs_dU']
    for r in runs:
        for name, rec in r.records.items():
            exact = rec.guess_exact or [None] * len(rec.solve_us)
            for k, row in enumerate(zip(rec.solve_us, rec.iterations, rec.changes, rec.active,
                                        exact, rec.du, strict=True)):
                t, it, ch, act, ex, du = row
                g = '' if ex is None else int(ex)
                lines.append(f'{r.scheme},{r.scenario},{name},{k},{t:.1f},{it},{ch},{act},{g},'
                             f'{du:.3e}')
    path.write_text('\n'.join(lines) + '\n')


def plots(runs: list[Run], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    paths = []
    by = {(r.scheme, r.scenario): r for r in runs}
    # Fig. 2: active constraint indices over the windows, constant sampling
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True, constrained_layout=True)
    for ax, scenario in zip(axes, ('nominal', 'push'), strict=True):
        r = by['constant', scenario]
        for k, rows in enumerate(r.active_rows):
            ax.plot([k] * len(rows), rows, 'k.', ms=2)
        if r.push_window is not None:
            ax.axvline(r.push_window, color='tab:red', lw=0.8, label='push')
            ax.legend(loc='upper right')
        ax.set_xlabel('preview window')
        ax.set_title(f'active constraints ({scenario}, constant sampling)')
    axes[0].set_ylabel('index of the active constraint')
    paths.append(out / 'fig2_active_constraints.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    # Fig. 3: solve time, constant against variable sampling, nominal
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    for ax, solver in zip(axes, ('proxsuite-cold', DEFAULT_MODE), strict=True):
        for scheme, color in (('constant', 'tab:red'), ('variable', 'tab:blue')):
            r = by[scheme, 'nominal']
            ax.plot(np.array(r.records[solver].solve_us) / 1e3, color=color, lw=0.8,
                    label=f'{scheme} ({r.n} variables)')
        ax.set_xlabel('preview window')
        ax.set_ylabel('solve time [ms]')
        ax.set_title(f'QP solve time, {solver}')
        ax.legend()
    paths.append(out / 'fig3_solve_time.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    # Fig. 4: active-set changes with and without the guess, and active constraints
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True, constrained_layout=True)
    for ax, scenario in zip(axes, ('nominal', 'push'), strict=True):
        r = by['constant', scenario]
        ax.plot(r.records['active-set-cold'].changes, color='tab:red', lw=0.8,
                label='changes, no guess')
        ax.plot(r.oracle.active, color='k', lw=0.8, label='active constraints')
        ax.plot(r.records[DEFAULT_MODE].changes, color='tab:blue', lw=0.8,
                label='changes, with guess')
        ax.set_xlabel('preview window')
        ax.set_title(f'primal active set, {scenario} (constant sampling)')
        ax.legend(loc='upper right')
    axes[0].set_ylabel('count')
    paths.append(out / 'fig4_active_set_changes.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def _stats(values_s: list[float]) -> dict:
    t = np.array(values_s) * 1e6
    return {'p50': float(np.percentile(t, 50)), 'p90': float(np.percentile(t, 90)),
            'p99': float(np.percentile(t, 99)), 'max': float(t.max()), 'count': len(t)}


def _timed(fn: Callable, total: list[float], clock: Callable[[], float]) -> Callable:
    """``fn``, adding the ``clock`` time each call takes to ``total[0]``."""
    def timed(*args, **kwargs):
        started = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            total[0] += clock() - started
    return timed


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
        controller.hot_start = _timed(make_hot, hot, time.perf_counter)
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
            'construction_per_window_us': _stats(whole),
            'construction_less_hot_starts_us': _stats(bare),
            'prepare_next_us': _stats(prepare),
            **{f'prepare_{k}_us': _stats(v) for k, v in by_tick.items() if v},
            'tick_window_first_us': _stats(first), 'tick_window_later_us': _stats(later),
            'solve_us': _stats(solve)}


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

    from .loop.engine import build_engine
    from .loop.inout import StampedPlan
    from .loop.settings import Settings, default_values
    from .loop.walking_loop import WalkingLoop
    from .ros import conversions as cv

    settings = Settings.from_values(default_values())
    loop = WalkingLoop(build_engine(settings))
    period = settings.control_period_ns
    solver, real = loop.engine.solver, loop.engine.solver.solve
    solve_cpu = [0.0]
    solver.solve = _timed(real, solve_cpu, time.thread_time)  # its own time, to leave it out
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


def _loop_intake_table(rows: list) -> str:
    lines = ['| footsteps | off the tick: read the Path [us] | offer_plan: validate, limits, '
             'prepare [us] | tick taking it, less its solve [us] | next tick, less its solve '
             "[us] | the tick's cost of a new plan [us] | solve: taking / next tick [us] |",
             '|' + '---|' * 7]
    for r in rows:
        lines.append(f'| {r["footsteps"]} | {r["read"]:.0f} | {r["offer"]:.0f} '
                     f'| {r["take"]:.0f} | {r["plain"]:.0f} | {r["new_plan_on_tick"]:.0f} '
                     f'| {r["take_solve"]:.0f} / {r["plain_solve"]:.0f} |')
    return '\n'.join(lines) + '\n'


def _intake_table(rows: list) -> str:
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


def _window_table(fig: dict) -> str:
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


def settling_time(log, schedule, after: float, distance: float = REST_DISTANCE,
                  speed: float = REST_SPEED) -> float:
    """Time [s] after ``after`` from which the CoM stays within ``distance`` [m] of the final
    stance's reference and slower than ``speed`` [m/s] (nan if it never does): the demos'
    ``core.simulation.at_rest``, from then on."""
    a = log.arrays()
    t, com = a['t'], a['com']
    v = np.gradient(com, t, axis=0)
    ok = ((np.linalg.norm(com - schedule.final.reference, axis=1) <= distance)
          & (np.linalg.norm(v, axis=1) <= speed) & (t >= after))
    bad = np.flatnonzero(~ok)
    if not len(bad):
        return 0.0
    if bad[-1] + 1 >= len(t):
        return math.nan
    return float(t[bad[-1] + 1] - after)


def settle_figures(overrides: tuple = (), horizon: float = 30.0) -> dict:
    """The default walk on the shipped parameters (active-set, the 5 ms loop), unpushed and
    with the demo's push (0.1 m/s at 4.7 s, ``lmpc-walking-demo``), ``horizon`` [s] past the
    last touchdown: the settling time and the worst ZMP margin."""
    params = load_walking_params().with_values(**dict(overrides))
    plan = default_plan(params.timing)
    out = {}
    for name in ('unpushed', 'demo push'):
        controller = RecedingHorizonController(params, plan, make_solver('active-set'))
        pushes = [lateral_push(controller.schedule, 4.7, 0.1)] if name != 'unpushed' else []
        log = simulate(controller, plan.last_touchdown + horizon, pushes=pushes,
                       keep_steps=False)
        out[name] = {'settle_s': settling_time(log, controller.schedule, plan.last_touchdown),
                     'worst_zmp_margin_mm': log.worst_margin * 1e3}
    return out


def capture_sweep_figures(weights: tuple[float, ...]) -> list[dict]:
    """Per terminal capture-point weight: see the module's docstring."""
    from .core.params import WalkingParams
    from .core.plans import CREEPING
    from .core.pushes import push_trial
    from .core.sampling import make_scheme

    out = []
    for w in weights:
        params = load_walking_params().with_values(capture_weight=w)
        scheme = make_scheme(params)
        row: dict = {'capture_weight': w}
        for name, plan in (('creeping', CREEPING), ('default', default_plan(params.timing))):
            c = RecedingHorizonController(params, plan, make_solver('active-set'),
                                          scheme=scheme)
            o = push_trial(c, None)
            row[name] = {'lost': o.lost, 'reason': o.reason,
                         'worst_capture_margin_mm': o.worst_capture_margin * 1e3,
                         'worst_zmp_margin_mm': o.worst_zmp_margin * 1e3,
                         'final_speed_mm_s': o.final_speed * 1e3}
        for sch in ('constant', 'variable'):  # test_guess's walk: the dataclass defaults
            p = WalkingParams().with_values(sampling_scheme=sch, capture_weight=w)
            plan = default_plan()
            c = RecedingHorizonController(p, plan, make_solver('active-set'))
            simulate(c, plan.last_touchdown + 1.0, keep_steps=False)
            row[f'guess_exact_{sch}'] = c.guess_stats.exact_share
        row['settle'] = settle_figures((('capture_weight', w),))
        out.append(row)
        print(_sweep_line(row), flush=True)
    return out


def _sweep_line(r: dict) -> str:
    cr, d, st = r['creeping'], r['default'], r['settle']
    return (f'| {r["capture_weight"]:g} | {"lost" if cr["lost"] else "kept"} '
            f'({cr["worst_capture_margin_mm"]:+.2f} mm; {cr["final_speed_mm_s"]:.1f} mm/s) | '
            f'{d["worst_capture_margin_mm"]:.1f} | '
            f'{100 * r["guess_exact_constant"]:.1f}% / {100 * r["guess_exact_variable"]:.1f}% | '
            f'{st["unpushed"]["settle_s"]:.2f} / {st["demo push"]["settle_s"]:.2f} |')


SWEEP_HEADER = ('| capture_weight | CREEPING walk (worst capture-point margin; CoM speed 2 s '
                'after the last touchdown, at most 50 mm/s) | default walk: '
                'worst capture-point margin [mm] | guess exact, constant / variable | at rest '
                'after the last touchdown [s], unpushed / demo push |\n|---|---|---|---|---|')


def main(argv: list[str] | None = None) -> int:
    import sys

    argv = sys.argv[1:] if argv is None else list(argv)
    if '--pushes' in argv:
        from . import bench_pushes

        return bench_pushes.main([a for a in argv if a != '--pushes'])
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--pushes', action='store_true',
                        help='the push benchmark instead (see lmpc-walking-bench --pushes -h)')
    parser.add_argument('--quick', action='store_true', help='a reduced walk (< 1 min)')
    parser.add_argument('--json', type=Path, default=None, help='write the summary here')
    parser.add_argument('--out', type=Path, default=Path('out/bench'),
                        help='directory for the table and the plots')
    parser.add_argument('--window', action='store_true',
                        help='only the window construction on the shipped configuration')
    parser.add_argument('--intake', action='store_true',
                        help='only the cost of a new plan, by plan length')
    parser.add_argument('--settle', action='store_true',
                        help='only the settling time of the demo walk after its last touchdown')
    parser.add_argument('--set', action='append', metavar='NAME=VALUE',
                        help='a core parameter other than the shipped one (repeatable), e.g. '
                        'capture_weight=0')
    parser.add_argument('--cpu-time', action='store_true',
                        help="solve times as the thread CPU time of the backends' calls "
                        '(a shared machine), not their wall-clock figures')
    parser.add_argument('--capture-sweep', default=None, metavar='W,W,...',
                        help='only the figures behind the choice of capture_weight, per weight')
    args = parser.parse_args(argv)
    from .bench_pushes import parse_overrides

    if args.capture_sweep:
        print(SWEEP_HEADER, flush=True)
        rows = capture_sweep_figures(tuple(float(w) for w in args.capture_sweep.split(',')))
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(rows, indent=2))
        return 0

    overrides = parse_overrides(args.set)
    if args.settle:
        figures = settle_figures(overrides)
        where = ''.join(f', {k} = {v}' for k, v in overrides)
        for name, f in figures.items():
            print(f'{name}{where}: at rest {f["settle_s"]:.2f} s after the last touchdown '
                  f'(CoM within 2 cm of the final reference, slower than 1 cm/s); worst ZMP '
                  f'margin {f["worst_zmp_margin_mm"]:.3f} mm')
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(figures, indent=2))
        return 0
    if args.window or args.intake:
        summary: dict = {}
        if args.window:
            summary['window'] = window_figures(args.quick)
            print(_window_table(summary['window']), end='')
        if args.intake:
            summary['intake'] = intake_figures((15, 35, 500) if args.quick else
                                               (15, 35, 500, 5000))
            print(_intake_table(summary['intake']), end='')
            summary['loop_intake'] = loop_intake_figures((15, 35, 500) if args.quick else
                                                         (15, 35, 500, 5000))
            print("\nThrough the walking loop (the node's path), thread CPU time:\n")
            print(_loop_intake_table(summary['loop_intake']), end='')
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(summary, indent=2))
        return 0
    started = time.perf_counter()
    runs = [run(scheme, scenario, args.quick, overrides, args.cpu_time)
            for scheme in ('constant', 'variable') for scenario in ('nominal', 'push')]
    rows = [summarise(r, name, rec) for r in runs for name, rec in r.records.items()]
    rows += [summarise(r, f'{ORACLE} (oracle)', r.oracle) for r in runs]
    args.out.mkdir(parents=True, exist_ok=True)
    write_windows(runs, args.out / 'windows.csv')
    figures = plots(runs, args.out)
    header = (f'lmpc-walking-bench{" --quick" * args.quick}'
              + ''.join(f' --set {k}={v}' for k, v in overrides) + ' --cpu-time' * args.cpu_time
              + f': {platform.machine()}, Python '
              f'{platform.python_version()}, {time.perf_counter() - started:.0f} s; solve '
              "times are the backends' own calls"
              + (' (thread CPU time)' if args.cpu_time else '')
              + ', interleaved in one process.\n\n')
    lam = max(r.max_multiplier for r in runs)
    text = (header + markdown(rows) + '\nTargets:\n\n' + targets(rows)
            + f'- largest multiplier at the optimum (quadprog): {lam:.0f}\n')
    (args.out / 'bench.md').write_text(text)
    print(text, end='')
    print('plots: ' + ', '.join(str(p) for p in figures) + f'; per window: {args.out}/windows.csv')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
