"""The node's ROS parameters: the table of ``loop/settings.py`` as ``ParameterDescriptor``s
(types, ranges, descriptions, read-only, choices), declared with the shipped parameters file's
values as defaults."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.node import Node

from ..loop.settings import SPECS, Spec, default_values
from .share import params_file

ROS_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
             str: ParameterType.PARAMETER_STRING, bool: ParameterType.PARAMETER_BOOL,
             list: ParameterType.PARAMETER_DOUBLE_ARRAY}


def descriptor(name: str, spec: Spec | None = None) -> ParameterDescriptor:
    """The descriptor of ``name`` from its spec (default: the generator's table)."""
    spec = spec or SPECS[name]
    d = ParameterDescriptor(name=name, type=ROS_TYPES[spec.type], description=spec.description,
                            read_only=spec.read_only, additional_constraints=spec.choices)
    if spec.low is not None and spec.type is float:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    elif spec.low is not None and spec.type is int:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                        step=1)]
    return d


def declare(node: Node, defaults: dict[str, Any] | None = None) -> None:
    """Declare every parameter of the table on ``node`` (overrides apply); defaults: the
    shipped ``config/hrp2.yaml`` (from the ament share directory in a colcon install)."""
    defaults = defaults or default_values(params_file())
    node.declare_parameters('', [(name, defaults[name], descriptor(name)) for name in SPECS])


def values(node: Node) -> dict[str, Any]:
    """Every parameter of the table by name, as the node holds them now."""
    return {name: node.get_parameter(name).value for name in SPECS}
