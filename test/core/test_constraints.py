"""Window constraints E Z + e >= 0 (eq. 9): counts, off-grid phase changes, stable keys."""

import numpy as np
import pytest

from core.problems import schedule_of
from lmpc_walking_ros.core.constraints import window_constraints
from lmpc_walking_ros.core.plans import walking_plan

TIMES = 0.02 * np.arange(1, 76)


def test_fig1_window_has_316_constraints(params, straight_plan):
    """T_s = 0.7 s, T_d = 0.1 s, 20 ms: m^i = 67 x 4 + 8 x 6 = 316 (Sec. III-A)."""
    sch = schedule_of(straight_plan, params)
    rows = window_constraints(sch, 1.0, TIMES)  # mid single support, two full DS ahead
    per_sample = rows.edges_per_sample()
    assert rows.m == 316
    assert np.sum(per_sample == 4) == 67 and np.sum(per_sample == 6) == 8
    assert rows.fallback_samples == 0


def test_counts_over_a_walk_stay_between_single_and_double_support(params, straight_plan):
    sch = schedule_of(straight_plan, params)
    counts = {window_constraints(sch, 0.02 * k, TIMES).m for k in range(40, 300)}
    assert min(counts) >= 75 * 4 and max(counts) <= 75 * 4 + 10 * 2
    assert 316 in counts


def test_sample_next_to_an_off_grid_phase_change_gets_the_foot(params):
    plan = walking_plan(4, start_time=0.013)  # every touchdown 13 ms off the 20 ms grid
    sch = schedule_of(plan, params)
    t2 = plan[2].time  # DS1-2 starts here, between samples
    t0 = 1.0
    rows = window_constraints(sch, t0, TIMES)
    times = t0 + TIMES
    j = int(np.searchsorted(times, t2))  # first sample after the change
    assert times[j - 1] < t2 < times[j]
    # both ends of the interval holding the change are kept in the single-support foot
    assert rows.phases[j - 1].label == 'SS1' and rows.phases[j].label == 'SS1'
    assert rows.phases[j + 1].label == 'DS1-2'
    # and at the end of double support the foot of the next single support takes over
    t_end = t2 + 0.1
    k = int(np.searchsorted(times, t_end))
    assert rows.phases[k - 1].label == 'SS2' and rows.phases[k].label == 'SS2'


def test_keys_are_stable_from_one_window_to_the_next(params, turning_plan):
    sch = schedule_of(turning_plan, params)
    a = window_constraints(sch, 2.0, TIMES)
    b = window_constraints(sch, 2.02, TIMES)
    assert len(set(a.keys)) == a.m  # unique within a window
    shared = set(a.keys) & set(b.keys)
    # everything but the first sample of window a and the last of window b carries over
    assert len(shared) == a.m - a.edges_per_sample()[0]
    ia = {k: i for i, k in enumerate(a.keys)}
    ib = {k: i for i, k in enumerate(b.keys)}
    for key in shared:
        i, j = ia[key], ib[key]
        assert (a.nx[i], a.ny[i], a.e[i]) == pytest.approx((b.nx[j], b.ny[j], b.e[j]))
        assert a.sample[i] == b.sample[j] + 1  # the same absolute time is one sample earlier


def _same_rows(a, b):
    assert a.keys == b.keys and a.fallback_samples == b.fallback_samples
    assert all(p is q for p, q in zip(a.phases, b.phases, strict=True))
    for x, y in ((a.sample, b.sample), (a.edge, b.edge), (a.normals, b.normals), (a.e, b.e),
                 (a.centres, b.centres), (a.references, b.references),
                 (a.E_interleaved, b.E_interleaved)):
        np.testing.assert_array_equal(x, y)


def test_rows_from_the_shared_structures_are_those_made_afresh(params, straight_plan,
                                                               turning_plan):
    """The neighbourhood rule's outcome is kept by relative timing and shared by windows and
    plans: a window reusing it gets the rows it would get alone, on and off the us grid."""
    from lmpc_walking_ros.core import constraints

    schedules = [schedule_of(p, params) for p in (straight_plan, turning_plan)]
    starts = [0.02 * k for k in range(0, 200, 7)] + [1.0000004, 2.3100007]
    for t0 in starts:
        for sch in schedules:
            for neighbourhood in (True, False):
                shared = window_constraints(sch, t0, TIMES, neighbourhood)
                constraints._STRUCTURES.clear()
                _same_rows(shared, window_constraints(sch, t0, TIMES, neighbourhood))
    # and the structures' cache stays bounded
    assert len(constraints._STRUCTURES) <= constraints._STRUCTURES_MAX


def test_objects_made_without_init_have_every_field(params):
    """The rows, tails, QPs and warm starts the 5 ms loop makes with ``frozen_instance``
    (no ``__init__``) carry every field of their dataclass."""
    import dataclasses

    from lmpc_walking_ros.core.controller import RecedingHorizonController
    from lmpc_walking_ros.core.plans import default_plan
    from lmpc_walking_ros.core.solvers import make_solver

    p = params.with_values(sampling_scheme='variable', sub_intervals=4)
    c = RecedingHorizonController(p, default_plan(), make_solver('active-set'))
    state, made = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]), []
    for k in range(9):
        step = c.step(k * c.control_period, state)
        made += [step.qp, step.qp.rows]
        c.prepare_next()
        made.append(c.warm_starter._prepared[2])
        state = step.next_state
    for obj in made:
        names = {f.name for f in dataclasses.fields(obj)}
        assert names <= set(vars(obj)), type(obj).__name__
