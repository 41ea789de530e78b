"""Footstep plans, the support schedule (timing convention) and the polygons (eq. 5)."""

import math

import numpy as np
import pytest

from lmpc_walking_ros.core.errors import PlanError
from lmpc_walking_ros.core.footsteps import Footstep, FootstepPlan, SupportSchedule
from lmpc_walking_ros.core.params import FootGeometry
from lmpc_walking_ros.core.plans import walking_plan
from lmpc_walking_ros.core.polygons import foot_corners, foot_polygon, hull_polygon

FOOT = FootGeometry()


def test_rotated_foot_rectangle():
    yaw = 0.6
    corners = foot_corners(1.0, 2.0, yaw, FOOT)
    poly = foot_polygon(3, corners)
    assert len(poly.offsets) == 4
    np.testing.assert_allclose(np.linalg.norm(poly.normals, axis=1), 1.0)
    np.testing.assert_allclose(poly.margin(corners), 0.0, atol=1e-12)
    assert poly.margin(np.array([1.0, 2.0])) == pytest.approx(FOOT.foot_width / 2)
    # a point just beyond the toe along the rotated x axis is outside by that much
    toe = np.array([1.0, 2.0]) + (FOOT.foot_length / 2 + 0.01) * np.array(
        [math.cos(yaw), math.sin(yaw)])
    assert poly.margin(toe) == pytest.approx(-0.01)
    assert poly.vertex_ids == ((3, 0), (3, 1), (3, 2), (3, 3))


def test_double_support_hull_of_rotated_feet():
    a = foot_corners(0.0, -0.095, 0.0, FOOT)
    b = foot_corners(0.2, 0.095, 0.0, FOOT)
    hull = hull_polygon({0: a, 1: b})
    assert len(hull.offsets) == 6  # diagonal feet: 6 edges (Fig. 1)
    assert np.all(hull.margin(np.vstack((a, b))) >= -1e-12)
    turned = hull_polygon({0: a, 1: foot_corners(0.2, 0.12, 0.5, FOOT)})
    assert 6 <= len(turned.offsets) <= 8
    side_by_side = hull_polygon({0: a, 1: foot_corners(0.0, 0.095, 0.0, FOOT)})
    assert len(side_by_side.offsets) == 4
    # counter-clockwise: positive area
    v = hull.vertices
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area > 0


def test_schedule_follows_the_timing_convention():
    plan = walking_plan(3, start_time=0.5)
    t = [s.time for s in plan.footsteps]
    sch = SupportSchedule(plan, 0.1, FOOT)
    labels = [(p.label, p.start, p.end) for p in sch.phases]
    assert labels[0] == ('DS0-1', -math.inf, pytest.approx(t[1] + 0.1))
    assert labels[1] == ('SS1', pytest.approx(t[1] + 0.1), t[2])
    assert labels[2] == ('DS1-2', t[2], pytest.approx(t[2] + 0.1))
    assert labels[-1] == (f'DS{len(t) - 2}-{len(t) - 1}', t[-1], math.inf)
    assert sch.phase_at(t[2] - 1e-6).label == 'SS1'
    assert sch.phase_at(t[2]).label == 'DS1-2'
    assert sch.phase_at(1e9).label == sch.final.label
    # references: sole centre in single support, midpoint of both in double support
    ss = sch.phase_at(t[1] + 0.3)
    np.testing.assert_allclose(ss.reference, [plan[1].x, plan[1].y])
    ds = sch.phase_at(t[2] + 0.05)
    np.testing.assert_allclose(ds.reference, [(plan[1].x + plan[2].x) / 2,
                                              (plan[1].y + plan[2].y) / 2])


def test_turning_plan_rotates_the_soles():
    plan = walking_plan(10, turn=0.15)
    sch = SupportSchedule(plan, 0.1, FOOT)
    assert plan[-1].yaw == pytest.approx(1.5)
    for p in sch.phases:
        if p.kind == 'single':
            step = plan[p.step]
            n0 = p.polygon.normals[0]  # toe edge faces backwards along the sole
            np.testing.assert_allclose(n0, [-math.cos(step.yaw), -math.sin(step.yaw)],
                                       atol=1e-12)


@pytest.mark.parametrize('steps, message', [
    ([Footstep(0, 0, 0, 0)], 'at least 2'),
    ([Footstep(0, 0, 0, 0), Footstep(0, float('nan'), 0, 1)], 'non-finite'),
    ([Footstep(0, 0, 0, 1.0), Footstep(0, 0.2, 0, 0.5)], 'decrease'),
    ([Footstep(0, 0, 0, 0), Footstep(0, 0.2, 0, 1.0), Footstep(0.2, 0, 0, 1.0)], 'increase'),
])
def test_bad_plans_are_refused_with_a_reason(steps, message):
    with pytest.raises(PlanError, match=message):
        FootstepPlan(steps)


def test_touchdowns_closer_than_double_support_are_refused():
    plan = FootstepPlan([Footstep(0, 0, 0, 0), Footstep(0, 0.2, 0, 1.0),
                         Footstep(0.2, 0, 0, 1.05)])
    with pytest.raises(PlanError, match='single support'):
        SupportSchedule(plan, 0.1, FOOT)


def test_schedule_builds_only_the_phases_the_preview_reaches():
    """A long plan costs arrays of its length; phases (polygons) are made as windows reach
    them, and equal those built from the plan directly."""
    from lmpc_walking_ros.core.constraints import window_constraints

    plan = walking_plan(2000, turn=0.05)
    sch = SupportSchedule(plan, 0.1, FOOT)
    assert len(sch.phases) == 2 * len(plan) - 3 and not sch._built
    t0 = plan[1000].time + 0.3
    rows = window_constraints(sch, t0, np.arange(1, 76) * 0.02)
    assert 0 < len(sch._built) <= 3 * SupportSchedule.AHEAD
    for p in rows.phases:  # the phases in reach, as the plan defines them
        i = p.step
        corners = [foot_corners(s.x, s.y, s.yaw, FOOT) for s in plan.footsteps[i - 1:i + 1]]
        if p.kind == 'single':
            assert p.start == plan[i].time + 0.1 and p.end == plan[i + 1].time
            expected = foot_polygon(i, corners[1])
        else:
            assert p.start == plan[i].time and p.end == plan[i].time + 0.1
            expected = hull_polygon({i - 1: corners[0], i: corners[1]})
        assert p.polygon.edge_ids == expected.edge_ids
        np.testing.assert_array_equal(p.polygon.normals, expected.normals)
    assert sch.phase_at(t0) is sch.phase_at(t0)  # kept once built (identity across windows)
    built = len(sch._built)
    refs = sch.references  # every phase's S_ref from the plan's array, no phase built
    assert len(sch._built) == built and refs.shape == (len(sch.phases), 2)
    for j in (0, 1, 2, 2001, len(refs) - 1):
        np.testing.assert_array_equal(refs[j], sch.phases[j].reference)
    assert [p.label for p in sch.phases_between(t0, t0 + 1.5)] == [
        p.label for p in dict.fromkeys(rows.phases)]


def test_a_plan_walked_far_keeps_only_the_phases_near_its_windows():
    """Walking a long plan, the phases and soles behind the windows are dropped (memory does
    not grow with the distance walked); one read again is built again, the same."""
    from lmpc_walking_ros.core.constraints import window_constraints

    plan = walking_plan(600)
    sch = SupportSchedule(plan, 0.1, FOOT)
    first = sch.phase(5)
    kept = []
    times = np.arange(1, 76) * 0.02
    for t0 in np.arange(0.0, plan[590].time, 0.02):  # every window start of the walk
        rows = window_constraints(sch, t0, times)
        kept.append(len(sch._built))
        built = {id(p) for p in sch._built.values()}
        assert all(id(p) in built for p in rows.phases)  # the window's phases are kept
    assert max(kept) <= 4 * SupportSchedule.AHEAD + SupportSchedule.BEHIND
    assert len(sch._corners) <= max(kept) and 5 not in sch._built
    again = sch.phase(5)  # dropped, read again: the same phase
    assert again is not first and again.label == first.label
    assert (again.start, again.end, again.polygon.edge_ids) == (
        first.start, first.end, first.polygon.edge_ids)
    np.testing.assert_array_equal(again.polygon.normals, first.polygon.normals)


def test_controller_takes_a_schedule_built_beforehand(params):
    from lmpc_walking_ros.core.controller import RecedingHorizonController
    from lmpc_walking_ros.core.errors import InputError
    from lmpc_walking_ros.core.solvers import make_solver

    plan = walking_plan(3)
    c = RecedingHorizonController(params, plan, make_solver('active-set'))
    sch = SupportSchedule(walking_plan(4), params.timing.double_support_duration, params.foot)
    c.set_plan(sch)
    assert c.schedule is sch
    with pytest.raises(InputError, match='double-support'):
        c.set_plan(SupportSchedule(walking_plan(4), 0.15, params.foot))


def test_edge_ids_read_as_vertex_pairs_and_hash_as_ints():
    from lmpc_walking_ros.core.polygons import EdgeId

    e = EdgeId((4999, 3), (5000, 0))
    assert (e[0], e[1]) == ((4999, 3), (5000, 0)) and len(e) == 2
    start, end = e
    assert start == (4999, 3) and end[0] == 5000
    assert repr(e) == '((4999, 3), (5000, 0))'
    assert e == EdgeId((4999, 3), (5000, 0)) and hash(e) == hash(EdgeId((4999, 3), (5000, 0)))
    assert e != EdgeId((5000, 0), (4999, 3))  # the direction counts
    assert len({EdgeId((i, c), (i, (c + 1) % 4)) for i in range(50) for c in range(4)}) == 200
    with pytest.raises(IndexError):
        e[2]
    with pytest.raises(ValueError, match='out of range'):
        EdgeId((-1, 0), (0, 0))
    poly = foot_polygon(7, foot_corners(0.0, 0.0, 0.0, FOOT))
    assert [tuple(ei) for ei in poly.edge_ids] == [((7, c), (7, (c + 1) % 4)) for c in range(4)]


def test_a_replanned_schedule_reuses_the_polygons_of_its_unchanged_footsteps():
    """A plan with its last footstep moved (a planner in a loop): the phases on the footsteps
    it kept have the very polygons of the plan before (``polygons.MADE_POLYGONS``: none made
    again), the others new ones; every polygon is the one the plain construction makes."""
    import dataclasses

    from lmpc_walking_ros.core import polygons

    plan = walking_plan(12)
    last = len(plan) - 1
    moved = FootstepPlan([dataclasses.replace(s, x=s.x + 0.001) if i == last else s
                          for i, s in enumerate(plan.footsteps)])
    before, after = SupportSchedule(plan, 0.1, FOOT), SupportSchedule(moved, 0.1, FOOT)
    for j in range(len(after.phases)):
        p, q = before.phase(j), after.phase(j)
        on_last = q.step == last  # (a double support stands on footsteps step - 1, step)
        assert (q.polygon is p.polygon) is not on_last
        corners = {i: foot_corners(s.x, s.y, s.yaw, FOOT)
                   for i, s in enumerate(moved.footsteps) if i in (q.step - 1, q.step)}
        if q.kind == 'single':
            plain = polygons.Polygon.from_vertices(
                corners[q.step], tuple((q.step, c) for c in range(4)))
        else:
            plain = polygons._hull_polygon.__wrapped__(
                tuple((i, c.tobytes()) for i, c in corners.items()))
        assert q.polygon.edge_ids == plain.edge_ids
        for a, b in ((q.polygon.vertices, plain.vertices), (q.polygon.normals, plain.normals),
                     (q.polygon.offsets, plain.offsets)):
            np.testing.assert_array_equal(a, b)
