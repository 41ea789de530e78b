"""Lifecycle transitions checked before they are triggered: one the state machine does not
have from the current state is refused, as an answer.

rclpy 7.1.6 lets the RCLError of such a transition (``configure`` while active, ...) escape
from ``~/change_state`` and from ``trigger_*`` and end the process (ros2/rclpy issue 1209,
fixed upstream later): :class:`GuardedLifecycleNode` checks every transition against the
available ones first. It also swallows an exception out of a transition's callback without a
word: each is guarded (reported with its traceback, then ERROR as rclpy makes it). A base
class, not a part the node owns, because the ``trigger_*`` it guards are ``LifecycleNode``'s
own methods.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from .reports import Guard


def _erring(guarded: Callable[[LifecycleState], TransitionCallbackReturn | None]
            ) -> Callable[[LifecycleState], TransitionCallbackReturn]:
    """A guarded transition callback (None when it raised) whose exception is ERROR, as
    rclpy makes it."""

    def run(state: LifecycleState) -> TransitionCallbackReturn:
        out = guarded(state)
        return TransitionCallbackReturn.ERROR if out is None else out

    return run


class GuardedLifecycleNode(LifecycleNode):
    """A ``LifecycleNode`` whose transitions, triggered in-process or requested on
    ``~/change_state``, are checked first (from :meth:`guard_transitions` on)."""

    def guard_transitions(self, refused: Callable[[str], None], guarded: Guard) -> None:
        """Check every transition from now on: ``refused(reason)`` reports one refused;
        ``guarded`` wraps the ``~/change_state`` service's callback (it never raises)."""
        self._transition_refused = refused
        # rclpy 7.1.6 turns an exception out of on_configure, on_activate, ... into ERROR
        # without a word (its TODO "log sth here"): reported like any callback's, then ERROR
        for state_id, callback in list(self._callbacks.items()):
            self._callbacks[state_id] = _erring(guarded(
                f'lifecycle {getattr(callback, "__name__", state_id)}', callback))
        service = getattr(self, '_service_change_state', None)
        if service is None:  # enable_communication_interface=False
            return
        handle = service.callback

        def change_state(request, response):
            reason = self.transition_refusal(request.transition.id, request.transition.label)
            if reason:
                refused(reason)
                response.success = False
                return response
            return handle(request, response)

        service.callback = guarded('lifecycle change_state', change_state)

    @property
    def lifecycle_state(self) -> str:
        """The label of the current lifecycle state ('unconfigured', 'active', ...)."""
        return self._state_machine.current_state[1]

    def transition_refusal(self, transition_id: int = 0, label: str = '') -> str | None:
        """Why the transition (by label, else by id) is not available now, or None."""
        available = self._state_machine.available_transitions  # (id, label, start, ...)
        if any((t[1] == label) if label else (t[0] == transition_id) for t in available):
            return None
        what = repr(label) if label else f'id {transition_id}'
        return (f'transition {what} is not available from state {self.lifecycle_state!r} '
                f'(available: {", ".join(sorted({t[1] for t in available})) or "none"})')

    def _transition_refused(self, reason: str) -> None:  # (until guard_transitions)
        self.get_logger().error(f'lifecycle request refused: {reason}')

    def _checked(self, label: str, trigger: Callable[[], TransitionCallbackReturn]
                 ) -> TransitionCallbackReturn:
        reason = self.transition_refusal(label=label)
        if reason:
            self._transition_refused(reason)
            return TransitionCallbackReturn.FAILURE
        return trigger()

    def trigger_configure(self) -> TransitionCallbackReturn:
        return self._checked('configure', super().trigger_configure)

    def trigger_activate(self) -> TransitionCallbackReturn:
        return self._checked('activate', super().trigger_activate)

    def trigger_deactivate(self) -> TransitionCallbackReturn:
        return self._checked('deactivate', super().trigger_deactivate)

    def trigger_cleanup(self) -> TransitionCallbackReturn:
        return self._checked('cleanup', super().trigger_cleanup)
