"""Pictures of a walk (matplotlib, headless): the paper's Fig. 1 top view and the ZMP against
its bounds. Imported by the demo and the benchmark, never by the core or the node."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch

from ..core.footsteps import SupportSchedule
from ..core.lip import Array
from ..core.polygons import Polygon, foot_corners


def draw_schedule(ax: Axes, schedule: SupportSchedule, label_steps: bool = True) -> None:
    """Soles (solid) and double-support hulls (dashed), as in Fig. 1."""
    for p in schedule.phases:
        if p.kind == 'double':
            ax.add_patch(PolygonPatch(p.polygon.vertices, closed=True, fill=False, ls='--',
                                      lw=0.7, ec='0.55'))
    for i, step in enumerate(schedule.plan.footsteps):
        c = foot_corners(step.x, step.y, step.yaw, schedule.foot)
        ax.add_patch(PolygonPatch(c, closed=True, fill=True, fc=(0.2, 0.4, 0.8, 0.08),
                                  ec=(0.2, 0.4, 0.8), lw=1.0))
        if label_steps:
            ax.annotate(str(i), (step.x, step.y), fontsize=7, ha='center', va='center',
                        color=(0.2, 0.4, 0.8))


def top_view(schedule: SupportSchedule, com: Array, zmp: Array,
             previews: Sequence[tuple[Array, Array]] = (),
             pushes: Sequence[tuple[Array, Array]] = (), title: str = '',
             feet: Sequence[tuple[Array, str, str]] = ()) -> Figure:
    """Footsteps, support polygons, CoM and ZMP paths (Fig. 1), optional previewed windows
    and feet paths ((k, 2) points, label, colour)."""
    fig, ax = plt.subplots(figsize=(11, 5.5), constrained_layout=True)
    draw_schedule(ax, schedule)
    ax.plot(zmp[:, 0], zmp[:, 1], color='tab:red', lw=1.0, label='ZMP (simulated, 1 ms)')
    ax.plot(com[:, 0], com[:, 1], color='k', lw=1.4, label='CoM (simulated)')
    for xy, label, color in feet:
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=0.8, ls=':', label=f'{label} (reference)')
    for i, (_, pz) in enumerate(previews):
        ax.plot(pz[:, 0], pz[:, 1], 'o', ms=2.5, mfc='none', color='tab:orange',
                label='previewed ZMP (one window)' if i == 0 else None)
    for i, (where, dv) in enumerate(pushes):
        ax.annotate('', xy=where + 0.6 * dv, xytext=where,
                    arrowprops={'arrowstyle': '->', 'color': 'tab:green', 'lw': 2})
        ax.plot([], [], color='tab:green', label='push' if i == 0 else None)
    ax.set_aspect('equal')
    ax.autoscale_view()
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    ax.set_title(title or 'Top view: footsteps, support polygons, CoM and ZMP')
    return fig


def slice_bounds(poly: Polygon, axis: int, other: float) -> tuple[float, float]:
    """Range of coordinate ``axis`` inside ``poly`` on the line where the other one is
    ``other`` (the exact bounds of the ZMP given its other coordinate)."""
    n_a = poly.normals[:, axis]
    rhs = -poly.offsets - poly.normals[:, 1 - axis] * other  # n_a * a >= rhs
    lo = np.max(rhs[n_a > 1e-12] / n_a[n_a > 1e-12], initial=-np.inf)
    hi = np.min(rhs[n_a < -1e-12] / n_a[n_a < -1e-12], initial=np.inf)
    return lo, hi


def zmp_bounds(t: Array, zmp: Array, margin: Array, schedule_at, title: str = '') -> Figure:
    """ZMP x and y against time with the polygon bounds, and the signed margin."""
    bounds = np.full((len(t), 2, 2), np.nan)
    for i, (ti, z) in enumerate(zip(t, zmp, strict=True)):
        poly = schedule_at(ti).polygon
        for axis in (0, 1):
            bounds[i, axis] = slice_bounds(poly, axis, z[1 - axis])
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True, constrained_layout=True)
    for axis, ax in enumerate(axes[:2]):
        name = 'xy'[axis]
        ax.fill_between(t, bounds[:, axis, 0], bounds[:, axis, 1], color='tab:blue',
                        alpha=0.15, step='post', label="support polygon (at the ZMP's "
                        f'{"yx"[axis]})')
        ax.plot(t, zmp[:, axis], color='tab:red', lw=1.0, label=f'ZMP {name}')
        ax.set_ylabel(f'{name} [m]')
        ax.grid(alpha=0.3)
        ax.legend(loc='upper left', fontsize=8)
    axes[2].plot(t, margin * 1e3, color='k', lw=0.8)
    axes[2].axhline(0.0, color='tab:red', lw=0.8)
    axes[2].set_ylabel('ZMP margin [mm]\n(distance inside)')
    axes[2].set_xlabel('t [s]')
    axes[2].grid(alpha=0.3)
    axes[0].set_title(title or 'ZMP against the support polygon, every 1 ms')
    return fig
