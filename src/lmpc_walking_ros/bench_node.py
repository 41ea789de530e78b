"""Rate benchmark of the node (a script, not a test): the real node on wall-clock time, its
timer at ``--rate``, open loop on a long straight walk, for each executor, with the other core
idle and busy (a busy-loop process). Each run is a fresh process.

Prints the achieved rate, the period between tick starts (p50/p99/max), tick compute (state
read -> references published, p50/p99/max), split into the solve, the core's window
construction (``controller.step`` less the solve) and the node's share (the rest: state read,
the loop's own work, publishing), the tick's CPU time (thread time: a compute far above it
means the thread was preempted) and deadline misses (compute > period). Every figure is read
off the node's per-tick records (``node.tick_observers``).
Before each run it waits for the machine to be idle (other jobs distort the figures) and
reports the idle share it found.

    lmpc-walking-bench-node [--duration 60] [--rate 200] [--executors single,events]
                            [--loads idle,busy] [--json out/bench_node.json]
    lmpc-walking-bench-node --encoders     # the CDR encoders against message objects
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _busy() -> None:  # pragma: no cover - runs in the load process
    while True:
        pass


def measure(executor_name: str, rate: float, duration: float, solver: str | None) -> dict:
    """One run in this process: the node ticking at ``rate`` for ``duration`` seconds; the
    figures are the per-tick records' timing (``loop.record.TickTiming``)."""
    import rclpy
    from rclpy.parameter import Parameter

    from .core.plans import walking_plan
    from .ros import conversions as cv
    from .ros.interface import FOOTSTEP_PLAN
    from .ros.main import make_executor
    from .ros.node import WalkingPatternGenerator

    period = 1.0 / rate
    sub = round(0.02 / period)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    records: list = []
    try:
        overrides = [Parameter('sub_intervals', value=sub)]  # control period 20 ms / sub
        if solver:
            overrides.append(Parameter('solver', value=solver))
        node = WalkingPatternGenerator(context=ctx, parameter_overrides=overrides)
        solver = node.get_parameter('solver').value
        node.tick_observers.append(records.append)
        publisher = rclpy.create_node('bench_planner', context=ctx)
        pub = publisher.create_publisher(FOOTSTEP_PLAN.type, FOOTSTEP_PLAN.name,
                                         FOOTSTEP_PLAN.qos)
        executor = make_executor(executor_name, ctx)
        executor.add_node(node)
        executor.add_node(publisher)
        steps = math.ceil((duration + 5.0) / 0.8)
        assert node.start()  # then the plan, starting now (configure takes a while)
        now = node.get_clock().now().nanoseconds
        pub.publish(cv.path_from_plan(walking_plan(steps), now, 'world'))
        warm_until = time.perf_counter() + 1.0
        while time.perf_counter() < warm_until:
            executor.spin_once(timeout_sec=0.05)
        records.clear()
        end = time.perf_counter() + duration
        while time.perf_counter() < end:
            executor.spin_once(timeout_sec=0.05)
        fallbacks = node.stats.fallbacks
        executor.shutdown()
        node.destroy_node()
        publisher.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    timings = [r.timing for r in records]
    per = np.diff([t.started for t in timings]) * 1e3

    def ms(values: list[float], keys: tuple[str, ...] = ('p50', 'p99', 'max')) -> dict:
        a = np.array(values) * 1e3
        out = {'p50': float(np.median(a)), 'p99': float(np.percentile(a, 99)),
               'max': float(a.max())}
        return {k: out[k] for k in keys}

    return {
        'executor': executor_name, 'rate_hz': rate, 'duration_s': duration, 'solver': solver,
        'ticks': len(records), 'achieved_hz': len(records) / duration,
        'period_ms': ms(list(per * 1e-3)),
        'compute_ms': ms([t.compute for t in timings]),
        'solve_ms': ms([t.solve for t in timings]),
        'tick_cpu_ms': ms([t.cpu for t in timings]),
        'core_window_ms': ms([t.window for t in timings], ('p50', 'p99')),
        'node_share_ms': ms([t.compute - t.window - t.solve for t in timings], ('p50', 'p99')),
        'deadline_misses': int(sum(r.deadline_miss for r in records)),
        'fallback_ticks': int(fallbacks),
    }


def cpu_idle(seconds: float = 2.0) -> float:
    """Share of the machine's CPU time idle over ``seconds`` (from /proc/stat)."""
    def sample() -> tuple[int, int]:
        with open('/proc/stat', encoding='ascii') as f:
            v = [int(x) for x in f.readline().split()[1:]]
        return v[3] + v[4], sum(v)  # idle + iowait, total
    i0, t0 = sample()
    time.sleep(seconds)
    i1, t1 = sample()
    return (i1 - i0) / max(t1 - t0, 1)


def wait_idle(limit: float, patience: float) -> float:
    """Wait (up to ``patience`` s) until the machine is at least ``limit`` idle; return the
    idle share measured last, so that a run on a busy machine is visible in the table."""
    deadline = time.monotonic() + patience
    idle = cpu_idle()
    while idle < limit and time.monotonic() < deadline:
        print(f'machine only {100 * idle:.0f}% idle: waiting', file=sys.stderr, flush=True)
        time.sleep(10.0)
        idle = cpu_idle()
    return idle


def run_one(executor: str, rate: float, duration: float, load: str,
            solver: str | None) -> dict:
    """A fresh process for the run; a busy-loop process beside it when ``load == 'busy'``."""
    busy = None
    if load == 'busy':
        busy = multiprocessing.get_context('spawn').Process(target=_busy, daemon=True)
        busy.start()
    try:
        out = subprocess.run(
            [sys.executable, '-m', 'lmpc_walking_ros.bench_node', '--child', executor,
             '--rate', str(rate), '--duration', str(duration)]
            + (['--solver', solver] if solver else []),
            capture_output=True, text=True, timeout=duration + 120,
            env=dict(os.environ, RCUTILS_LOGGING_SEVERITY='WARN'))
    finally:
        if busy is not None:
            busy.terminate()
            busy.join()
    if out.returncode != 0:
        raise RuntimeError(f'benchmark run failed:\n{out.stderr[-3000:]}')
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row['load'] = 'other core busy' if load == 'busy' else 'idle'
    return row


def markdown(rows: list[dict]) -> str:
    lines = ['| executor | other core | target [Hz] | achieved [Hz] | period p50/p99/max [ms] '
             '| compute p50/p99/max [ms] | solve p50/p99/max [ms] | core window p50/p99 [ms] '
             '| node share p50/p99 [ms] | tick CPU p50/p99/max [ms] | deadline misses | ticks '
             '| idle before |', '|' + '---|' * 13]
    for r in rows:
        p, c, s, u = r['period_ms'], r['compute_ms'], r['solve_ms'], r['tick_cpu_ms']
        w, o = r['core_window_ms'], r['node_share_ms']
        lines.append(f'| {r["executor"]} | {r["load"]} | {r["rate_hz"]:g} | '
                     f'{r["achieved_hz"]:.1f} | {p["p50"]:.2f} / {p["p99"]:.2f} / '
                     f'{p["max"]:.2f} | {c["p50"]:.2f} / {c["p99"]:.2f} / {c["max"]:.2f} | '
                     f'{s["p50"]:.2f} / {s["p99"]:.2f} / {s["max"]:.2f} | '
                     f'{w["p50"]:.2f} / {w["p99"]:.2f} | {o["p50"]:.2f} / {o["p99"]:.2f} | '
                     f'{u["p50"]:.2f} / {u["p99"]:.2f} / {u["max"]:.2f} | '
                     f'{r["deadline_misses"]} | {r["ticks"]} | '
                     f'{100 * r.get("idle_before", float("nan")):.0f}% |')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--duration', type=float, default=60.0, help='seconds per run')
    parser.add_argument('--rate', type=float, default=200.0, help='control rate [Hz]')
    parser.add_argument('--executors', default='single,events')
    parser.add_argument('--loads', default='idle,busy')
    parser.add_argument('--solver', default=None,
                        help="QP backend (default: config/hrp2.yaml's solver)")
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--patience', type=float, default=600.0,
                        help='wait up to this long [s] for an idle machine before each run')
    parser.add_argument('--encoders', action='store_true',
                        help='instead: time the CDR encoders against message objects')
    parser.add_argument('--child', default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.encoders:
        from . import bench_cdr
        print(f'Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} '
              f'cores, Python {platform.python_version()}; median thread CPU time of one '
              'publication.\n')
        print(bench_cdr.markdown(bench_cdr.measure()), end='')
        return 0
    if args.child:
        print(json.dumps(measure(args.child, args.rate, args.duration, args.solver)))
        return 0
    rows = []
    for load in args.loads.split(','):
        for executor in args.executors.split(','):
            idle = wait_idle(0.9, args.patience)
            rows.append(run_one(executor, args.rate, args.duration, load, args.solver))
            rows[-1]['idle_before'] = idle
            print(markdown(rows[-1:]).splitlines()[-1], flush=True)
    header = (f'Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
              f'Python {platform.python_version()}; solver {rows[0]["solver"]}, '
              f'{args.duration:g} s per run.\n\n')
    print('\n' + header + markdown(rows), end='')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
