"""Smoke test of the soak benchmark (``lmpc-walking-soak``): a few seconds, the node in the
same process (the tests' discovery range is OFF); the benchmark itself runs the node as a
process for minutes."""

from __future__ import annotations

import math

import numpy as np

from lmpc_walking_ros.bench import follower, soak


def test_soak_runs_and_reports(tmp_path):
    code = soak.main(['--duration', '6', '--warmup', '2', '--renew', '1.5', '--in-process',
                      '--bad-share', '0.1', '--out', str(tmp_path),
                      '--json', str(tmp_path / 'soak.json')])
    import json
    r = json.loads((tmp_path / 'soak.json').read_text())
    assert code == 0, r
    assert r['ticks'] > 300 and r['references'] > 300
    assert r['non_finite_outputs'] == 0 and r['viability_violations_published'] == 0
    assert r['bad_states_sent'] > 0 and r['plans_sent'] >= 3
    assert r['rss_end_mib'] > 0 and math.isfinite(r['worst_zmp_margin_mm'])
    assert r['rss_samples_mib'] and r['rss_half_mib'] > 0


def _reference_points(jerks, period, t_k, count):
    """(times, accelerations) of a reference at t_k: point 0 at t_k + period, then count - 1
    more, one period apart, on the exact trajectory of piecewise-constant ``jerks``."""
    from lmpc_walking_ros.core.lip import integrate
    state, times, accs = np.zeros((3, 2)), [], []
    for i, j in enumerate(jerks):
        state = integrate(state, j, period)
        t = (i + 1) * period
        if t > t_k + 1e-12 and len(times) < count:
            times.append(t)
            accs.append(state[2].copy())
    return np.array(times), np.array(accs), state


def test_the_robot_rides_out_late_references_along_the_last_ones_points():
    """The soak's robot follows a reference's points: with three of every four references
    lost, it still lands on the trajectory the references describe (a held jerk would not)."""
    from lmpc_walking_ros.core.params import LipParams
    from lmpc_walking_ros.core.simulation import LipSimulator
    period = 0.005
    rng = np.random.default_rng(3)
    jerks = rng.uniform(-20.0, 20.0, (60, 2))  # piecewise constant, as the node's (eq. 1-4)
    robot = follower.Follower(LipSimulator(LipParams(), np.zeros((3, 2)), t0=0.0))
    for k in range(0, 52, 4):  # a reference every 20 ms, 8 points each (40 ms)
        times, accs, _ = _reference_points(jerks, period, k * period, 8)
        robot.advance(k * period)
        assert not robot.take(times, accs)
    robot.advance(52 * period)
    _, _, exact = _reference_points(jerks[:52], period, 0.0, 0)
    np.testing.assert_allclose(robot.sim.state, exact, atol=1e-9)
    # past the last point it holds its acceleration; a far acceleration saturates
    robot.advance(0.3)  # the last reference's points end at 0.28 s
    a = robot.sim.state[2].copy()
    robot.advance(0.4)
    np.testing.assert_allclose(robot.sim.state[2], a, atol=1e-12)
    assert robot.take(np.array([0.405]), np.array([a + 5.0]))
