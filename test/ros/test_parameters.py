"""Parameter changes mid-walk: accepted (rebuilt off the loop, swapped in between ticks with
no jump in the references), refused by rclpy's ranges, refused by the cross-field check, and
reverted when the rebuild fails."""

from __future__ import annotations

import re

import numpy as np
import pytest
from rclpy.parameter import Parameter

from lmpc_walking_ros.core.lip import integrate
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.loop import rebuild as rebuild_module
from lmpc_walking_ros.loop import settings
from ros.harness import Harness, reference_state


@pytest.fixture
def walking():
    h = Harness()
    try:
        h.send_plan(default_plan())
        for k in range(40):
            h.tick(k)
        yield h
    finally:
        h.close()


def wait_rebuilt(h: Harness) -> None:
    assert h.node.rebuild_pending()
    h.node.loop.rebuild.wait(timeout=60)


def test_weight_change_rebuilds_and_swaps_without_a_jump(walking):
    h = walking
    old_engine = h.node.engine
    res = h.node.set_parameters([Parameter('alpha', value=4.0), Parameter('beta', value=5.0)])
    assert all(r.successful for r in res)
    assert h.node.engine is old_engine  # not on the control path
    wait_rebuilt(h)
    before = reference_state(h.got['com_reference'][-1])
    jerk = h.node.loop.jerk.copy()
    ref = h.tick(40)
    assert h.node.engine is not old_engine
    assert h.node.engine.params.weights.alpha == 4.0
    assert h.node.engine.params.weights.beta == 5.0
    assert h.node.rebuild_pending() is False
    # the window after the swap starts from the previous point 0 (open loop): continuous
    assert np.allclose(h.node.last_step.state, before, atol=1e-12)
    after = reference_state(ref)
    period = h.period_ns * 1e-9
    # position and velocity follow the previous reference to second order in the period
    assert np.allclose(after[0], integrate(before, jerk, period)[0], atol=5e-4)
    assert np.linalg.norm(after[0] - before[0]) < 0.5 * period
    for k in range(41, 50):
        h.tick(k)
    assert all(r['status'] == 0 for r in h.records())


def test_sampling_change_swaps_on_the_new_grid(walking):
    h = walking
    res = h.node.set_parameters_atomically([
        Parameter('sampling_period', value=0.03), Parameter('control_period', value=0.03),
        Parameter('variable_intervals', value=[0.03, 0.06]),
        Parameter('preview_duration', value=1.5)])
    assert res.successful, res.reason
    wait_rebuilt(h)
    h.tick(40)  # t = 0.80 s: not a multiple of 30 ms, the old QP still runs
    assert h.node.engine.control_period_ns == 20_000_000
    h.tick(41)
    h.tick(42)  # t = 0.84 s = 28 x 30 ms: swapped
    assert h.node.engine.control_period_ns == 30_000_000
    assert h.node.last_step.qp.seq.N == 50
    assert h.node.loop_timers.running['control'].timer_period_ns == 30_000_000
    n = len(h.got['com_reference'])
    assert h.node.tick(h.node.epoch_ns + 29 * 30_000_000)
    assert h.spin_until(lambda: len(h.got['com_reference']) > n)


def test_out_of_range_refused_by_rclpy(walking):
    h = walking
    for name, value in (('alpha', -1.0), ('com_height', 10.0), ('sub_intervals', 0),
                        ('state_timeout', 0.0)):
        res = h.node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful
    assert h.node.get_parameter('alpha').value == 10.0
    assert not h.node.rebuild_pending()
    assert h.node.stats.refused == 4
    assert 'state_timeout = 0.0 is outside its range [0.001, 10]' in h.node.stats.last_refusal
    res = h.node.set_parameters([Parameter('autostart', value=False)])[0]
    assert not res.successful and 'read-only' in h.node.stats.last_refusal
    res = h.node.set_parameters([Parameter('alpha', value='ten')])[0]
    assert not res.successful and 'expects a float' in h.node.stats.last_refusal
    values = {kv.key: kv.value for kv in h.diagnostics().values}
    assert values['refused inputs total'] == '6'
    h.tick(40)


def test_cross_field_refused_with_reason(walking):
    h = walking
    res = h.node.set_parameters([Parameter('sub_intervals', value=4)])[0]
    assert not res.successful and 'control_period' in res.reason
    res = h.node.set_parameters([Parameter('solver', value='nonexistent')])[0]
    assert not res.successful and 'not available' in res.reason
    assert h.node.get_parameter('sub_intervals').value == 1
    assert h.node.stats.refused == 2
    status = h.diagnostics()
    assert 'parameters' in {kv.key: kv.value for kv in status.values}['last refusal']
    h.tick(40)


def test_failed_rebuild_keeps_the_old_qp_and_reverts(walking, monkeypatch):
    h = walking

    def broken(*args, **kwargs):
        raise NotImplementedError('no such scheme here')

    monkeypatch.setattr(rebuild_module, 'build_engine', broken)
    old = h.node.engine
    assert h.node.set_parameters([Parameter('beta', value=7.0)])[0].successful
    h.node.loop.rebuild.wait(timeout=60)
    h.tick(40)
    assert h.node.engine is old
    assert h.node.get_parameter('beta').value == 2.0
    status = h.diagnostics()
    assert status.level == status.ERROR and 'no such scheme' in status.message


def test_non_rebuild_parameters_apply_at_once(walking):
    h = walking
    assert h.node.set_parameters([Parameter('reference_preview_points', value=3)])[0].successful
    assert not h.node.rebuild_pending()
    assert len(h.tick(40).points) == 4
    assert h.node.set_parameters([Parameter('world_frame', value='map')])[0].successful
    assert h.tick(41).header.frame_id == 'map'


def test_readme_lists_every_parameter_as_declared():
    """The docs' parameter table (docs/interface.md, linked from the README) is
    ``settings.markdown_table()``: names, types, defaults (from config/hrp2.yaml), ranges and
    meanings cannot drift from the code."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / 'docs' / 'interface.md').read_text()
    assert settings.markdown_table() in doc, (
        'regenerate the tables: python -m lmpc_walking_ros.ros.doc_tables')


@pytest.mark.parametrize('name', ['hrp2.yaml', 'hrp2_plain.yaml'])
def test_shipped_parameter_files_pass_the_cross_check(name):
    from lmpc_walking_ros.core.config import default_params_file

    values = settings.default_values(default_params_file(name))
    assert settings.cross_check(values) is None


def test_parameters_as_users_type_them():
    """Integers for doubles from overrides (files, ``-p``) and at run time through the
    parameter service (what ``ros2 param set`` calls), and double arrays as rclpy hands them
    over (``array('d')``), are taken."""
    from rcl_interfaces.srv import SetParameters

    h = Harness({'alpha': 10, 'beta': 3}, start=False)  # ints, as `alpha: 10` in a file
    try:
        assert h.node.get_parameter('alpha').value == 10.0
        assert h.node.get_parameter('alpha').type_ == Parameter.Type.DOUBLE
        assert h.node.start()
        client = h.probe.create_client(SetParameters,
                                       f'{h.node.get_fully_qualified_name()}/set_parameters')
        assert client.wait_for_service(timeout_sec=5.0)
        request = SetParameters.Request(parameters=[
            Parameter('alpha', value=3).to_parameter_msg(),
            Parameter('variable_intervals', value=[0.02, 0.04, 0.06]).to_parameter_msg(),
            Parameter('max_step_length', value=1).to_parameter_msg()])
        future = client.call_async(request)
        assert h.spin_until(future.done)
        assert [r.successful for r in future.result().results] == [True, True, True], [
            r.reason for r in future.result().results]
        assert h.node.get_parameter('alpha').value == 3.0
        assert h.node.settings.max_step_length == 1.0
        assert h.node.stats.refused == 0
    finally:
        h.close()


def test_changes_that_cannot_be_built_are_refused_when_set(walking):
    h = walking
    res = h.node.set_parameters_atomically([Parameter('sampling_scheme', value='variable'),
                                            Parameter('variable_horizon', value=2)])
    assert not res.successful and 'no variable sampling sequence of 2 intervals' in res.reason
    res = h.node.set_parameters([Parameter('double_support_duration', value=0.8)])[0]
    assert not res.successful and 'does not fit the plan in use' in res.reason
    assert not h.node.rebuild_pending() and h.node.engine.params.timing.double_support_duration \
        == 0.1
    h.tick(40)


def test_startup_values_are_checked_before_declaring():
    import rclpy

    from lmpc_walking_ros.ros.node import WalkingPatternGenerator
    from lmpc_walking_ros.ros.parameters import StartupParameterError

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        for name, value, why in (('com_height', 5.0, 'com_height = 5.0 is outside its range '
                                  '[0.1, 3]'), ('alpha', 'ten', 'alpha expects a float')):
            with pytest.raises(StartupParameterError, match=re.escape(why)):
                WalkingPatternGenerator(context=ctx, parameter_overrides=[
                    Parameter(name, value=value)])
    finally:
        rclpy.shutdown(context=ctx)


def test_parameter_churn_without_a_jump(walking):
    """A change every other tick (20 a second on the 5 ms loop's scale), valid and invalid,
    rebuilding and not: the references stay continuous (open loop: each tick starts from the
    previous point 0) and finite, the invalid ones are refused with their reasons."""
    h = walking
    changes = [('alpha', 9.0), ('alpha', -1.0), ('reference_preview_points', 5),
               ('variable_horizon', 0), ('beta', 2.5), ('com_height', 9.0), ('alpha', 11),
               ('max_step_length', 0.5), ('double_support_duration', 0.9),
               ('state_timeout', 0.06)]
    refused = 0
    before = reference_state(h.got['com_reference'][-1])
    for k in range(40, 100):
        if k % 2 == 0:
            name, value = changes[(k // 2) % len(changes)]
            ok = h.node.set_parameters([Parameter(name, value=value)])[0].successful
            refused += not ok
        if k % 10 == 5:
            h.node.loop.rebuild.wait(timeout=60)  # let some rebuilds land mid-walk
        after = reference_state(h.tick(k))
        assert np.all(np.isfinite(after))
        assert np.linalg.norm(after[0] - before[0]) < 0.5 * h.period_ns * 1e-9  # < 0.5 m/s
        before = after
    assert refused == 12 and h.node.stats.refused == 12  # -1, 0, 9.0 and 0.9 (the plan), x3
    assert h.node.get_parameter('alpha').value == 11.0
    assert all(r['safety'] == 0 for r in h.records())
