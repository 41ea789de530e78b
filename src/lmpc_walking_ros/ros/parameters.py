"""The node's ROS parameters: the table of ``loop/settings.py`` as ``ParameterDescriptor``s
(types, ranges, descriptions, read-only, choices), declared with the shipped parameters file's
values as defaults, and the values users type made what the table expects.

rclpy refuses an integer for a double parameter (``alpha: 10`` in a file, ``-p alpha:=3``,
``ros2 param set ... alpha 3``) and a number's text (``ros2 param set`` sends ``1e-9`` as a
string), and raises on an out-of-range value at declare time, with a traceback. So the
overrides (file, command line, ``parameter_overrides``) are coerced and checked against the
table before anything is declared (:func:`declare`): an invalid one raises
:class:`StartupParameterError` naming the parameter, the value and the allowed range
(``main`` logs it in one line and exits with code 2); at run time the node's pre-set callback
coerces the same way (:func:`coerced`).
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import InputError
from ..core.solvers import SOLVERS
from ..loop.settings import SPECS, Spec, coerce, default_values, range_error
from .share import params_file

ROS_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
             str: ParameterType.PARAMETER_STRING, bool: ParameterType.PARAMETER_BOOL,
             list: ParameterType.PARAMETER_DOUBLE_ARRAY}
# parameters rclpy itself declares or reads: not ours, never reported as unknown
ROS_OWN = ('use_sim_time', 'start_type_description_service')


class StartupParameterError(InputError):
    """Parameters given at start-up that the node cannot take (one reason per parameter)."""

    def __init__(self, reasons: list[str]) -> None:
        super().__init__('; '.join(reasons))
        self.reasons = reasons


def descriptor(name: str, spec: Spec | None = None) -> ParameterDescriptor:
    """The descriptor of ``name`` from its spec (default: the generator's table)."""
    spec = spec or SPECS[name]
    choices = spec.choices
    if spec is SPECS.get('solver'):  # the backends that import here (``ros2 param describe``)
        choices = f'one of: {", ".join(sorted(SOLVERS))}'
    d = ParameterDescriptor(name=name, type=ROS_TYPES[spec.type], description=spec.description,
                            read_only=spec.read_only, additional_constraints=choices)
    if spec.low is not None and spec.type is float:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    elif spec.low is not None and spec.type is int:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                        step=1)]
    return d


def _number_text(value: Any) -> Any:
    """A string that reads as a number, as that float (else the string): the ``ros2 param``
    command line parses values as YAML 1.1, where ``1e-9`` is a string, so ``ros2 param set
    ... solver_tolerance 1e-9`` and ``ros2 param load`` of the node's own dump (which writes
    ``1.0e-09``, sent as ``str(1e-09)``) would send one for a double."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    return value


def coerced(param: Parameter) -> Parameter:
    """``param`` with its value made the table's type where that is lossless (an integer or a
    number's text for a double, a list of numbers for a double array), else unchanged."""
    if param.name not in SPECS or param.type_ == Parameter.Type.NOT_SET:
        return param
    value = param.value
    if SPECS[param.name].type is float:
        value = _number_text(value)
    value = coerce(param.name, value)
    if value is param.value or (isinstance(value, list) and not value):
        return param
    new = Parameter(param.name, value=value)
    return param if new.type_ == param.type_ and new.value == param.value else new


def declare(node: Node, defaults: dict[str, Any] | None = None) -> list[str]:
    """Declare every parameter of the table on ``node`` (overrides apply, coerced); defaults:
    the shipped ``config/hrp2.yaml`` (from the ament share directory in a colcon install).

    Returns the names of overrides that are not parameters of this node (ignored by rclpy;
    the node warns of them).

    Raises
    ------
    StartupParameterError
        An override of the wrong type, out of its range (named with the range), before any
        parameter is declared.
    """
    defaults = defaults or default_values(params_file())
    # rclpy 7.1.6 keeps the node's overrides (file, command line, parameter_overrides) in
    # this dict and reads it in declare_parameters; it has no public accessor
    overrides: dict[str, Parameter] = getattr(node, '_parameter_overrides', {})
    reasons, unknown = [], []
    for name, param in list(overrides.items()):
        if name not in SPECS:
            if name not in ROS_OWN and not name.startswith('qos_overrides.'):
                unknown.append(name)
            continue
        param = overrides[name] = coerced(param)
        reason = range_error(name, param.value, read_only=False)
        if reason:
            reasons.append(reason)
    if reasons:
        raise StartupParameterError(reasons)
    node.declare_parameters('', [(name, defaults[name], descriptor(name)) for name in SPECS])
    return unknown


def values(node: Node) -> dict[str, Any]:
    """Every parameter of the table by name, as the node holds them now."""
    return {name: node.get_parameter(name).value for name in SPECS}
