"""Taking over a new plan mid-walk: the footsteps on the ground must not move.

At the instant the new plan would start, the support phase of the current plan and of the new
one must be of the same kind (single or double support) on the same footsteps, in the same
order, within a position and a yaw tolerance; otherwise the new plan would teleport a foot
that carries the robot, and it is refused.
"""

from __future__ import annotations

import math

from ..core.footsteps import Footstep, SupportSchedule


def on_ground(schedule: SupportSchedule, t: float) -> tuple[str, list[Footstep]]:
    """(phase label, footsteps on the ground) at time t, oldest first."""
    phase = schedule.phase_at(t)
    idx = [phase.step] if phase.kind == 'single' else [phase.step - 1, phase.step]
    return phase.label, [schedule.plan[i] for i in idx]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def handover_error(current: SupportSchedule, new: SupportSchedule, t: float,
                   position_tolerance: float, yaw_tolerance: float) -> str | None:
    """Why ``new`` cannot replace ``current`` at time t, or None if it can.

    Parameters
    ----------
    current, new : SupportSchedule
        The schedule in use and the candidate, on the same time axis.
    t : float
        The control instant from which the new plan would be used [s].
    position_tolerance, yaw_tolerance : float
        [m] and [rad] within which a footstep on the ground counts as the same.
    """
    old_label, old_steps = on_ground(current, t)
    new_label, new_steps = on_ground(new, t)
    if len(old_steps) != len(new_steps):
        return (f'at t = {t:.3f} s the robot is in {old_label} '
                f'({len(old_steps)} foot on the ground{"s" if len(old_steps) > 1 else ""}) '
                f'but the new plan says {new_label}')
    for a, b in zip(old_steps, new_steps, strict=True):
        d = math.hypot(a.x - b.x, a.y - b.y)
        dyaw = abs(_wrap(a.yaw - b.yaw))
        if d > position_tolerance or dyaw > yaw_tolerance:
            return (f'at t = {t:.3f} s the new plan moves a foot on the ground ({old_label} -> '
                    f'{new_label}) by {d * 1e3:.1f} mm and {math.degrees(dyaw):.1f} deg '
                    f'(tolerances {position_tolerance * 1e3:.1f} mm, '
                    f'{math.degrees(yaw_tolerance):.1f} deg)')
    return None
