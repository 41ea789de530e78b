"""Property-based tests (issue 7) over random valid plans: step lengths, widths, turns,
timings within limits and touchdowns off the sampling grid. For each plan: the QP of every
window builds, eq. 14's U_0 is feasible, every solver agrees with the oracle (quadprog) to
1e-6, and the closed loop on the shipped parameters keeps the ZMP inside, the capture point
in the region the footsteps can reach, and ends at rest over the final stance.

Derandomized (the same examples on every run) and few of them, for the suite's budget."""

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from lmpc_walking_ros.bench.push_trials import push_trial
from lmpc_walking_ros.core.config import load_walking_params
from lmpc_walking_ros.core.controller import ControlMode, RecedingHorizonController
from lmpc_walking_ros.core.feasible import feasible_point
from lmpc_walking_ros.core.params import GaitTiming
from lmpc_walking_ros.core.plans import CREEPING, walking_plan
from lmpc_walking_ros.core.recovery import RecoveryQP
from lmpc_walking_ros.core.sampling import make_scheme
from lmpc_walking_ros.core.solvers import WarmStart, make_solver

PARAMS = load_walking_params()
SCHEME = make_scheme(PARAMS)  # built once: the plans change, the sampling does not
ORACLE = make_solver('quadprog')
SOLVERS = {name: make_solver(name) for name in ('active-set', 'proxsuite', 'daqp')}
RECOVERY = RecoveryQP()


@st.composite
def plans(draw):
    """A walk of 1-5 steps from a standing stance within the limits of a small humanoid:
    strides up to 0.25 m (backwards to 0.1 m), widths 0.16-0.26 m, turns up to 0.15 rad a
    step, single support 0.6-0.9 s, double support 0.1-0.2 s, touchdowns anywhere on the
    clock (off the 20 ms grid)."""
    steps = draw(st.integers(1, 5))
    timing = GaitTiming(single_support_duration=draw(st.floats(0.6, 0.9)),
                        double_support_duration=draw(st.floats(0.1, 0.2)))
    return walking_plan(
        steps, stride=draw(st.floats(-0.1, 0.25)), width=draw(st.floats(0.16, 0.26)),
        turn=draw(st.lists(st.floats(-0.15, 0.15), min_size=steps, max_size=steps)),
        timing=timing, first_touchdown=draw(st.floats(0.6, 1.2)),
        start_time=draw(st.floats(0.0, 0.02)), left_first=draw(st.booleans()))


@settings(max_examples=20, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(plan=plans())
@example(plan=CREEPING)  # found by this test on the paper's QP (core.plans)
def test_random_plans_walk_safely_and_every_solver_agrees(plan):
    c = RecedingHorizonController(PARAMS, plan, make_solver('active-set'), scheme=SCHEME)
    steps = []
    out = push_trial(c, None, on_tick=steps.append)
    assert not out.lost, out.reason  # ZMP inside, capture point viable, at rest at the end
    assert out.modes[ControlMode.HARD.value] == len(steps)
    for step in steps[1::len(steps) // 8]:  # windows all along the walk, pinned ones too
        qp = step.qp
        assert qp.E_bar.shape == (qp.m, qp.n) and np.all(np.isfinite(qp.g))
        U0, _ = feasible_point(qp)
        assert qp.constraint_values(U0).min() > -1e-9  # eq. 14
        if qp.n_eq:
            np.testing.assert_allclose(U0[qp.pinned_vars], qp.b_eq, atol=1e-12)
        ref = ORACLE.solve(qp)
        assert ref.ok
        for name, solver in SOLVERS.items():
            sol = solver.solve(qp)
            assert sol.ok, name
            assert np.max(np.abs(sol.U - ref.U)) < 1e-6, name
        hot = SOLVERS['active-set'].solve(qp, WarmStart(active_keys=ref.active_keys(qp)))
        assert hot.iterations == 1 and np.max(np.abs(hot.U - ref.U)) < 1e-6
        assert np.max(np.abs(RECOVERY.solve(qp).solution.U - ref.U)) < 1e-6
