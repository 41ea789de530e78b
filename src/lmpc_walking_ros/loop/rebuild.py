"""The rebuild after a parameter change: the new engine is built on a worker thread, off the
control loop, and handed over at the start of a window (T_1) on its own grid, so no window's
pinned jerks are lost; a build that fails is handed over as a :class:`RebuildError` (the
loop keeps its engine, the caller sets the parameters back). At the swap
(:meth:`Rebuild.swap`) the new engine gets its controller on the plan in use
(:func:`controller_for`, warm).

While a build runs, the interpreter's thread switch interval is cut from CPython's 5 ms to
the settings' ``rebuild_switch_interval``: the build is Python on the worker thread, and the
control thread, woken by its timer, waits for the GIL until the worker is made to drop it
(after one switch interval; each wait a tick late by up to that long).
"""

from __future__ import annotations

import concurrent.futures
import sys
import threading
from collections.abc import Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

from ..core.controller import RecedingHorizonController
from ..core.errors import LmpcError
from ..core.footsteps import FootstepPlan
from ..core.lip import Array
from .engine import Engine, build_engine
from .settings import Settings


class _SwitchInterval:
    """The shorter switch interval while at least one build runs, the previous one after."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._builds = 0
        self._saved = sys.getswitchinterval()

    def enter(self, interval: float) -> None:
        with self._lock:
            if self._builds == 0:
                self._saved = sys.getswitchinterval()
                if interval > 0.0:
                    sys.setswitchinterval(min(interval, self._saved))
            self._builds += 1

    def leave(self) -> None:
        with self._lock:
            self._builds -= 1
            if self._builds == 0:
                sys.setswitchinterval(self._saved)


_SWITCH = _SwitchInterval()


def _build(settings: Settings, plan: FootstepPlan | None,
           warm_up: tuple[float, Array] | None) -> Engine:
    _SWITCH.enter(settings.rebuild_switch_interval)
    try:
        return build_engine(settings, plan, warm_up)
    finally:
        _SWITCH.leave()


class RebuildError(LmpcError):
    """A rebuild did not build; ``names`` are the parameters it was for."""

    def __init__(self, names: tuple[str, ...], reason: str) -> None:
        super().__init__(reason)
        self.names = names


def controller_for(old: RecedingHorizonController,
                   engine: Engine) -> RecedingHorizonController:
    """The controller of a new engine on the plan of ``old`` (the one in use), cheap enough for
    the tick of the swap: the support schedule in use when the new parameters keep its T_d and
    feet (else the plan's own, rebuilt), and the warm start of the controller in use (the
    guess works by row keys, whatever the QP), so that the first window after a swap is not
    solved cold."""
    timing, foot = engine.params.timing, engine.params.foot
    same_support = (old.schedule.double_support == timing.double_support_duration
                    and old.schedule.foot == foot)
    controller = engine.controller(old.schedule if same_support else old.plan)
    if controller.warm_starter is not None and old.warm_starter is not None:
        controller.warm_starter = old.warm_starter
    return controller


@dataclass(frozen=True, eq=False)
class Swap:
    """A finished rebuild taken at a window start: the new engine and, with a plan in use,
    its controller; or (``engine`` None) why it failed and the parameters to set back."""

    engine: Engine | None
    controller: RecedingHorizonController | None = None
    error: str = ''
    names: tuple[str, ...] = ()


class Rebuild:
    """At most one engine in the making (a newer request replaces an older one)."""

    def __init__(self) -> None:
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='qp-rebuild')
        self._future: Future[Engine] | None = None
        self.names: tuple[str, ...] = ()  # the parameters the engine in the making is for

    @property
    def pending(self) -> bool:
        return self._future is not None

    def request(self, settings: Settings, names: Iterable[str], plan: FootstepPlan | None,
                warm_up: tuple[float, Array] | None) -> None:
        """Build an engine for ``settings`` (set up on ``plan`` at ``warm_up``, see
        ``build_engine``); the names of a request it replaces are kept."""
        if self._future is not None:
            self._future.cancel()
        self.names = tuple(sorted(set(names) | set(self.names if self._future else ())))
        self._future = self._worker.submit(_build, settings, plan, warm_up)

    def take(self, t_ns: int) -> Engine | None:
        """The new engine, once built, when ``t_ns`` [ns on the loop's axis] starts a window
        on its grid; else None.

        Raises
        ------
        RebuildError
            The build raised (its reason names the parameters); nothing is pending after it.
        """
        fut = self._future
        if fut is None or not fut.done():
            return None
        try:
            engine = fut.result()
        except Exception as exc:  # re-raised as a RebuildError: any failure keeps the old engine
            self._future = None
            raise RebuildError(self.names, f'rebuild for {", ".join(self.names)} failed: '
                                f'{exc}') from exc
        if t_ns % engine.window_period_ns:
            return None  # wait for the start of a window (T_1) on the new grid
        self._future = None
        return engine

    def swap(self, t_ns: int, controller: RecedingHorizonController | None) -> Swap | None:
        """The new engine, once built, at a window start ``t_ns`` on its grid (``take``), with
        the ``controller`` in use carried over to it (``controller_for``); a failure of either
        as a :class:`Swap` without an engine; else None."""
        try:
            engine = self.take(t_ns)
            if engine is None:
                return None
            new = controller_for(controller, engine) if controller else None
        except RebuildError as exc:
            return Swap(None, error=str(exc), names=exc.names)
        except Exception as exc:  # noqa: BLE001 - the plan in use does not fit it: keep the old
            names = self.names
            return Swap(None, error=f'rebuild for {", ".join(names)} failed: {exc}',
                        names=names)
        return Swap(engine, new)

    def wait(self, timeout: float | None = None) -> None:
        """Until the engine in the making is built or failed (or ``timeout`` [s])."""
        if self._future is not None:
            concurrent.futures.wait([self._future], timeout)

    def close(self) -> None:
        """Drop what is pending and stop the worker thread."""
        if self._future is not None:
            self._future.cancel()
        self._future = None
        self._worker.shutdown(wait=True, cancel_futures=True)
