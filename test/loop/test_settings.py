"""The loop's settings (one typed, frozen object from the parameter table, the control period
derived) and the record's tables (status codes from the core's enum, modes)."""

from __future__ import annotations

import dataclasses
from array import array

import pytest

from lmpc_walking_ros.core.errors import InputError
from lmpc_walking_ros.core.params import WalkingParams
from lmpc_walking_ros.core.solvers import SolverStatus
from lmpc_walking_ros.loop import record, settings
from lmpc_walking_ros.loop.settings import SPECS, Settings


def test_settings_are_the_table_typed_and_frozen():
    s = Settings.from_values(settings.default_values())
    assert s.walking.preview.sub_intervals == 4 and s.solver == 'active-set'
    assert set(s.values()) == set(SPECS) and Settings.from_values(s.values()) == s
    for f in dataclasses.fields(Settings)[1:]:  # every field but ``walking`` has its spec
        assert isinstance(getattr(s, f.name), SPECS[f.name].type), f.name
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.solver = 'proxsuite'


def test_the_core_parameters_are_the_cores_declarations():
    """The table's rows of the core's parameters are made from ``core.params.PARAM_SPECS``
    (description, range, unit, rebuild, choices), typed by their defaults."""
    from lmpc_walking_ros.core.params import PARAM_SPECS

    assert list(settings.WALKING_SPECS) == list(PARAM_SPECS) == list(SPECS)[:len(PARAM_SPECS)]
    for name, core in PARAM_SPECS.items():
        spec = SPECS[name]
        assert (spec.description, spec.low, spec.high, spec.unit, spec.rebuild, spec.choices) == (
            core.description, core.low, core.high, core.unit, core.rebuild, core.choices)
    assert SPECS['variable_intervals'].type is list and SPECS['sub_intervals'].type is int
    assert settings.range_text(SPECS['com_height']) == '[0.1, 3] m'


def test_control_period_is_derived_and_a_given_one_must_agree():
    s = Settings.from_values(settings.default_values())
    assert s.control_period == pytest.approx(0.005) and s.control_period_ns == 5_000_000
    plain = s.replace(sub_intervals=1)  # no control_period to change with it
    assert plain.control_period_ns == 20_000_000
    assert s.replace(sub_intervals=2, control_period=0.01).control_period_ns == 10_000_000
    with pytest.raises(InputError, match=r'control_period 0.005 s must equal .* = 0.01 s'):
        s.replace(sub_intervals=2, control_period=0.005)
    with pytest.raises(InputError, match='whole number of microseconds'):
        s.replace(sub_intervals=3)  # 20 ms / 3


def test_time_budget_zero_means_the_control_period():
    s = Settings()
    assert s.time_budget == 0.0 and s.effective_time_budget == s.control_period == 0.02
    assert s.replace(time_budget=0.004).effective_time_budget == 0.004
    with pytest.raises(InputError, match='exceeds control_period'):
        s.replace(time_budget=0.03)


def test_values_are_checked_by_type():
    s = Settings()
    assert s.replace(alpha=3).walking.weights.alpha == 3.0  # an int for a float
    # double arrays as rclpy hands them over (array('d'), a tuple, ints among them): taken
    for value in (array('d', [0.02, 0.04, 0.06]), (0.02, 0.04, 0.06), [0.02, 0.04, 0.06]):
        assert settings.range_error('variable_intervals', value) is None
        assert s.replace(variable_intervals=value).values()['variable_intervals'] == [
            0.02, 0.04, 0.06]
    assert settings.coerce('variable_intervals', array('d', [1.0, 2])) == [1.0, 2.0]
    for name, value, why in (('sub_intervals', True, 'expects an int'),
                             ('alpha', 'ten', 'expects a float'),
                             ('variable_intervals', [0.02, 'x'], 'expects a list'),
                             ('solver', 'cplex', 'not available'),
                             ('com_height', 5.0, 'outside')):
        with pytest.raises(InputError, match=why):
            s.replace(**{name: value})
    with pytest.raises(InputError, match='no value for alpha'):
        Settings.from_values({k: v for k, v in s.values().items() if k != 'alpha'})


def test_status_codes_come_from_the_core_and_modes_say_open_loop():
    assert [record.status_code(s) for s in SolverStatus] == list(range(len(SolverStatus)))
    assert record.status_code(None) == record.NOT_SOLVED == -1
    assert all(s.value in record.markdown_table() for s in SolverStatus)
    assert [m.open_loop for m in record.LoopMode] == [False, True, True, True]
    assert len(record.NAMES) == len(set(record.NAMES)) == len(record.FIELDS)


def test_defaults_come_from_the_yaml(tmp_path):
    values = settings.default_values()
    assert set(values) == set(settings.SPECS)
    assert settings.cross_check(values) is None
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    alpha: 3.0\n    solver_max_iterations: 77\n')
    values = settings.default_values(f)
    assert values['alpha'] == 3.0 and values['solver_max_iterations'] == 77
    assert values['beta'] == WalkingParams().weights.beta


@pytest.mark.parametrize('change, match', [
    ({'sub_intervals': 2, 'control_period': 0.005}, 'control_period'),
    ({'preview_duration': 1.51}, 'multiple'),
    ({'solver': 'cplex'}, 'not available'),
    ({'time_budget': 0.5}, 'exceeds control_period'),
    ({'variable_intervals': [0.04, 0.06]}, 'smallest'),
    ({'sampling_scheme': 'random'}, 'sampling_scheme'),
])
def test_cross_check_reasons(change, match):
    values = settings.default_values() | change
    assert match in settings.cross_check(values)


def test_cross_check_accepts_the_5ms_loop():
    values = settings.default_values() | {'sub_intervals': 4, 'control_period': 0.005}
    assert settings.cross_check(values) is None
