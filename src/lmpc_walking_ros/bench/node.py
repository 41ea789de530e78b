"""Rate benchmark of the node (a script, not a test): the real node on wall-clock time, its
timer at ``--rate``, open loop on a long straight walk, for each executor, with the other cores
idle or busy (``busy``: one busy-loop process, the other core; ``busy2``: two, every core).
Each run is a fresh process that discovers nothing beyond itself.

Prints the achieved rate, control instants missed, the period between tick starts
(p50/p99/max), tick compute (state read -> references published), the solve, the tick's CPU
time (thread time, the whole tick: a compute far above it means the thread was preempted),
deadline misses (compute > period) and how many of them fell in a stall of the virtual
machine (``stall_watch.py``: a watcher process beside the node sees the hypervisor stop a CPU;
the table gives the stalls it saw, the longest, and the time stolen from every CPU), late
references (published after the next control instant), solves stopped early and fallback
ticks, and the longest run of consecutive ticks
stopped early or on a fallback (a loaded machine should degrade a tick or two, not a walk);
then where the time of a tick went (the record's timing fields), every garbage collection,
and, with ``--rebuild-every``, the loop's period while rebuilds are built and swapped in.
Every figure is read off the node's per-tick records (``node.tick_observers``).

``--variants`` compares parameter sets in one run, interleaved ``--rounds`` times (e.g.
``'shipped;blas_threads=0'``: A/B of one parameter). Before each run it waits (up to
``--patience``) for the machine to be idle and reports the idle share it found.

    lmpc-walking-bench-node [--duration 60] [--rate 200] [--executors single,events]
                            [--loads idle,busy,busy2] [--solver proxsuite]
                            [--variants 'shipped;name=value,...'] [--rounds 1]
                            [--rebuild-every 0] [--replan-rate 0] [--records DIR]
                            [--json out/bench_node.json]
    lmpc-walking-bench-node --encoders     # the CDR encoders against message objects
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .machine_load import BusyLoops, load_name
from .stall_watch import StallWatch, during_stalls


def parse_overrides(text: str) -> dict:
    """'name=value,name=value' (values read as YAML: 1, 0.5, true, proxsuite) -> dict;
    'shipped' or '' -> {}."""
    import yaml

    out = {}
    for item in filter(None, (x.strip() for x in text.split(','))):
        if item == 'shipped':
            continue
        name, sep, value = item.partition('=')
        if not sep:
            raise ValueError(f'{item!r}: expected name=value')
        out[name.strip()] = yaml.safe_load(value)
    from ..loop.settings import SPECS

    for name, value in out.items():  # '0' for a double parameter is 0.0
        spec = SPECS.get(name)
        if spec is not None and spec.type is float and isinstance(value, int):
            out[name] = float(value)
    return out


def measure(executor_name: str, rate: float, duration: float, solver: str | None,
            overrides: dict | None = None, rebuild_every: float = 0.0,
            records: Path | None = None, replan_rate: float = 0.0) -> dict:
    """One run in this process: the node ticking at ``rate`` for ``duration`` seconds, with
    parameter ``overrides``; with ``rebuild_every`` > 0, a rebuild parameter (``alpha``)
    changed that often from the executor's thread, as a ``ros2 param set`` would arrive; with
    ``replan_rate`` > 0, the plan sent again that often (not in the driven mode), its last
    footstep moved by 1 mm one way and back, as a planner replanning in a loop would. The
    figures are the per-tick records' timing (``loop.record.TickTiming``); ``records`` gets
    every tick's record as CSV (the wire fields, ``loop.record.NAMES``)."""
    import gc

    import rclpy
    from rclpy.parameter import Parameter

    from ..core.footsteps import FootstepPlan
    from ..core.plans import walking_plan
    from ..ros import conversions as cv
    from ..ros.interface import FOOTSTEP_PLAN
    from ..ros.main import make_executor
    from ..ros.node import WalkingPatternGenerator

    period = 1.0 / rate
    sub = round(0.02 / period)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    # every tick's record as numbers in one preallocated array: keeping the records
    # themselves would grow the heap the garbage collector scans (by a million objects in
    # 10 minutes), which the node alone never does
    rows = TickTable(math.ceil((duration + 2.0) * rate * 1.2) + 100)
    swaps: list[int] = []  # indices in rows of the ticks that swapped an engine in
    requests: list[int] = []
    # 'driven': ticks back to back on simulated time (CPU figures); 'paced': the same ticks
    # one period apart on the wall clock, a sleep between them (no timer, no dispatch)
    driven = executor_name in ('driven', 'paced')
    paced = executor_name == 'paced'
    try:
        values = {'sub_intervals': sub} | ({'solver': solver} if solver else {})
        values |= overrides or {}
        node = WalkingPatternGenerator(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in values.items()]
            + ([Parameter('use_sim_time', value=True)] if driven else []))
        solver = node.get_parameter('solver').value

        def observe(rec) -> None:
            pending = node.rebuild_pending()
            if rows.n and rows.last('rebuild_pending') and not pending:
                swaps.append(rows.n)
            rows.add(rec, pending)

        node.tick_observers.append(observe)
        publisher = rclpy.create_node('bench_planner', context=ctx)
        pub = publisher.create_publisher(FOOTSTEP_PLAN.type, FOOTSTEP_PLAN.name,
                                         FOOTSTEP_PLAN.qos)
        if rebuild_every > 0.0:
            alphas = [10.0, 10.5]

            def change() -> None:
                alphas.reverse()
                requests.append(rows.n)
                node.set_parameters([Parameter('alpha', value=alphas[0])])

            publisher.create_timer(rebuild_every, change)
        executor = make_executor('single' if driven else executor_name, ctx)
        executor.add_node(node)
        executor.add_node(publisher)
        steps = math.ceil((duration + 5.0) / 0.8)
        assert node.start()  # then the plan, starting now (configure takes a while)
        now = DRIVEN_EPOCH if driven else node.get_clock().now().nanoseconds
        plan = walking_plan(steps)
        pub.publish(cv.path_from_plan(plan, now, 'world'))
        replans = [0]
        if replan_rate > 0.0:
            last = plan.footsteps[-1]
            moved = [FootstepPlan([*plan.footsteps[:-1], replace(last, x=last.x + dx)])
                     for dx in (0.001, 0.0)]

            def replan() -> None:
                replans[0] += 1
                pub.publish(cv.path_from_plan(moved[replans[0] % 2], now, 'world',
                                              stamp=publisher.get_clock().now().nanoseconds))

            publisher.create_timer(1.0 / replan_rate, replan)
        warm_until = time.perf_counter() + 1.0
        while time.perf_counter() < warm_until:
            executor.spin_once(timeout_sec=0.05)
        period_ns = round(period * 1e9)
        if driven:  # the control thread's set-up, as the timer's first tick does it
            node.apply_realtime()
            for k in range(round(rate)):  # one second of ticks before the figures
                node.tick(now + k * period_ns)
        rows.clear()
        swaps.clear()
        requests.clear()
        pauses: list[tuple[int, float]] = []  # every collection: (generation, duration [s])

        def on_gc(phase: str, info: dict) -> None:
            if phase == 'start':
                on_gc.started = time.perf_counter()
            else:
                pauses.append((info['generation'], time.perf_counter() - on_gc.started))

        gc.callbacks.append(on_gc)
        end = time.perf_counter() + duration
        try:
            if driven:  # with the diagnostics and visualisation at their rates, as timers
                cfg = node.settings  # would run them (the statistics' window resets there)
                every_diag = max(1, round(rate / cfg.diagnostics_rate))
                every_viz = (max(1, round(rate / cfg.visualization_rate))
                             if cfg.visualization_rate > 0 else 0)
                deadline = time.perf_counter()
                for k in range(round(rate), round(rate * (duration + 1.0))):
                    node.tick(now + k * period_ns)
                    if paced:  # the executor's work between ticks, then a sleep
                        executor.spin_once(timeout_sec=0.0)
                        deadline += period
                        time.sleep(max(0.0, deadline - time.perf_counter()))
                    if k % every_diag == 0:
                        node.publish_diagnostics()
                    if every_viz and k % every_viz == 0:
                        node.publish_visualization()
            while not driven and time.perf_counter() < end:
                executor.spin_once(timeout_sec=0.05)
        finally:
            gc.callbacks.remove(on_gc)
        realtime = [o.text for o in node.realtime_outcomes]
        plans_received = node.received[FOOTSTEP_PLAN.name]
        executor.shutdown()
        node.destroy_node()
        publisher.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    if records is not None:
        rows.write_csv(records)
    out = figures(rows, executor_name, rate, duration, solver, values, realtime, swaps,
                  requests)
    out['replans'] = {'sent': replans[0], 'received': plans_received}
    out['gc'] = {'collections': [sum(g == k for g, _ in pauses) for k in range(3)],
                 'longest_ms': 1e3 * max((d for _, d in pauses), default=0.0),
                 'total_ms': 1e3 * sum(d for _, d in pauses)}
    return out


class TickTable:
    """Every tick's wire record (``loop.record.NAMES``) and the benchmark's own columns
    (``started``: ``perf_counter`` at the tick's start; ``cpu_total``: the tick's whole thread
    CPU time; ``rebuild_pending``), as rows of one float array."""

    EXTRA = ('started', 'cpu_total', 'rebuild_pending')

    def __init__(self, capacity: int) -> None:
        from ..loop.record import NAMES

        self.names = (*NAMES, *self.EXTRA)
        self.column = {name: i for i, name in enumerate(self.names)}
        self.data = np.zeros((capacity, len(self.names)))
        self.n = 0
        self.period = 0.0

    def add(self, rec, pending: bool) -> None:
        from ..loop.record import wire_values

        if self.n == len(self.data):
            self.data = np.concatenate((self.data, np.zeros_like(self.data)))
        row = self.data[self.n]
        k = len(self.names) - len(self.EXTRA)
        row[:k] = wire_values(rec)
        row[k:] = (rec.timing.started, rec.timing.cpu, float(pending))
        self.period = rec.period
        self.n += 1

    def clear(self) -> None:
        self.n = 0

    def last(self, name: str) -> float:
        return float(self.data[self.n - 1, self.column[name]])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:self.n, self.column[name]]

    def write_csv(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(path, self.data[:self.n], delimiter=',', fmt='%.9g',
                   header=','.join(self.names), comments='')


def longest_run(flags: np.ndarray) -> int:
    """The longest run of consecutive True values."""
    best = run = 0
    for flag in flags.tolist():
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def figures(rows: TickTable, executor_name: str, rate: float, duration: float, solver: str,
            values: dict, realtime: list[str], swaps: list[int], requests: list[int]) -> dict:
    """The run's figures from its ticks' records (and, with rebuilds, which ticks they
    spanned)."""
    from ..core.solvers import SolverStatus
    from ..loop.record import status_code

    n = rows.n
    per = np.diff(rows['started'])
    period = 1.0 / rate

    def ms(values: np.ndarray, keys: tuple[str, ...] = ('p50', 'p99', 'max')) -> dict:
        a = np.asarray(values, dtype=float) * 1e3
        if not len(a):
            a = np.zeros(1)
        out = {'p50': float(np.median(a)), 'p99': float(np.percentile(a, 99)),
               'max': float(a.max())}
        return {k: out[k] for k in keys}

    t = rows['t']
    instants = round((t[-1] - t[0]) / rows.period) + 1 if n else 0
    compute, window, solve = rows['compute'], rows['window_time'], rows['solve_time']
    status = rows['status']
    stopped = np.isin(status, [status_code(s) for s in SolverStatus if s.stopped_early])
    parts = {name: ms(rows[column]) for name, column in (
        ('lateness', 'lateness'), ('state_read', 'state_read_time'), ('window', 'window_time'),
        ('solve', 'solve_time'), ('loop', 'loop_time'), ('publish', 'publish_time'),
        ('prepare', 'prepare_time'), ('gc', 'gc_time'))}
    out = {
        'executor': executor_name, 'rate_hz': rate, 'duration_s': duration, 'solver': solver,
        'overrides': values, 'realtime': realtime,
        'ticks': n, 'achieved_hz': n / duration,
        'missed_instants': int(instants - n),
        'period_ms': ms(per),
        'compute_ms': ms(compute),
        'solve_ms': ms(solve),
        'tick_cpu_ms': ms(rows['cpu_total']),
        'core_window_ms': ms(window, ('p50', 'p99')),
        'node_share_ms': ms(compute - window - solve, ('p50', 'p99')),
        'parts_ms': parts,
        'deadline_misses': int(rows['deadline_miss'].sum()),
        # [start, end] (perf_counter) of each, against the stalls the watcher saw
        'miss_intervals': [[float(a), float(a + c)] for a, c in zip(
            rows['started'][rows['deadline_miss'] > 0], compute[rows['deadline_miss'] > 0],
            strict=True)],
        # references out after the next control instant: started late + compute > period
        'late_references': int(np.sum(rows['lateness'] + compute > period)),
        'stopped_early': int(stopped.sum()),
        'fallback_ticks': int(rows['fallback'].sum()),
        # a loaded machine should degrade a tick or two, not a walk: the longest run of
        # consecutive ticks whose solve was stopped early or replaced by a fallback
        'longest_degraded_run': longest_run(stopped | (rows['fallback'] > 0)),
    }
    if requests:
        # the loop's period from each request until a window after its swap
        during = np.zeros(n, dtype=bool)
        for req in requests:
            later = [s for s in swaps if s >= req]
            stop = (later[0] if later else n) + 4 * round(0.02 / period)
            during[req:min(stop, n)] = True
        out['rebuild'] = {'requests': len(requests), 'swaps': len(swaps),
                          'period_during_ms': ms(per[during[1:]]),
                          'period_outside_ms': ms(per[~during[1:]]),
                          'ticks_during': int(during.sum()),
                          'compute_during_ms': ms(compute[during])}
    return out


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


def child_environment() -> dict[str, str]:
    """The run's environment: WARN logging, and no discovery beyond the process (the node
    and the planner share it) unless the caller chose a range: another process's com_state
    on the same domain would otherwise close the benchmark's loop."""
    env = dict(os.environ, RCUTILS_LOGGING_SEVERITY='WARN')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')
    return env


DRIVEN_EPOCH = 5_000_000_000  # [ns] simulated time of the plan's start in a driven run
LOADS = {'idle': 0, 'busy': 1, 'busy2': 2}  # busy-loop processes beside the node


def run_one(executor: str, rate: float, duration: float, load: str, solver: str | None,
            variant: str = 'shipped', rebuild_every: float = 0.0,
            records: Path | None = None, replan_rate: float = 0.0) -> dict:
    """A fresh process for the run, with the ``variant``'s parameter overrides; busy-loop
    processes beside it as ``load`` says (``busy``: one, the other core; ``busy2``: two)."""
    # the busy loops, and the VM's stalls seen beside the node (stall_watch.py)
    with BusyLoops(LOADS[load]), StallWatch() as watch:
        out = subprocess.run(
            [sys.executable, '-m', 'lmpc_walking_ros.bench.node', '--child', executor,
             '--rate', str(rate), '--duration', str(duration), '--set', variant,
             '--rebuild-every', str(rebuild_every), '--replan-rate', str(replan_rate)]
            + (['--solver', solver] if solver else [])
            + (['--records', str(records)] if records else []),
            capture_output=True, text=True, timeout=duration + 120,
            env=child_environment())
    if out.returncode != 0:
        raise RuntimeError(f'benchmark run failed:\n{out.stderr[-3000:]}')
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row['misses_in_stalls'] = during_stalls(row.pop('miss_intervals'), watch.stalls)
    row['stalls'] = {'count': len(watch.stalls),
                     'longest_ms': 1e3 * max((max(x.stolen, x.unexplained)
                                              for x in watch.stalls), default=0.0),
                     'steal_ms': 1e3 * watch.steal}
    row['load'] = load_name(LOADS[load])
    row['variant'] = variant
    row['warnings'] = [line for line in out.stderr.splitlines() if 'WARN' in line][-5:]
    return row


def _f(d: dict, keys: tuple[str, ...] = ('p50', 'p99', 'max')) -> str:
    return ' / '.join(f'{d[k]:.2f}' for k in keys)


def _stalls(st: dict | None) -> str:
    if not st:
        return '-'
    return f'{st["count"]} ({st["longest_ms"]:.1f}, {st["steal_ms"]:.0f})'


def markdown(rows: list[dict]) -> str:
    """The main table: rate, period, compute, solve, CPU, deadlines, solver outcome."""
    lines = ['| variant | executor | other cores | achieved [Hz] | missed instants | period '
             'p50/p99/max [ms] | compute p50/p99/max [ms] | solve p50/p99/max [ms] | tick '
             'CPU p50/p99/max [ms] | deadline misses | of which in VM stalls | late refs | '
             'stopped early | fallback | longest degraded run | ticks | VM stalls (longest '
             '[ms], stolen [ms]) | idle before |', '|' + '---|' * 18]
    for r in rows:
        lines.append(
            f'| {r.get("variant", "shipped")} | {r["executor"]} | {r["load"]} | '
            f'{r["achieved_hz"]:.1f} | {r["missed_instants"]} | {_f(r["period_ms"])} | '
            f'{_f(r["compute_ms"])} | {_f(r["solve_ms"])} | {_f(r["tick_cpu_ms"])} | '
            f'{r["deadline_misses"]} | {r.get("misses_in_stalls", "-")} | '
            f'{r["late_references"]} | {r["stopped_early"]} | '
            f'{r["fallback_ticks"]} | {r.get("longest_degraded_run", "-")} | {r["ticks"]} | '
            f'{_stalls(r.get("stalls"))} | {100 * r.get("idle_before", float("nan")):.0f}% |')
    return '\n'.join(lines) + '\n'


PARTS = ('lateness', 'state_read', 'window', 'solve', 'loop', 'publish', 'prepare', 'gc')


def _label(r: dict) -> str:
    """The variant, with its executor when several were measured apart from ``single``."""
    name = r.get('variant', 'shipped')
    return name if r.get('executor', 'single') == 'single' else f'{name} ({r["executor"]})'


def parts_markdown(rows: list[dict]) -> str:
    """Where the time of a tick went (the record's timing fields), p50 / p99 [ms]."""
    lines = ['| variant | other cores | ' + ' | '.join(PARTS) + ' |', '|' + '---|' * 10]
    for r in rows:
        p = r['parts_ms']
        lines.append(f'| {_label(r)} | {r["load"]} | '
                     + ' | '.join(_f(p[k], ('p50', 'p99')) for k in PARTS) + ' |')
    return '\n'.join(lines) + '\n'


def gc_markdown(rows: list[dict]) -> str:
    """Every garbage collection of the run: how many per generation, the longest, the total
    (with ``gc_control`` they run between ticks, after the publish; without, wherever the
    allocation count makes CPython run one, inside a solve as well)."""
    lines = ['| variant | other cores | collections gen 0 / 1 / 2 | longest [ms] | total [ms] |',
             '|' + '---|' * 5]
    for r in rows:
        g = r.get('gc')
        if g:
            lines.append(f'| {_label(r)} | {r["load"]} | '
                         f'{" / ".join(map(str, g["collections"]))} | {g["longest_ms"]:.2f} | '
                         f'{g["total_ms"]:.1f} |')
    return '\n'.join(lines) + '\n'


def rebuild_markdown(rows: list[dict]) -> str:
    """The loop's period while a rebuild is built and swapped in, against the rest."""
    lines = ['| variant | other cores | rebuilds / swaps | period during p50/p99/max [ms] | '
             'period outside p50/p99/max [ms] | compute during p50/p99/max [ms] |',
             '|' + '---|' * 6]
    for r in rows:
        b = r.get('rebuild')
        if b:
            lines.append(f'| {r.get("variant", "shipped")} | {r["load"]} | {b["requests"]} / '
                         f'{b["swaps"]} | {_f(b["period_during_ms"])} | '
                         f'{_f(b["period_outside_ms"])} | {_f(b["compute_during_ms"])} |')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--duration', type=float, default=60.0, help='seconds per run')
    parser.add_argument('--rate', type=float, default=200.0, help='control rate [Hz]')
    parser.add_argument('--executors', default='single,events',
                        help="rclpy executors to run the node with; 'driven': no executor, "
                        'the ticks back to back on simulated time (thread CPU time figures, '
                        "independent of the timer: period and lateness mean nothing there); "
                        "'paced': those ticks one period apart on the wall clock, the "
                        "executor spun once after each and a sleep until the next (a tick's "
                        "cost after its thread slept, without the timer's dispatch)")
    parser.add_argument('--loads', default='idle,busy',
                        help='idle, busy (a busy loop on the other core), busy2 (two)')
    parser.add_argument('--solver', default=None,
                        help="QP backend (default: config/hrp2.yaml's solver)")
    parser.add_argument('--variants', default='shipped',
                        help="';'-separated parameter override sets compared in one run, "
                        "e.g. 'shipped;blas_threads=0' (each 'name=value,name=value')")
    parser.add_argument('--rounds', type=int, default=1,
                        help='repeat every variant this many times, interleaved')
    parser.add_argument('--rebuild-every', type=float, default=0.0,
                        help='change a rebuild parameter (alpha) this often [s] and report '
                        "the loop's period during the rebuilds")
    parser.add_argument('--replan-rate', type=float, default=0.0,
                        help='send the plan again at this rate [Hz], its last footstep moved '
                        'by 1 mm and back (a planner in a loop); 0: once')
    parser.add_argument('--records', type=Path, default=None,
                        help="a directory: every run's per-tick records as CSV")
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--patience', type=float, default=600.0,
                        help='wait up to this long [s] for an idle machine before each run')
    parser.add_argument('--encoders', action='store_true',
                        help='instead: time the CDR encoders against message objects')
    parser.add_argument('--child', default=None, help=argparse.SUPPRESS)
    parser.add_argument('--set', default='', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.encoders:
        from . import cdr as bench_cdr
        print(f'Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} '
              f'cores, Python {platform.python_version()}; median thread CPU time of one '
              'publication.\n')
        print(bench_cdr.markdown(bench_cdr.measure()), end='')
        return 0
    if args.child:
        print(json.dumps(measure(args.child, args.rate, args.duration, args.solver,
                                 parse_overrides(args.set), args.rebuild_every,
                                 args.records, args.replan_rate)))
        return 0
    # a SIGTERM (kill) ends the run through its finally blocks: the busy loops go with it
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    variants = [v.strip() or 'shipped' for v in args.variants.split(';')]
    for v in variants:
        parse_overrides(v)  # a typo fails now, not after the first run
    rows = []
    for load in args.loads.split(','):
        for _ in range(args.rounds):
            for variant in variants:
                for executor in args.executors.split(','):
                    idle = wait_idle(0.9, args.patience)
                    n = len(rows)
                    csv = (args.records / f'{n:02d}-{load}-{executor}-'
                           f'{variant.replace("=", "").replace(",", "_")}.csv'
                           if args.records else None)
                    rows.append(run_one(executor, args.rate, args.duration, load,
                                        args.solver, variant, args.rebuild_every, csv,
                                        args.replan_rate))
                    rows[-1]['idle_before'] = idle
                    rows[-1]['started'] = time.strftime('%Y-%m-%d %H:%M:%S')
                    print(markdown(rows[-1:]).splitlines()[-1], flush=True)
    header = (f'{time.strftime("%Y-%m-%d")}; machine: {platform.processor() or platform.machine()}'
              f', {os.cpu_count()} cores, Python {platform.python_version()}; solver '
              f'{rows[0]["solver"]}, {args.duration:g} s per run, {args.rate:g} Hz; command: '
              f'lmpc-walking-bench-node {" ".join(argv if argv is not None else sys.argv[1:])}'
              '\n\n')
    print('\n' + header + markdown(rows) + '\nWhere the time goes (p50 / p99 [ms]; lateness: '
          'the tick started after its instant; prepare, gc: after the publish):\n\n'
          + parts_markdown(rows), end='')
    print('\nGarbage collections:\n\n' + gc_markdown(rows), end='')
    if args.replan_rate > 0:
        print(f'\nReplanning at {args.replan_rate:g} Hz: plans sent / received by the node: '
              + ', '.join(f'{r["variant"]} {r["load"]} {r["replans"]["sent"]} / '
                          f'{r["replans"]["received"]}' for r in rows))
    if args.rebuild_every > 0:
        print('\nRebuilds (a change of alpha every '
              f'{args.rebuild_every:g} s):\n\n' + rebuild_markdown(rows), end='')
    for r in rows:
        for w in r.get('warnings', []):
            print(f'warning ({r["variant"]}, {r["load"]}): {w}')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
