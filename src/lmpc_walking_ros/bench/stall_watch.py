"""A watcher process that sees the machine's stalls (a script's helper, not part of the node):
the benchmarks run it beside the node to tell a deadline miss the node caused from one the
virtual machine did.

On a VM the hypervisor may stop a virtual CPU for milliseconds (its time is then "stolen":
``steal`` in ``/proc/stat``). A process cannot see that from its own figures: its clock goes
on and, without the kernel's schedstats, the stall looks like a slow tick. The watcher wakes
every ``POLL`` and keeps, as evidence of a stall, every interval between two wakes in which

- a CPU's steal counter grew (``/proc/stat``, in 10 ms units), or
- more time passed than its sleep, its own run-queue wait (``/proc/self/schedstat``: another
  task held its CPU, which is no stall) and ``SLACK`` together: it was not run, and no task
  of this machine ran instead.

Its cost: a wake every 2 ms reading two small files (about 1% of one core).
"""

from __future__ import annotations

import multiprocessing
import time
from dataclasses import dataclass

POLL = 0.002  # [s] between wakes
SLACK = 0.002  # [s] unexplained time between two wakes beyond which it is a stall
JIFFY = 0.01  # [s] the unit of /proc/stat (USER_HZ = 100)


def _steal() -> list[int]:
    """Every CPU's steal counter [jiffies] (the 8th value of its ``cpuN`` line)."""
    with open('/proc/stat', encoding='ascii') as f:
        return [int(line.split()[8]) for line in f
                if line.startswith('cpu') and line[3].isdigit()]


def _run_delay() -> float:
    """This process's time waiting on a run queue [s] (``/proc/self/schedstat``)."""
    with open('/proc/self/schedstat', encoding='ascii') as f:
        return int(f.read().split()[1]) * 1e-9


def steal_total() -> float:
    """Time stolen from every CPU so far [s]."""
    return sum(_steal()) * JIFFY


@dataclass(frozen=True)
class Stall:
    """An interval [start, end] (``time.perf_counter``, the same clock in every process) in
    which the watcher saw a stall: ``stolen`` [s] on the CPU stolen from most (0 if none),
    ``unexplained`` [s] the time it was not run, less its sleep and run-queue wait."""

    start: float
    end: float
    stolen: float
    unexplained: float


def _watch(conn, ready, stop) -> None:  # pragma: no cover - runs in the watcher process
    stalls: list[tuple[float, float, float, float]] = []
    steal, delay, last = _steal(), _run_delay(), time.perf_counter()
    ready.set()
    while not stop.is_set():
        time.sleep(POLL)
        now = time.perf_counter()
        s, d = _steal(), _run_delay()
        stolen = max((b - a for a, b in zip(steal, s, strict=True)), default=0) * JIFFY
        unexplained = (now - last) - POLL - (d - delay)
        if stolen > 0.0 or unexplained > SLACK:
            stalls.append((last, now, stolen, max(unexplained, 0.0)))
        steal, delay, last = s, d, now
    conn.send(stalls)
    conn.close()


class StallWatch:
    """The watcher process, for a ``with`` block: ``stalls`` once it has ended."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context('spawn')
        self._ready, self._stop = ctx.Event(), ctx.Event()
        self._recv, send = ctx.Pipe(duplex=False)
        self.process = ctx.Process(target=_watch, args=(send, self._ready, self._stop),
                                   daemon=True)
        self.stalls: list[Stall] = []
        self.steal = 0.0  # [s] stolen from every CPU during the block

    def __enter__(self) -> StallWatch:
        self._steal0 = steal_total()
        self.process.start()
        self._ready.wait(30.0)  # watching before the block runs
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._recv.poll(5.0):
            self.stalls = [Stall(*s) for s in self._recv.recv()]
        self.process.join(5.0)
        if self.process.is_alive():
            self.process.terminate()
        self.steal = steal_total() - self._steal0


def during_stalls(intervals: list[tuple[float, float]], stalls: list[Stall],
                  margin: float = 0.001) -> int:
    """How many of ``intervals`` [start, end] overlap a stall (each widened by ``margin``
    [s]: the watcher sees a stall only between two of its wakes)."""
    return sum(any(s.start - margin <= b and a <= s.end + margin for s in stalls)
               for a, b in intervals)
