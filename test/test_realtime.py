"""The real-time set-up (loop/realtime.py): each setting applied where the system permits it,
refused with a reason (never an exception) where it does not, and the node going on either
way. Thread settings are tried in a thread of their own, so the test process keeps its own
scheduling; a refusal is made by the system's own error (EPERM) through a stand-in."""

from __future__ import annotations

import ctypes
import errno
import gc
import os
import struct
import threading

import pytest
from rclpy.parameter import Parameter

from lmpc_walking_ros.loop import realtime
from lmpc_walking_ros.loop.settings import Settings


def in_thread(fn):
    out = []
    t = threading.Thread(target=lambda: out.append(fn()))
    t.start()
    t.join()
    return out[0]


def eperm(*args, **kwargs):
    raise PermissionError(errno.EPERM, os.strerror(errno.EPERM))


def test_fifo_priority_is_applied_to_the_calling_thread_or_refused_with_how_to_grant(
        monkeypatch):
    def try_fifo():
        outcome = realtime.set_priority(10)
        policy = os.sched_getscheduler(0)
        back = realtime.set_priority(0)
        return outcome, policy, back, os.sched_getscheduler(0)

    outcome, policy, back, after = in_thread(try_fifo)
    if outcome.ok:  # permitted here (root, CAP_SYS_NICE or an rtprio limit)
        assert policy == os.SCHED_FIFO and 'SCHED_FIFO, priority 10' in outcome.text
    else:
        assert 'refused' in outcome.text and 'CAP_SYS_NICE' in outcome.text
    assert back.ok and after == os.SCHED_OTHER
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # this thread untouched
    monkeypatch.setattr(realtime.os, 'sched_setscheduler', eperm)
    refused = in_thread(lambda: realtime.set_priority(80))
    assert not refused.ok and refused.name == 'realtime_priority'
    assert 'Operation not permitted' in refused.text and 'rtprio' in refused.text


def test_cpu_affinity_pins_the_calling_thread_or_is_refused():
    cpu = min(os.sched_getaffinity(0))

    def pin():
        outcome = realtime.set_affinity(cpu)
        mine = os.sched_getaffinity(0)
        return outcome, mine, realtime.set_affinity(-1), os.sched_getaffinity(0)

    outcome, mine, back, after = in_thread(pin)
    assert outcome.ok and mine == {cpu}
    assert back.ok and after == os.sched_getaffinity(os.getpid())
    refused = in_thread(lambda: realtime.set_affinity(1023))  # a CPU the machine lacks
    assert not refused.ok and 'CPU 1023 refused' in refused.text


class _Libc:
    """libc's mlockall/munlockall failing as an unprivileged process's do (EPERM)."""

    def mlockall(self, flags: int) -> int:
        assert flags == realtime.MCL_CURRENT | realtime.MCL_FUTURE
        ctypes.set_errno(errno.EPERM)
        return -1

    def munlockall(self) -> int:
        return 0


def test_memory_lock_is_applied_or_refused_with_how_to_grant():
    outcome = realtime.lock_memory(True)
    try:
        assert outcome.ok or ('CAP_IPC_LOCK' in outcome.text and 'memlock' in outcome.text)
    finally:
        assert realtime.lock_memory(False).ok
    refused = realtime.lock_memory(True, libc=_Libc())
    assert not refused.ok and 'Operation not permitted' in refused.text


def test_cpu_latency_request_is_held_replaced_and_given_back_or_refused(tmp_path):
    device = tmp_path / 'cpu_dma_latency'  # a stand-in: what the node writes, and when
    device.write_bytes(b'')
    try:
        first = realtime.set_cpu_latency(0, str(device))
        assert first.ok and realtime.cpu_latency_held() and 'idle CPUs poll' in first.text
        assert realtime.set_cpu_latency(20, str(device)).ok  # the same request, a new bound
        assert device.read_bytes() == struct.pack('=i', 0) + struct.pack('=i', 20)
        off = realtime.set_cpu_latency(-1, str(device))
        assert off.ok and not realtime.cpu_latency_held()
        refused = realtime.set_cpu_latency(0, str(tmp_path / 'missing' / 'device'))
        assert not refused.ok and not realtime.cpu_latency_held()
        assert 'cpu_dma_latency: 0 us refused' in refused.text and 'udev' in refused.text
        real = realtime.set_cpu_latency(0)  # the kernel's own device: root, or a WARN
        assert real.ok is realtime.cpu_latency_held()
        assert real.ok or 'refused' in real.text
    finally:
        realtime.release_cpu_latency()
    assert not realtime.cpu_latency_held()


def test_blas_threads_are_limited_and_given_back():
    import numpy  # noqa: F401 - its BLAS is loaded

    assert realtime.limit_blas_threads(0).ok  # the libraries' defaults (one per core)
    defaults = realtime.blas_threads_in_force()
    assert realtime.limit_blas_threads(1).ok
    assert set(realtime.blas_threads_in_force().values()) == {1}
    assert realtime.limit_blas_threads(0).ok
    assert realtime.blas_threads_in_force() == defaults


def test_the_collector_collects_between_ticks_only():
    collector = realtime.Collector()
    try:
        collector.start()
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        junk = [[] for _ in range(gc.get_threshold()[0] + 10)]  # young objects
        assert collector.after_tick() > 0.0 and collector.collections[0] >= 1
        assert collector.after_tick() == 0.0  # nothing due right after a collection
        del junk
    finally:
        collector.stop()
        gc.unfreeze()
    assert gc.isenabled()


def test_apply_covers_every_setting_of_the_table_in_order():
    s = Settings()
    values = {n: getattr(s, n) for n in realtime.NAMES}
    assert values == {'blas_threads': 1, 'lock_memory': False, 'cpu_dma_latency': -1,
                      'cpu_affinity': -1, 'realtime_priority': 0, 'gc_control': True}
    collector = realtime.Collector()
    try:
        outcomes = in_thread(lambda: realtime.apply(values, collector))
        assert [o.name for o in outcomes] == list(realtime.NAMES)
        assert all(o.ok for o in outcomes) and collector.running
        only = realtime.apply(values | {'gc_control': False}, collector,
                              frozenset({'gc_control'}))
        assert [o.name for o in only] == ['gc_control'] and not collector.running
    finally:
        collector.stop()
        gc.unfreeze()
        realtime.limit_blas_threads(0)


@pytest.mark.parametrize('name, value', [('realtime_priority', 50), ('lock_memory', True),
                                         ('cpu_dma_latency', 0), ('cpu_affinity', 0),
                                         ('blas_threads', 1), ('gc_control', True)])
def test_the_node_applies_each_setting_from_its_control_thread_or_warns(monkeypatch, name,
                                                                        value):
    """Each parameter: applied (INFO) or, where the system refuses it, a WARN, and the node
    keeps ticking."""
    from ros_harness import Harness

    monkeypatch.setattr(realtime.os, 'sched_setscheduler', eperm)  # refuse SCHED_FIFO
    monkeypatch.setattr(realtime, '_libc', lambda: _Libc())  # refuse mlockall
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
    from ros_harness import Harness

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
    from ros_harness import Harness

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
