"""Push benchmark (a script, not a test): how often lateral pushes lose the walk, and the
largest push the closed loop absorbs with fixed footsteps.

On the shipped parameters (config/hrp2.yaml: variable sampling, the 5 ms loop, the
active-set solver) and the default walk, the CoM velocity jumps sideways (across footstep
5's heading, to the left or the right) at phases 0.0-0.7 s after footstep 5's touchdown (0.0:
double support, then single support). A walk is lost when the measured state's capture point
leaves the region the footsteps can still reach, when the simulated ZMP leaves its polygon,
or when it does not end at rest over the final stance (``push_trials.py``).

1. Walk-loss rates over push sizes x phases x sides for the optimal solver, the active-set
   capped at 1, 2 and 3 iterations, and time-capped (``--time-cap``, CPU time of the
   solve's thread: the only figures here that depend on the machine), in one run.
2. The largest push absorbed at each phase and side (bisection to ``--resolution``): the
   physical limit of the fixed footsteps (the capture region of ``core.viability``, from
   the unpushed state), the walking QP (the shipped one: the paper's eq. 11 with the
   terminal capture-point cost of ``capture_weight``) with and without the recovery QP,
   and, to settle the design question of issue 7, a reference: the same QP with the
   terminal capture point constrained to that region (dense, quadprog) with and without a
   soft recovery.
3. The viability check's cost per tick.

    lmpc-walking-bench --pushes [--quick] [--json PATH] [--out DIR]
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import quadprog

from ..core.config import load_walking_params
from ..core.controller import RecedingHorizonController
from ..core.params import WalkingParams
from ..core.plans import default_plan, walking_plan
from ..core.qp import WindowQP
from ..core.recovery import PENALTY, Recovery
from ..core.sampling import SamplingScheme, make_scheme
from ..core.simulation import Push
from ..core.solvers import QPSolution, SolverOptions, SolverStatus, make_solver
from ..core.solvers.active_set_ import ActiveSetSettings
from ..core.viability import CaptureRegion, capture_point, check_step
from .push_trials import Outcome, lateral, push_trial

STEP = 5
SIDES = {'left': 1.0, 'right': -1.0}
GRID_PHASES = tuple(round(0.1 * i, 2) for i in range(8))
LIMIT_PHASES = {'double support': (0.0, 0.05),
                'single support': tuple(round(0.1 * i, 2) for i in range(1, 8))}


# ---- the reference: the walking QP with a terminal capture-point constraint ------------

def _terminal_rows(qp: WindowQP, region: CaptureRegion) -> tuple[np.ndarray, np.ndarray]:
    """Rows A U + b >= 0 of xi_N in V(t_N): xi_N = (Pps + Pvs / omega)[N] x_hat +
    (Ppu + Pvu / omega)[N] U per axis, and V's facets u . xi <= h."""
    pr, w = qp.seq.prediction, region.omega
    u, h = region.facets(qp.t0 + pr.times[-1])
    Pxs, Pxu = pr.Pps[-1] + pr.Pvs[-1] / w, pr.Ppu[-1] + pr.Pvu[-1] / w
    A = -np.hstack((u[:, [0]] * Pxu, u[:, [1]] * Pxu))
    return A, h - u @ (Pxs @ qp.state)


class CaptureConstrained:
    """quadprog on the window's QP plus the terminal capture rows (hard): INFEASIBLE when
    the fixed footsteps cannot stop the previewed CoM."""

    name = 'capture-quadprog'

    def __init__(self, region: CaptureRegion) -> None:
        self.region = region
        self.binding = False  # the last solve's terminal rows had a positive multiplier

    def solve(self, qp: WindowQP, warm=None) -> QPSolution:
        A, b = _terminal_rows(qp, self.region)
        E, e = np.vstack((qp.E_bar, A)), np.concatenate((qp.e_bar, b))
        p = qp.n_eq
        C = np.vstack((qp.A_eq, E)).T if p else E.T
        rhs = np.concatenate((qp.b_eq, -e)) if p else -e
        t = time.perf_counter()
        try:
            U, *_, lam, _ = quadprog.solve_qp(np.array(qp.seq.H), -qp.g,
                                              np.ascontiguousarray(C), rhs, p)
        except ValueError:
            return QPSolution(U=np.full(qp.n, np.nan), multipliers=np.zeros(qp.m),
                              active=np.zeros(0, dtype=np.intp),
                              status=SolverStatus.INFEASIBLE, iterations=0,
                              solve_time=time.perf_counter() - t, solver=self.name)
        self.binding = float(np.max(lam[p + qp.m:], initial=0.0)) > 1e-10
        lam = lam[p:p + qp.m]
        return QPSolution(U=U, multipliers=lam, active=np.flatnonzero(lam > 1e-10),
                          status=SolverStatus.OPTIMAL, iterations=0,
                          solve_time=time.perf_counter() - t, solver=self.name)


class CaptureSoft:
    """Its recovery: the terminal rows softened by one slack with an exact penalty (the ZMP
    rows kept hard), so that the previewed capture point ends as close to the region as the
    feet allow."""

    name = 'capture-soft'

    def __init__(self, region: CaptureRegion, penalty: float = PENALTY) -> None:
        self.region, self.penalty = region, penalty

    def solve(self, qp: WindowQP) -> Recovery:
        A, b = _terminal_rows(qp, self.region)
        n, m, p, q = qp.n, qp.m, qp.n_eq, len(b)
        H = np.zeros((n + 1, n + 1))
        H[:n, :n] = qp.seq.H
        H[n, n] = 1.0  # the penalty stays exact with a curvature on the slack
        a = -np.concatenate((qp.g, [self.penalty]))
        rows = np.zeros((p + m + q + 1, n + 1))
        if p:
            rows[:p, :n] = qp.A_eq
        rows[p:p + m, :n] = qp.E_bar
        rows[p + m:p + m + q, :n] = A
        rows[p + m:p + m + q, n] = 1.0
        rows[-1, n] = 1.0
        rhs = np.concatenate((qp.b_eq, -qp.e_bar, -b, [0.0]))
        t = time.perf_counter()
        x, *_, lam, _ = quadprog.solve_qp(H, a, np.ascontiguousarray(rows.T), rhs, p)
        sol = QPSolution(U=x[:n], multipliers=lam[p:p + m], active=np.zeros(0, dtype=np.intp),
                         status=SolverStatus.OPTIMAL, iterations=0,
                         solve_time=time.perf_counter() - t, solver=self.name)
        return Recovery(solution=sol, slack=np.zeros(qp.seq.N))  # the ZMP stays inside


# ---- the solvers compared ---------------------------------------------------------------

@dataclass(frozen=True)
class Mode:
    name: str
    make: Callable[[object], RecedingHorizonController]  # plan -> controller


def _active_set(max_iterations: int | None = None, time_budget: float | None = None):
    settings = ActiveSetSettings(clock=time.thread_time) if time_budget is not None else None
    return make_solver('active-set', SolverOptions(max_iterations=max_iterations,
                                                   time_budget=time_budget), settings=settings)


Overrides = tuple[tuple[str, Any], ...]


@functools.lru_cache(maxsize=4)
def shipped(overrides: Overrides = ()) -> tuple[WalkingParams, SamplingScheme]:
    """The shipped parameters (with ``overrides``, (name, value) pairs of core parameters)
    and their sampling scheme, built once (its 40 sequences' matrices take about a second):
    every trial's controller shares them."""
    params = load_walking_params().with_values(**dict(overrides))
    return params, make_scheme(params)


def parse_overrides(items: list[str] | None) -> Overrides:
    """``name=value`` strings (``--set``) as (name, value) pairs, the value typed like the
    parameter's default (a bool from true/false, a tuple from a comma list)."""
    defaults = WalkingParams().flat()
    out = []
    for item in items or ():
        name, sep, text = item.partition('=')
        if not sep or name not in defaults:
            raise SystemExit(f'--set {item!r}: expected name=value, name one of '
                             f'{", ".join(defaults)}')
        kind = defaults[name]
        if isinstance(kind, bool):
            value: Any = text.lower() in ('1', 'true', 'yes')
        elif isinstance(kind, tuple):
            value = tuple(float(v) for v in text.split(','))
        else:
            value = type(kind)(text)
        out.append((name, value))
    return tuple(out)


def grid_modes(time_cap: float, overrides: Overrides = ()) -> list[Mode]:
    params, scheme = shipped(overrides)

    def mode(name, **kw):
        return Mode(name, lambda plan: RecedingHorizonController(
            params, plan, _active_set(**kw), scheme=scheme))

    return [mode('optimal'), mode('1 iteration', max_iterations=1),
            mode('2 iterations', max_iterations=2), mode('3 iterations', max_iterations=3),
            mode(f'time cap {time_cap * 1e6:.0f} us', time_budget=time_cap)]


LIMIT_KEYS = ('paper', 'paper+recovery', 'capture', 'capture+soft')  # limit_modes' order


def limit_modes(overrides: Overrides = ()) -> list[Mode]:
    params, scheme = shipped(overrides)

    def paper(recovery):
        return lambda plan: RecedingHorizonController(params, plan, _active_set(),
                                                      scheme=scheme, recovery=recovery)

    def capture(soft):
        def make(plan):
            c = RecedingHorizonController(params, plan, make_solver('quadprog'),
                                          scheme=scheme, recovery=None)
            region = CaptureRegion(c.schedule, params.lip.omega)
            c.solver = CaptureConstrained(region)
            c.recovery = CaptureSoft(region) if soft else None
            return c
        return make

    return [Mode('QP, hard only', paper(None)),
            Mode('QP + recovery QP', paper(True)),
            Mode('QP + terminal capture constraint, hard only', capture(False)),
            Mode('QP + terminal capture constraint + soft recovery', capture(True))]


# ---- trials --------------------------------------------------------------------------------

class Walks:
    """The default walk, unpushed (optimal solver): trials start from its state shortly
    before their push, so that the solver under test is warm when the push lands."""

    def __init__(self, plan=None, overrides: Overrides = ()) -> None:
        self.plan = plan or default_plan()
        self.overrides = overrides
        self.params, scheme = shipped(overrides)
        c = RecedingHorizonController(self.params, self.plan, _active_set(), scheme=scheme)
        self.tick = c.control_period
        self.window = c.scheme.period
        self.steps: list = []
        self.unpushed = push_trial(c, None, on_tick=self.steps.append)
        self.states = {round(s.t / self.tick): s.state for s in self.steps}  # by tick index
        self.region = CaptureRegion(c.schedule, self.params.lip.omega)
        self.inset = c.schedule.foot.zmp_margin

    def start(self, t: float, lead: float = 0.5) -> tuple[float, np.ndarray]:
        """A window start ``lead`` before t, and the state there."""
        t0 = math.floor((t - lead) / self.window + 1e-6) * self.window
        return t0, self.states[round(t0 / self.tick)].copy()

    def push(self, phase: float, side: float, speed: float) -> Push:
        return Push(self.plan[STEP].time + phase, lateral(self.plan, STEP, side * speed))

    def trial(self, mode: Mode, phase: float, side: float, speed: float,
              whole: bool = False) -> Outcome:
        """One pushed walk: from the start (``whole``), or from the unpushed walk's state
        0.5 s before the push (an optimal solver's result does not depend on its warm
        start; a capped one's does, so the grid walks whole)."""
        push = self.push(phase, side, speed)
        start = None if whole else self.start(push.time)
        return push_trial(mode.make(self.plan), push, start=start)

    def physical_limit(self, phase: float, side: float) -> float:
        """The largest push whose capture point stays in the region the footsteps can reach
        (from the unpushed state at the tick the push lands on)."""
        t = self.plan[STEP].time + phase
        x = self.states[round(t / self.tick)]
        d = np.asarray(lateral(self.plan, STEP, side))
        w = self.params.lip.omega
        xi = capture_point(x, w)
        lo, hi = 0.0, 2.0
        for _ in range(50):
            mid = (lo + hi) / 2
            # on the real soles (the schedule's polygons are shrunk by zmp_margin)
            inside = self.region.margins([t], [xi + mid / w * d])[0] >= -self.inset
            lo, hi = (mid, hi) if inside else (lo, mid)
        return lo


def largest_absorbed(walks: Walks, mode: Mode, phase: float, side: float,
                     resolution: float, high: float) -> float:
    """Bisection on the push size in [0, high]: the largest kept (the unpushed walk is)."""
    lo, hi = 0.0, high
    while hi - lo > resolution:
        mid = (lo + hi) / 2
        if walks.trial(mode, phase, side, mid).lost:
            hi = mid
        else:
            lo = mid
    return lo


def terminal_activity(walks: Walks) -> dict:
    """The unperturbed walk with the terminal capture constraint: on how many ticks it binds,
    and its summed objective against the QP's without it (each on its own walk)."""
    params, scheme = shipped(walks.overrides)
    c = RecedingHorizonController(params, walks.plan, make_solver('quadprog'), scheme=scheme,
                                  recovery=None)
    c.solver = CaptureConstrained(CaptureRegion(c.schedule, params.lip.omega))
    binding, cost = [], []

    def tick(step):
        binding.append(c.solver.binding)
        cost.append(step.qp.objective(step.U))

    out = push_trial(c, None, on_tick=tick)
    paper = sum(s.qp.objective(s.U) for s in walks.steps)
    return {'ticks': len(binding), 'binding': int(sum(binding)), 'kept': not out.lost,
            'objective_ratio': float(sum(cost) / paper)}


def preview_reach(walks: Walks, tolerance: float = 1e-3) -> dict:
    """How far ahead the unpushed walk's previews stay viable: per tick, the first previewed
    sample whose capture point is more than ``tolerance`` outside V(t) (its time after the
    tick; the whole preview when none is). Figures in s over the ticks."""
    region, reach = walks.region, []
    for s in walks.steps:
        later = np.flatnonzero(s.times > s.t + 1e-12)
        xi = capture_point(s.states_at(later), region.omega)
        bad = np.flatnonzero(region.margins(s.times[later], xi) < -tolerance)
        end = s.times[later[bad[0]]] if len(bad) else s.times[-1]
        reach.append(float(end - s.t))
    r = np.array(reach)
    full = np.array([s.times[-1] - s.t for s in walks.steps])
    return {'ticks': len(r), 'min_s': float(r.min()), 'p10_s': float(np.percentile(r, 10)),
            'median_s': float(np.median(r)),
            'whole_preview_share': float(np.mean(r >= full - 1e-9))}


def viability_cost(walks: Walks) -> dict:
    """CPU time of ``check_step`` per tick [us], on the unpushed walk's ticks."""
    steps, region = walks.steps, walks.region
    times = []
    for s in steps:
        t = time.thread_time()
        check_step(s, region)
        times.append(time.thread_time() - t)
    t = np.array(times) * 1e6
    return {'ticks': len(t), 'p50_us': float(np.median(t)), 'p99_us': float(np.percentile(t, 99)),
            'share_of_tick_p50': float(np.median(t) / (walks.tick * 1e6))}


# ---- report ----------------------------------------------------------------------------------

def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(','))


def grid(walks: Walks, modes: list[Mode], sizes: tuple[float, ...],
         phases: tuple[float, ...], sides: dict[str, float]) -> dict:
    out = {}
    for speed in sizes:
        for mode in modes:
            lost = [(phase, side) for side in sides for phase in phases
                    if walks.trial(mode, phase, sides[side], speed, whole=True).lost]
            out[(speed, mode.name)] = lost
            print(f'  {speed:.2f} m/s, {mode.name}: lost {len(lost)} of '
                  f'{len(sides) * len(phases)}', flush=True)
    return out


def grid_table(result: dict, modes: list[Mode], sizes, phases, sides) -> str:
    n = len(sides) * len(phases)
    lines = ['| push [m/s] | ' + ' | '.join(m.name for m in modes) + ' |',
             '|---|' + '---|' * len(modes)]
    for speed in sizes:
        cells = [f'{len(result[(speed, m.name)])}/{n} '
                 f'({100 * len(result[(speed, m.name)]) / n:.0f}%)' for m in modes]
        lines.append(f'| {speed:.2f} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def limits_table(limits: dict, modes: list[Mode]) -> str:
    head = '| support | phase [s] | side | physical limit | ' + ' | '.join(
        m.name for m in modes) + ' |'
    lines = [head, '|---|---|---|---|' + '---|' * len(modes)]
    for (kind, phase, side), row in limits.items():
        lines.append(f'| {kind} | {phase:.2f} | {side} | {row["physical"]:.3f} | '
                     + ' | '.join(f'{row[m.name]:.3f}' for m in modes) + ' |')
    lines.append('')
    lines.append('| support | ' + 'physical limit | ' + ' | '.join(m.name for m in modes)
                 + ' |')
    lines.append('|---|---|' + '---|' * len(modes))
    for kind in LIMIT_PHASES:
        rows = [r for (k, _, _), r in limits.items() if k == kind]
        if not rows:
            continue
        cells = [f'{min(r[m.name] for r in rows):.3f} / '
                 f'{np.mean([r[m.name] / r["physical"] for r in rows]) * 100:.0f}%'
                 for m in modes]
        lines.append(f'| {kind}: smallest / mean share of the limit | '
                     f'{min(r["physical"] for r in rows):.3f} / 100% | ' + ' | '.join(cells)
                     + ' |')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='lmpc-walking-bench --pushes',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='one push size, four phases, a coarse bisection (a few minutes)')
    parser.add_argument('--sizes', type=_floats, default=None,
                        help='push sizes of the walk-loss grid [m/s], e.g. 0.05,0.1')
    parser.add_argument('--phases', type=_floats, default=None,
                        help='phases of the grid [s after the touchdown]')
    parser.add_argument('--sides', default='left,right', help='left, right or both')
    parser.add_argument('--limit-phases', type=_floats, default=None,
                        help='phases of the largest-push search (< 0.1: double support)')
    parser.add_argument('--steps', type=int, default=None,
                        help='a straight walk of this many steps (>= 4) instead of the default')
    parser.add_argument('--time-cap', type=float, default=1e-4,
                        help='CPU time per solve of the time-capped solver [s]')
    parser.add_argument('--resolution', type=float, default=None,
                        help='of the largest push absorbed [m/s] (default 0.005)')
    parser.add_argument('--limit-modes', default=None,
                        help='of the largest-push search, a comma list of: paper, '
                        'paper+recovery, capture, capture+soft (default: all)')
    parser.add_argument('--set', action='append', metavar='NAME=VALUE',
                        help='a core parameter other than the shipped one (repeatable), e.g. '
                        'capture_weight=0')
    parser.add_argument('--json', type=Path, default=None, help='write the figures here')
    parser.add_argument('--out', type=Path, default=Path('out/bench'),
                        help='directory for pushes.md')
    args = parser.parse_args(argv)
    overrides = parse_overrides(args.set)
    started = time.perf_counter()
    sides = {k: SIDES[k] for k in args.sides.split(',')}
    sizes = args.sizes or ((0.10,) if args.quick else (0.05, 0.10, 0.15))
    phases = args.phases or (GRID_PHASES[::2] if args.quick else GRID_PHASES)
    if args.limit_phases is not None:
        limit_phases = {kind: tuple(p for p in args.limit_phases if (p < 0.1) == (i == 0))
                        for i, kind in enumerate(LIMIT_PHASES)}
    else:
        limit_phases = ({k: v[:1] for k, v in LIMIT_PHASES.items()} if args.quick
                        else LIMIT_PHASES)
    resolution = args.resolution or (0.05 if args.quick else 0.005)
    walks = Walks(walking_plan(args.steps) if args.steps else None, overrides)
    modes = grid_modes(args.time_cap, overrides)
    print('walk-loss grid:', flush=True)
    result = grid(walks, modes, sizes, phases, sides)
    lmodes = limit_modes(overrides)
    if args.limit_modes:
        keys = args.limit_modes.split(',')
        unknown = set(keys) - set(LIMIT_KEYS)
        if unknown:
            raise SystemExit(f'--limit-modes: unknown {sorted(unknown)}; one of {LIMIT_KEYS}')
        lmodes = [m for k, m in zip(LIMIT_KEYS, lmodes, strict=True) if k in keys]
    limits: dict = {}
    print('largest push absorbed:', flush=True)
    for kind, kind_phases in limit_phases.items():
        for phase in kind_phases:
            for side, sign in sides.items():
                row = {'physical': walks.physical_limit(phase, sign)}
                high = row['physical'] + 2 * resolution  # beyond: lost at the push's tick
                for mode in lmodes:
                    row[mode.name] = largest_absorbed(walks, mode, phase, sign, resolution,
                                                      high)
                limits[(kind, phase, side)] = row
                print(f'  {kind} {phase:.2f} s {side}: ' + ', '.join(
                    f'{k} {v:.3f}' for k, v in row.items()), flush=True)
    cost = viability_cost(walks)
    reach = preview_reach(walks)
    terminal = terminal_activity(walks)
    lost_optimal = {speed: result[(speed, 'optimal')] for speed in sizes}
    lines = [f'lmpc-walking-bench --pushes{" --quick" * args.quick}: {platform.machine()}, '
             f'Python {platform.python_version()}, {time.perf_counter() - started:.0f} s; the '
             'shipped parameters (config/hrp2.yaml)'
             + ''.join(f', {k} = {v}' for k, v in overrides) + ', '
             f'{"the default walk" if not args.steps else f"a walk of {args.steps} steps"}, '
             'lateral pushes across '
             f'footstep {STEP} at phases {", ".join(f"{p:.2f}" for p in phases)} s after its '
             f'touchdown, to the {" and the ".join(sides)}; lost: the capture point leaves the '
             'region the footsteps can reach, the ZMP its polygon (by more than 1 mm), or the '
             'walk does not end at rest over the final stance.', '',
             '## Walk-loss rate (lost / trials)', '',
             grid_table(result, modes, sizes, phases, sides)]
    for speed, lost in lost_optimal.items():
        if lost:
            where = ', '.join(f'{side} at {phase:.1f} s (physical limit '
                              f'{walks.physical_limit(phase, SIDES[side]):.3f} m/s)'
                              for phase, side in lost)
            lines.append(f'- optimal solver, {speed:.2f} m/s: lost {where}')
    for (speed, name), lost in result.items():
        extra = sorted(set(lost) - set(lost_optimal[speed]))
        if extra:
            lines.append(f'- {name}, {speed:.2f} m/s, lost where the optimal solver is not: '
                         + ', '.join(f'{side} at {phase:.1f} s' for phase, side in extra))
    u = walks.unpushed
    lines += ['', f'Unpushed: {"lost (" + u.reason + ")" if u.lost else "kept"}, worst capture '
              f'point margin {u.worst_capture_margin * 1e3:.2f} mm, worst ZMP margin '
              f'{u.worst_zmp_margin * 1e3:.3f} mm; its previews stay viable (capture point '
              f'within 1 mm of V) {reach["min_s"]:.2f} s ahead at worst, {reach["p10_s"]:.2f} s '
              f'(p10), {reach["median_s"]:.2f} s (median), the whole preview on '
              f'{100 * reach["whole_preview_share"]:.0f}% of the ticks.', '',
              f'## Largest lateral push absorbed [m/s] (bisection to {resolution} m/s)', '',
              limits_table(limits, lmodes),
              f'Unpushed, the terminal capture constraint binds on {terminal["binding"]} of '
              f'{terminal["ticks"]} ticks; summed objective {terminal["objective_ratio"]:.3f}x '
              "the QP's without it.", '',
              f'## Viability check: {cost["p50_us"]:.0f} us per tick (p50, CPU time), p99 '
              f'{cost["p99_us"]:.0f} us, {100 * cost["share_of_tick_p50"]:.1f}% of the 5 ms '
              'tick', '']
    text = '\n'.join(lines)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'pushes.md').write_text(text)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({
            'grid': {f'{s:.2f} {n}': [[p, side] for p, side in v]
                     for (s, n), v in result.items()},
            'limits': {f'{k} {p:.2f} {side}': v for (k, p, side), v in limits.items()},
            'viability_check': cost, 'terminal_unpushed': terminal,
            'unpushed': {'lost': u.lost, 'reason': u.reason,
                         'worst_capture_margin': u.worst_capture_margin,
                         'worst_zmp_margin': u.worst_zmp_margin, 'preview_reach': reach},
            'overrides': dict(overrides)}, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
