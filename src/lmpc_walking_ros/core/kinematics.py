"""Kinematic limits of a footstep plan: how far, how wide and how much turned each footstep may
be from the previous one, checked on the plan's array at once (any length).

Each footstep i >= 1 is seen in the frame of footstep i - 1 (its sole centre, rotated by its
yaw): the offset (dx, dy) = R(-yaw_{i-1}) (p_i - p_{i-1}) gives the step length |dx| (forward
or backward) and the step width |dy| (across, the sole centres' lateral distance, so the
stance width of a straight walk); the yaw change is |yaw_i - yaw_{i-1}| wrapped to [0, pi].
Footsteps 0 and 1 (the initial stance) are checked like any other pair. Which side each
footstep is on (the signs of dy alternating) is another check (``footsteps.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import PlanError
from .lip import Array


@dataclass(frozen=True)
class KinematicLimits:
    """Largest offsets between consecutive footsteps; the defaults suit HRP-2 (its legs reach
    about 0.3 m forward at the walking height; the paper's walks step 0.2 m, 0.19 m apart)."""

    max_step_length: float = 0.4  # |dx| in the previous footstep's frame [m]
    max_step_width: float = 0.4  # |dy| in the previous footstep's frame [m]
    max_step_yaw: float = 0.6  # |yaw change| [rad]


def step_offsets(array: Array) -> tuple[Array, Array, Array]:
    """(dx, dy, dyaw), each (n - 1,), of footstep i in the frame of footstep i - 1, from rows
    [x, y, yaw, ...] (``FootstepPlan.array``)."""
    a = np.asarray(array, dtype=float)
    d = np.diff(a[:, :2], axis=0)
    c, s = np.cos(a[:-1, 2]), np.sin(a[:-1, 2])
    dx = c * d[:, 0] + s * d[:, 1]
    dy = -s * d[:, 0] + c * d[:, 1]
    dyaw = np.abs((np.diff(a[:, 2]) + math.pi) % (2.0 * math.pi) - math.pi)
    return dx, dy, dyaw


def kinematic_error(array: Array, limits: KinematicLimits) -> str | None:
    """Why the plan's rows [x, y, yaw, ...] break ``limits`` (the first footstep that does),
    or None."""
    if len(array) < 2:
        return None
    dx, dy, dyaw = step_offsets(array)
    checks = ((np.abs(dx), limits.max_step_length, 'step length', 'm', 'max_step_length'),
              (np.abs(dy), limits.max_step_width, 'step width', 'm', 'max_step_width'),
              (dyaw, limits.max_step_yaw, 'yaw change', 'rad', 'max_step_yaw'))
    first = None
    for values, limit, what, unit, name in checks:
        over = ~(values <= limit)  # NaN counts as over
        if over.any():
            i = int(over.argmax())
            if first is None or i < first[0]:
                first = (i, f'footstep {i + 1}: {what} {values[i]:.3f} {unit} from footstep '
                            f'{i} exceeds {name} = {limit:g} {unit}')
    return None if first is None else first[1]


def check_kinematics(array: Array, limits: KinematicLimits) -> None:
    """Raise PlanError with :func:`kinematic_error`'s reason if the plan breaks ``limits``."""
    reason = kinematic_error(array, limits)
    if reason:
        raise PlanError(reason)
