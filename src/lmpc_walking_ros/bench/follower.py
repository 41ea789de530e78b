"""A robot's CoM tracking of ``com_reference``, for the benchmarks that close the loop on the
node or the walking loop (the soak, the noise benchmark, the tests): the LIP
(``core.simulation.LipSimulator``) following the points of the last reference as a trajectory
controller follows its points."""

from __future__ import annotations

import numpy as np

JERK_LIMIT = 500.0  # [m/s^3] the robot's tracking saturates there (the nominal walk: < 6)


class Follower:
    """The robot's CoM tracking, as a trajectory controller follows its points: from point to
    point, the jerk that takes its acceleration (``sim``, a ``LipSimulator``) to the next
    point's at that point's time, saturated at ``JERK_LIMIT``; past the last point, its
    acceleration held. On time and unsaturated, it reproduces the references' piecewise-
    constant jerk exactly (eq. 1-4); a late reference is ridden out along the last one's
    preview, not on a held jerk."""

    def __init__(self, sim) -> None:
        self.sim = sim
        self.jerk = np.zeros(2)
        self.times = np.zeros(0)  # the points to follow: times [s], accelerations (n, 2)
        self.accelerations = np.zeros((0, 2))

    def take(self, times: np.ndarray, accelerations: np.ndarray) -> bool:
        """Follow these points from now on; whether the next one is out of reach (the jerk
        to it saturated)."""
        self.times, self.accelerations = times, accelerations
        k = int(np.searchsorted(times, self.sim.t + 1e-9))
        return k < len(times) and bool(np.abs(
            (accelerations[k] - self.sim.state[2]) / (times[k] - self.sim.t)).max() > JERK_LIMIT)

    def advance(self, t: float, on_step=None) -> None:
        """Integrate to time t; ``on_step(t, state)`` at every step within the points."""
        sim = self.sim
        while sim.t < t - 1e-9:
            k = int(np.searchsorted(self.times, sim.t + 1e-9))  # the next point
            if k < len(self.times):  # its acceleration at its time
                end = min(t, self.times[k])
                self.jerk = np.clip((self.accelerations[k] - sim.state[2])
                                    / (self.times[k] - sim.t), -JERK_LIMIT, JERK_LIMIT)
                sim.advance(self.jerk, end - sim.t, on_step=on_step)
            else:  # past the last point: its acceleration held
                self.jerk = np.zeros(2)
                sim.advance(self.jerk, t - sim.t)
