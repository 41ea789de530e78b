"""The node's ROS parameters: declarations with descriptors and ranges, and the cross-field
check of the on-set callback.

Defaults come from ``config/hrp2.yaml`` (the file ``--params-file`` loads too), so that
editing the YAML changes the node's defaults; a key missing from the file falls back to the
core's dataclass default or to :data:`NODE_DEFAULTS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)

from ..core.config import read_ros_parameters
from ..core.errors import InputError
from ..core.params import RANGES, WalkingParams
from ..core.solvers import SOLVERS
from .share import params_file


@dataclass(frozen=True)
class Spec:
    """One parameter: type, range, description, and whether a change rebuilds the QP."""

    type: int  # ParameterType.PARAMETER_*
    description: str
    low: float | None = None
    high: float | None = None
    rebuild: bool = False  # a change alters the QP (or the solver): rebuilt off the loop
    read_only: bool = False
    choices: str = ''  # additional_constraints text for strings


_D, _I, _S, _B, _DA = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER,
                       ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_BOOL,
                       ParameterType.PARAMETER_DOUBLE_ARRAY)


def _r(name: str) -> tuple[float, float]:
    return RANGES[name]


SPECS: dict[str, Spec] = {
    # the core's walking parameters (core/params.py); every one alters the QP
    'com_height': Spec(_D, 'CoM height h [m] of the LIP (eq. 1)', *_r('com_height'), True),
    'gravity': Spec(_D, 'gravity g [m/s^2] (eq. 1)', *_r('gravity'), True),
    'jerk_weight': Spec(_D, 'weight of |U|^2 in the objective (eq. 11)', *_r('jerk_weight'),
                        True),
    'alpha': Spec(_D, 'alpha: weight of the CoM velocity |S_dot|^2 (eq. 11)', *_r('alpha'),
                  True),
    'beta': Spec(_D, 'beta: weight of the CoM-to-reference distance (eq. 11)', *_r('beta'),
                 True),
    'time_weighted': Spec(_B, "weight each sample's terms by T_k / T_1 (the same integral "
                          'for any sampling; no effect with constant T_k)', rebuild=True),
    'foot_length': Spec(_D, 'sole length along the foot x axis [m]', *_r('foot_length'), True),
    'foot_width': Spec(_D, 'sole width along the foot y axis [m]', *_r('foot_width'), True),
    'single_support_duration': Spec(_D, 'T_s [s], used by the variable sampling pattern',
                                    *_r('single_support_duration'), True),
    'double_support_duration': Spec(_D, 'T_d [s]: double support from each touchdown t_i '
                                    'to t_i + T_d', *_r('double_support_duration'), True),
    'preview_duration': Spec(_D, 'T_p [s], a multiple of sampling_period',
                             *_r('preview_duration'), True),
    'sampling_period': Spec(_D, 'T_1 [s]: the constant T_k, the first interval of every '
                            'sequence', *_r('sampling_period'), True),
    'sampling_scheme': Spec(_S, 'sampling of the preview: constant or variable (Sec. III-E-2)',
                            rebuild=True, choices='one of: constant, variable'),
    'variable_intervals': Spec(_DA, 'allowed T_k of the variable scheme [s]; the smallest '
                               'equals sampling_period', rebuild=True),
    'variable_horizon': Spec(_I, 'N of the variable scheme (paper: 32 samples)',
                             *_r('variable_horizon'), True),
    'sub_intervals': Spec(_I, 'the first interval split into this many control periods '
                          '(Sec. III-E-1)', *_r('sub_intervals'), True),
    # the node's own
    'control_period': Spec(_D, 'time between two ticks [s]; must equal sampling_period / '
                           'sub_intervals', 0.001, 0.2, True),
    'solver': Spec(_S, "QP backend (core.solvers registry): active-set (the paper's primal "
                   'active-set, hot-started) or proxsuite', rebuild=True,
                   choices='a name in core.solvers.SOLVERS'),
    'solver_tolerance': Spec(_D, 'tolerance of the backend (core.solvers.SolverOptions): '
                             'active-set primal [m] and dual (relative), proxsuite residuals '
                             'and duality gap', 1e-12, 1e-3, True),
    'solver_max_iterations': Spec(_I, 'iteration cap of the backend', 1, 100000, True),
    'time_budget': Spec(_D, 'compute budget of one solve [s]; 0 means control_period. The '
                        'active-set solver stops there with a feasible iterate; a solve over '
                        'budget is counted and reported (WARN)', 0.0, 1.0, True),
    'state_feedback': Spec(_B, 'close the loop on com_state; false: open loop on the '
                           "node's own model"),
    'state_timeout': Spec(_D, 'a com_state older than this [s] is stale: open loop with a '
                          'WARN', 0.001, 10.0),
    'world_frame': Spec(_S, 'frame of the plan, the state and every output; inputs in '
                        'another (non-empty) frame are refused'),
    'com_joint_name': Spec(_S, 'joint name of the CoM in com_reference'),
    'reference_preview_points': Spec(_I, 'previewed points after point 0 in com_reference',
                                     0, 400),
    'plan_position_tolerance': Spec(_D, 'a new plan must place the footsteps on the ground '
                                    'within this distance [m] of the current ones', 1e-6, 0.5),
    'plan_yaw_tolerance': Spec(_D, 'same, for their yaw [rad]', 1e-6, math.pi),
    'visualization_rate': Spec(_D, 'rate [Hz] of preview/* and support_polygons; 0 turns '
                               'them off', 0.0, 100.0),
    'diagnostics_rate': Spec(_D, 'rate [Hz] of /diagnostics', 0.1, 100.0),
    'autostart': Spec(_B, 'configure and activate at start (no lifecycle manager needed)',
                      read_only=True),
}

WALKING_NAMES = frozenset(WalkingParams().flat())


def _core_spec(name: str, value: Any) -> Spec:
    """A spec for a core parameter the node does not describe yet (see core/params.py)."""
    kind = (_B if isinstance(value, bool) else _I if isinstance(value, int)
            else _D if isinstance(value, float) else _DA if isinstance(value, tuple) else _S)
    low, high = RANGES.get(name, (None, None))
    return Spec(kind, f'{name}: a parameter of the core (core/params.py)', low, high, True)


for _name, _value in WalkingParams().flat().items():  # every core parameter is declared
    SPECS.setdefault(_name, _core_spec(_name, _value))

NODE_DEFAULTS: dict[str, Any] = {
    'control_period': 0.02,  # with the core's defaults (the YAML ships the 5 ms loop)
    'solver': 'active-set',
    'solver_tolerance': 1e-9,
    'solver_max_iterations': 1000,
    'time_budget': 0.0,
    'state_feedback': True,
    'state_timeout': 0.05,
    'world_frame': 'world',
    'com_joint_name': 'com',
    'reference_preview_points': 8,
    'plan_position_tolerance': 0.01,
    'plan_yaw_tolerance': 0.05,
    'visualization_rate': 5.0,
    'diagnostics_rate': 1.0,
    'autostart': True,
}


def _coerce(spec: Spec, value: Any) -> Any:
    if spec.type == _D:
        return float(value)
    if spec.type == _DA:
        return [float(v) for v in value]
    if spec.type == _I:
        return int(value)
    if spec.type == _B:
        return bool(value)
    return str(value)


def default_values(path=None) -> dict[str, Any]:
    """Name -> default: the YAML's value, else the core's or the node's built-in one."""
    values: dict[str, Any] = {k: (list(v) if isinstance(v, tuple) else v)
                              for k, v in WalkingParams().flat().items()}
    values.update(NODE_DEFAULTS)
    try:
        from_file = read_ros_parameters(path or params_file())
    except (FileNotFoundError, InputError):
        from_file = {}
    for k, v in from_file.items():
        if k in SPECS:
            values[k] = v
    return {k: _coerce(SPECS[k], values[k]) for k in SPECS}


def descriptor(name: str) -> ParameterDescriptor:
    spec = SPECS[name]
    d = ParameterDescriptor(name=name, type=spec.type, description=spec.description,
                            read_only=spec.read_only, additional_constraints=spec.choices)
    if spec.low is not None and spec.type == _D:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    elif spec.low is not None and spec.type == _I:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                        step=1)]
    return d


def declare(node, defaults: dict[str, Any] | None = None) -> None:
    """Declare every parameter of :data:`SPECS` on ``node`` (overrides apply)."""
    defaults = defaults or default_values()
    node.declare_parameters('', [(name, defaults[name], descriptor(name)) for name in SPECS])


_TYPES = {_D: float, _I: int, _S: str, _B: bool, _DA: list}


def range_error(name: str, value: Any) -> str | None:
    """Why rclpy will refuse ``value`` for ``name`` by its descriptor (type, range), or None.

    rclpy checks the descriptors itself before any on-set callback; the node calls this from
    its pre-set callback only to log the refusal and count it in the diagnostics.
    """
    spec = SPECS.get(name)
    if spec is None:
        return None
    expected = _TYPES[spec.type]
    if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
        return f'{name} expects a {expected.__name__}, got {value!r}'
    if spec.read_only:
        return f'{name} is read-only'
    if spec.low is not None and not (spec.low <= value <= spec.high):
        return f'{name} = {value!r} is outside [{spec.low:g}, {spec.high:g}]'
    return None


def walking_params(values: dict[str, Any]) -> WalkingParams:
    """The core's parameters from a full name -> value mapping (InputError if invalid)."""
    chosen = {k: (tuple(v) if isinstance(v, list) else v)
              for k, v in values.items() if k in WALKING_NAMES}
    return WalkingParams().with_values(**chosen)


def cross_check(values: dict[str, Any]) -> str | None:
    """The reason a full set of values is inconsistent, or None (the on-set callback's test).

    Checks the core's own validation (ranges, preview a multiple of the sampling period, the
    variable intervals), ``control_period = sampling_period / sub_intervals``, the solver's
    availability, and ``time_budget <= control_period``.
    """
    try:
        params = walking_params(values)
    except (InputError, TypeError) as exc:
        return str(exc)
    expected = params.preview.sampling_period / params.preview.sub_intervals
    period = values['control_period']
    if abs(period - expected) > 1e-9:
        return (f'control_period {period} s must equal sampling_period / sub_intervals = '
                f'{params.preview.sampling_period} / {params.preview.sub_intervals} = '
                f'{expected:g} s')
    if round(period * 1e9) % 1000:
        return f'control_period {period} s must be a whole number of microseconds'
    if values['solver'] not in SOLVERS:
        return f'solver {values["solver"]!r} is not available; available: {sorted(SOLVERS)}'
    if values['time_budget'] > period:
        return f'time_budget {values["time_budget"]} s exceeds control_period {period} s'
    return None


_TYPE_NAMES = {_D: 'double', _I: 'int', _S: 'string', _B: 'bool', _DA: 'double[]'}


def markdown_table(path=None) -> str:
    """The README's table of parameters: name, type, default (the YAML's), range, whether a
    change rebuilds the QP, meaning."""
    defaults = default_values(path)
    lines = ['| name | type | default | range | rebuilds the QP | meaning |',
             '|---|---|---|---|---|---|']
    for name, spec in SPECS.items():
        value = defaults[name]
        if spec.low is not None:
            span = f'[{spec.low:g}, {spec.high:g}]'
        elif spec.choices:
            span = spec.choices
        else:
            span = '-'
        meaning = spec.description.replace('|', '\\|') + (' (read-only)' * spec.read_only)
        lines.append(f'| `{name}` | {_TYPE_NAMES[spec.type]} | `{value}` | {span} '
                     f'| {"yes" if spec.rebuild else "no"} | {meaning} |')
    return '\n'.join(lines) + '\n'
