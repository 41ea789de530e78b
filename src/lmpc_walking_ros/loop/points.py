"""The points a tick publishes (a control period after it, then the window's samples ahead of
that), the times its viability check reads, and the feet's references at the points, made a
tick ahead.

The points and their check times depend on the window (its start and sampling sequence) and
the tick's instant only: :class:`PointsAhead` makes them after the tick before, for the window
the next tick is expected to solve, and that tick takes them when its window is that one.

The feet depend on the plan in use and on time only, not on the measured state or the solve
(``core/feet.py``). So once a tick's references are out, :meth:`FeetAhead.prepare` samples
them at the points the next tick will publish if it solves the window expected, and that tick
takes them (:meth:`FeetAhead.take`) when its instant, its points and the feet's version are
those; otherwise it samples them itself, on its path, as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..core.feet import FootTrajectories, SupportState
from ..core.lip import Array
from .inout import all_finite


def reference_points(times: Array, t: float, period_ns: int,
                     count: int) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """(offsets [ns] after the tick at t [s] of the points published: one control period,
    then the window's samples (absolute ``times`` [s]) later than that, at most ``count``;
    the indices of those samples in the window)."""
    offsets = np.rint((times - t) * 1e9).astype(np.int64)
    keep = (offsets > period_ns).nonzero()[0][:count]  # (np.flatnonzero, 1-D)
    return np.concatenate(([period_ns], offsets[keep])), keep


def check_times(t_ns: int, offsets: NDArray[np.int64]) -> Array:
    """The times [s] the viability check reads at a tick at ``t_ns`` [ns] publishing points
    at ``offsets``: the tick's, then the points' (``safety.Monitor.check``)."""
    t = t_ns * 1e-9
    return np.concatenate(([t], t + offsets * 1e-9))


def sample_feet(feet: FootTrajectories, t_ns: int,
                offsets: NDArray[np.int64]) -> tuple[Array, SupportState] | None:
    """Both feet at the points ``offsets`` [ns] after ``t_ns`` (on the loop's axis), and the
    support at the first; None if a value is not finite."""
    times = (t_ns + offsets) * 1e-9
    out = feet.samples(times)
    if not all_finite(out):
        return None
    return out, feet.support(float(times[0]))


class PointsAhead:
    """The points of the next tick, made after the tick before: the tick at ``t_ns`` of the
    window starting at ``t0`` with sampling sequence ``seq`` publishes ``reference_points`` of
    its sample times ``t0 + seq.prediction.times`` and checks them at ``check_times``; all of
    it depends on that key only (and on the period and the count of preview points), so a
    tick whose window has that very key takes them instead of computing them."""

    def __init__(self) -> None:
        # (t_ns, t [s], t0, seq, period_ns, count, offsets, samples, check times)
        self.prepared: tuple | None = None

    def prepare(self, t_ns: int, t0: float, seq, period_ns: int,
                count: int) -> tuple[NDArray[np.int64], Array]:
        """Make the points of a tick at ``t_ns`` of the window (t0, seq); returns (offsets,
        check times)."""
        t = t_ns * 1e-9
        offsets, keep = reference_points(t0 + seq.prediction.times, t, period_ns, count)
        times = check_times(t_ns, offsets)
        self.prepared = (t_ns, t, t0, seq, period_ns, count, offsets, keep, times)
        return offsets, times

    def after(self, step, controller, t_ns: int, period_ns: int,
              count: int) -> tuple[NDArray[np.int64], Array] | None:
        """(offsets [ns], check times [s]) of the points the tick after the one at ``t_ns``
        publishes if it goes on as expected (None if that tick, which solved ``step``, the
        last window whose references went out, published none), made now for it: the next
        sub-interval of ``step``'s window, or the first of the next window (at the start the
        ``controller`` gives it; its sequence by the scheme)."""
        if step is None or step.t != t_ns * 1e-9:  # (the tick's own t, the same float)
            self.prepared = None
            return None
        if step.tick + 1 < controller.sub_intervals:
            t0, seq = step.qp.t0, step.qp.seq
        else:
            t0, seq = controller.window_after(step.qp.t0)
        return self.prepare(t_ns + period_ns, t0, seq, period_ns, count)

    def take(self, t_ns: int, step, period_ns: int,
             count: int) -> tuple[NDArray[np.int64], NDArray[np.intp], Array]:
        """(offsets, the window's sample indices, check times) of the tick at ``t_ns`` that
        solved ``step`` (a ``ControlStep``): those made ahead if made for its very window, its
        time, period and count, else computed now (the same function of the same values)."""
        ready, self.prepared = self.prepared, None
        qp = step.qp
        if (ready is not None and ready[0] == t_ns and ready[1] == step.t and ready[2] == qp.t0
                and ready[3] is qp.seq and ready[4] == period_ns and ready[5] == count):
            return ready[6], ready[7], ready[8]
        offsets, keep = reference_points(step.times, step.t, period_ns, count)
        return offsets, keep, check_times(t_ns, offsets)


@dataclass(frozen=True, eq=False)
class FeetPrepared:
    """The feet sampled for the next tick's points, before it (``FeetAhead.prepare``)."""

    t_ns: int  # the next tick's instant [ns on the loop's axis]
    offsets_ns: NDArray[np.int64]  # its points, after t_ns
    feet: Array  # (k, 3, 2, 4) both feet at the points (``FootTrajectories.samples``)
    support: SupportState  # at the first point


class FeetAhead:
    """The feet sampled for the next tick's points, before it."""

    def __init__(self) -> None:
        self.prepared: FeetPrepared | None = None  # made ahead
        self._key: tuple | None = None  # (trajectories, their version)

    def clear(self) -> None:
        self.prepared = self._key = None

    def prepare(self, feet: FootTrajectories, t_ns: int, offsets: NDArray[np.int64]) -> None:
        """Sample ``feet`` now at the points ``offsets`` [ns] after the next instant ``t_ns``."""
        sampled = sample_feet(feet, t_ns, offsets)
        if sampled is None:  # the tick samples them itself, and reports it
            self.clear()
            return
        self.prepared = FeetPrepared(t_ns, offsets, *sampled)
        self._key = (feet, feet.version)

    def take(self, feet: FootTrajectories, t_ns: int,
             offsets: NDArray[np.int64]) -> tuple[Array, SupportState] | None:
        """The feet made ahead for this tick, if they are those of its points (else None)."""
        ready, key = self.prepared, self._key
        self.clear()
        if (ready is None or ready.t_ns != t_ns or key[0] is not feet
                or key[1] != feet.version
                or not (ready.offsets_ns is offsets or np.array_equal(ready.offsets_ns, offsets))):
            return None
        return ready.feet, ready.support
