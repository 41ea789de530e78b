"""The feet: both feet's reference trajectories and the support state, from a plan's support
schedule (``footsteps.py``), vectorised over sample times.

A foot frame is the sole centre of its footstep (the plan's pose) on the ground, z = 0 there
(assumption a2: flat ground). The foot on a footstep stays put; in single support on footstep
i the other foot swings from footstep i - 1 to footstep i + 1 (the same side: feet alternate,
``footstep_sides``) between lift-off ``t_i + T_d`` and touch-down ``t_{i+1}``: x, y and yaw
follow the minimum-jerk profile ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (yaw the short way
round), z the profile ``64 h tau^3 (1 - tau)^3`` with its apex ``h = step_height`` at
mid-swing; all of them have zero velocity and acceleration at lift-off and touch-down.

:class:`FootTrajectories` keeps the references continuous when the schedule changes (a new
plan, a rebuild with another T_d, another ``step_height``): at the change, the difference
between the trajectory in use and the new one (pose, velocity, acceleration) becomes a
correction that a foot on the ground keeps (it does not move) until it lifts off, and that
fades out over its swing (a quintic from that difference to zero at touch-down); a swinging
foot fades it out over the rest of its swing. Touch-downs are then on the new plan's
footsteps, with zero velocity and acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .footsteps import LEFT, SupportSchedule
from .lip import Array

FEET = ('left', 'right')  # the column order of every (k, 2, 4) array below
POSE = ('x', 'y', 'z', 'yaw')  # [m, m, m, rad]; the derivatives are per second


@dataclass(frozen=True, eq=False)
class FeetSamples:
    """Both feet at sample times: ``pose[k, f] = [x, y, z, yaw]`` of foot f (0 left, 1 right),
    ``velocity`` and ``acceleration`` its time derivatives (yaw rate and its derivative)."""

    times: Array  # (k,) [s]
    pose: Array  # (k, 2, 4)
    velocity: Array  # (k, 2, 4)
    acceleration: Array  # (k, 2, 4)


@dataclass(frozen=True)
class SupportState:
    """Which feet carry the robot at an instant, and for how long still."""

    kind: str  # 'double', 'left' or 'right' (the foot of a single support)
    time_left: float  # [s] until the phase ends (inf in the final double support)
    step: int  # the phase's footstep (single support on it, double on it and the one before)


def wrap(a: Array | float) -> Array | float:
    """Angle(s) in [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def support_state(schedule: SupportSchedule, t: float) -> SupportState:
    """The support at time t: double, or single on the left or right foot, and the time left."""
    j = schedule.index_at(t)
    i = j // 2 + 1
    left = float(schedule.ends[j]) - t
    if schedule.single[j]:
        kind = 'left' if schedule.plan.sides[i] == LEFT else 'right'
    else:
        kind = 'double'
    return SupportState(kind, left, i)


def _derivative(c: Array) -> Array:
    """The derivative of polynomials whose coefficients (powers 0, 1, ...) run along axis 0."""
    k = np.arange(1, len(c)).reshape(-1, *([1] * (c.ndim - 1)))
    return np.concatenate((c[1:] * k, np.zeros_like(c[:1])))


def _with_derivatives(c: Array) -> Array:
    """(powers, 3 * ...): the polynomials, their first and second derivatives, side by side."""
    d1 = _derivative(c)
    return np.stack((c, d1, _derivative(d1)), axis=1).reshape(len(c), -1)


# The swing as polynomials in tau (rows: powers 0 .. 6): the minimum-jerk s for x, y and yaw,
# the height g = 64 tau^3 (1 - tau)^3 for z; columns: [x, y, z, yaw] of the pose, then of its
# first and second derivative in tau
_S = np.array([0, 0, 0, 10, -15, 6, 0], dtype=float)
_G = 64.0 * np.array([0, 0, 0, 1, -3, 3, -1], dtype=float)
_SHAPES = _with_derivatives(np.stack((_S, _S, _G, _S), axis=1))  # (7, 12)
_POWERS = np.arange(7)
_RATES = np.arange(3)

@dataclass(frozen=True, eq=False)
class SwingTable:
    """Every phase of a schedule as the feet see it: ``origin[j, f]`` the pose of foot f at the
    phase's start, ``delta[j, f]`` how far it goes ([dx, dy, step_height, dyaw]: zero for a
    foot on the ground), ``start[j]`` and ``rate[j]`` = 1 / duration of its swing (0 when no
    foot swings), so that foot f at time t in phase j is
    ``origin + delta * shape((t - start) * rate)``."""

    starts: Array  # the schedule's phase starts (the look-up)
    origin: Array  # (P, 2, 4)
    delta: Array  # (P, 2, 4)
    start: Array  # (P,)
    rate: Array  # (P,)

    @classmethod
    def of(cls, schedule: SupportSchedule, step_height: float) -> SwingTable:
        a = schedule.plan.array  # (n, 4) [x, y, yaw, time]
        n, P = len(a), len(schedule.starts)
        j = np.arange(P)
        i = j // 2 + 1  # the phase's footstep: the stance foot
        single = schedule.single
        stance, origin, target = a[i], a[i - 1], a[np.minimum(i + 1, n - 1)]
        left_stands = schedule.plan.sides[i] == LEFT
        pose = np.zeros((P, 2, 4))  # [stance, other] then ordered [left, right]
        pose[:, 0, [0, 1, 3]] = stance[:, :3]
        pose[:, 1, [0, 1, 3]] = origin[:, :3]
        delta = np.zeros((P, 2, 4))
        moves = target[:, :3] - origin[:, :3]
        moves[:, 2] = wrap(moves[:, 2])
        delta[:, 1, 0:2] = np.where(single[:, None], moves[:, :2], 0.0)
        delta[:, 1, 3] = np.where(single, moves[:, 2], 0.0)
        delta[:, 1, 2] = np.where(single, step_height, 0.0)
        order = np.where(left_stands[:, None], [0, 1], [1, 0])  # row of left, of right
        rows = np.arange(P)[:, None]
        start = np.where(single, schedule.starts, 0.0)
        rate = np.where(single, 1.0 / (schedule.ends - schedule.starts), 0.0)
        return cls(schedule.starts, pose[rows, order], delta[rows, order], start, rate)

    def __post_init__(self) -> None:
        # every phase's values in one row, for one look-up per call of ``at``: [start, rate,
        # rate^0, rate^1, rate^2, delta (8), origin (8)]; row 0 repeats phase 0, so that row
        # searchsorted(starts, t, 'right') is phase max(that - 1, 0)
        rows = np.concatenate((self.start[:, None], self.rate[:, None],
                               np.power.outer(self.rate, _RATES),
                               self.delta.reshape(-1, 8), self.origin.reshape(-1, 8)), axis=1)
        rows = np.concatenate((rows[:1], rows))
        rows.setflags(write=False)
        object.__setattr__(self, '_rows', rows)

    def at(self, t: Array) -> Array:
        """(k, 3, 2, 4): pose, velocity, acceleration of both feet at times t (k,)."""
        row = self._rows.take(self.starts.searchsorted(t, side='right'), 0)
        tau = (t - row[:, 0]) * row[:, 1]  # in [0, 1) inside a swing, 0 outside
        shape = (np.power.outer(tau, _POWERS) @ _SHAPES).reshape(-1, 3, 1, 4)
        shape *= row[:, 2:5, None, None]  # d/dt = rate d/dtau
        out = row[:, None, 5:13].reshape(-1, 1, 2, 4) * shape  # delta
        out[:, 0] += row[:, 13:21].reshape(-1, 2, 4)  # origin
        return out


def nominal_feet(schedule: SupportSchedule, t: Array, step_height: float) -> FeetSamples:
    """Both feet at times t (k,) on ``schedule`` alone (no correction)."""
    t = np.asarray(t, dtype=float)
    out = SwingTable.of(schedule, step_height).at(t)
    return FeetSamples(t, out[:, 0], out[:, 1], out[:, 2])


def _swinging(schedule: SupportSchedule, t: float) -> tuple[bool, bool]:
    """(left swings, right swings) at time t."""
    j = schedule.index_at(t)
    if not schedule.single[j]:
        return False, False
    left_stands = schedule.plan.sides[j // 2 + 1] == LEFT
    return not left_stands, bool(left_stands)


def _next_swing(schedule: SupportSchedule, t: float, foot: int) -> tuple[float, float] | None:
    """(lift-off, touch-down) of the swing of ``foot`` (0 left, 1 right) in progress at time t
    or the next one, None if the plan has none."""
    j0 = schedule.index_at(t)
    side = LEFT if foot == 0 else -LEFT
    for j in range(j0, min(j0 + 4, len(schedule.starts))):
        if schedule.single[j] and schedule.plan.sides[j // 2 + 1] == -side:
            return float(schedule.starts[j]), float(schedule.ends[j])
    return None


# The quintic Hermite basis from (value, rate, acceleration) at tau = 0 to zero at tau = 1:
# h0 = 1 - s, h1, h2 for c0, c1 D, c2 D^2, as polynomials in tau (rows: powers 0 .. 5), and
# their first and second derivatives: columns [derivative][basis]
_HERMITE = _with_derivatives(np.array([[1, 0, 0, -10, 15, -6], [0, 1, 0, -6, 8, -3],
                                       [0, 0, 0.5, -1.5, 1.5, -0.5]], dtype=float).T)  # (6, 9)
_POWERS_5 = np.arange(6)


class FootTrajectories:
    """Both feet's references on the schedule in use, continuous across schedule changes.

    Parameters
    ----------
    schedule : SupportSchedule
        The first plan's schedule.
    step_height : float
        Apex of the swing above the ground [m].
    """

    def __init__(self, schedule: SupportSchedule, step_height: float,
                 table: SwingTable | None = None) -> None:
        self.schedule = schedule
        self.step_height = float(step_height)
        # ``table``: SwingTable.of(schedule, step_height) made beforehand (off the tick: it
        # costs arrays of the plan's length)
        self._table = table if table is not None else SwingTable.of(schedule, self.step_height)
        # the correction of each foot: held until t_a, faded out over [t_a, t_a + 1 / rate]
        self._t_a = np.zeros(2)
        self._rate = np.zeros(2)  # 0: held for good
        self._coef = np.zeros((2, 3, 4))  # [c0, c1 D, c2 D^2] per foot
        self._end = math.inf  # when the last correction has faded out
        self._active = False
        self.version = 0  # counts the retargets: samples made before one are out of date

    def samples(self, t: Array) -> Array:
        """(k, 3, 2, 4): pose, velocity, acceleration of both feet at times t (k,)."""
        out = self._table.at(t)
        if self._active:
            out += self._correction(t)
            if t[0] >= self._end:  # faded out for good
                self._active = False
        return out

    def at(self, t: Array) -> FeetSamples:
        """Both feet at times t (k,)."""
        t = np.asarray(t, dtype=float)
        out = self.samples(t)
        return FeetSamples(t, out[:, 0], out[:, 1], out[:, 2])

    def support(self, t: float) -> SupportState:
        return support_state(self.schedule, t)

    def retarget(self, schedule: SupportSchedule, t: float,
                 step_height: float | None = None, table: SwingTable | None = None) -> None:
        """Use ``schedule`` (and ``step_height``) from time t on, without a jump: the feet are
        where, and move as, they were at t, and reach the new plan's footsteps at their
        touch-downs. ``table``: the new schedule's ``SwingTable`` for that height, made
        beforehand (off the tick)."""
        self.version += 1
        at = np.array([t])
        before = self.samples(at)[0]
        was_swinging = _swinging(self.schedule, t)
        self.schedule = schedule
        if step_height is not None:
            self.step_height = float(step_height)
        self._table = table if table is not None else SwingTable.of(schedule, self.step_height)
        c = before - self._table.at(at)[0]  # (3, 2, 4)
        c[0, :, 3] = wrap(c[0, :, 3])
        swinging = _swinging(schedule, t)
        ends = []
        for f in (0, 1):
            swing = _next_swing(schedule, t, f)
            if not (swinging[f] or was_swinging[f]):  # on the ground: held until lift-off
                c[1:, f] = 0.0
                t_a, t_b = swing if swing is not None else (0.0, math.inf)
            elif swing is not None and swinging[f]:  # in the air: faded over the swing's rest
                t_a, t_b = t, swing[1]
            else:  # landed early by the new plan (another T_d): faded over a short while
                t_a, t_b = t, t + max(0.1, schedule.double_support)
            D = t_b - t_a
            finite = math.isfinite(D)
            self._t_a[f], self._rate[f] = t_a, 1.0 / D if finite else 0.0
            self._coef[f, 0] = c[0, f]
            self._coef[f, 1:] = (c[1, f] * D, c[2, f] * D * D) if finite else 0.0
            ends.append(t_b)
        self._end = max(ends)
        self._active = bool(np.any(c != 0.0))

    def _correction(self, t: Array) -> Array:
        """(k, 3, 2, 4): the correction's value and time derivatives at times t."""
        tau = np.minimum(np.maximum(np.subtract.outer(t, self._t_a) * self._rate, 0.0), 1.0)
        basis = (np.power.outer(tau, _POWERS_5) @ _HERMITE).reshape(-1, 2, 3, 3)  # k f d b
        basis *= np.power.outer(self._rate, _RATES)[None, :, :, None]  # d/dt = rate d/dtau
        return np.einsum('kfdb,fbx->kdfx', basis, self._coef)
