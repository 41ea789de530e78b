"""The walk through a state estimator's noise (``lmpc-walking-bench --noise``): the walking
loop on the shipped settings (or ``--set`` changes), a long curved walk, and a robot that
tracks the references perfectly (its state at the next instant is the last reference's point
0) but reports that state with white noise, as an estimator would: sigma 3 mm, 20 mm/s and
0.3 m/s^2 by default (issue 20), with its accelerations or without (``--no-acceleration``:
many estimators send none), optionally a few milliseconds of stamp jitter.

    lmpc-walking-bench --noise [--minutes 10] [--sigma 0.003,0.02,0.3] [--no-acceleration]
                               [--jitter 0.003] [--seed 0] [--set NAME=VALUE ...] [--json PATH]
    lmpc-walking-bench --noise --seeds 8 [--set state_disturbance=0.5]   # walks held of 8

It reports the share of ticks published, the holds (how many, the first's time and reason),
how far the references jump (the ZMP reference from one tick to the next, and the state the
tick starts from against the previous reference's prediction for that instant: the part of
the noise the loop lets through), and the tick's compute (thread CPU time of ``tick`` and
``prepare_next``). While the loop holds, the robot's own controller is taken to hold it where
it is, at rest, until the loop resumes.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import Counter

import numpy as np

from ..core.plans import default_plan, walking_plan
from ..core.solvers import SolverOptions, make_solver
from ..loop.engine import build_engine
from ..loop.inout import StampedPlan
from ..loop.settings import Settings, default_values
from ..loop.walking_loop import WalkingLoop

EPOCH = 7_000_000_000
SIGMA = (0.003, 0.02, 0.3)  # [m, m/s, m/s^2] the noise of issue 20


def noisy_walk(minutes: float = 10.0, sigma: tuple[float, float, float] = SIGMA,
               acceleration: bool = True, jitter: float = 0.0, seed: int = 0,
               overrides: dict | None = None, time_limit: bool = False,
               default: bool = False) -> dict:
    """Walk ``minutes`` of a curved plan (``default``: the demo's default plan to its end
    and 3 s beyond) with noise on the state; the figures (see module)."""
    values = default_values() | dict(overrides or {})
    settings = Settings.from_values(values)
    engine = build_engine(settings)
    if not time_limit:  # a loaded machine must not change a solve
        engine = dataclasses.replace(engine, solver=make_solver(settings.solver, SolverOptions(
            tolerance=settings.solver_tolerance, max_iterations=settings.solver_max_iterations,
            time_budget=math.inf)))
    step_time = engine.params.timing.single_support_duration + \
        engine.params.timing.double_support_duration
    steps = max(4, int(minutes * 60.0 / step_time))
    plan = (default_plan(engine.params.timing) if default else
            walking_plan(steps, turn=0.05, timing=engine.params.timing))
    rng = np.random.default_rng(seed)
    scale = np.array(sigma, dtype=float)[:, None]
    events: list = []
    lp = WalkingLoop(engine, settings, on_event=events.append)
    period = engine.control_period_ns
    ticks = round((plan.last_touchdown + 3.0 if default else
                   min(minutes * 60.0, plan.last_touchdown + 3.0)) * 1e9) // period
    published = held = holds = 0
    first_hold = None
    zmp_steps, state_jumps, speed_jumps, cpu = [], [], [], []
    last_zmp = None
    truth = None
    was_holding = False
    try:
        lp.offer_plan(StampedPlan.of(plan, EPOCH), EPOCH)
        for k in range(ticks):
            t_ns = EPOCH + k * period
            c0 = time.thread_time()
            out = lp.tick(t_ns)
            lp.prepare_next()
            cpu.append(time.thread_time() - c0)
            refs = None if out is None else out.references
            holding = out is not None and out.record.safety != 0
            if holding and not was_holding:
                holds += 1
                if first_hold is None:
                    first_hold = (k * period * 1e-9, _hold_reason(events))
            was_holding = holding
            if refs is None:
                held += 1
                if truth is not None:
                    truth = truth.copy()
                    truth[1:] = 0.0  # its own controller holds it where it is
            else:
                published += 1
                if last_zmp is not None:
                    zmp_steps.append(float(np.linalg.norm(refs.zmp - last_zmp)))
                last_zmp = refs.zmp.copy()
                if truth is not None and out.step is not None:
                    # the state the tick started from, against the robot's true state there
                    state_jumps.append(float(np.linalg.norm(out.step.state[0] - truth[0])))
                    speed_jumps.append(float(np.linalg.norm(out.step.state[1] - truth[1])))
                truth = refs.states[0].copy()
            if truth is None:
                continue
            measured = truth + rng.standard_normal((3, 2)) * scale
            stamp = EPOCH + (k + 1) * period
            if jitter:
                stamp += int(rng.uniform(-jitter, jitter) * 1e9)
            if not acceleration:
                measured[2] = 0.0  # (an estimator without: row 2 not sent)
            lp.offer_state(measured, stamp, 'world', acceleration=acceleration)
    finally:
        lp.close()
    reasons = Counter(e.text.split(':')[0] for e in events if e.source.name == 'SAFETY')
    return {
        'minutes_walked': ticks * period * 1e-9 / 60.0, 'ticks': ticks,
        'published_share': published / max(ticks, 1), 'holds': holds,
        'first_hold': first_hold, 'held_ticks': held, 'safety_events': dict(reasons),
        'zmp_step_mm': _pct(zmp_steps, 1e3), 'state_vs_truth_mm': _pct(state_jumps, 1e3),
        'velocity_vs_truth_mm_s': _pct(speed_jumps, 1e3),
        'tick_cpu_ms': _pct(cpu, 1e3),
        'settings': {'sigma': list(sigma), 'acceleration': acceleration, 'jitter': jitter,
                     'seed': seed, 'overrides': dict(overrides or {})},
    }


def _overrides(items: list[str]) -> dict:
    """``name=value`` (``--set``) for any loop setting, typed like its shipped value."""
    shipped, out = default_values(), {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep or name not in shipped:
            raise SystemExit(f'--set {item!r}: expected name=value, name a parameter')
        kind = shipped[name]
        out[name] = (text.lower() in ('1', 'true', 'yes') if isinstance(kind, bool)
                     else type(kind)(text) if isinstance(kind, (int, float, str)) else text)
    return out


def _hold_reason(events: list) -> str:
    for e in reversed(events):
        if e.source.name == 'SAFETY':
            return e.text
    return ''


def _pct(values: list[float], scale: float) -> dict:
    if not values:
        return {'p50': math.nan, 'p99': math.nan, 'max': math.nan}
    a = np.asarray(values) * scale
    return {'p50': float(np.percentile(a, 50)), 'p99': float(np.percentile(a, 99)),
            'max': float(a.max())}


def markdown(rows: list[tuple[str, dict]]) -> str:
    lines = ['| run | walked [min] | published | holds | first hold | ZMP step p99 / max [mm] '
             '| QP start vs truth p99 / max [mm, mm/s] | tick CPU p50 / p99 [ms] |',
             '|---|---|---|---|---|---|---|---|']
    for name, r in rows:
        first = r['first_hold']
        fh = f'{first[0]:.3f} s: {first[1][:90]}' if first else '-'
        z, s, c = r['zmp_step_mm'], r['state_vs_truth_mm'], r['tick_cpu_ms']
        v = r['velocity_vs_truth_mm_s']
        lines.append(f"| {name} | {r['minutes_walked']:.2f} | {100 * r['published_share']:.1f}% "
                     f"| {r['holds']} | {fh} | {z['p99']:.2f} / {z['max']:.2f} "
                     f"| {s['p99']:.1f} / {s['max']:.1f}, {v['p99']:.0f} / {v['max']:.0f} "
                     f"| {c['p50']:.2f} / {c['p99']:.2f} |")
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    import argparse
    import json
    from pathlib import Path

    ap = argparse.ArgumentParser(prog='lmpc-walking-bench --noise', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--minutes', type=float, default=10.0)
    ap.add_argument('--sigma', default=','.join(map(str, SIGMA)),
                    help='noise sigma of position [m], velocity [m/s], acceleration [m/s^2]')
    ap.add_argument('--no-acceleration', action='store_true',
                    help='only the run without accelerations (default: with, then without)')
    ap.add_argument('--with-acceleration', action='store_true',
                    help='only the run with accelerations')
    ap.add_argument('--jitter', type=float, default=0.0, help='[s] uniform stamp jitter')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--seeds', type=int, default=0, metavar='N',
                    help='instead: the default plan walked to its end with N noise draws '
                    '(seeds 0..N-1, 2 ms of jitter unless --jitter), the walks held counted')
    ap.add_argument('--set', action='append', metavar='NAME=VALUE',
                    help='a loop setting other than the shipped one (repeatable)')
    ap.add_argument('--json', type=Path, default=None)
    args = ap.parse_args(argv)
    sigma = tuple(float(x) for x in args.sigma.split(','))
    overrides = _overrides(args.set or [])
    runs = [True, False]
    if args.no_acceleration:
        runs = [False]
    elif args.with_acceleration:
        runs = [True]
    if args.seeds:
        held = [noisy_walk(0.0, sigma, False, args.jitter or 0.002, seed, overrides,
                           default=True)['holds'] > 0 for seed in range(args.seeds)]
        print(f'default plan, without accelerations: {sum(held)} of {len(held)} walks held '
              f'(seeds held: {[k for k, h in enumerate(held) if h]})')
        return 0
    rows = []
    for acc in runs:
        name = 'with accelerations' if acc else 'without accelerations'
        rows.append((name, noisy_walk(args.minutes, sigma, acc, args.jitter, args.seed,
                                      overrides)))
    print(markdown(rows), end='')
    for name, r in rows:
        if r['first_hold']:
            print(f'- {name}: first hold at {r["first_hold"][0]:.3f} s: {r["first_hold"][1]}')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(dict(rows), indent=2))
    return 0
