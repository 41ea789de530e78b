"""Benchmark of the QP solvers on a closed-loop walk (a script, not a test).

Every window of the walk is built once and solved by every solver mode, in an order rotated
from one window to the next, in one process; the walk itself follows the oracle (quadprog),
so that every mode sees the same windows. Writes a markdown table, a JSON summary and plots.

    lmpc-walking-bench [--quick] [--json PATH] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .core.controller import RecedingHorizonController
from .core.lip import integrate
from .core.params import WalkingParams
from .core.plans import walking_plan
from .core.simulation import Push, initial_state
from .core.solvers import QPSolution, make_solver

ORACLE = 'quadprog'


@dataclass
class Mode:
    """A solver mode: a name, a backend, and how it is started from the previous window."""

    name: str
    solver: object
    default: bool = False

    def solve(self, qp) -> QPSolution:
        return self.solver.solve(qp)


@dataclass
class Record:
    solve_us: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    changes: list[int] = field(default_factory=list)
    active: list[int] = field(default_factory=list)
    du: list[float] = field(default_factory=list)
    guess_exact: list[bool] = field(default_factory=list)


def make_modes() -> list[Mode]:
    return [Mode('proxsuite-cold', make_solver('proxsuite'), default=True),
            Mode('daqp', make_solver('daqp'))]


def scenario_plan(quick: bool):
    steps = 4 if quick else 10
    return walking_plan(steps, turn=0.1)


def scenario_push(scenario: str, plan) -> list[Push]:
    if scenario == 'nominal':
        return []
    t = plan[4].time + 0.6  # late in single support on footstep 4, towards the next foot
    yaw = plan[4].yaw
    return [Push(t, (0.1 * math.sin(yaw), -0.1 * math.cos(yaw)))]


def run(params: WalkingParams, scenario: str, quick: bool) -> tuple[dict[str, Record], dict]:
    plan = scenario_plan(quick)
    oracle = make_solver(ORACLE)
    controller = RecedingHorizonController(params, plan, oracle)
    modes = make_modes()
    records = {m.name: Record() for m in modes}
    period = controller.scheme.period
    pushes = scenario_push(scenario, plan)
    state = initial_state(controller.schedule)
    windows = round((plan.last_touchdown + 1.0) / period)
    trace = {'t0': [], 'active_rows': [], 'active_keys': []}
    for k in range(windows):
        t0 = k * period
        for p in pushes:
            if t0 - period < p.time <= t0:
                state[1] += np.asarray(p.velocity)
        qp = controller.window(t0, state)
        ref = oracle.solve(qp)
        order = modes[k % len(modes):] + modes[:k % len(modes)]
        for mode in order:
            sol = mode.solve(qp)
            rec = records[mode.name]
            rec.solve_us.append(sol.solve_time * 1e6)
            rec.iterations.append(sol.iterations)
            rec.changes.append(sol.active_set_changes)
            rec.active.append(len(sol.active))
            rec.du.append(float(np.max(np.abs(sol.U - ref.U))))
        trace['t0'].append(t0)
        trace['active_rows'].append(ref.active.tolist())
        N = qp.seq.N
        state = integrate(state, np.array([ref.U[0], ref.U[N]]), qp.seq.intervals[0])
    return records, {'modes': modes, 'windows': windows, 'n': qp.n, 'trace': trace}


def summarise(name: str, rec: Record, mode: Mode, scheme: str, scenario: str) -> dict:
    t = np.array(rec.solve_us)
    return {
        'scheme': scheme, 'scenario': scenario, 'solver': name, 'default': mode.default,
        'windows': len(t),
        'solve_us': {q: float(np.percentile(t, p)) for q, p in
                     (('p50', 50), ('p95', 95), ('p99', 99))} | {'max': float(t.max())},
        'iterations_p50': float(np.median(rec.iterations)),
        'active_set_changes_p50': float(np.median(rec.changes)),
        'active_constraints_p50': float(np.median(rec.active)),
        'active_constraints_max': int(max(rec.active)),
        'guess_exact_share': (float(np.mean(rec.guess_exact)) if rec.guess_exact else None),
        'max_abs_dU': float(max(rec.du)),
    }


def markdown(rows: list[dict]) -> str:
    head = ('| scheme | scenario | solver | n | windows | p50 [us] | p95 | p99 | max | iters p50 '
            '| changes p50 | active p50/max | guess exact | max abs dU |')
    lines = [head, '|' + '---|' * 14]
    for r in rows:
        s = r['solve_us']
        g = '-' if r['guess_exact_share'] is None else f'{100 * r["guess_exact_share"]:.1f}%'
        lines.append(
            f'| {r["scheme"]} | {r["scenario"]} | {r["solver"]}{" (default)" * r["default"]} '
            f'| {r["n"]} | {r["windows"]} | {s["p50"]:.0f} | {s["p95"]:.0f} | {s["p99"]:.0f} '
            f'| {s["max"]:.0f} | {r["iterations_p50"]:.0f} | {r["active_set_changes_p50"]:.0f} '
            f'| {r["active_constraints_p50"]:.0f}/{r["active_constraints_max"]} | {g} '
            f'| {r["max_abs_dU"]:.1e} |')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='a reduced walk (< 1 min)')
    parser.add_argument('--json', type=Path, default=None, help='write the summary here')
    parser.add_argument('--out', type=Path, default=Path('out/bench'),
                        help='directory for the table and plots')
    args = parser.parse_args(argv)
    params = WalkingParams()
    rows = []
    started = time.perf_counter()
    for scheme in ('constant',):
        for scenario in ('nominal', 'push'):
            records, info = run(params, scenario, args.quick)
            for mode in info['modes']:
                row = summarise(mode.name, records[mode.name], mode, scheme, scenario)
                row['n'] = info['n']
                rows.append(row)
    table = markdown(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    header = (f'Machine: {platform.processor() or platform.machine()}, Python '
              f'{platform.python_version()}; {time.perf_counter() - started:.0f} s.\n\n')
    (args.out / 'bench.md').write_text(header + table)
    print(header + table, end='')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
