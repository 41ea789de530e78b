"""``/diagnostics`` from the walking loop's statistics (``loop/stats.py``): a report as a
``DiagnosticStatus``, in a ``DiagnosticArray``; the walking pattern generator's status (its
lifecycle, solver, plan, rebuild and safety state around the statistics)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ..loop.stats import Health, Report, TickStats

if TYPE_CHECKING:  # (the velocity planner's node uses this module without the loop)
    from ..loop.walking_loop import WalkingLoop

LEVELS = {Health.OK: DiagnosticStatus.OK, Health.WARN: DiagnosticStatus.WARN,
          Health.ERROR: DiagnosticStatus.ERROR}


def diagnostic_status(report: Report, name: str, hardware_id: str) -> DiagnosticStatus:
    return DiagnosticStatus(level=LEVELS[report.level], name=name, message=report.message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in report.values.items()])


def walking_status(loop: WalkingLoop | None, stats: TickStats, active: bool, name: str,
                   reset: bool = True) -> DiagnosticStatus:
    """The generator's status (node ``name``; with ``reset``, a new statistics window)."""
    context: dict[str, str] = {'lifecycle': 'active' if active else 'inactive'}
    if loop is not None:
        context['solver'] = loop.engine.solver_name
        context['control period [ms]'] = f'{loop.engine.control_period * 1e3:g}'
    ctrl = loop.controller if loop else None
    if ctrl is not None:
        p = ctrl.plan
        context['plan'] = (f'{len(p)} footsteps, last touchdown {p.last_touchdown:.3f} s '
                           f'after the epoch')
    else:
        context['plan'] = 'none'
    context['rebuild'] = 'pending' if loop and loop.rebuild.pending else 'none'
    hold = loop.hold if loop else None
    context['safety'] = ('walking' if hold is None else
                         f'holding since t = {hold.since:.3f} s on {hold.support}')
    if active and ctrl is None:  # (not an error: a node started before its planner)
        context['note'] = 'waiting for a footstep plan: no reference yet'
    elif active and hold is not None:
        context['problem'] = (f'holding since t = {hold.since:.3f} s, no reference '
                              f'published: {hold.reason}'
                              + (f'; {hold.retried}' if hold.retried else ''))
    status = diagnostic_status(stats.report(context, reset), f'{name}: walking pattern generator',
                               name)
    if not active and status.level == DiagnosticStatus.OK:
        status.message = 'inactive: holding'
    return status


def diagnostic_array(stamp: Time, status: DiagnosticStatus) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = [status]
    return msg


def values_of(status: DiagnosticStatus) -> dict[str, str]:
    """Key -> value of a status (for tests and tools)."""
    return {kv.key: kv.value for kv in status.values}
