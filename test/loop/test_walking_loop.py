"""The walking loop without ROS: plan intake and handover, the time axis, open and closed
loop, stale and bad states, the solver's fallback, the rebuild swapped at a window start, and
what one tick outputs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lmpc_walking_ros.core.footsteps import FootstepPlan, initial_state
from lmpc_walking_ros.core.lip import integrate
from lmpc_walking_ros.core.plans import default_plan, walking_plan
from lmpc_walking_ros.core.solvers import SolverStatus
from lmpc_walking_ros.loop import rebuild as rebuild_module
from lmpc_walking_ros.loop.engine import build_engine
from lmpc_walking_ros.loop.inout import Level, Source, StampedPlan
from lmpc_walking_ros.loop.record import FIELDS, LoopMode, status_code, wire_values
from lmpc_walking_ros.loop.settings import Settings
from lmpc_walking_ros.loop.walking_loop import WalkingLoop

EPOCH = 7_000_000_000  # ROS time [ns] of the plans' time 0
NS = 1_000_000_000
PERIOD = 20_000_000  # the loop of Settings(): constant 20 ms sampling, one tick per window


@pytest.fixture
def loop():
    events = []
    lp = WalkingLoop(build_engine(Settings()), on_event=events.append)
    lp.events = events  # what it reported, for the tests
    try:
        yield lp
    finally:
        lp.close()


def walk(lp: WalkingLoop, ks, plan: FootstepPlan | None = None):
    if plan is not None:
        assert lp.offer_plan(StampedPlan.of(plan, EPOCH)) is None
    return [lp.tick(EPOCH + k * PERIOD) for k in ks]


def refused(lp: WalkingLoop) -> list[str]:
    return [e.text for e in lp.events if e.level is Level.REFUSED]


def test_plan_taken_at_the_next_tick_on_its_own_time_axis(loop):
    assert loop.tick(EPOCH) is None  # no plan yet: nothing to tick
    assert loop.offer_plan(StampedPlan.of(default_plan(), EPOCH, stamp_ns=EPOCH)) is None
    assert loop.controller is None and loop.epoch_ns is None  # taken at the next tick
    out = loop.tick(EPOCH + 3 * PERIOD + 7)  # a late timer runs the instant it is in
    assert loop.epoch_ns == EPOCH  # the plan's footstep 0 touchdown: t = 0
    assert out.t_ns == 3 * PERIOD and out.stamp_ns == EPOCH + 3 * PERIOD
    assert len(loop.controller.plan) == len(default_plan())
    assert loop.tick(EPOCH + 3 * PERIOD + 9) is None  # that instant again: skipped
    assert np.allclose(out.step.state, initial_state(loop.controller.schedule))
    refs = out.references
    assert refs.offsets_ns[0] == PERIOD and np.all(np.diff(refs.offsets_ns) > 0)
    assert len(refs.offsets_ns) == 1 + loop.settings.reference_preview_points
    assert refs.states.shape == (len(refs.offsets_ns), 3, 2)
    assert np.allclose(refs.zmp, refs.states[0, 0] - 0.814 / 9.81 * refs.states[0, 2])
    assert out.record.mode is LoopMode.NO_STATE and out.record.status is SolverStatus.OPTIMAL
    assert any(e.source is Source.PLAN and 'in use from t = 0.060 s' in e.text
               for e in loop.events)


def test_open_loop_starts_each_window_at_the_previous_point_0(loop):
    outs = walk(loop, range(4), default_plan())
    for before, after in zip(outs, outs[1:], strict=False):
        assert np.allclose(after.step.state, before.references.states[0], atol=1e-12)
        assert np.array_equal(before.references.jerk, before.step.jerk)
    assert all(o.record.mode.open_loop for o in outs)


@pytest.mark.parametrize('state_filter', [False, True])
def test_closed_loop_brings_the_state_to_the_instant(loop, state_filter):
    """The measured state is brought to the instant through the jerks applied since its
    stamp; with ``state_filter`` (shipped) the window starts from the model corrected by it
    as core/estimation.py says, the acceleration the model's; without, from it as it is."""
    loop.apply(loop.settings.replace(state_filter=state_filter,
                                     measured_acceleration=not state_filter))
    walk(loop, range(2), default_plan())
    state = initial_state(loop.controller.schedule)
    state[1] = [0.01, -0.02]
    assert loop.offer_state(state, EPOCH + PERIOD + PERIOD // 2, 'world') is None
    jerk = loop.jerk.copy()
    model = loop.robot.model_state(2 * PERIOD, loop.controller.schedule)
    out = loop.tick(EPOCH + 2 * PERIOD)
    assert out.record.mode is LoopMode.CLOSED_LOOP
    assert out.record.state_age == pytest.approx(0.01)
    brought = integrate(state, jerk, 0.01)
    if state_filter:
        expected, sigmas = loop.robot.filter(loop.settings, PERIOD).update(model, brought)
        assert sigmas < loop.settings.state_gate  # (20 mm/s: smoothed, not taken at once)
        assert np.allclose(out.step.state, expected, atol=1e-12)
        assert np.array_equal(out.step.state[2], model[2])
        assert 0 < abs(out.step.state[1, 1]) < 0.02  # part of the way to the measured
    else:
        assert np.allclose(out.step.state, brought, atol=1e-12)
    rec = dict(zip([f.name for f in FIELDS], wire_values(out.record), strict=True))
    assert rec['open_loop'] == 0.0 and rec['state_age'] == pytest.approx(0.01)


def test_a_state_stamped_now_is_taken_when_the_tick_runs_late(loop):
    """A robot stamps its state with its clock; a node whose tick is late (a long solve, a
    busy core) receives it several periods after its last control instant. The state is not
    from the future: it is judged against the receiving clock, and closes the loop."""
    walk(loop, range(2), default_plan())
    state = initial_state(loop.controller.schedule)
    late = EPOCH + 4 * PERIOD  # the node's clock at receipt: two ticks not run yet
    assert loop.offer_state(state, late, 'world', now_ns=late) is None
    out = loop.tick(late)
    assert out.record.mode is LoopMode.CLOSED_LOOP and out.record.state_age == 0.0
    # stamped ahead of the receiving clock by more than two periods: from the future
    ahead = late + 3 * PERIOD
    assert 'in the future' in loop.offer_state(state, ahead, 'world', now_ns=late)


def test_stale_state_and_state_feedback_off_are_open_loop(loop):
    walk(loop, range(1), default_plan())
    assert loop.offer_state(initial_state(loop.controller.schedule), EPOCH) is None
    outs = walk(loop, (4, 5))  # 80 ms old: older than state_timeout (50 ms)
    assert [o.record.mode for o in outs] == [LoopMode.STATE_STALE] * 2
    assert sum(e.level is Level.WARN and 'open loop' in e.text for e in loop.events) == 1
    assert wire_values(outs[0].record)[[f.name for f in FIELDS].index('state_age')] == -1.0
    loop.apply(loop.settings.replace(state_feedback=False))
    assert walk(loop, (6,))[0].record.mode is LoopMode.FEEDBACK_OFF


def test_a_slow_estimator_warns_of_stale_states_at_most_once_a_second(loop):
    """States at 10 Hz with the 50 ms state_timeout: a stale spell every 100 ms. Each is
    open loop in the record, but the WARN comes at most once a second (from outside it came
    ten times a second)."""
    walk(loop, range(1), default_plan())
    state = initial_state(loop.controller.schedule)
    for k in range(1, 101):  # 2 s of 20 ms ticks, a state every 5th
        if k % 5 == 0:
            assert loop.offer_state(state, EPOCH + k * PERIOD, 'world') is None
        loop.tick(EPOCH + k * PERIOD)
    stale = [e for e in loop.events if e.level is Level.WARN and 'open loop' in e.text]
    assert len(stale) == 2


def test_bad_inputs_are_refused_with_a_reason_and_the_plan_in_use_stays(loop):
    plan = walking_plan(4)
    walk(loop, range(1), plan)
    in_use = loop.controller.plan
    ok = StampedPlan.of(plan, EPOCH, 'world', stamp_ns=EPOCH + 10)
    assert loop.offer_plan(ok) is None
    walk(loop, (1,))
    assert loop.controller.plan is not in_use and not refused(loop)
    in_use = loop.controller.plan
    bad_time = ok.touchdowns_ns.copy()
    bad_time[3] = bad_time[2]
    for bad, why in (
            (dataclasses.replace(ok, frame_id='odom'), "frame 'odom', expected 'world'"),
            (dataclasses.replace(ok, poses=ok.poses[:0], touchdowns_ns=bad_time[:0]),
             'empty plan'),
            (dataclasses.replace(ok, stamp_ns=EPOCH), 'stale'),
            (dataclasses.replace(ok, touchdowns_ns=bad_time), 'leave no single support')):
        assert why in loop.offer_plan(bad)
    assert len(refused(loop)) == 4
    nan = initial_state(loop.controller.schedule)
    nan[1, 1] = np.nan
    assert 'non-finite' in loop.offer_state(nan, EPOCH)
    assert 'shape' in loop.offer_state(np.zeros((2, 3)), EPOCH)
    assert 'frame' in loop.offer_state(np.zeros((3, 2)), EPOCH, 'odom')
    assert 'in the future' in loop.offer_state(np.zeros((3, 2)), EPOCH + 50 * PERIOD)
    assert 'not stamped' in loop.offer_state(np.zeros((3, 2)), 0)  # (was taken: stale)
    out = walk(loop, (2,))[0]  # no state was taken: open loop
    assert out.record.mode is LoopMode.NO_STATE
    assert loop.controller.plan is in_use
    assert all(e.source in (Source.PLAN, Source.STATE) for e in loop.events
               if e.level is Level.REFUSED)


def shifted(plan: FootstepPlan, first: int, dy: float) -> FootstepPlan:
    return FootstepPlan([s if i < first else dataclasses.replace(s, y=s.y + dy)
                         for i, s in enumerate(plan.footsteps)])


def test_a_new_plan_must_keep_the_feet_on_the_ground(loop):
    plan = default_plan()
    walk(loop, range(50), plan)  # t = 1.0 s: single support on footstep 1
    assert loop.offer_plan(StampedPlan.of(shifted(plan, 1, 0.05), EPOCH)) is None
    walk(loop, (50,))
    assert 'moves a foot on the ground' in refused(loop)[-1]
    assert loop.controller.plan[1].y == plan[1].y
    assert loop.offer_plan(StampedPlan.of(shifted(plan, 2, 0.03), EPOCH)) is None
    walk(loop, (51,))
    assert loop.controller.plan[2].y == pytest.approx(plan[2].y + 0.03)


def test_solver_failures_fall_back(loop, monkeypatch):
    walk(loop, range(10), default_plan())
    solver = loop.engine.solver
    real = solver.solve

    def infeasible(qp, warm=None):
        return dataclasses.replace(real(qp, warm), status=SolverStatus.INFEASIBLE,
                                   U=np.full(qp.n, np.nan))

    monkeypatch.setattr(solver, 'solve', infeasible)
    out = walk(loop, (10,))[0]  # the core's feasible plan replaces the solver's jerks
    assert out.step is not None and out.record.status is SolverStatus.INFEASIBLE
    assert out.record.fallback.startswith('solver infeasible')
    assert status_code(out.record.status) == list(SolverStatus).index(SolverStatus.INFEASIBLE)

    def raising(qp, warm=None):
        raise ZeroDivisionError('a bug in a backend')

    last = loop.last_step
    monkeypatch.setattr(solver, 'solve', raising)
    out = walk(loop, (11,))[0]  # nothing from the core: the last good preview
    assert out.step is None and out.record.status is None
    assert 'ZeroDivisionError in the core' in out.record.fallback
    assert wire_values(out.record)[[f.name for f in FIELDS].index('status')] == -1.0
    assert np.allclose(out.references.states[0], last.state_at(12 * PERIOD * 1e-9)[0][0])


def test_rebuild_is_swapped_in_at_a_window_start_or_reported(loop, monkeypatch):
    walk(loop, range(40), default_plan())
    old = loop.engine
    new = loop.settings.replace(sampling_period=0.03, variable_intervals=[0.03, 0.06])
    loop.request_rebuild(new, ['sampling_period', 'variable_intervals'])
    loop.rebuild.wait(60)
    walk(loop, (40, 41))  # 0.80 s, 0.82 s: not multiples of 30 ms, the old QP runs
    assert loop.engine is old and loop.rebuild.pending
    out = walk(loop, (42,))[0]  # 0.84 s = 28 x 30 ms: swapped
    assert loop.engine is not old and loop.engine.control_period_ns == 30_000_000
    assert out.step.qp.seq.N == 50 and out.record.period == pytest.approx(0.03)
    assert any('swapped in at t = 0.840 s' in e.text for e in loop.events)

    def broken(*args, **kwargs):
        raise NotImplementedError('no such scheme here')

    monkeypatch.setattr(rebuild_module, 'build_engine', broken)
    current = loop.engine
    loop.request_rebuild(loop.settings.replace(beta=7.0), ['beta'])
    loop.rebuild.wait(60)
    loop.tick(EPOCH + 29 * 30_000_000)
    assert loop.engine is current and not loop.rebuild.pending
    failed = loop.events[-1]
    assert failed.level is Level.ERROR and failed.revert == ('beta',)
    assert 'no such scheme' in failed.text


def test_a_tick_reports_its_timing_and_its_wire_record(loop):
    out = walk(loop, (0, 1), default_plan())[1]
    t = out.record.timing
    assert t.solve == out.step.solution.solve_time > 0.0
    assert min(t.state_read, t.window, t.loop) >= 0.0
    values = wire_values(out.record)
    assert len(values) == len(FIELDS) and all(np.isfinite(values))
    rec = dict(zip([f.name for f in FIELDS], values, strict=True))
    assert rec['t'] == pytest.approx(0.02) and rec['status'] == 0.0
    assert rec['variables'] == 150 and rec['rows'] == out.step.qp.m
    assert (rec['jerk_x'], rec['jerk_y']) == tuple(out.references.jerk)
    preview = loop.preview()
    assert preview.finite and len(preview.stamps_ns) == 75
    assert preview.stamps_ns[0] == EPOCH + 2 * PERIOD


def test_an_old_state_is_brought_to_the_instant_through_the_jerks_applied(loop):
    """A state three periods old (an estimator's latency) is integrated through each jerk
    applied since, not the last one only: it lands where the loop's own walk is."""
    loop.apply(loop.settings.replace(state_timeout=0.1))
    outs = walk(loop, range(6), default_plan())
    then = outs[2].references.states[0]  # the state at instant 3
    assert loop.offer_state(then, EPOCH + 3 * PERIOD, 'world') is None
    out = walk(loop, (6,))[0]
    assert out.record.mode is LoopMode.CLOSED_LOOP
    assert np.allclose(out.step.state, outs[5].references.states[0], atol=1e-12)


def test_a_rebuild_before_the_first_plan_is_taken_at_once(loop):
    """With no plan, a finished rebuild is swapped in at the next tick (nothing walks, any
    instant starts a window): the first plan is then prepared on the engine in force, and
    a later change's report names only its own parameters."""
    old = loop.engine
    loop.request_rebuild(loop.settings.replace(beta=7.0), ['beta'])
    loop.rebuild.wait(60)
    assert loop.tick(EPOCH + 7) is None
    assert loop.engine is not old and not loop.rebuild.pending
    assert loop.engine.params.weights.beta == 7.0
    loop.request_rebuild(loop.settings.replace(alpha=3.0), ['alpha'])
    assert loop.events[-1].text == 'rebuilding the QP for alpha off the loop'
    loop.rebuild.wait(60)
    out = walk(loop, (0,), default_plan())[0]
    assert loop.engine.params.weights.alpha == 3.0 and out.references is not None


def test_a_failed_first_solve_publishes_rest_only_where_it_is_viable(loop, monkeypatch):
    """No window solved yet and the solver raises: the fallback is the current position at
    rest, whose capture point is the CoM; a CoM outside the stance moving back in is
    viable as it is (the plan is taken) but not at rest there: the loop holds instead."""
    def raising(qp, warm=None):
        raise ZeroDivisionError('a bug in a backend')

    monkeypatch.setattr(loop.engine.solver, 'solve', raising)
    plan = default_plan()
    state = np.zeros((3, 2))
    omega = loop.engine.params.lip.omega
    state[0] = [0.0, plan[0].y + 0.11]  # 6 cm outside the left sole, within max_com_distance
    state[1] = [0.0, -0.15 * omega]  # its capture point inside the stance
    assert loop.offer_plan(StampedPlan.of(plan, EPOCH), EPOCH) is None
    assert loop.offer_state(state, EPOCH, now_ns=EPOCH) is None
    out = loop.tick(EPOCH)
    assert loop.controller is not None  # joined: the state can follow the plan
    assert out.references is None and loop.hold is not None
    assert 'no window solved yet; at rest where it is: the capture point' in loop.hold.reason
    # at rest inside the stance, the same failure publishes the standing reference
    loop.close()
    lp = WalkingLoop(build_engine(Settings()), on_event=lambda e: None)
    try:
        monkeypatch.setattr(lp.engine.solver, 'solve', raising)
        assert lp.offer_plan(StampedPlan.of(plan, EPOCH), EPOCH) is None
        out = lp.tick(EPOCH)
        assert out.references is not None and lp.hold is None
        assert np.allclose(out.references.states[0, 1:], 0.0)
    finally:
        lp.close()
def test_a_swap_keeps_the_schedule_and_the_warm_start_and_builds_with_short_switches(
        loop, monkeypatch):
    """A rebuild that keeps T_d and the feet takes the schedule in use and the warm start
    over (the first window after the swap is not solved cold); while it builds, the thread
    switch interval is short (the tick waits less for the GIL), and restored after."""
    import sys

    walk(loop, range(40), default_plan())
    schedule, warm = loop.controller.schedule, loop.controller.warm_starter
    seen = []

    def build(*args, **kwargs):
        seen.append(sys.getswitchinterval())
        return build_engine(*args, **kwargs)

    before = sys.getswitchinterval()
    monkeypatch.setattr(rebuild_module, 'build_engine', build)
    loop.request_rebuild(loop.settings.replace(beta=2.5), ['beta'])
    loop.rebuild.wait(60)
    assert seen == [pytest.approx(loop.settings.rebuild_switch_interval)]
    assert sys.getswitchinterval() == before
    out = walk(loop, (40,))[0]
    assert loop.engine.params.weights.beta == 2.5
    assert loop.controller.schedule is schedule and loop.controller.warm_starter is warm
    assert out.step.solution.ok and out.step.solution.iterations <= 3  # warm, not cold


def test_a_stall_past_the_last_preview_holds_with_the_reason(loop):
    """No tick for longer than the last window's preview (a clock jumping 3 s forward): the
    model would extrapolate the preview's end into no robot's state (from outside: a hold on
    'capture point 563 mm outside'); the loop holds and says why."""
    walk(loop, range(60), default_plan())
    out = walk(loop, (300,))[0]  # 4.8 s later: past the 1.5 s preview
    assert out.references is None and loop.hold is not None
    assert 'past the last preview' in loop.hold.reason


def test_after_a_stall_the_open_loop_model_follows_the_last_plan(loop):
    """No tick for 1.2 s (the process was not run): the model is the last good window's
    planned state at the instant, and the walk goes on on the hard QP, not on fallbacks."""
    walk(loop, range(60), default_plan())  # 1.2 s of walking, open loop
    last = loop.last_step
    out = walk(loop, (120,))[0]  # 2.4 s: a gap of 60 periods (beyond MAX_MODEL_GAP)
    assert any('no tick for 1.200 s' in e.text for e in loop.events)
    planned, _ = last.state_at([120 * PERIOD * 1e-9])
    assert np.allclose(out.step.state, planned[0])
    later = walk(loop, range(121, 200))
    assert all(o.step.solution.ok and not o.record.fallback for o in later)



def test_what_is_made_after_the_tick_before_is_what_the_tick_would_make(monkeypatch):
    """The shipped 5 ms loop preparing the next tick (``prepare_next``: its points, their
    check times and h_V, the feet) publishes, checks and records exactly what a loop making
    them on each tick does, through pushes, a setting change and a new plan; and its ticks
    took the points made ahead (but after a skipped tick or a change of the points)."""
    import math

    from lmpc_walking_ros.core.solvers import SolverOptions, make_solver
    from lmpc_walking_ros.loop import points
    from lmpc_walking_ros.loop.settings import default_values

    shipped = Settings.from_values(default_values())
    engine = build_engine(shipped)  # solves without a time limit: the same on a busy machine
    engine = dataclasses.replace(engine, solver=make_solver(shipped.solver, SolverOptions(
        tolerance=shipped.solver_tolerance, max_iterations=shipped.solver_max_iterations,
        time_budget=math.inf)))
    ahead, alone = WalkingLoop(engine), WalkingLoop(engine)
    made = []  # the ticks that made their points themselves, per loop
    reference_points = points.reference_points
    monkeypatch.setattr(points, 'reference_points',
                        lambda *a: made.append(current[0]) or reference_points(*a))
    current = [None]
    period = shipped.control_period_ns
    plan = walking_plan(8)
    try:
        for lp in (ahead, alone):
            assert lp.offer_plan(StampedPlan.of(plan, EPOCH), EPOCH) is None
        for k in range(600):  # 3 s: supports change, windows start, pushes, changes
            if k in (401, 442):  # a tick skipped (not run): in a window, at its end
                continue
            outs = []
            for lp in (ahead, alone):
                current[0] = lp
                out = lp.tick(EPOCH + k * period)
                current[0] = None
                outs.append(out)
                if lp is ahead:
                    lp.prepare_next()
                else:  # the controller's own preparation only
                    lp.controller.prepare_next()
                refs = out.references
                if 100 <= k < 160 and refs is not None:  # measured states, pushed at 0.6 s
                    state = refs.states[0].copy()
                    state[1, 1] += 0.05 if k == 120 else 0.0
                    lp.offer_state(state, EPOCH + (k + 1) * period, 'world')
                if k == 200:  # settings that apply at once: the feet retarget, fewer points
                    lp.apply(lp.settings.replace(step_height=0.07,
                                                 reference_preview_points=5))
                if k == 300:  # a new plan taking over
                    assert lp.offer_plan(StampedPlan.of(walking_plan(10), EPOCH),
                                         EPOCH + k * period) is None
            a, b = outs
            assert a.step.qp.t0 == b.step.qp.t0 and np.array_equal(a.step.U, b.step.U), k
            ra, rb = a.references, b.references
            assert (ra is None) == (rb is None), k
            if ra is not None:
                for name in ('offsets_ns', 'states', 'jerk', 'zmp', 'feet'):
                    assert np.array_equal(getattr(ra, name), getattr(rb, name)), (k, name)
                assert ra.support == rb.support, k
            for name in ('capture_margin', 'zmp_margin', 'safety', 'mode'):
                assert getattr(a.record, name) == getattr(b.record, name), (k, name)
        assert made.count(alone) == 598 and made.count(ahead) <= 6, made.count(ahead)
    finally:
        ahead.close()
        alone.close()


def test_a_noisy_measured_acceleration_can_be_left_to_the_model():
    """A robot tracks the references' points, so the measured acceleration's noise fed back
    into point 0 goes into the robot: with 0.05 m/s^2 of it (a ZMP measured to 4 mm), the
    default walk on the shipped loop loses its capture-point margin and the node holds within
    1.5 s (from outside, 0.02 m/s^2 held it at the end of the walk). With
    ``measured_acceleration`` false the loop closes on position and velocity, the acceleration
    the references' own, and it walks on with the noiseless walk's margins."""
    from lmpc_walking_ros.bench.follower import Follower
    from lmpc_walking_ros.core.params import LipParams
    from lmpc_walking_ros.core.simulation import LipSimulator
    from lmpc_walking_ros.loop.settings import default_values

    START, TICKS = int(1e9), 300  # the walk starts in 1 s (the CoM shifts first): 1.5 s

    def walk_noisy(measured: bool) -> tuple[int, float]:
        # measured: the loop before issue 20 (the state as it is, the paper's constraints)
        settings = Settings.from_values(default_values()).replace(
            measured_acceleration=measured, **(
                {'state_filter': False, 'zmp_margin': 0.0} if measured else {}))
        lp = WalkingLoop(build_engine(settings), settings)
        period = settings.control_period_ns
        assert lp.offer_plan(StampedPlan.of(default_plan(), EPOCH + START), EPOCH) is None
        sim = LipSimulator(LipParams(), initial_state(lp.intake.pending.schedule), t0=0.0)
        robot, rng = Follower(sim), np.random.default_rng(0)
        holds, margin = 0, np.inf
        for k in range(TICKS):
            now = EPOCH + k * period
            robot.advance(k * period * 1e-9)
            measured_state = sim.state.copy()
            measured_state[2] += 0.05 * rng.standard_normal(2)
            assert lp.offer_state(measured_state, now, 'world', now_ns=now) is None
            out = lp.tick(now)
            lp.prepare_next()
            holds += out.record.safety
            if out.references is not None:
                margin = min(margin, out.record.capture_margin)
                refs = out.references
                robot.take(k * period * 1e-9 + refs.offsets_ns * 1e-9, refs.states[:, 2])
        lp.close()
        return holds, margin

    holds, _ = walk_noisy(True)
    assert holds > 0
    holds, margin = walk_noisy(False)
    assert holds == 0 and margin > 0.01


def test_ros_time_going_back_forgets_the_walk():
    """A simulator reset sends /clock back: the plan, the state and the time axis are of the
    time before. From outside the node went silent (diagnostics OK, 'no tick') until the clock
    came back to its last instant, and every new state was refused as out of order. Now it
    says so (ERROR), waits for a new plan, and takes the new plan and states."""
    from lmpc_walking_ros.core.simulation import initial_state as stance
    from lmpc_walking_ros.loop.settings import default_values

    settings = Settings.from_values(default_values())  # the shipped 5 ms loop
    events = []
    lp = WalkingLoop(build_engine(settings), settings, on_event=events.append)
    period = settings.control_period_ns
    late = EPOCH + 10 * NS  # the clock before the reset
    assert lp.offer_plan(StampedPlan.of(default_plan(), late, stamp_ns=late), late) is None
    for k in range(40):
        now = late + k * period
        out = lp.tick(now)
        lp.offer_state(out.references.states[0], now + period, 'world', now_ns=now)
    reset = EPOCH + 2 * NS  # the simulator restarted 8 s earlier
    assert lp.tick(reset) is None and lp.controller is None
    assert any(e.level is Level.ERROR and 'ROS time went back by 8.195 s' in e.text
               for e in events)
    assert lp.offer_plan(StampedPlan.of(default_plan(), reset + NS, stamp_ns=reset),
                         reset) is None
    state = stance(lp.intake.pending.schedule)
    assert lp.offer_state(state, reset, 'world', now_ns=reset) is None  # not out of order
    out = lp.tick(reset)
    assert out.references is not None and out.record.mode is LoopMode.CLOSED_LOOP
    assert not [e for e in events if e.level is Level.REFUSED]
    lp.close()
