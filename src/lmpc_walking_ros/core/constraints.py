"""ZMP constraints of one preview window, E Z + e >= 0 (eq. 9), with a stable key per row.

Phase changes need not fall on the sampling grid (a planner has its own clock). The ZMP is
only constrained at the samples, and between two samples it moves almost along the chord, so
the ZMP at sample t_j is kept inside every polygon that holds on (t_{j-1}, t_{j+1}): both ends
of each interval then lie in the polygon of every instant of it. Around a phase change this
is the intersection of the two polygons, which is the single-support foot (it lies inside the
double-support hull). If a neighbourhood spans two different single supports (sampling
coarser than T_d), the sample falls back to the polygon at t_j and is counted in
``fallback_samples``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .footsteps import SupportPhase, SupportSchedule, to_ns
from .lip import Array
from .polygons import EdgeId


class RowKey(NamedTuple):
    """Identity of one inequality row across windows: which edge, at which absolute time."""

    time_us: int  # absolute sample time [us]
    edge: EdgeId  # ((footstep, corner), (footstep, corner)) of the edge's two vertices


@dataclass(frozen=True, eq=False)
class WindowConstraints:
    """Rows n_x z^x_k + n_y z^y_k + e >= 0 of one window, one per (sample, edge)."""

    sample: NDArray[np.intp]  # 0-based sample k: the row constrains z at t_{k+1}
    edge: NDArray[np.intp]  # index of the row's edge in its sample's polygon
    normals: Array  # (m, 2) unit inward normals; nx, ny are its columns
    e: Array
    keys: tuple[RowKey, ...]
    phases: tuple[SupportPhase, ...]  # the polygon used at each sample (N,)
    centres: Array  # (N, 2) a point inside each sample's polygon (its vertex mean)
    fallback_samples: int

    @cached_property
    def sizes(self) -> list[int]:
        """Number of edges of each sample's polygon."""
        return [len(p.polygon.offsets) for p in self.phases]

    @property
    def nx(self) -> Array:
        return self.normals[:, 0]

    @property
    def ny(self) -> Array:
        return self.normals[:, 1]

    @cached_property
    def index(self) -> dict[RowKey, int]:
        """Row index of each key."""
        return {k: i for i, k in enumerate(self.keys)}

    @property
    def m(self) -> int:
        """Number of inequality rows m^i."""
        return len(self.e)

    def edges_per_sample(self) -> NDArray[np.intp]:
        return np.bincount(self.sample, minlength=len(self.phases))

    def after(self, first: int) -> WindowConstraints:
        """The rows of samples ``first`` and later only (the earlier samples' ZMP is fixed by
        pinned jerks, eq. 16c, and lies in the past)."""
        if first <= 0:
            return self
        keep = self.sample >= first
        return WindowConstraints(
            sample=self.sample[keep], edge=self.edge[keep], normals=self.normals[keep],
            e=self.e[keep], keys=tuple(k for k, f in zip(self.keys, keep, strict=True) if f),
            phases=self.phases, centres=self.centres, fallback_samples=self.fallback_samples)

    def values(self, Zx: Array, Zy: Array) -> Array:
        """Row values at ZMP samples Zx, Zy (N,); >= 0 when feasible."""
        return self.nx * Zx[self.sample] + self.ny * Zy[self.sample] + self.e


def window_constraints(schedule: SupportSchedule, t0: float, times: Array,
                       neighbourhood: bool = True) -> WindowConstraints:
    """Constraints for the window starting at absolute time t0 with sample offsets ``times``.

    ``neighbourhood=False`` uses the polygon at each sample time only (the plain rule, which
    lets the ZMP leave the foot between samples when phases change off the grid).
    """
    t_abs = t0 + np.asarray(times)
    t_ns = to_ns(t_abs)
    N = len(t_ns)
    lo = np.concatenate(([round(t0 * 1e9)], t_ns[:-1]))
    hi = np.concatenate((t_ns[1:], [t_ns[-1] + 1]))
    starts = schedule.starts_ns
    first = np.maximum(np.searchsorted(starts, lo, side='right') - 1, 0)
    last = np.maximum(np.searchsorted(starts, hi, side='left') - 1, 0)
    at = np.maximum(np.searchsorted(starts, t_ns, side='right') - 1, 0)
    chosen = np.empty(N, dtype=np.intp)
    fallback = 0
    for j in range(N):
        a, b = first[j], last[j]
        if a == b or not neighbourhood:
            chosen[j] = a if neighbourhood else at[j]
            continue
        singles = [p for p in range(a, b + 1) if schedule.phases[p].kind == 'single']
        if len(singles) == 1:
            chosen[j] = singles[0]
        else:
            chosen[j] = at[j]
            fallback += 1
    phases = tuple(schedule.phases[p] for p in chosen)
    counts = np.array([len(p.polygon.offsets) for p in phases])
    sample = np.repeat(np.arange(N), counts)
    edge = np.concatenate([np.arange(c) for c in counts])
    normals = np.concatenate([p.polygon.normals for p in phases])
    offsets = np.concatenate([p.polygon.offsets for p in phases])
    t_us = (t_ns + 500) // 1000
    keys = tuple(RowKey(int(t_us[j]), edge)
                 for j, p in enumerate(phases) for edge in p.polygon.edge_ids)
    return WindowConstraints(sample=sample, edge=edge, normals=normals, e=offsets, keys=keys,
                             phases=phases, centres=np.array([p.centre for p in phases]),
                             fallback_samples=fallback)
