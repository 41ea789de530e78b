"""What the feet add to a tick (a script, not a test): the real node, ticked by this script on
the shipped configuration (the 5 ms loop) along a long straight walk in open loop, with
``publish_feet`` switched on or off at random for each block of ``--block`` ticks in one run
(A/B: the machine's load, and the cost of each phase of the walk, fall on both alike; fixed
blocks commensurate with the step would not); the figure is each tick's thread CPU time
(``TickTiming.cpu``: from the tick's start to its record out). Then the parts alone, median
thread CPU time of one call: the feet at the tick's samples (``FootTrajectories.samples``,
nominal and with a correction after a new plan), the support state, ``cv.feet_cdr`` and
``cv.support_cdr`` with their publications.

    python -m lmpc_walking_ros.bench.feet [--ticks 8000] [--block 4]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
from collections.abc import Callable

import numpy as np


def _cpu_us(call: Callable[[], object], repeat: int = 3000) -> float:
    """Median thread CPU time [us] of one call."""
    for _ in range(50):
        call()
    times = []
    for _ in range(repeat):
        t = time.thread_time_ns()
        call()
        times.append(time.thread_time_ns() - t)
    return float(np.median(times)) * 1e-3


def measure(ticks: int, block: int) -> dict:
    import rclpy
    from rclpy.parameter import Parameter

    from ..core.feet import FootTrajectories
    from ..core.footsteps import FootstepPlan
    from ..core.plans import walking_plan
    from ..ros import conversions as cv
    from ..ros import interface as io
    from ..ros.node import WalkingPatternGenerator

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    cpu = {True: [], False: []}
    try:
        node = WalkingPatternGenerator(context=ctx, parameter_overrides=[
            Parameter('use_sim_time', value=True), Parameter('visualization_rate', value=0.0)])
        records: list = []
        node.tick_observers.append(records.append)
        assert node.start()
        period = node.loop.engine.control_period_ns
        start = 10 * cv.NS
        plan = walking_plan(int(ticks * period * 1e-9 / 0.8) + 4)
        node.loop.offer_plan(cv.stamped_plan(cv.path_from_plan(plan, start, 'world')))
        on, rng = True, np.random.default_rng(0)
        for k in range(ticks + 200):
            if k >= 200 and (k - 200) % block == 0:  # 200 ticks of warm-up, then A/B blocks
                on = bool(rng.integers(2))
                node.set_parameters([Parameter('publish_feet', value=on)])
            node.tick(start + k * period)
            if k >= 200:
                cpu[on].append(records[-1].timing.cpu)
        loop = node.loop
        t = loop.last_tick_ns - loop.epoch_ns
        refs = node._latest
        times = (t + refs.offsets_ns) * 1e-9
        feet = loop.feet
        parts = {'samples': len(times)}
        parts['feet at the samples'] = _cpu_us(lambda: feet.samples(times))
        parts['support state'] = _cpu_us(lambda: feet.support(float(times[0])))
        steps = list(feet.schedule.plan.footsteps)  # a new plan moving a footstep in the air
        i = feet.support(float(times[0])).step + 1
        steps[i] = dataclasses.replace(steps[i], x=steps[i].x + 0.03)
        moved = FootTrajectories(feet.schedule, feet.step_height)
        moved.retarget(loop.controller.schedule_of(FootstepPlan(steps)), float(times[0]))
        parts['feet at the samples, after a new plan'] = _cpu_us(lambda: moved.samples(times))
        samples = feet.samples(times)
        pub = node._pubs[io.FOOT_REFERENCES.name]
        support = node._pubs[io.SUPPORT_STATE.name]
        joints = ('left_foot', 'right_foot')
        parts['feet_cdr'] = _cpu_us(lambda: cv.feet_cdr(refs.stamp_ns, 'world', joints,
                                                        refs.offsets_ns, samples))
        parts['feet_cdr + publish'] = _cpu_us(lambda: pub.publish(cv.feet_cdr(
            refs.stamp_ns, 'world', joints, refs.offsets_ns, samples)))
        parts['support_cdr + publish'] = _cpu_us(lambda: support.publish(
            cv.support_cdr('left', 0.25)))
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)

    def stats(values: list[float]) -> dict:
        a = np.array(values) * 1e6
        return {'ticks': len(a), 'median_us': float(np.median(a)),
                'mean_us': float(a.mean()), 'p99_us': float(np.percentile(a, 99))}

    return {'with feet': stats(cpu[True]), 'without feet': stats(cpu[False]), 'parts': parts}


def markdown(result: dict) -> str:
    on, off = result['with feet'], result['without feet']
    lines = ['| tick thread CPU [us] | ticks | median | mean | p99 |', '|---|---|---|---|---|']
    for name, r in (('publish_feet: true', on), ('publish_feet: false', off)):
        lines.append(f'| {name} | {r["ticks"]} | {r["median_us"]:.0f} | {r["mean_us"]:.0f} | '
                     f'{r["p99_us"]:.0f} |')
    lines.append(f'| added by the feet | | {on["median_us"] - off["median_us"]:.0f} | '
                 f'{on["mean_us"] - off["mean_us"]:.0f} | |')
    parts = result['parts']
    lines += ['', f'| part ({parts["samples"]} samples) | thread CPU per call [us] |',
              '|---|---|']
    lines += [f'| {k} | {v:.1f} |' for k, v in parts.items() if k != 'samples']
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].replace('\n', ' '))
    parser.add_argument('--ticks', type=int, default=8000, help='ticks measured (A and B)')
    parser.add_argument('--block', type=int, default=4, help='ticks per A or B block')
    args = parser.parse_args(argv)
    os.environ.setdefault('RCUTILS_LOGGING_SEVERITY', 'WARN')
    result = measure(args.ticks, args.block)
    print(f'Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}; the shipped config/hrp2.yaml (5 ms loop), '
          f'open loop on a straight walk, blocks of {args.block} ticks with the feet on or '
          'off at random, in one run.\n')
    print(markdown(result), end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
