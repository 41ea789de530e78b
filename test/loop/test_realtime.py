"""The real-time set-up (loop/realtime.py): each setting applied where the system permits it,
refused with a reason (never an exception) where it does not, and the node going on either
way. Thread settings are tried in a thread of their own, so the test process keeps its own
scheduling; a refusal is made by the system's own error (EPERM) through a stand-in."""

from __future__ import annotations

import gc
import os
import struct

from lmpc_walking_ros.loop import realtime
from lmpc_walking_ros.loop.settings import Settings
from loop.helpers import Libc, eperm, in_thread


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


def test_memory_lock_is_applied_or_refused_with_how_to_grant():
    outcome = realtime.lock_memory(True)
    try:
        assert outcome.ok or ('CAP_IPC_LOCK' in outcome.text and 'memlock' in outcome.text)
    finally:
        assert realtime.lock_memory(False).ok
    refused = realtime.lock_memory(True, libc=Libc())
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
