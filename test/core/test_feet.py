"""The feet (core/feet.py) and the sides of a plan (core/footsteps.py): touch-downs on the
footsteps, zero velocity and acceleration at contact, continuity, the stance foot still, and
continuity across a plan handover."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from core.problems import schedule_of
from lmpc_walking_ros.core.errors import PlanError
from lmpc_walking_ros.core.feet import FootTrajectories, nominal_feet, support_state, wrap
from lmpc_walking_ros.core.footsteps import LEFT, RIGHT, Footstep, FootstepPlan
from lmpc_walking_ros.core.plans import default_plan, walking_plan

H = 0.05  # step height [m]


def test_sides_alternate_from_footstep_0_given_by_geometry():
    assert default_plan().sides.tolist()[:4] == [LEFT, RIGHT, LEFT, RIGHT]
    mirrored = walking_plan(4, left_first=False)
    assert mirrored.sides.tolist()[:3] == [RIGHT, LEFT, RIGHT]
    steps = list(default_plan().footsteps)
    s4, s5 = steps[4], steps[5]
    steps[5] = dataclasses.replace(s5, y=s4.y + 0.05 * (s4.y - s5.y) / abs(s4.y - s5.y))
    with pytest.raises(PlanError, match='footsteps 4 and 5 are on the same side'):
        FootstepPlan(steps)
    with pytest.raises(PlanError, match='footsteps 0 and 1 are on the same side'):
        FootstepPlan([Footstep(0, 0, 0, 0), Footstep(0.2, 0, 0, 0)])  # ahead, not beside


def test_touchdowns_on_the_footsteps_with_zero_velocity_and_acceleration(params):
    plan = walking_plan(6, turn=0.3)
    sched = schedule_of(plan, params)
    T_d = params.timing.double_support_duration
    eps = 1e-9
    for i in range(2, len(plan)):
        s, f = plan[i], 0 if plan.sides[i] == LEFT else 1
        lift, land = plan[i - 1].time + T_d, s.time
        feet = nominal_feet(sched, np.array([lift + eps, land - eps, land]), H)
        for k in (1, 2):  # just before and at touch-down: on footstep i
            x, y, z, yaw = feet.pose[k, f]
            assert abs(x - s.x) < 1e-9 and abs(y - s.y) < 1e-9 and abs(z) < 1e-9
            assert abs(wrap(yaw - s.yaw)) < 1e-9
        start = plan[i - 2]
        assert np.allclose(feet.pose[0, f], [start.x, start.y, 0.0, start.yaw], atol=1e-9)
        assert np.abs(feet.velocity[:, f]).max() < 1e-6  # at lift-off and touch-down
        assert np.abs(feet.acceleration[:, f]).max() < 1e-5
        mid = nominal_feet(sched, np.array([(lift + land) / 2]), H)
        assert mid.pose[0, f, 2] == pytest.approx(H)  # the apex


def test_continuous_with_consistent_derivatives_and_a_still_stance_foot(params):
    plan = walking_plan(6, turn=0.3)
    sched = schedule_of(plan, params)
    dt = 1e-4
    t = np.arange(-0.5, plan.last_touchdown + 1.0, dt)
    feet = nominal_feet(sched, t, H)
    # the derivatives are those of the pose (so pose and velocity are continuous)
    pose = feet.pose.copy()
    pose[..., 3] = np.unwrap(pose[..., 3], axis=0)
    vel = np.gradient(pose, dt, axis=0)
    acc = np.gradient(feet.velocity, dt, axis=0)
    assert np.abs(vel - feet.velocity)[1:-1].max() < 1e-3
    assert np.abs(acc - feet.acceleration)[1:-1].max() < 2e-2
    # no jump: no step of 0.1 ms moves more than the fastest velocity (acceleration) allows
    top_v = np.abs(feet.velocity).max(axis=0)
    top_a = np.abs(feet.acceleration).max(axis=0)
    assert np.all(np.abs(np.diff(pose, axis=0)) <= top_v * dt * 1.001 + 1e-15)
    assert np.all(np.abs(np.diff(feet.velocity, axis=0)) <= top_a * dt * 1.001 + 1e-15)
    # a foot on the ground is where its footstep is, and still
    for k in range(0, len(t), 50):
        support = support_state(sched, t[k])
        on_ground = {0, 1} if support.kind == 'double' else {0 if support.kind == 'left' else 1}
        i = support.step
        for f in on_ground:
            step = plan[i] if (plan.sides[i] == LEFT) == (f == 0) else plan[i - 1]
            assert np.allclose(feet.pose[k, f], [step.x, step.y, 0.0, step.yaw], atol=1e-12)
            assert not feet.velocity[k, f].any() and not feet.acceleration[k, f].any()
        assert len(on_ground) == 2 or feet.pose[k, 1 - next(iter(on_ground)), 2] >= -1e-12


def test_support_state_and_time_left(params):
    plan = default_plan()
    sched = schedule_of(plan, params)
    T_d = params.timing.double_support_duration
    first = support_state(sched, 0.0)
    assert first.kind == 'double' and first.time_left == pytest.approx(plan[1].time + T_d)
    single = support_state(sched, plan[1].time + T_d + 0.2)  # on footstep 1, the right foot
    assert single.kind == 'right' and single.step == 1
    assert single.time_left == pytest.approx(plan[2].time - plan[1].time - T_d - 0.2)
    assert support_state(sched, plan[2].time + T_d + 0.1).kind == 'left'
    final = support_state(sched, plan.last_touchdown + 5.0)
    assert final.kind == 'double' and final.time_left == math.inf


def test_yaw_swings_the_short_way_across_pi(params):
    """A turning walk rotated so that its headings cross +-pi, yaws given in [-pi, pi)."""
    turn = walking_plan(6, turn=0.15)
    a = math.pi - 0.1
    c, s = math.cos(a), math.sin(a)
    plan = FootstepPlan([Footstep(c * f.x - s * f.y, s * f.x + c * f.y, float(wrap(f.yaw + a)),
                                  f.time) for f in turn.footsteps])
    assert min(f.yaw for f in plan.footsteps) < -3.0 < 3.0 < max(f.yaw for f in plan.footsteps)
    sched = schedule_of(plan, params)
    T_d = params.timing.double_support_duration
    for i in range(2, len(plan)):
        t = np.linspace(plan[i - 1].time + T_d, plan[i].time, 50)
        f = 0 if plan.sides[i] == LEFT else 1
        yaw = np.unwrap(nominal_feet(sched, t, H).pose[:, f, 3])
        assert abs(yaw[-1] - yaw[0]) <= 0.3 + 1e-9  # two steps' turn, not 2 pi less
        assert abs(wrap(yaw[-1] - plan[i].yaw)) < 1e-9


@pytest.mark.parametrize('when', ['mid-swing', 'double support', 'step height'])
def test_continuous_across_a_plan_handover(params, when):
    """A new plan moves the swing target by 5 cm (and the stance footstep by 8 mm, within the
    handover tolerance): the feet neither jump nor change speed, the stance foot stays where
    it is, and the swing lands on the new footstep at rest."""
    plan = default_plan()
    T_d = params.timing.double_support_duration
    sched = schedule_of(plan, params)
    feet = FootTrajectories(sched, H)
    t_h = {'mid-swing': 1.3, 'double support': plan[2].time + 0.02,
           'step height': 1.25}[when]
    k = 3 if when == 'double support' else 2  # the footstep whose target moves
    steps = list(plan.footsteps)
    steps[k] = dataclasses.replace(steps[k], x=steps[k].x + 0.05)
    steps[k - 1] = dataclasses.replace(steps[k - 1], y=steps[k - 1].y + 0.008)
    new = FootstepPlan(steps) if when != 'step height' else plan
    f = 0 if plan.sides[k] == LEFT else 1
    eps = 1e-7
    before = feet.at(np.array([t_h - eps, t_h]))
    stance_pose = before.pose[1, 1 - f].copy()
    feet.retarget(schedule_of(new, params), t_h, step_height=2 * H if when == 'step height'
                  else None)
    after = feet.at(np.array([t_h, t_h + eps]))
    for a, b in ((before.pose, after.pose), (before.velocity, after.velocity)):
        assert np.abs(a[1] - b[0]).max() < 1e-9  # the same at t_h
        assert np.abs(a[0] - b[1]).max() < 1e-5  # no jump across it
    assert np.abs(before.acceleration[1] - after.acceleration[0]).max() < 1e-9
    land = new[k].time
    t = np.arange(t_h, land + 0.3, 1e-3)
    path = feet.at(t)
    stance_until = land if when != 'double support' else plan[k - 1].time + T_d
    still = path.pose[t < stance_until, 1 - f]
    assert np.abs(still - stance_pose).max() < 1e-12  # the stance foot never moves
    at_land = feet.at(np.array([land - 1e-9, land]))
    target = new[k]
    assert np.allclose(at_land.pose[:, f, :3], [target.x, target.y, 0.0], atol=1e-9)
    assert np.abs(at_land.velocity[:, f]).max() < 1e-6
    assert np.abs(at_land.acceleration[:, f]).max() < 1e-4
    gradient = np.gradient(path.pose[:, f, :3], 1e-3, axis=0)
    assert np.abs(gradient - path.velocity[:, f, :3])[1:-1].max() < 5e-3
    if when == 'step height':  # from the next swing on (this one was past its apex)
        i = k + 1
        nxt = feet.at(np.linspace(plan[i - 1].time + T_d, plan[i].time, 101))
        assert nxt.pose[50, 1 - f, 2] == pytest.approx(2 * H)


def test_the_loop_never_publishes_non_finite_feet(monkeypatch):
    from lmpc_walking_ros.loop.engine import build_engine
    from lmpc_walking_ros.loop.inout import Level, StampedPlan
    from lmpc_walking_ros.loop.settings import Settings
    from lmpc_walking_ros.loop.walking_loop import WalkingLoop

    events = []
    loop = WalkingLoop(build_engine(Settings()), on_event=events.append)
    try:
        epoch = 10**9
        loop.offer_plan(StampedPlan.of(default_plan(), epoch))
        out = loop.tick(epoch)
        assert out.references.feet.shape == (9, 3, 2, 4) and out.references.support.kind
        monkeypatch.setattr(loop.feet, 'samples', lambda t: np.full((len(t), 3, 2, 4), np.nan))
        out = loop.tick(epoch + 20_000_000)
        assert out.references is not None and out.references.feet is None
        assert any(e.level is Level.ERROR and 'foot references' in e.text for e in events)
    finally:
        loop.close()


def test_the_feet_made_a_tick_ahead_are_those_of_its_points(monkeypatch):
    """After a tick, the loop samples the feet at the next tick's points (loop/points.py): on
    the 5 ms scheme every tick but the first takes them, at window starts too, and they are
    the feet at its own points."""
    from lmpc_walking_ros.loop import references, walking_loop
    from lmpc_walking_ros.loop.engine import build_engine
    from lmpc_walking_ros.loop.inout import StampedPlan
    from lmpc_walking_ros.loop.settings import Settings

    on_path = []
    sample = references.sample_feet
    monkeypatch.setattr(references, 'sample_feet',
                        lambda *a: on_path.append(a[1]) or sample(*a))
    settings = Settings().replace(sampling_scheme='variable', sub_intervals=4,
                                  control_period=0.005)
    loop = walking_loop.WalkingLoop(build_engine(settings))
    try:
        epoch, period = 10**9, 5_000_000
        loop.offer_plan(StampedPlan.of(default_plan(), epoch))
        ticks = 0
        for k in range(400):  # 2 s: double and single supports, 100 windows
            out = loop.tick(epoch + k * period)
            refs = out.references
            times = (out.t_ns + refs.offsets_ns) * 1e-9
            expected = nominal_feet(loop.controller.schedule, times, settings.step_height)
            assert np.allclose(refs.feet[:, 0], expected.pose, atol=1e-12)
            assert np.allclose(refs.feet[:, 1], expected.velocity, atol=1e-12)
            assert refs.support.kind == loop.feet.support(float(times[0])).kind
            loop.prepare_next()
            ticks += 1
        assert ticks == 400 and on_path == [0]  # only the first tick sampled them itself
    finally:
        loop.close()


def test_the_swing_table_gives_the_formula_to_the_last_bit(params):
    """``SwingTable.at`` (one look-up of a row per time) gives the very floats of origin +
    delta * shape(tau) with each derivative times rate^d, tau = (t - start) * rate, in the
    phase holding t (the first before any), on turning walks, at phase bounds."""
    from lmpc_walking_ros.core.feet import _POWERS, _RATES, _SHAPES, SwingTable

    rng = np.random.default_rng(0)
    for plan in (walking_plan(8), walking_plan(8, turn=0.3)):
        schedule = schedule_of(plan, params)
        table = SwingTable.of(schedule, 0.06)
        for case in range(200):
            t = np.sort(rng.uniform(-0.5, plan.array[-1, 3] + 0.5, int(rng.integers(1, 10))))
            if case % 3 == 0:
                t[0] = schedule.starts[int(rng.integers(1, len(schedule.starts)))]
            j = np.maximum(np.searchsorted(table.starts, t, side='right') - 1, 0)
            rate = table.rate[j]
            shape = (np.power.outer((t - table.start[j]) * rate, _POWERS) @ _SHAPES
                     ).reshape(-1, 3, 1, 4) * np.power.outer(rate, _RATES)[:, :, None, None]
            expected = table.delta[j][:, None] * shape
            expected[:, 0] += table.origin[j]
            assert np.array_equal(table.at(t), expected), case
