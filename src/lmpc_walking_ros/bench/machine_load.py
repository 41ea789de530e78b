"""The benchmarks' machine load (a script's helper, not part of the node): busy-loop
processes beside the node, and how a table names them.

One busy loop keeps the other core of a 2-core machine busy; two overload both, the node and
the benchmark's own driver starved in turn.
"""

from __future__ import annotations

import multiprocessing


def _spin() -> None:  # pragma: no cover - runs in the load process
    while True:
        pass


class BusyLoops:
    """``count`` busy-loop processes (spawned: they import only this module), from ``start``
    to ``stop``, or within a ``with``."""

    def __init__(self, count: int) -> None:
        ctx = multiprocessing.get_context('spawn')
        self.processes = [ctx.Process(target=_spin, daemon=True) for _ in range(count)]

    def start(self) -> BusyLoops:
        for p in self.processes:
            p.start()
        return self

    def stop(self) -> None:
        for p in self.processes:
            if p.is_alive():
                p.terminate()
                p.join()

    def __enter__(self) -> BusyLoops:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def load_name(count: int) -> str:
    """What ``count`` busy loops beside the node make of the other cores (a table's words)."""
    return 'idle' if count <= 0 else 'other core busy' if count == 1 else 'every core busy'
