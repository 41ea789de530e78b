"""The benchmarks' stall watcher (stall_watch.py): a stop of its process it did not cause is
seen as a stall, and the ticks inside one are counted."""

from __future__ import annotations

import os
import signal
import time

from lmpc_walking_ros.bench.stall_watch import Stall, StallWatch, during_stalls


def test_a_stop_of_the_watcher_is_a_stall_and_ticks_in_it_are_counted():
    with StallWatch() as watch:
        time.sleep(0.05)
        os.kill(watch.process.pid, signal.SIGSTOP)  # not run, not waiting on a run queue
        start = time.perf_counter()
        time.sleep(0.1)
        end = time.perf_counter()
        os.kill(watch.process.pid, signal.SIGCONT)
        time.sleep(0.05)
    seen = [s for s in watch.stalls if s.unexplained > 0.05]
    assert len(seen) == 1 and seen[0].start <= start + 0.01 and seen[0].end >= end - 0.01
    assert watch.steal >= 0.0
    inside, before, after = (start + 0.04, start + 0.05), (start - 1.0, start - 0.9), (end + 1.0,
                                                                                       end + 2.0)
    assert during_stalls([inside, before, after], seen) == 1


def test_intervals_overlap_a_stall_within_the_margin():
    stalls = [Stall(1.0, 1.1, 0.0, 0.09)]
    assert during_stalls([(0.9, 0.9995), (1.1005, 1.2)], stalls) == 2  # within 1 ms
    assert during_stalls([(0.9, 0.99), (1.2, 1.3)], stalls) == 0
