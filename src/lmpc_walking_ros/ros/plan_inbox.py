"""The node's footstep-plan inbox: the plans received, kept serialized (taking one in is done
once, after a tick, so a flood costs one copy per message), the newest waiting by its header
stamp, and which plan the walking loop was offered and which it walks."""

from __future__ import annotations

from . import cdr


class PlanInbox:
    """Serialized ``footstep_plan`` messages, from their receipt to the loop walking one."""

    def __init__(self) -> None:
        self._waiting: bytes | None = None  # the newest plan received, not yet taken in
        self._stamp = 0  # its header stamp [ns] (0: unstamped)
        self._offered: bytes | None = None  # the plan last offered to the loop
        self._in_use: bytes | None = None  # the plan the loop walks, as received
        self.renewed = 0  # header stamp of the plan in use if put just had it again (else 0)

    def put(self, data: bytes, walking: bool) -> bool:
        """Keep ``data`` as the newest plan; returns whether a plan was dropped unread: the
        one waiting (superseded), or ``data`` itself if it is stamped before the one waiting
        (a flood of an older plan must not hide a newer one) or is the plan in use sent again
        while ``walking``, whatever its header stamp (a planner in a loop re-stamps the same
        plan: re-taking it at every tick reset the solver's warm start)."""
        stamp = cdr.header_stamp(data)
        self.renewed = 0
        if walking and self._in_use is not None and cdr.same_but_stamp(data, self._in_use):
            self.renewed = stamp  # (the caller judges later plans' stamps against it)
            return True
        dropped = self._waiting is not None
        if dropped and stamp and self._stamp and stamp < self._stamp:
            return True
        self._waiting, self._stamp = data, stamp
        return dropped

    def take(self) -> bytes | None:
        """The plan waiting (None if none), now taken out."""
        data, self._waiting = self._waiting, None
        return data

    def offered(self, data: bytes) -> None:
        """``data`` was offered to the loop (prepared, swapped in at its next tick)."""
        self._offered = data

    def ticked(self, took_plan: bool) -> None:
        """After a tick of the loop: whether it took the plan offered (else it refused it)."""
        if took_plan:
            self._in_use = self._offered
        self._offered = None

