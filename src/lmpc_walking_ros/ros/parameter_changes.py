"""Parameter changes at run time, through rclpy's three set-parameters callbacks: a value as
users type it made the declared type (and a range error logged and counted before rclpy
refuses it), the table's cross-check against the plans in use, the parameters in force
rebuilt and handed to the node after a change, and the parameters of a failed rebuild set
back (:meth:`ParameterChanges.revert`).
"""

from __future__ import annotations

from collections.abc import Callable

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import InputError
from ..loop.settings import SPECS, Settings, cross_check, range_error
from ..loop.walking_loop import WalkingLoop
from . import parameters


class ParameterChanges:
    """The set-parameters callbacks of ``node`` (registered here). ``loop()`` is the walking
    loop (None before configure); ``refused(reason)`` reports a refused change;
    ``take(settings, changed)`` hands over the parameters in force after a change, with the
    names a user changed (none for a revert: only the values change)."""

    def __init__(self, node: Node, loop: Callable[[], WalkingLoop | None],
                 refused: Callable[[str], None],
                 take: Callable[[Settings, list[str]], None]) -> None:
        self._node, self._loop, self._refused, self._take = node, loop, refused, take
        self._reverting = False
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._after_set)

    def _pre_set(self, params: list[Parameter]) -> list[Parameter]:
        """Values as users type them (``ros2 param set ... alpha 3``: an integer for a
        double) made the declared type; then log and count what rclpy's descriptor check is
        about to refuse (it refuses it itself, with the same reason, right after this)."""
        out = [parameters.coerced(p) for p in params]
        for p in out:
            reason = range_error(p.name, p.value)
            if reason and not self._reverting:
                self._refused(reason)
        return out

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        mine = [p for p in params if p.name in SPECS]
        if not mine or self._reverting:
            return SetParametersResult(successful=True)
        loop = self._loop()
        plans = loop.plans() if loop is not None else ()
        reason = cross_check(parameters.values(self._node) | {p.name: p.value for p in mine},
                             plans)
        if reason:
            self._refused(reason)
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _after_set(self, params: list[Parameter]) -> None:
        mine = [p.name for p in params if p.name in SPECS]
        loop = self._loop()
        if not mine or loop is None:
            return
        try:
            settings = Settings.from_values(parameters.values(self._node))
        except InputError as exc:  # a revert over other changes: keep what is in force
            self._node.get_logger().error(f'parameters inconsistent after a revert: {exc}')
            return
        # a value set to what is in force rebuilds nothing (``ros2 param load`` of a dump sets
        # every parameter); the others apply again (a real-time setting refused: retried)
        before, after = loop.settings.values(), settings.values()
        changed = [n for n in mine if before[n] != after[n] or not SPECS[n].rebuild]
        self._take(settings, [] if self._reverting else changed)

    def revert(self, names: tuple[str, ...]) -> None:
        """Set ``names`` back to the values the loop's engine was built with."""
        old = self._loop().engine.settings.values()
        self._reverting = True
        try:
            self._node.set_parameters([Parameter(n, value=old[n]) for n in names])
        finally:
            self._reverting = False
