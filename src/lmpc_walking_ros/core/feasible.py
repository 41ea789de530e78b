"""A cheap feasible initial point (Sec. III-D, eq. 14).

    U_0 = Pu_bar^-1 (Z^f - Ps_bar [x_hat; y_hat])

with Z^f inside every polygon: the polygon's centre, or on a guessed edge (its midpoint), or
at the vertex two adjacent guessed edges share, so the guessed rows are active at U_0. Since
Pu is lower-triangular and invertible, any Z^f is reached exactly; with pinned jerks
(eq. 16c) only the samples after them are free, through inv(Pu[p:, p:]).

``shifted_feasible``: the previous plan's jerks on this window, made feasible the same way,
the start of a capped solve and the controller's fallback (anytime safety, issue 11).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .constraints import WindowConstraints
from .lip import Array
from .qp import WindowQP


def _by_sample(qp: WindowQP, rows: Iterable[int]) -> dict[int, list[int]]:
    sample = qp.rows.sample
    out: dict[int, list[int]] = {}
    for r in sorted(set(rows)):
        out.setdefault(int(sample[r]), []).append(r)
    return out


def select_guess(qp: WindowQP, guess: Iterable[int]) -> list[int]:
    """The guessed rows that can be active together: per sample one row, or two rows on
    adjacent edges (a vertex); the first ones are kept."""
    return select_rows(qp.rows, guess)


def select_rows(rows: WindowConstraints, guess: Iterable[int]) -> list[int]:
    """``select_guess`` on a window's rows (what it reads of the QP)."""
    guess = sorted(set(guess))
    samples = rows.sample.take(guess).tolist()
    if len(set(samples)) == len(guess):  # one row per sample
        return guess
    edges = rows.edge.take(guess).tolist()
    phases = rows.phases  # (the edge count read only for a sample with two rows)
    kept: list[int] = []
    first_at: dict[int, tuple[int, int]] = {}  # sample -> (row, edge) kept first
    paired: set[int] = set()
    for r, k, e1 in zip(guess, samples, edges, strict=True):
        if k not in first_at:
            first_at[k] = (r, e1)
            kept.append(r)
        elif k not in paired:
            e0, p = first_at[k][1], len(phases[k].polygon.offsets)
            if e1 in ((e0 + 1) % p, (e0 - 1) % p):
                kept.append(r)
                paired.add(k)
    return kept


def zmp_targets(qp: WindowQP, kept: Iterable[int]) -> Array:
    """Z^f (N, 2): the centre of every polygon, moved onto the kept guessed edge (its
    midpoint) or onto the vertex two kept edges share (see ``select_guess``)."""
    rows = qp.rows
    Zf = rows.centres.copy()
    for k, rs in _by_sample(qp, kept).items():
        poly = rows.phases[k].polygon
        e1 = int(rows.edge[rs[0]])
        if len(rs) == 1:
            Zf[k] = poly.midpoints[e1]
        else:  # the vertex the two edges share: the end of the earlier edge
            e2 = int(rows.edge[rs[1]])
            Zf[k] = poly.ends[e1] if e2 == (e1 + 1) % len(poly.offsets) else poly.ends[e2]
    return Zf


def feasible_point(qp: WindowQP, guess: Iterable[int] = ()) -> tuple[Array, list[int]]:
    """U_0 of eq. 14 and the guessed rows active at it.

    Z^f is always reachable (Pu is invertible), so U_0 satisfies every row and the pins
    exactly, up to rounding.
    """
    kept = select_guess(qp, guess)
    return reach(qp, zmp_targets(qp, kept)), kept


def into_polygons(qp: WindowQP, Z: Array) -> Array:
    """Z (N, 2) with every sample's point moved towards its polygon's centre until inside
    (unchanged where it already is)."""
    rows = qp.rows
    out = np.array(Z, dtype=float)
    c = rows.centres
    d = out - c  # from the centre
    k = rows.sample
    nd = np.einsum('ij,ij->i', rows.normals, d.take(k, 0))  # n . (z - c), < 0 towards out
    room = np.einsum('ij,ij->i', rows.normals, c.take(k, 0)) + rows.e  # > 0: centre inside
    with np.errstate(divide='ignore', invalid='ignore'):
        s = np.where(nd < 0.0, room / -nd, np.inf)
    scale = np.ones(len(out))
    np.minimum.at(scale, k, s)
    return c + np.minimum(scale, 1.0)[:, None] * d


def reach(qp: WindowQP, Z: Array) -> Array:
    """U (2N,) whose ZMP is Z (N, 2) at the samples after the pins (eq. 14, pins kept)."""
    seq, p, N = qp.seq, qp.n_pins, qp.seq.N
    if p:  # Pu[p:, p:] U_free = Z - Ps x_hat - Pu[p:, :p] U_pinned
        rhs = Z[p:] - qp.Zs2[p:] - seq.prediction.Pu[p:, :p] @ qp.pins
        free = seq.Pu_tail_inv(p) @ rhs
    else:  # eq. 14 as printed, with Pu^-1 and Pu^-1 Ps precomputed
        free = seq.Pu_inv @ Z - seq.Pu_inv_Ps @ qp.state
    U = np.empty(qp.n)
    U[:p], U[N:N + p] = qp.pins[:, 0], qp.pins[:, 1]
    U[p:N], U[N + p:] = free[:, 0], free[:, 1]
    return U


def shifted_feasible(qp: WindowQP, U: Array, tight_tol: float = 1e-9) -> tuple[Array, Array]:
    """The previous plan's jerks ``U`` (2N,), shifted to this window (``warm.shift_jerks``)
    and applied from its state, made feasible: where their ZMP leaves a sample's polygon,
    that sample's ZMP is moved inside (``into_polygons``) and the jerks are re-derived from
    there on (eq. 14, ``reach``), so the point keeps the shifted plan's ZMP wherever it was
    feasible, and its jerks up to the first sample that was not. The pins are imposed.

    Returns the point and the rows tight at it (within ``tight_tol`` [m]: the edges the
    moved samples now sit on, and those the shifted plan already touched), a working set a
    primal active-set method can start from.
    """
    U = np.array(U, dtype=float)
    if qp.n_pins:
        U[qp.pinned_vars] = qp.b_eq
    c = qp.constraint_values(U)
    if qp.m and float(c.min()) < 0.0:
        U = reach(qp, into_polygons(qp, np.stack(qp.zmp(U), axis=1)))  # inside: unchanged
        c = qp.constraint_values(U)
    return U, np.flatnonzero(c <= tight_tol)
