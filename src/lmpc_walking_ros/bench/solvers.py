"""Benchmark of the QP solvers on closed-loop walks (``lmpc-walking-bench``).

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

``--cpu-time`` times each backend call by the thread's CPU time instead of the backends' own
wall-clock figures: on a shared machine another process's turn on the core is not counted.
``--set name=value`` (repeatable) changes a core parameter of the walks (e.g.
``capture_weight=0``: the paper's QP).

    lmpc-walking-bench [--quick] [--cpu-time] [--set NAME=VALUE ...] [--json PATH] [--out DIR]
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.config import load_walking_params
from ..core.controller import RecedingHorizonController
from ..core.lip import integrate
from ..core.plans import default_plan, walking_plan
from ..core.qp import WindowQP
from ..core.simulation import Push, initial_state
from ..core.solvers import QPSolution, QPSolver, make_solver, prepare_solver
from ..core.solvers.proxsuite_ import ProxsuiteSettings
from ..core.warm import WarmStarter
from .timing import timed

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
                                 hot=timed(timed(hot, cpu, time.thread_time), wall,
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
