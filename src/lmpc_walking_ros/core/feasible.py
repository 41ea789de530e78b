"""A cheap feasible initial point (Sec. III-D, eq. 14).

    U_0 = Pu_bar^-1 (Z^f - Ps_bar [x_hat; y_hat])

with Z^f inside every polygon: the polygon's centre, or on a guessed edge (its midpoint), or
at the vertex two adjacent guessed edges share, so the guessed rows are active at U_0. Since
Pu is lower-triangular and invertible, any Z^f is reached exactly; with pinned jerks
(eq. 16c) only the samples after them are free, through inv(Pu[p:, p:]).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .lip import Array
from .qp import WindowQP


def select_guess(qp: WindowQP, guess: Iterable[int]) -> list[tuple[int, int, int]]:
    """The guessed rows that can be active together: per sample, one row, or two rows on
    adjacent edges (a vertex). Returns (sample, row, second row or -1)."""
    rows = qp.rows
    by_sample: dict[int, list[int]] = {}
    for r in sorted(set(guess)):
        by_sample.setdefault(int(rows.sample[r]), []).append(r)
    chosen = []
    edge = rows.edge
    for k, rs in by_sample.items():
        first = rs[0]
        if len(rs) == 1:
            chosen.append((k, first, -1))
            continue
        p = len(rows.phases[k].polygon.offsets)
        e1 = int(edge[first])
        pair = next((r for r in rs[1:] if int(edge[r]) in ((e1 + 1) % p, (e1 - 1) % p)), -1)
        chosen.append((k, first, pair))
    return chosen


def zmp_targets(qp: WindowQP, chosen: list[tuple[int, int, int]]) -> Array:
    """Z^f (N, 2): the centre of every polygon, moved onto the chosen guessed edges (their
    midpoint) or vertices."""
    rows = qp.rows
    Zf = rows.centres.copy()
    for k, first, pair in chosen:
        poly = rows.phases[k].polygon
        e1 = int(rows.edge[first])
        if pair < 0:
            Zf[k] = poly.midpoints[e1]
        else:  # the vertex the two edges share: the end of the earlier edge
            e2 = int(rows.edge[pair])
            Zf[k] = poly.ends[e1] if e2 == (e1 + 1) % len(poly.offsets) else poly.ends[e2]
    return Zf


def feasible_point(qp: WindowQP, guess: Iterable[int] = ()) -> tuple[Array, list[int]]:
    """U_0 of eq. 14 and the guessed rows active at it.

    Z^f is always reachable (Pu is invertible), so U_0 satisfies every row and the pins
    exactly, up to rounding.
    """
    seq, p, N = qp.seq, qp.n_pins, qp.seq.N
    chosen = select_guess(qp, guess)
    Zf = zmp_targets(qp, chosen)
    rhs = Zf[p:] - qp.Zs2[p:]
    if p:
        rhs -= seq.prediction.Pu[p:, :p] @ qp.pins
    free = seq.Pu_tail_inv(p) @ rhs  # (N - p, 2)
    U = np.empty(qp.n)
    U[:p], U[N:N + p] = qp.pins[:, 0], qp.pins[:, 1]
    U[p:N], U[N + p:] = free[:, 0], free[:, 1]
    return U, [r for _, first, pair in chosen for r in (first, pair) if r >= 0]
