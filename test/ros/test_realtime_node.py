"""The real-time set-up through the node (``loop/realtime.py`` applied by its control thread):
each setting applied from the control thread at its next tick after activate or a change, or
refused with a WARN; the control timer on the control grid; the CPU latency request held only
while active."""

from __future__ import annotations

import gc
import struct

import pytest
from rclpy.parameter import Parameter

from lmpc_walking_ros.loop import realtime
from loop.helpers import Libc, eperm, in_thread


@pytest.mark.parametrize('name, value', [('realtime_priority', 50), ('lock_memory', True),
                                         ('cpu_dma_latency', 0), ('cpu_affinity', 0),
                                         ('blas_threads', 1), ('gc_control', True)])
def test_the_node_applies_each_setting_from_its_control_thread_or_warns(monkeypatch, name,
                                                                        value):
    """Each parameter: applied (INFO) or, where the system refuses it, a WARN, and the node
    keeps ticking."""
    from ros.harness import Harness

    monkeypatch.setattr(realtime.os, 'sched_setscheduler', eperm)  # refuse SCHED_FIFO
    monkeypatch.setattr(realtime, '_libc', lambda: Libc())  # refuse mlockall
    monkeypatch.setattr(realtime, 'CPU_DMA_LATENCY', '/nonexistent/cpu_dma_latency')
    h = Harness({name: value})
    try:
        h.send_plan()
        h.tick(0)
        outcomes = in_thread(h.node.apply_realtime)  # what activate left due
        mine = [o for o in outcomes if o.name == name]
        assert len(mine) == 1
        refusable = name in ('realtime_priority', 'lock_memory', 'cpu_dma_latency')
        assert mine[0].ok is not refusable
        if refusable:
            assert 'refused' in mine[0].text
        h.node.collector.stop()
        h.tick(1)  # the node goes on either way
        assert h.records()[-1]['fallback'] == 0.0
        # a change at run time is applied at the next tick of the control thread
        h.node.set_parameters([Parameter(name, value=value)])
        again = in_thread(h.node.apply_realtime)
        assert [o.name for o in again] == [name]
    finally:
        h.node.collector.stop()
        gc.unfreeze()
        realtime.limit_blas_threads(0)
        h.close()


class _Timer:
    """The control timer as rcl keeps it: the next call one period after the one before."""

    def __init__(self, node, phase_ns: int) -> None:
        self.node, self.phase_ns, self.timer_period_ns = node, phase_ns, 0

    def time_until_next_call(self) -> int:
        now = self.node.get_clock().now().nanoseconds
        period = self.node.loop_timers.period_ns
        k = (now - self.node.epoch_ns - self.phase_ns) // period + 1
        return self.node.epoch_ns + k * period + self.phase_ns - now


class _FrozenClock:
    """The node's clock stopped at one instant (what the node and the timer read agree)."""

    def __init__(self, ns: int) -> None:
        self.ns = ns

    def now(self):
        from rclpy.time import Time

        return Time(nanoseconds=self.ns)


def test_the_control_timer_is_moved_onto_the_control_grid(monkeypatch):
    """A timer firing 3.2 ms after each instant gets one shortened period (to 1% of a period
    after them), set back at the firing after; one already on the grid is left alone."""
    from lmpc_walking_ros.ros import timers as timers_module
    from ros.harness import Harness

    h = Harness({'sampling_period': 0.02, 'sub_intervals': 4, 'control_period': 0.005},
                sim_time=False)
    try:
        # a plan starting now on the node's (wall) clock, taken at a tick of its timer: the
        # grid's epoch
        h.send_plan(start_ns=h.node.get_clock().now().nanoseconds + 50_000_000)
        assert h.spin_until(lambda: h.node.epoch_ns is not None)
        timers = h.node.loop_timers
        timers.shifted = False  # (what the real timer's ticks did to the alignment)
        node, period = h.node, timers.period_ns
        assert period == 5_000_000
        # the clock stopped: the node's reading and the timer's are the same instant
        frozen = _FrozenClock(node.get_clock().now().nanoseconds)
        monkeypatch.setattr(node, 'get_clock', lambda: frozen)
        timer = timers.running['control'] = _Timer(node, 3_200_000)
        timers.align()
        target = round(timers_module.ALIGN_TARGET * period)
        assert timer.timer_period_ns == period - 3_200_000 + target
        assert timers.shifted
        timers.align()  # the next firing: the period set back
        assert timer.timer_period_ns == period and not timers.shifted
        on_grid = timers.running['control'] = _Timer(node, target)
        timers.align()
        assert on_grid.timer_period_ns == 0 and not timers.shifted  # untouched
    finally:
        h.node.loop_timers.running.pop('control', None)
        h.close()


def test_the_node_holds_the_cpu_latency_request_only_while_active(monkeypatch, tmp_path):
    from ros.harness import Harness

    device = tmp_path / 'cpu_dma_latency'
    device.write_bytes(b'')
    monkeypatch.setattr(realtime, 'CPU_DMA_LATENCY', str(device))
    h = Harness({'cpu_dma_latency': 0})
    try:
        h.send_plan()
        h.tick(0)
        in_thread(h.node.apply_realtime)
        assert realtime.cpu_latency_held() and device.read_bytes() == struct.pack('=i', 0)
        h.node.trigger_deactivate()
        assert not realtime.cpu_latency_held()  # inactive: the CPUs may halt again
        h.node.trigger_activate()
        in_thread(h.node.apply_realtime)  # activate makes every setting due again
        assert realtime.cpu_latency_held()
    finally:
        h.node.collector.stop()
        gc.unfreeze()
        realtime.limit_blas_threads(0)
        h.close()
    assert not realtime.cpu_latency_held()  # destroyed: given back
