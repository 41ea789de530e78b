"""``/diagnostics`` from the walking loop's statistics (``loop/stats.py``): a report as a
``DiagnosticStatus``, in a ``DiagnosticArray``."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ..loop.stats import Health, Report

LEVELS = {Health.OK: DiagnosticStatus.OK, Health.WARN: DiagnosticStatus.WARN,
          Health.ERROR: DiagnosticStatus.ERROR}


def diagnostic_status(report: Report, name: str, hardware_id: str) -> DiagnosticStatus:
    return DiagnosticStatus(level=LEVELS[report.level], name=name, message=report.message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in report.values.items()])


def diagnostic_array(stamp: Time, status: DiagnosticStatus) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = [status]
    return msg


def values_of(status: DiagnosticStatus) -> dict[str, str]:
    """Key -> value of a status (for tests and tools)."""
    return {kv.key: kv.value for kv in status.values}
