"""The last good preview, replayed when a solve fails: the robot keeps following the last
trajectory the solver vouched for instead of receiving nothing (or a NaN)."""

from __future__ import annotations

import numpy as np

from ..core.controller import ControlStep
from ..core.lip import Array, integrate


class LastGoodPreview:
    """The piecewise-constant-jerk trajectory of one solved window, evaluable at any time."""

    def __init__(self, step: ControlStep) -> None:
        intervals = step.qp.seq.intervals
        N = len(intervals)
        U = step.U  # the jerks used (pinned sub-intervals included), from the window start
        self.jerks = np.stack((U[:N], U[N:]), axis=1)
        self.bounds = step.qp.t0 + np.concatenate(([0.0], np.cumsum(intervals)))
        states = [np.array(step.window_state, dtype=float)]
        for j, T in enumerate(intervals):
            states.append(integrate(states[-1], self.jerks[j], T))
        self.states = states
        self.end = states[-1].copy()
        self.end[1:] = 0.0  # past the preview: hold the last position

    @property
    def t_end(self) -> float:
        return float(self.bounds[-1])

    def at(self, t: float) -> tuple[Array, Array]:
        """(state (3, 2), jerk (2,)) of the preview at time t (held after its end)."""
        if t >= self.bounds[-1]:
            return self.end.copy(), np.zeros(2)
        j = max(int(np.searchsorted(self.bounds, t, side='right')) - 1, 0)
        return integrate(self.states[j], self.jerks[j], t - self.bounds[j]), self.jerks[j].copy()
