"""The viability check (issue 7): the capture point, the region the footsteps can still
reach, and the report on a ControlStep."""

import math

import numpy as np
import pytest

from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.footsteps import SupportSchedule
from lmpc_walking_ros.core.params import WalkingParams
from lmpc_walking_ros.core.plans import default_plan, walking_plan
from lmpc_walking_ros.core.polygons import Polygon
from lmpc_walking_ros.core.simulation import simulate
from lmpc_walking_ros.core.solvers import make_solver
from lmpc_walking_ros.core.viability import (
    CaptureRegion,
    capture_point,
    check_step,
    distance_to_polygon,
)

OMEGA = WalkingParams().lip.omega


@pytest.fixture(scope='module')
def walk():
    p = WalkingParams().with_values(sampling_scheme='variable', sub_intervals=4)
    plan = default_plan()
    c = RecedingHorizonController(p, plan, make_solver('active-set'))
    log = simulate(c, plan.last_touchdown + 1.0, keep_steps=True)
    return c, log, CaptureRegion(c.schedule, p.lip.omega)


def test_capture_point_of_states():
    s = np.array([[1.0, 2.0], [0.5, -1.0], [9.0, 9.0]])
    np.testing.assert_allclose(capture_point(s, 2.0), [1.25, 1.5])
    np.testing.assert_allclose(capture_point(np.stack((s, s)), 2.0), [[1.25, 1.5]] * 2)


def test_distance_to_a_polygon():
    square = Polygon.from_vertices(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]),
                                   tuple((0, i) for i in range(4)))
    z = np.array([[0.5, 0.5], [2.0, 0.5], [2.0, 2.0], [-3.0, -4.0]])
    np.testing.assert_allclose(distance_to_polygon(square, z), [0.0, 1.0, math.sqrt(2), 5.0])
    assert distance_to_polygon(square, z[2]) == pytest.approx(math.sqrt(2))


def test_at_rest_after_the_walk_the_region_is_the_final_stance(walk):
    c, _, region = walk
    t = c.plan.last_touchdown + 3.0
    final = c.schedule.final.polygon
    V = region.polygon(t)
    assert len(V) == len(final.vertices)
    assert {tuple(v) for v in np.round(V, 12)} == {tuple(v) for v in np.round(final.vertices,
                                                                               12)}
    probe = np.array([final.centroid, final.vertices[0] * 1.01 - 0.01 * final.centroid])
    np.testing.assert_allclose(region.margins([t, t], probe), final.margin(probe), atol=1e-12)


def test_the_region_is_exactly_the_capture_points_that_can_be_stopped(walk):
    """V(t) = sum_i w_i(t) P_i: a capture point on its boundary, sum_i w_i z_i with z_i the
    extreme points of the phases' polygons in one direction, stays bounded with the ZMP held
    at z_i in phase i; moved 1 mm outwards it diverges, whatever the ZMP does (the extreme
    points are the best it can do in that direction)."""
    c, _, region = walk
    sch = c.schedule
    t = 4.35  # single support on footstep 5
    i0, i1 = region._span(t, t)
    w = region.weights(np.array([t]), i0, i1)[0]
    assert w.sum() == pytest.approx(1.0, abs=1e-12) and np.all(w >= 0)
    for angle in np.linspace(0, 2 * np.pi, 12, endpoint=False):
        u = np.array([np.cos(angle), np.sin(angle)])
        z = [p.polygon.vertices[np.argmax(p.polygon.vertices @ u)]
             for p in sch.phases[i0:i1]]
        xi = np.sum(w[:, None] * np.array(z), axis=0)
        assert abs(region.margins([t], [xi])[0]) < 1e-9  # on the boundary
        for offset, bounded in ((0.0, True), (1e-3, False)):
            x = xi + offset * u
            s = t  # xi' = omega (xi - z): exact over each phase with z constant
            for p, zi in zip(sch.phases[i0:i1], z, strict=True):
                end = min(p.end, t + 25.0 / OMEGA)
                if end <= s:
                    continue
                x = zi + np.exp(OMEGA * (end - s)) * (x - zi)
                s = end
            drift = float((x - z[-1]) @ u)
            assert (abs(drift) < 1e-3) == bounded, (angle, offset, drift)


def test_the_walk_is_viable_at_every_tick_and_over_its_near_preview(walk):
    _, log, region = walk
    reports = [check_step(s, region, horizon=0.5) for s in log.steps]
    assert all(r.viable for r in reports), next(r.reason for r in reports if not r.viable)
    assert min(r.margin for r in reports) > 0.0
    assert max(r.com_distance for r in reports) < 0.05


def test_the_papers_preview_is_not_viable_at_its_end(walk):
    """Without a terminal constraint, the last half second of the preview plans a CoM the
    footsteps cannot stop: why the check looks only as far ahead as asked."""
    _, log, region = walk
    full = [check_step(s, region, horizon=math.inf) for s in log.steps[::10]]
    assert sum(not r.viable for r in full) > len(full) / 2
    late = [r for r in full if not r.viable]
    assert all('previewed state' in r.reason for r in late)


def test_a_push_beyond_the_footsteps_reach_is_reported(walk):
    _, log, region = walk
    step = log.steps[round(4.35 / 0.005)]
    assert check_step(step, region).viable
    xi = capture_point(step.state, OMEGA)
    state = step.state.copy()
    for dv, viable in ((0.05, True), (1.0, False)):
        state[1] = step.state[1] + np.array([0.0, dv])
        pushed = _with_state(step, state)
        r = check_step(pushed, region)
        assert r.viable == viable
        if not viable:
            assert r.time == step.t and 'state at the tick' in r.reason
            assert r.margin < -0.2
    assert region.margins([step.t], [xi])[0] > 0


def test_the_com_limit_and_non_finite_states(walk):
    _, log, region = walk
    step = log.steps[500]
    far = step.state.copy()
    far[0] += [0.0, 0.5]
    far[1] = -far[0] * OMEGA + step.state[0] * OMEGA  # capture point unchanged
    r = check_step(_with_state(step, far), region, com_limit=0.3)
    assert not r.viable and 'CoM' in r.reason and r.com_distance > 0.3
    nan = step.state.copy()
    nan[0, 0] = np.nan
    r = check_step(_with_state(step, nan), region)
    assert not r.viable and r.margin == -math.inf


def test_the_check_is_cheap(walk):
    """A small fraction of a 5 ms tick (timed in ``lmpc-walking-bench --pushes``); here:
    the per-plan caches are reused from one tick to the next."""
    _, log, region = walk
    for s in log.steps[:200]:
        check_step(s, region)
    assert region._supports.cache_info().currsize <= 8


def test_the_capture_point_of_the_reference_path(walk):
    """CaptureRegion.reference(t), the terminal target of the capture-point cost: the
    integral of omega e^(-omega (s - t)) z_ref(s) over the reference ZMP path (each phase's
    S_ref), inside V(t) (by 7 cm and more on the default walk, where S_ref at t often is not),
    and continuous in t across the phase changes."""
    c, _, region = walk
    sch = c.schedule
    for t in np.linspace(0.0, sch.plan.last_touchdown + 1.0, 23):
        ds = 1e-4
        s = t + (np.arange(round(30.0 / OMEGA / ds)) + 0.5) * ds
        j = np.maximum(np.searchsorted(sch.starts, s, side='right') - 1, 0)  # phase at s
        z = np.array([sch.phases[i].reference for i in range(j.max() + 1)])[j]
        integral = (OMEGA * ds * np.exp(-OMEGA * (s - t)))[:, None] * z
        np.testing.assert_allclose(region.reference(t), integral.sum(axis=0), atol=1e-4)
    times = np.arange(0.0, sch.plan.last_touchdown, 0.01)
    xi = np.array([region.reference(t) for t in times])
    assert region.margins(times, xi).min() > 0.07
    here = np.array([sch.phase_at(t).reference for t in times])
    assert region.margins(times, here).min() < -0.05
    assert np.abs(np.diff(xi, axis=0)).max() < 0.01  # 1 cm per 10 ms at most: no jumps


def test_a_plan_with_a_single_stance_is_its_polygon():
    p = WalkingParams()
    plan = walking_plan(1)
    c = RecedingHorizonController(p, plan, make_solver('active-set'))
    region = CaptureRegion(c.schedule, p.lip.omega)
    t = plan.last_touchdown + 10.0
    np.testing.assert_allclose(region.margins([t], [c.schedule.final.reference]),
                               c.schedule.final.polygon.margin(c.schedule.final.reference))


def _with_state(step, state):
    from dataclasses import replace

    return replace(step, state=state)


def test_the_weights_are_the_formula_to_the_last_bit(params):
    """``weights`` (both exponentials in one array) gives the very floats of w_i(t) written
    out: e^(-omega (a_i - t)^+) - e^(-omega (b_i - t)^+) where b_i > t (else 0), and the
    last phase kept e^(-omega (a - t)^+) (all the phases after it), at times in phases, on
    their bounds and past the spans."""
    schedule = SupportSchedule(walking_plan(12), params.timing.double_support_duration,
                               params.foot)
    region = CaptureRegion(schedule, params.lip.omega)
    n, rng = len(schedule.starts), np.random.default_rng(0)
    for case in range(300):
        t = np.sort(rng.uniform(-0.5, 12.0, int(rng.integers(1, 10))))
        if case % 3 == 0:
            t[0] = schedule.starts[int(rng.integers(1, n))]
        i0 = int(rng.integers(0, n - 1))
        i1 = int(rng.integers(i0 + 1, n + 1))
        a, b, col = schedule.starts[i0:i1], schedule.ends[i0:i1], t[:, None]
        upper = np.exp(-region.omega * np.maximum(a - col, 0.0))
        lower = np.exp(-region.omega * np.maximum(b - col, 0.0))
        expected = np.where(b > col, upper - lower, 0.0)
        expected[:, -1] = np.where(b[-1] > t, upper[:, -1], 0.0)
        assert np.array_equal(region.weights(t, i0, i1), expected), case
