"""The references of the default walk as one fingerprint: a refactor that claims no behaviour
change must print the same line before and after.

    python -m lmpc_walking_ros.bench.references_hash [--ticks 6000] [--push-at 4.7]

The shipped settings, the default plan, a robot following the exact LIP (its state at the next
instant is the reference's point 0), pushed 0.1 m/s sideways once; solves without a time limit,
so that a loaded machine cannot change a solve. Prints the ticks published, the ticks held and
the first 16 hex digits of the SHA-256 of every published reference (states, jerk, ZMP, feet).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import math

import numpy as np

from ..core.plans import default_plan
from ..core.solvers import SolverOptions, make_solver
from ..loop.engine import build_engine
from ..loop.inout import StampedPlan
from ..loop.settings import Settings, default_values
from ..loop.walking_loop import WalkingLoop

EPOCH = 7_000_000_000


def fingerprint(ticks: int, push_at: float, push: float = 0.1) -> tuple[int, int, str]:
    settings = Settings.from_values(default_values())
    engine = build_engine(settings)
    engine = dataclasses.replace(engine, solver=make_solver(settings.solver, SolverOptions(
        tolerance=settings.solver_tolerance, max_iterations=settings.solver_max_iterations,
        time_budget=math.inf)))
    lp = WalkingLoop(engine, settings)
    period = engine.control_period_ns
    digest, published, held = hashlib.sha256(), 0, 0
    pushed = False
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        for k in range(ticks):
            out = lp.tick(EPOCH + k * period)
            lp.prepare_next()
            refs = None if out is None else out.references
            if refs is None:
                held += 1
                continue
            published += 1
            for a in (refs.states, refs.jerk, refs.zmp, refs.feet):
                if a is not None:
                    digest.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
            state = refs.states[0].copy()
            if not pushed and (k + 1) * period * 1e-9 >= push_at:
                state[1, 1] += push
                pushed = True
            lp.offer_state(state, EPOCH + (k + 1) * period, 'world')
    finally:
        lp.close()
    return published, held, digest.hexdigest()[:16]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--ticks', type=int, default=6000)
    ap.add_argument('--push-at', type=float, default=4.7, help='time of the push [s]')
    args = ap.parse_args(argv)
    published, held, digest = fingerprint(args.ticks, args.push_at)
    print(f'published {published} held {held} sha256 {digest}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
