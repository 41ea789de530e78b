"""The walking loop through a state estimator's noise (issue 20), seeded and without ROS: the
shipped loop walks the default plan to rest with no hold, the references do not jump with the
noise, stamp jitter never holds, hold and resume cannot flap, and a push the footsteps cannot
absorb still holds at once."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lmpc_walking_ros.core.lip import integrate
from lmpc_walking_ros.core.plans import default_plan, walking_plan
from lmpc_walking_ros.core.solvers import SolverOptions, make_solver
from lmpc_walking_ros.loop.engine import build_engine
from lmpc_walking_ros.loop.inout import Source, StampedPlan
from lmpc_walking_ros.loop.settings import Settings, default_values
from lmpc_walking_ros.loop.walking_loop import WalkingLoop

EPOCH = 7_000_000_000
SHIPPED = Settings.from_values(default_values())
SIGMA = np.array([0.003, 0.02, 0.3])[:, None]  # the issue's: 3 mm, 20 mm/s, 0.3 m/s^2


@pytest.fixture(scope='module')
def engine():
    """The shipped engine, its solves without a time limit (a loaded machine must not stop
    one early: these tests are about the state, not the budget)."""
    engine = build_engine(SHIPPED)
    return dataclasses.replace(engine, solver=make_solver(SHIPPED.solver, SolverOptions(
        tolerance=SHIPPED.solver_tolerance, max_iterations=SHIPPED.solver_max_iterations,
        time_budget=math.inf)))


def noisy_walk(engine, seconds: float, sigma=SIGMA, acceleration: bool = True,
               jitter: float = 0.0, seed: int = 0, settings: Settings = SHIPPED,
               push: tuple[float, float] | None = None, plant: str = 'lip'):
    """The default plan walked by a robot that reports its state with white noise
    (``sigma``, rows position, velocity, acceleration; ``acceleration`` False: none sent) and
    stamp jitter (uniform, [s]); ``push``: (time [s], lateral velocity [m/s]) added to the
    robot once. The robot (``plant``) is the LIP applying each reference's jerk to its own
    state (``lip``), or one whose state at the next instant is the reference's point 0
    (``points``: it realises whatever the loop believed, the estimate's error included).
    Returns (loop, outputs, the robot's last true state)."""
    rng = np.random.default_rng(seed)
    events = []
    lp = WalkingLoop(engine, settings, on_event=events.append)
    lp.events = events
    period = engine.control_period_ns
    truth = None
    outs = []
    lp.offer_plan(StampedPlan.of(default_plan(), EPOCH), EPOCH)
    for k in range(round(seconds * 1e9) // period):
        out = lp.tick(EPOCH + k * period)
        lp.prepare_next()
        outs.append(out)
        if out.references is not None:
            truth = (out.references.states[0].copy() if truth is None or plant == 'points'
                     else integrate(truth, out.references.jerk, period * 1e-9))
        elif truth is not None:
            truth[1:] = 0.0  # held: the robot's own controller stops it where it is
        if truth is None:
            continue
        if push is not None and abs((k + 1) * period * 1e-9 - push[0]) < period * 0.5e-9:
            truth[1, 1] += push[1]
        measured = truth + rng.standard_normal((3, 2)) * sigma
        if not acceleration:
            measured[2] = 0.0
        stamp = EPOCH + (k + 1) * period + int(rng.uniform(-jitter, jitter) * 1e9)  # (< T/2)
        assert lp.offer_state(measured, stamp, 'world', acceleration=acceleration) is None
    return lp, outs, truth


def holds(outs) -> int:
    return sum(o.record.safety for o in outs)


@pytest.mark.parametrize('acceleration', [True, False])
def test_the_default_walk_goes_through_the_noise_to_rest(engine, acceleration):
    """With the issue's noise (3 mm, 20 mm/s, 0.3 m/s^2; with accelerations and without)
    the shipped loop publishes every tick, the walk ends at rest over its final stance, and
    the window starts within a millimetre of the robot's true state (the filter keeps most of
    the noise out: the measured positions are 3 mm off)."""
    lp, outs, truth = noisy_walk(engine, 19.0, acceleration=acceleration)
    try:
        assert holds(outs) == 0 and all(o.references is not None for o in outs)
        final = lp.controller.schedule.final.reference
        assert np.linalg.norm(truth[0] - final) < 0.02 and np.linalg.norm(truth[1]) < 0.01
    finally:
        lp.close()
    # the robot that realises the loop's belief, the estimate's error included (the client
    # that sends point 0 back): every correction the loop makes becomes motion, so what the
    # filter lets through must stay small; four noise draws, with 2 ms of stamp jitter
    for seed in range(4):
        lp, outs, truth = noisy_walk(engine, 12.0, acceleration=acceleration, plant='points',
                                     seed=seed, jitter=0.002)
        try:
            assert holds(outs) == 0, seed
            errors = [np.linalg.norm(o.step.state[0] - outs[k - 1].references.states[0][0])
                      for k, o in enumerate(outs) if k and o.step is not None]
            assert np.percentile(errors, 99) < 1.5e-3
            # on the real soles the ZMP keeps the shipped 1 cm (the QP's margin)
            assert min(o.record.zmp_margin for o in outs) >= 0.01 - 1e-6
        finally:
            lp.close()


def test_the_references_do_not_jump_with_the_noise(engine):
    """The ZMP reference moves from one tick to the next no more than on the noiseless walk,
    give or take a millimetre: the noise does not reach it."""
    steps = []
    for sigma in (SIGMA * 0.0, SIGMA):
        lp, outs, _ = noisy_walk(engine, 12.0, sigma=sigma)
        lp.close()
        zmp = np.array([o.references.zmp for o in outs])
        steps.append(np.linalg.norm(np.diff(zmp, axis=0), axis=1))
    quiet, noisy = steps
    assert np.percentile(noisy, 99) < np.percentile(quiet, 99) + 1.5e-3
    assert noisy.max() < quiet.max() + 6e-3


def test_stamp_jitter_never_holds(engine):
    """Stamps up to 2 ms off either way (an estimator's clock, a transport): no hold."""
    lp, outs, _ = noisy_walk(engine, 12.0, sigma=SIGMA * 0.0, jitter=0.002)
    try:
        assert holds(outs) == 0 and all(o.references is not None for o in outs)
    finally:
        lp.close()


def test_a_push_the_footsteps_cannot_absorb_still_holds_at_once(engine):
    """0.5 m/s sideways in single support: far beyond the gate, so the state is taken as it
    is, and the very tick that starts from it holds (issue 7's rule stands)."""
    lp, outs, _ = noisy_walk(engine, 3.0, push=(2.0, 0.5))
    try:
        k = round(2.0 / 0.005)
        assert holds(outs[:k]) == 0
        assert outs[k].record.safety == 1 and outs[k].references is None
        text = next(e.text for e in lp.events if e.source is Source.SAFETY)
        assert text.startswith('holding from t = 2.000 s')
        assert 'outside the region the footsteps can still reach' in text
    finally:
        lp.close()


def test_hold_and_resume_cannot_flap(engine):
    """On a plan whose initial stance lasts 4 s, a robot whose estimator reports a viable
    state at some window starts and one 1 m/s off at others, at random: the loop holds on
    a bad one at once, but resumes only after the state has passed at every window start for
    resume_delay, so a resume never follows a hold sooner than that."""
    settings = SHIPPED
    rng = np.random.default_rng(3)
    lp = WalkingLoop(engine, settings, on_event=(events := []).append)
    period = engine.control_period_ns
    try:
        lp.offer_plan(StampedPlan.of(walking_plan(4, first_touchdown=4.0), EPOCH), EPOCH)
        good = None
        for k in range(round(0.3e9) // period):  # walked to 0.3 s, tracked exactly
            out = lp.tick(EPOCH + k * period)
            lp.prepare_next()
            good = out.references.states[0].copy()
            lp.offer_state(good, EPOCH + (k + 1) * period, 'world')
        bad = good.copy()
        bad[1, 1] += 1.0
        transitions = []
        state = bad
        for k in range(round(0.3e9) // period, round(3.6e9) // period):
            t_ns = EPOCH + k * period
            if k % 4 == 0 and transitions:  # a window start: the estimator's next verdict
                state = good if rng.random() < 0.8 else bad
            lp.offer_state(state, t_ns, 'world')
            out = lp.tick(t_ns)
            lp.prepare_next()
            walking = out.references is not None
            if not transitions or transitions[-1][1] != walking:
                transitions.append((k * period * 1e-9, walking))
            if walking:  # the robot follows, and is caught again where it is
                good = out.references.states[0].copy()
                good[1:] = 0.0
                bad = good.copy()
                bad[1, 1] += 1.0
        resumes = [t for t, w in transitions if w]
        held_since = [t for t, w in transitions if not w]
        assert len(resumes) >= 3 and len(held_since) >= 3  # it does resume, and hold
        for t in resumes:
            before = max(h for h in held_since if h < t)
            assert t - before >= settings.resume_delay - 1e-9
        texts = [e.text for e in events if e.source is Source.SAFETY]
        assert sum(x.startswith('resumed') for x in texts) == len(resumes)
    finally:
        lp.close()
