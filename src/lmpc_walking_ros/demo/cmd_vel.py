"""The cmd_vel demo (``lmpc-walking-demo --cmd-vel``): a scripted velocity command (stand,
forward, faster than the strides allow (clamped), turning left, sideways, stop) on
``cmd_vel`` to the real ``velocity_footstep_planner`` node, whose plans the real generator
walks on the simulated robot, on simulated time (``ros_walk.run``), until the robot is at rest
on its closing stance. Draws the walk (footsteps, CoM, ZMP, the feet), the commands as
commanded and applied, the swing heights with the support state, and the ZMP margin."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..core.footsteps import FootstepPlan, SupportSchedule
from ..core.params import FootGeometry
from ..core.simulation import rest_summary
from ..core.velocity_planner import Command
from ..ros import conversions as cv
from ..ros import interface as io
from ..ros.bag import read_bag
from .ros_walk import Run, per_tick_figure, run

# (from [s], command): stand, forward, too fast (clamped), forward and turning left,
# sideways to the left, stop
SCRIPT: tuple[tuple[float, Command], ...] = (
    (0.0, Command()), (0.5, Command(0.2)), (3.7, Command(0.45)), (5.3, Command(0.15, 0.0, 0.2)),
    (8.5, Command(0.0, 0.05)), (10.9, Command()))


def walked_schedule(r: Run, double_support: float, foot: FootGeometry) -> SupportSchedule:
    """The schedule of every footstep of the walk (for drawing)."""
    return SupportSchedule(FootstepPlan(r.walked), double_support, foot)


def feet_of(bag: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(t [s after the start], (k, 3, 2, 4) feet at point 0, support of each tick) from the
    bag's foot_references and support_state."""
    from .ros_walk import START_NS

    msgs = read_bag(bag, {io.FOOT_REFERENCES.absolute: io.FOOT_REFERENCES.type,
                          io.SUPPORT_STATE.absolute: io.SUPPORT_STATE.type})
    t, feet, support = [], [], []
    for topic, _, m in msgs:
        if topic == io.FOOT_REFERENCES.absolute:
            offsets, samples = cv.feet_from_msg(m)
            t.append((cv.stamp_ns(m.header.stamp) + offsets[0] - START_NS) * 1e-9)
            feet.append(samples[0])
        else:
            support.append(m.key)
    return np.array(t), np.array(feet), support


def commands_figure(r: Run, t_feet: np.ndarray, feet: np.ndarray,
                    support: list[str]) -> Figure:
    """Commanded and applied velocities; swing heights over the support state; ZMP margin."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(11, 8.5), sharex=True, constrained_layout=True)
    ts = np.array([t for t, _ in r.strides])
    for name, color in (('vx', 'tab:blue'), ('vy', 'tab:green'), ('wz', 'tab:purple')):
        cmd = [getattr(s.commanded, name) for _, s in r.strides]
        app = [getattr(s.applied, name) for _, s in r.strides]
        unit = 'rad/s' if name == 'wz' else 'm/s'
        axes[0].step(ts, cmd, where='post', color=color, lw=0.8, ls='--',
                     label=f'{name} commanded [{unit}]')
        axes[0].step(ts, app, where='post', color=color, lw=1.4, label=f'{name} applied')
    axes[0].set_ylabel('cmd_vel')
    axes[0].legend(loc='upper right', fontsize=7, ncol=3)
    axes[0].set_title('cmd_vel as commanded and as the strides allow (clamped: dashed above '
                      'solid)')
    colors = {'double': '0.85', 'left': (0.75, 0.82, 1.0), 'right': (0.78, 0.95, 0.8)}
    n = min(len(support), len(t_feet))
    start = 0
    for k in range(1, n + 1):  # the support state as bands
        if k == n or support[k] != support[start]:
            axes[1].axvspan(t_feet[start], t_feet[min(k, n - 1)], color=colors[support[start]],
                            lw=0)
            start = k
    axes[1].plot(t_feet, feet[:, 0, 0, 2] * 100, color='tab:blue', lw=1.0, label='left foot z')
    axes[1].plot(t_feet, feet[:, 0, 1, 2] * 100, color='tab:green', lw=1.0,
                 label='right foot z')
    axes[1].set_ylabel('swing height [cm]')
    axes[1].legend(loc='upper right', fontsize=7)
    axes[1].set_title('foot_references (point 0) over support_state (grey double, blue left, '
                      'green right)')
    axes[2].plot(r.t, r.margin * 1e3, color='k', lw=0.8)
    axes[2].axhline(0.0, color='tab:red', lw=0.8)
    axes[2].set_ylabel('ZMP margin [mm]')
    axes[2].set_xlabel('t [s]')
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig


def summary(r: Run, clamped: int, support: list[str], period: float) -> str:
    rec = r.records
    comp = np.array([x['compute'] for x in rec]) * 1e6
    plans = r.counts.get(io.FOOTSTEP_PLAN.absolute, 0)
    lines = [
        '# lmpc_walking_ros cmd_vel demo: velocity_footstep_planner -> walking_pattern_generator',
        '',
        '- script: ' + '; '.join(f'{t:g} s: ({c.vx:g}, {c.vy:g}, {c.wz:g})' for t, c in SCRIPT),
        f'- simulated {r.simulated:.2f} s in {r.wall:.1f} s of wall time; {len(rec)} ticks every '
        f'{period * 1e3:g} ms',
        f'- plans published {plans}, refused by the generator {r.refused}; '
        f'{len(r.walked)} footsteps walked; planner updates with the command clamped: '
        f'{clamped}',
        f'- worst ZMP margin over {len(r.t)} robot steps (1 ms), against the plan in use: '
        f'{r.margin.min() * 1e3:.3f} mm (negative = outside)',
        f'- solver status optimal on {sum(x["status"] == 0 for x in rec)} of {len(rec)} ticks; '
        f'fallback ticks: {int(sum(x["fallback"] for x in rec))}',
        f'- tick compute median {np.median(comp):.0f} us, p99 {np.percentile(comp, 99):.0f} us',
        f'- support at the end: {support[-1] if support else "n/a"}; '
        + rest_summary(r.schedule, float(r.t[-1]),
                       np.array([r.com[-1], r.speed[-1], [0.0, 0.0]])),
        f'- bag {r.bag}: ' + ', '.join(f'{k} {v}' for k, v in sorted(r.counts.items())),
    ]
    return '\n'.join(lines) + '\n'


def main(out: Path, params_file: Path | None, duration: float | None = None,
         solver: str | None = None, script=SCRIPT, overrides: dict | None = None) -> int:
    """Run the cmd_vel demo into ``out``; 0 if the ZMP stayed inside (within 1 mm), no plan
    was refused and the walk ended in double support."""
    from . import plotting

    out.mkdir(parents=True, exist_ok=True)
    r = run(out, params_file, duration, push_time=-1.0, solver=solver, commands=script,
            overrides=overrides)
    period = r.records[1]['t'] - r.records[0]['t'] if len(r.records) > 1 else 0.0
    t_feet, feet, support = feet_of(r.bag)
    schedule = walked_schedule(r, r.schedule.double_support, r.schedule.foot)
    clamped = sum(bool(s.clamped) for _, s in r.strides)
    figures = {
        'top_view.png': plotting.top_view(
            schedule, r.com, r.zmp, feet=[(feet[:, 0, 0, :2], 'left foot', 'tab:blue'),
                                          (feet[:, 0, 1, :2], 'right foot', 'tab:green')],
            title='Top view: cmd_vel -> velocity_footstep_planner -> the generator '
                  '(ROS, simulated time)'),
        'cmd_vel.png': commands_figure(r, t_feet, feet, support),
        'solve_time.png': per_tick_figure(r.records, period),
    }
    for name, fig in figures.items():
        fig.savefig(out / name, dpi=110)
    text = summary(r, clamped, support, period)
    (out / 'summary.md').write_text(text)
    print(text, end='')
    print('pictures: ' + ', '.join(str(out / n) for n in figures))
    ok = r.margin.min() >= -1e-3 and r.refused == 0 and support and support[-1] == 'double'
    return 0 if ok else 1
