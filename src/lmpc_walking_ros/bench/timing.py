"""Timing helpers of the benchmarks: percentiles of a sample of durations, and a call timed
into a running total."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def stats(values_s: list[float]) -> dict:
    t = np.array(values_s) * 1e6
    return {'p50': float(np.percentile(t, 50)), 'p90': float(np.percentile(t, 90)),
            'p99': float(np.percentile(t, 99)), 'max': float(t.max()), 'count': len(t)}


def timed(fn: Callable, total: list[float], clock: Callable[[], float]) -> Callable:
    """``fn``, adding the ``clock`` time each call takes to ``total[0]``."""
    def timed(*args, **kwargs):
        started = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            total[0] += clock() - started
    return timed
