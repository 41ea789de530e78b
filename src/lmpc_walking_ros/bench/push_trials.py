"""Closed-loop push trials: a walk on the simulated LIP with one lateral push, judged lost or
kept by the viability check and by the state it ends in.

A walk is lost when (checked at every tick, the trial stops there):

- the measured state's capture point leaves the region the footsteps can still reach
  (``viability.CaptureRegion``) by more than ``tolerance``: no ZMP the feet allow can bring
  it back, whatever the controller does next; or
- the simulated ZMP leaves its support polygon by more than ``tolerance`` (a reference the
  robot could not follow);

and, when neither happened, when it does not end at rest over the final stance: ``settle``
after the last touchdown, the CoM and its capture point inside the final polygon and the CoM
slower than ``rest_speed``.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..core.controller import ControlMode, RecedingHorizonController
from ..core.footsteps import FootstepPlan
from ..core.lip import Array
from ..core.simulation import Push, initial_state
from ..core.viability import TOLERANCE, CaptureRegion, capture_point

# TOLERANCE [m]: on the capture point's margin (viability.TOLERANCE) and the simulated ZMP's
REST_SPEED = 0.05  # [m/s]
SETTLE = 2.0  # [s] after the last touchdown


@dataclass(frozen=True)
class Outcome:
    """What one pushed walk did."""

    lost: bool
    reason: str  # '' when kept
    t_end: float  # [s] the trial's last tick (the instant it was found lost, if it was)
    worst_capture_margin: float  # [m] of the measured state's capture point over the walk
    worst_zmp_margin: float  # [m] of the simulated ZMP
    modes: dict[str, int] = field(default_factory=dict)  # ticks per ControlMode value
    stopped_early: int = 0  # ticks whose solve stopped at a cap
    final_com: tuple[float, float] = (math.nan, math.nan)
    final_speed: float = math.nan  # [m/s] of the CoM at the trial's last tick


def lateral(plan: FootstepPlan, step: int, speed: float) -> tuple[float, float]:
    """A CoM velocity impulse of ``speed`` [m/s] across footstep ``step``'s heading, to its
    left (speed > 0) or right (speed < 0)."""
    yaw = plan[step].yaw
    return (-speed * math.sin(yaw), speed * math.cos(yaw))


def push_trial(controller: RecedingHorizonController, push: Push | None,
               settle: float = SETTLE, tolerance: float = TOLERANCE,
               rest_speed: float = REST_SPEED, start: tuple[float, Array] | None = None,
               dt: float = 1e-3,
               on_tick: Callable[[object], None] | None = None) -> Outcome:
    """Walk ``controller``'s plan on the simulated LIP with ``push``, from ``start`` =
    (t, state) (default: at rest at t = 0).

    The LIP is integrated exactly over each tick's constant jerk, its ZMP checked against
    the support polygon every ``dt``; the push lands at the first of those instants at or
    after its time (as ``simulation.LipSimulator`` does). ``on_tick(step)`` sees every
    ``ControlStep``. See the module's docstring for "lost".
    """
    schedule = controller.schedule
    lip = controller.params.lip
    region = CaptureRegion(schedule, lip.omega)
    inset = schedule.foot.zmp_margin  # its polygons are shrunk by it: judge the real soles
    t0, state = start if start is not None else (0.0, initial_state(schedule))
    x = np.array(state, dtype=float)
    period = controller.control_period
    k0 = round(t0 / period)
    t_final = schedule.plan.last_touchdown + settle
    pending = [push] if push is not None else []
    worst_zmp = math.inf
    modes: Counter = Counter()
    stopped = 0
    worst_xi = math.inf
    reason = ''
    t = t0
    for k in range(round((t_final - t0) / period)):
        t = (k0 + k) * period
        margin = float(region.margins([t], [capture_point(x, lip.omega)])[0]) + inset
        worst_xi = min(worst_xi, margin)
        if not margin >= -tolerance:
            reason = (f'capture point {-margin * 1e3:.1f} mm outside the region the footsteps '
                      f'can reach at t = {t:.3f} s')
            break
        if not worst_zmp >= -tolerance:
            reason = f'ZMP {-worst_zmp * 1e3:.1f} mm outside the support before t = {t:.3f} s'
            break
        step = controller.step(t, x)
        controller.prepare_next()
        modes[step.mode.value] += 1
        stopped += step.solution.status.stopped_early
        if on_tick is not None:
            on_tick(step)
        x, z_margin = _advance(x, step.jerk, t, step.interval, dt, lip.zeta, schedule,
                               pending)
        worst_zmp = min(worst_zmp, z_margin)
    if not reason:
        final = schedule.final.polygon
        xi = capture_point(x, lip.omega)
        speed = float(np.linalg.norm(x[1]))
        if not (final.margin(x[0]) >= 0.0 and final.margin(xi) >= 0.0 and speed <= rest_speed):
            reason = (f'not at rest over the final stance at t = {t:.3f} s: CoM margin '
                      f'{float(final.margin(x[0])) * 1e3:.1f} mm, capture point margin '
                      f'{float(final.margin(xi)) * 1e3:.1f} mm, speed {speed:.3f} m/s')
    for mode in ControlMode:
        modes.setdefault(mode.value, 0)
    return Outcome(lost=bool(reason), reason=reason, t_end=t,
                   worst_capture_margin=worst_xi, worst_zmp_margin=worst_zmp,
                   modes=dict(modes), stopped_early=stopped,
                   final_com=(float(x[0, 0]), float(x[0, 1])),
                   final_speed=float(np.linalg.norm(x[1])))


def _advance(x: Array, jerk: Array, t: float, duration: float, dt: float, zeta: float,
             schedule, pending: list[Push]) -> tuple[Array, float]:
    """The state after ``duration`` of constant ``jerk`` (eq. 3, exact), the due pushes
    applied, and the smallest ZMP margin at the instants t + dt, t + 2 dt, ..."""
    n = max(1, round(duration / dt))
    tau = np.arange(1, n + 1) * (duration / n)
    worst = math.inf
    done = 0
    while done < n:
        due = n
        if pending and pending[0].time <= t + tau[-1] + 1e-12:
            due = min(n, int(np.searchsorted(tau, pending[0].time - t - 1e-12)) + 1)
        h = tau[done:due] - (tau[done - 1] if done else 0.0)
        h = h[:, None]
        pos = x[0] + x[1] * h + x[2] * h ** 2 / 2 + jerk * h ** 3 / 6
        acc = x[2] + jerk * h
        z = pos - zeta * acc
        for j, tj in enumerate((t + tau[done:due]).tolist()):
            worst = min(worst, schedule.sole_margin(tj - 1e-9, z[j]))
        hl = float(h[-1, 0])
        x = np.stack((pos[-1], x[1] + x[2] * hl + jerk * hl ** 2 / 2, acc[-1]))
        done = due
        while pending and pending[0].time <= t + tau[done - 1] + 1e-12:
            x[1] += np.asarray(pending.pop(0).velocity)
    return x, worst
