"""A simulated robot: the same LIP integrated at a fine step (1 ms), with pushes and noise,
closed with a controller (``initial_state`` is re-exported from ``footsteps``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .controller import ControlStep
from .footsteps import SupportSchedule, initial_state
from .lip import Array, integrate
from .params import LipParams


@dataclass(frozen=True)
class Push:
    """An impulse on the CoM: its velocity jumps by ``velocity`` [m/s] at ``time`` [s]."""

    time: float
    velocity: tuple[float, float]


@dataclass(frozen=True)
class StateNoise:
    """Gaussian noise on the measured state, per derivative, same on both axes."""

    position: float = 0.0  # std [m]
    velocity: float = 0.0  # std [m/s]
    acceleration: float = 0.0  # std [m/s^2]
    seed: int = 0


class LipSimulator:
    """The true robot: exact LIP integration of a piecewise-constant jerk at step ``dt``."""

    def __init__(self, lip: LipParams, state: Array, t0: float = 0.0, dt: float = 1e-3,
                 pushes: Sequence[Push] = (), noise: StateNoise | None = None) -> None:
        self.lip = lip
        self.state = np.array(state, dtype=float)
        self.t = t0
        self.dt = dt
        self._pushes = sorted(pushes, key=lambda p: p.time)
        self._noise = noise
        self._rng = np.random.default_rng(noise.seed if noise else 0)

    def measure(self) -> Array:
        """The state as an estimator would report it (with noise, if any)."""
        if self._noise is None:
            return self.state.copy()
        n = self._noise
        std = np.array([[n.position], [n.velocity], [n.acceleration]])
        return self.state + std * self._rng.standard_normal((3, 2))

    def zmp(self) -> Array:
        return self.state[0] - self.lip.zeta * self.state[2]

    def advance(self, jerk: Array, duration: float,
                on_step: Callable[[float, Array], None] | None = None) -> None:
        """Apply ``jerk`` (2,) for ``duration``, in steps of dt, applying due pushes."""
        steps = max(1, round(duration / self.dt))
        h = duration / steps
        for _ in range(steps):
            self.state = integrate(self.state, jerk, h)
            self.t += h
            while self._pushes and self._pushes[0].time <= self.t + 1e-12:
                self.state[1] += np.asarray(self._pushes.pop(0).velocity)
            if on_step is not None:
                on_step(self.t, self.state)


@dataclass
class WalkLog:
    """What a closed-loop walk did, at every simulation step and every window."""

    t: list[float] = field(default_factory=list)
    com: list[Array] = field(default_factory=list)
    zmp: list[Array] = field(default_factory=list)
    margin: list[float] = field(default_factory=list)  # signed distance to the real soles [m]
    steps: list[ControlStep] = field(default_factory=list)

    def __repr__(self) -> str:
        return f'WalkLog({len(self.t)} simulation steps, {len(self.steps)} control steps)'

    def arrays(self) -> dict[str, Array]:
        return {'t': np.array(self.t), 'com': np.array(self.com), 'zmp': np.array(self.zmp),
                'margin': np.array(self.margin)}

    @property
    def worst_margin(self) -> float:
        return float(min(self.margin))


def lateral_push(schedule: SupportSchedule, time: float, speed: float) -> Push:
    """A push at ``time`` of ``speed`` [m/s] to the right of the current support foot's
    heading (towards the next foot when standing on the left one)."""
    yaw = schedule.plan[schedule.phase_at(time).step].yaw
    return Push(time, (speed * math.sin(yaw), -speed * math.cos(yaw)))


REST_DISTANCE = 0.02  # [m] at rest: the CoM this close to the final stance's reference ...
REST_SPEED = 0.01  # [m/s] ... and slower than this
REST_WAIT = 30.0  # [s] after the last touchdown: the longest the demos wait for it


def at_rest(schedule: SupportSchedule, t: float, state: Array) -> bool:
    """Whether the walk is over and the robot stands still: after the last touchdown, the CoM
    within ``REST_DISTANCE`` of the final stance's reference and slower than ``REST_SPEED``."""
    return bool(t >= schedule.plan.last_touchdown
                and math.hypot(*(state[0] - schedule.final.reference)) < REST_DISTANCE
                and math.hypot(*state[1]) < REST_SPEED)


def rest_summary(schedule: SupportSchedule, t: float, state: Array) -> str:
    """How a walk ended, in words: at rest or not, when after the last touchdown, how far the
    CoM is from the final stance's reference and how fast it moves."""
    gap = math.hypot(*(state[0] - schedule.final.reference))
    speed = math.hypot(*state[1])
    rest = 'at rest' if at_rest(schedule, t, state) else 'not at rest'
    return (f'ended {rest} {t - schedule.plan.last_touchdown:.2f} s after the last touchdown: '
            f"CoM {gap * 1e2:.1f} cm from the final stance's reference, moving at "
            f'{speed * 1e2:.2f} cm/s')


def simulate(controller, duration: float, pushes: Sequence[Push] = (),
             noise: StateNoise | None = None, dt: float = 1e-3, t0: float = 0.0,
             state: Array | None = None, keep_steps: bool = True,
             until: Callable[[float, Array], bool] | None = None) -> WalkLog:
    """Close ``controller`` (anything with ``step(t, state)`` and ``schedule``) on the LIP.

    The controller runs every ``controller.control_period``; the ZMP is checked against the
    support polygon of the current phase at every step of ``dt``. ``until(t, state)``, asked
    after every control period, ends the walk early (e.g. ``at_rest`` on the schedule).
    """
    schedule = controller.schedule
    lip = controller.params.lip
    sim = LipSimulator(lip, initial_state(schedule) if state is None else state, t0, dt,
                       pushes, noise)
    log = WalkLog()

    def record(t: float, s: Array) -> None:
        z = s[0] - lip.zeta * s[2]
        log.t.append(t)
        log.com.append(s[0].copy())
        log.zmp.append(z)
        log.margin.append(controller.schedule.sole_margin(t, z))

    period = controller.control_period
    record(sim.t, sim.state)
    k0 = round(t0 / period)
    for k in range(round(duration / period)):
        t = (k0 + k) * period
        step = controller.step(t, sim.measure())
        if keep_steps:
            log.steps.append(step)
        prepare = getattr(controller, 'prepare_next', None)
        if prepare is not None:
            prepare()
        sim.advance(step.jerk, step.interval, record)
        if until is not None and until(sim.t, sim.state):
            break
    return log
