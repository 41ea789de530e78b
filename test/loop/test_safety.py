"""The loop's safe mode and the joining of a walk, without ROS: a reference the robot cannot
follow is never published (the loop holds, says why, and resumes only on a state or a plan
the robot can follow), and a plan is taken only if the robot can join it where it is."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lmpc_walking_ros.core.footsteps import FootstepPlan, initial_state
from lmpc_walking_ros.core.plans import default_plan, walking_plan
from lmpc_walking_ros.core.solvers import SolverOptions, SolverStatus, make_solver
from lmpc_walking_ros.core.viability import CaptureRegion, capture_point
from lmpc_walking_ros.loop.engine import build_engine
from lmpc_walking_ros.loop.inout import Level, Source, StampedPlan
from lmpc_walking_ros.loop.safety import Safety
from lmpc_walking_ros.loop.settings import Settings, default_values
from lmpc_walking_ros.loop.walking_loop import WalkingLoop

EPOCH = 7_000_000_000
SHIPPED = Settings.from_values(default_values())  # the 5 ms loop of config/hrp2.yaml


@pytest.fixture(scope='module')
def engine():
    """The shipped engine, its solves without a time limit: on a loaded machine a solve can
    reach the control period and stop early, which these tests are not about."""
    engine = build_engine(SHIPPED)
    return dataclasses.replace(engine, solver=make_solver(SHIPPED.solver, SolverOptions(
        tolerance=SHIPPED.solver_tolerance, max_iterations=SHIPPED.solver_max_iterations,
        time_budget=math.inf)))


def make_loop(engine, **changes) -> WalkingLoop:
    events = []
    lp = WalkingLoop(engine, SHIPPED.replace(**changes) if changes else SHIPPED,
                     on_event=events.append)
    lp.events = events
    return lp


def ns(t: float) -> int:
    return EPOCH + round(t * 1e9)


def walk(lp: WalkingLoop, t0: float, t1: float, track: bool = False) -> list:
    """Tick from t0 to t1; with ``track``, a perfectly tracking robot reports each reference's
    point 0 as its state at the next instant."""
    period = lp.engine.control_period_ns
    outs = []
    for k in range(round(t0 * 1e9) // period, round(t1 * 1e9) // period):
        out = lp.tick(EPOCH + k * period)
        outs.append(out)
        lp.prepare_next()
        if track and out.references is not None:
            lp.offer_state(out.references.states[0], EPOCH + (k + 1) * period, 'world')
    return outs


def hold_after_a_push(lp: WalkingLoop):
    """The default plan walked to 1.2 s by a tracking robot, then a state pushed 0.5 m/s
    sideways: the loop holds from 1.2 s; returns the state before the push."""
    lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
    walk(lp, 0.0, 1.2, track=True)
    good = lp.robot.measured.state.copy()
    bad = good.copy()
    bad[1, 1] += 0.5
    lp.offer_state(bad, ns(1.2), 'world')
    walk(lp, 1.2, 1.25)
    assert lp.safety is Safety.HOLDING
    return good


def texts(lp: WalkingLoop, level: Level) -> list[str]:
    return [e.text for e in lp.events if e.level is level]


def assert_viable(lp: WalkingLoop, outs: list) -> None:
    """An independent check of what was published: every point 0's capture point inside
    the capture region of the plan's footsteps (1 mm), the CoM within 0.25 m of them."""
    region = CaptureRegion(lp.controller.schedule, lp.engine.params.lip.omega)
    for out in outs:
        refs = out.references
        if refs is None:
            continue
        t = (refs.stamp_ns + int(refs.offsets_ns[0]) - lp.epoch_ns) * 1e-9
        xi = capture_point(refs.states[0], lp.engine.params.lip.omega)
        assert region.margins(np.array([t]), xi[None])[0] >= -1e-3, t
        assert out.record.safety == 0 and out.record.capture_margin >= -1e-3


def test_a_plan_under_way_is_refused_without_a_measured_state(engine):
    """Defect 1: a latched plan received 4 s after its start (or a ``ros2 topic pub`` of a
    plan a few seconds old) was taken, the model started at rest on the first stance, and the
    references diverged. Now it is refused with the reason and nothing is published."""
    lp = make_loop(engine)
    try:
        assert lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), ns(4.0)) is None
        assert lp.tick(ns(4.0)) is None and lp.controller is None and lp.epoch_ns is None
        assert 'plan already under way: at t = 4.000 s it is in DS4-5' in texts(
            lp, Level.REFUSED)[-1]
        assert 'no measured state to join it' in texts(lp, Level.REFUSED)[-1]
        # within its initial stance, it is taken
        assert lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), ns(0.5)) is None
        assert lp.tick(ns(0.5)).references is not None
    finally:
        lp.close()


def test_a_late_plan_is_re_timed_when_asked(engine):
    lp = make_loop(engine, retime_late_plans=True)
    try:
        assert lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), ns(4.0)) is None
        assert 're-timed to start now' in texts(lp, Level.WARN)[-1]
        out = lp.tick(ns(4.0))
        assert lp.epoch_ns == ns(4.0) and out.t_ns == 0  # footstep 0 touches down now
        outs = walk(lp, 4.005, 16.0)  # the whole walk, 4 s late
        assert all(o.references is not None for o in outs)
        assert_viable(lp, outs[::10])
    finally:
        lp.close()


def test_a_plan_under_way_is_joined_from_a_measured_state_that_can_follow_it(engine):
    """With a measured state, the state decides: the one of a robot walking the plan joins
    it mid-walk; a state with 0.4 m/s sideways does not (its capture point is out of reach)."""
    walker = make_loop(engine)
    try:
        walker.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        on_its_way = walk(walker, 0.0, 3.0)[-1].references.states[0]
    finally:
        walker.close()
    for push, joined in ((0.0, True), (0.4, False)):
        lp = make_loop(engine)
        try:
            state = on_its_way.copy()
            state[1, 1] += push
            assert lp.offer_state(state, ns(3.0), 'world') is None
            assert lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), ns(3.0)) is None
            out = lp.tick(ns(3.0))
            if joined:
                assert out.references is not None and out.record.mode.value == 'closed loop'
                assert_viable(lp, walk(lp, 3.005, 4.0, track=True))
            else:
                assert out is None and lp.controller is None
                reason = texts(lp, Level.REFUSED)[-1]
                assert 'the robot cannot follow the plan from t = 3.000 s: the measured ' \
                       'state' in reason and 'outside the region' in reason
        finally:
            lp.close()


@pytest.mark.parametrize('push', [0.2, 0.5, 1.0])
def test_a_push_the_footsteps_cannot_absorb_holds_instead_of_diverging(engine, push):
    """Defects 5 and 6: after a lateral push the fixed footsteps cannot absorb, the references
    ran away (1e6 m, finite, published). Now the first reference that leaves the capture
    region is not published: the loop holds, at once, with the reason; the record says so
    every tick and nothing more is published until the robot can follow again."""
    lp = make_loop(engine)
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        walk(lp, 0.0, 1.2, track=True)  # t = 1.2 s: single support on footstep 1
        state = lp.robot.measured.state.copy()
        state[1, 1] += push
        lp.offer_state(state, ns(1.2), 'world')
        outs = walk(lp, 1.2, 2.0, track=True)
        assert outs[0].references is None and lp.safety is Safety.HOLDING
        assert all(o.references is None and o.record.safety == 1 for o in outs)
        assert all(o.step is None for o in outs[1:])  # nothing is solved while holding
        held = [e for e in lp.events if e.source is Source.SAFETY]
        assert len(held) == 1 and held[0].level is Level.ERROR
        assert 'holding from t = 1.200 s on SS1' in held[0].text
        assert 'outside the region the footsteps can still reach' in held[0].text
        assert outs[0].record.capture_margin < -1e-3
    finally:
        lp.close()


def test_capped_solves_that_do_not_stabilise_hold_before_the_walk_is_lost(engine,
                                                                        monkeypatch):
    """Defect 4 (and the chain of issue 11): feasible iterates that keep the ZMP inside but
    do not stabilise the pendulum. A backend that always stops early at the feasible point
    of eq. 14: whatever it publishes stays viable, and the loop holds before the CoM runs
    away."""
    from lmpc_walking_ros.core.feasible import feasible_point

    lp = make_loop(engine)
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        walk(lp, 0.0, 1.0)
        solver = lp.engine.solver
        real = solver.solve

        def capped(qp, warm=None):
            sol = real(qp, warm)
            return dataclasses.replace(sol, status=SolverStatus.MAX_ITER,
                                       U=feasible_point(qp)[0])

        monkeypatch.setattr(solver, 'solve', capped)
        outs = walk(lp, 1.0, 4.0)
        assert_viable(lp, outs)
        assert lp.safety is Safety.HOLDING
        assert any(o.record.safety == 1 for o in outs)
    finally:
        lp.close()


@pytest.mark.parametrize('resume_margin', [SHIPPED.resume_margin, 0.2])
def test_the_hold_ends_on_a_measured_state_that_can_follow_the_plan(engine, resume_margin):
    """... with ``resume_margin`` to spare (the safe mode's hysteresis): the same good state
    resumes with the shipped margin, not with one larger than its capture points' (the hold
    then goes on, quietly, the refusal kept for the diagnostics). (No resume_delay here: one
    state, at one window start; test_a_resume_waits_for_the_state_to_pass_for_resume_delay.)"""
    lp = make_loop(engine, resume_margin=resume_margin, resume_delay=0.0)
    try:
        good = hold_after_a_push(lp)
        lp.offer_state(good, ns(1.25), 'world')  # the robot's controller caught it
        outs = walk(lp, 1.25, 1.4, track=True)
        safety = [e.text for e in lp.events if e.source is Source.SAFETY]
        assert_viable(lp, outs)
        if resume_margin == 0.2:
            assert lp.safety is Safety.HOLDING and all(o.references is None for o in outs)
            assert 'mm inside the region the footsteps can still reach (resume_margin 200 mm)' \
                in lp.hold.retried
            assert safety[-1].startswith('holding from t = 1.200 s')
            return
        first = next(o for o in outs if o.references is not None)
        assert first.t_ns == round(1.26e9)  # the next window start (T_1 = 20 ms)
        assert first.record.capture_margin >= resume_margin
        assert lp.safety is Safety.WALKING
        assert 'resumed at t = 1.260 s' in safety[-1]
    finally:
        lp.close()


def test_a_resume_its_own_references_refuse_does_not_end_the_hold(engine):
    """A robot whose estimator reports no acceleration (zeros) and stands still once the
    loop holds: at each window start its state alone passes the check, but the references
    from it do not. The hold goes on as it began (one ERROR in the log, not a resume and a
    new hold every 20 ms), and the refusal is kept for the diagnostics. (The loop before
    issue 20: its zeros taken as the acceleration, the state as it is, no resume_delay.)"""
    lp = make_loop(engine, measured_acceleration=True, state_filter=False, resume_delay=0.0)
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        period = lp.engine.control_period_ns
        state = None
        outs = []
        for k in range(round(1.5e9) // period):
            out = lp.tick(EPOCH + k * period)
            lp.prepare_next()
            outs.append(out)
            if out.references is not None:
                state = out.references.states[0].copy()
                state[2] = 0.0  # no acceleration estimated
            lp.offer_state(state, EPOCH + (k + 1) * period, 'world')
        safety = [e.text for e in lp.events if e.source is Source.SAFETY]
        assert len(safety) == 1 and safety[0].startswith('holding from t = 0.865 s')
        assert lp.safety is Safety.HOLDING and lp.hold.since == pytest.approx(0.865)
        assert lp.hold.retried.startswith('a resume at t = 0.880 s was refused: the capture')
        assert all(o.references is None for o in outs[round(0.865e9) // period:])
        assert_viable(lp, outs)
    finally:
        lp.close()


def test_in_hold_a_new_plan_from_the_robots_stance_resumes(engine):
    """In hold without a measured state, a plan still on its initial stance restarts the
    loop's model at rest on it (as after configure); a late one is refused."""
    lp = make_loop(engine, state_feedback=False)
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        walk(lp, 0.0, 1.0)
        lp._enter_hold(1.0, 'a test')
        walk(lp, 1.0, 1.1)
        late = StampedPlan.of(walking_plan(4), ns(0.0))
        lp.offer_plan(late, ns(1.1))
        assert walk(lp, 1.1, 1.2)[0].references is None
        assert 'plan already under way' in texts(lp, Level.REFUSED)[-1]
        lp.offer_plan(StampedPlan.of(walking_plan(4), ns(1.2)), ns(1.2))
        outs = walk(lp, 1.2, 3.0)
        assert all(o.references is not None for o in outs) and lp.safety is Safety.WALKING
        assert np.allclose(outs[0].step.state, initial_state(lp.controller.schedule))
    finally:
        lp.close()


def test_in_hold_the_measured_state_is_taken_where_the_robot_stands(engine):
    """In hold the robot stands where its own balance controller caught it, not on the
    support the plan has reached since: its states are not refused as far from that support
    (from outside, a hold after a 0.3 m push had every state refused for 4 s, "CoM is 0.661 m
    from the support SS8"), and a new plan from the robot's stance is joined from the
    measured state, not from the model at rest on the plan's initial stance."""
    lp = make_loop(engine)
    try:
        hold_after_a_push(lp)
        walk(lp, 1.25, 3.0)  # the plan is on SS3 (x = 0.4 m) by now
        caught = np.zeros((3, 2))
        caught[0] = [0.03, -0.02]  # at rest over its stance (footsteps 0 and 1)
        assert lp.offer_state(caught, ns(3.0), 'world') is None
        lp.offer_plan(StampedPlan.of(walking_plan(4), ns(3.1)), ns(3.0))
        out = walk(lp, 3.0, 3.2, track=True)[0]
        assert lp.safety is Safety.WALKING and out.references is not None
        assert out.record.mode.value == 'closed loop'
        assert np.allclose(out.step.state[0], caught[0])
    finally:
        lp.close()


def test_a_pause_is_rejoined_only_where_the_robot_stands(engine):
    """deactivate / activate: without a measured state the loop goes on only if the plan is
    still on the support of the pause (the robot does not walk while the node is inactive)."""
    lp = make_loop(engine)
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        walk(lp, 0.0, 1.0)
        lp.resume()  # a short pause: the same single support
        assert walk(lp, 1.02, 1.1)[0].references is not None and lp.safety is Safety.WALKING
        lp.resume()  # a long one: the plan went on
        outs = walk(lp, 3.0, 3.1)
        assert outs[0].references is None and lp.safety is Safety.HOLDING
        assert 'the plan went on while the node was inactive (SS1 then, SS3 now)' in \
            lp.hold.reason
    finally:
        lp.close()


def test_long_and_frequent_plans_stay_followable(engine):
    """Defects 9 and 10: a valid continuation of 5000 footsteps, then a continuation with
    the future steps moved by 2 cm every 0.5 s: each is taken at a tick or refused, and every
    published reference stays followable."""
    lp = make_loop(engine)
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        walk(lp, 0.0, 2.0)
        long = walking_plan(4997)
        assert lp.offer_plan(StampedPlan.of(long, EPOCH), ns(2.0)) is None
        outs = walk(lp, 2.0, 2.5)
        assert len(lp.controller.plan) == 5000 and all(o.references is not None for o in outs)
        plan, t = long, 2.5
        while t < 7.0:
            steps = [s if s.time < t + 0.9 else dataclasses.replace(s, y=s.y + 0.02)
                     for s in plan.footsteps[:40]]
            plan = FootstepPlan(steps)
            lp.offer_plan(StampedPlan.of(plan, EPOCH, stamp_ns=ns(t)), ns(t))
            outs = walk(lp, t, t + 0.5)
            assert_viable(lp, outs)
            t += 0.5
        assert not texts(lp, Level.REFUSED) or lp.safety is Safety.WALKING
    finally:
        lp.close()


def test_the_checks_support_values_are_made_after_the_tick_before(engine):
    """``prepare_next`` makes the support values of the span the next tick's viability check
    reads: across the phase changes of a walk, no check on a tick computes them itself."""
    lp = make_loop(engine)
    try:
        lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
        walk(lp, 0.0, 0.1)
        region = lp.monitor.region(lp.controller.schedule)
        period = lp.engine.control_period_ns
        for k in range(round(0.1e9) // period, round(4.0e9) // period):  # phase changes
            misses = region._supports.cache_info().misses
            assert lp.tick(EPOCH + k * period).references is not None
            assert region._supports.cache_info().misses == misses, k * period * 1e-9
            lp.prepare_next()
    finally:
        lp.close()


def test_the_check_reads_the_support_values_made_after_the_tick_before(engine, monkeypatch):
    """``prepare_next`` makes h_V at the times the next tick checks (``Monitor.warm``): on the
    shipped loop only the first tick makes them itself, and every margin is the one a check
    from nothing finds."""
    from lmpc_walking_ros.loop.points import check_times
    from lmpc_walking_ros.loop.safety import Monitor

    loop = make_loop(engine)
    on_tick, ticking = [], [False, 0]
    values = CaptureRegion.support_values
    monkeypatch.setattr(CaptureRegion, 'support_values',
                        lambda self, *a: (on_tick.append(ticking[1]) if ticking[0] else None)
                        or values(self, *a))
    fresh = Monitor(engine.params.lip)
    try:
        loop.offer_plan(StampedPlan.of(default_plan(), EPOCH))
        for k in range(300):  # 1.5 s: supports change, windows start
            ticking[:] = [True, k]
            out = loop.tick(EPOCH + k * SHIPPED.control_period_ns)
            ticking[0] = False
            refs = out.references
            times = check_times(out.t_ns, refs.offsets_ns)
            states = np.concatenate((out.step.state[None], refs.states))
            _, margin = fresh.check(times, states, loop.controller.schedule, SHIPPED)
            assert out.record.capture_margin == pytest.approx(margin, abs=1e-12)
            loop.prepare_next()
        assert set(on_tick) == {0}  # the first tick (taking the plan) only
    finally:
        loop.close()


def test_a_resume_whose_window_is_not_solved_does_not_end_the_hold(engine, monkeypatch):
    """At a resume the solve fails (an exception in the core): the loop does not fall back on
    the last good window's trajectory, which is from before the hold (the robot was caught
    elsewhere since); the hold goes on, the refusal kept for the diagnostics, and the next
    window start, solved, resumes."""
    from lmpc_walking_ros.core.errors import LmpcError
    lp = make_loop(engine, resume_delay=0.0)
    try:
        good = hold_after_a_push(lp)
        lp.offer_state(good, ns(1.25), 'world')
        step = lp.controller.step

        def failing(t, state):
            raise LmpcError('the solver broke')

        monkeypatch.setattr(lp.controller, 'step', failing)
        outs = walk(lp, 1.25, 1.27)  # the window start at 1.26 s tries to resume
        assert all(o.references is None for o in outs)
        assert lp.safety is Safety.HOLDING and lp.hold.since == pytest.approx(1.2)
        assert lp.hold.retried == ('a resume at t = 1.260 s was refused: the window from the '
                                   'measured state was not solved (the solver broke)')
        monkeypatch.setattr(lp.controller, 'step', step)
        lp.offer_state(good, ns(1.27), 'world')
        outs = walk(lp, 1.27, 1.3, track=True)
        assert lp.safety is Safety.WALKING
        assert next(o for o in outs if o.references is not None).t_ns == round(1.28e9)
        assert_viable(lp, outs)
    finally:
        lp.close()
