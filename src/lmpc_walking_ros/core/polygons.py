"""Support polygons as half-planes E_k z + e_k >= 0 (eq. 5).

Every vertex carries an id (footstep index, corner index) and every edge the pair of its
vertex ids, so that a constraint keeps its identity from one preview window to the next.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy.spatial import ConvexHull

from .lip import Array
from .params import FootGeometry

VertexId = tuple[int, int]  # (footstep index, corner index)


class EdgeId(int):
    """The pair of vertex ids of an edge, ((footstep, corner), (footstep, corner)), read as
    a pair (``edge[0]``, ``edge[1]``, unpacking) and hashed and compared as one int: row keys
    (constraints.RowKey) are hashed many times per window, and a nested tuple's hash is
    recomputed at each (an int's is not)."""

    __slots__ = ()

    def __new__(cls, start: VertexId, end: VertexId) -> EdgeId:
        return super().__new__(cls, (_vertex_code(start) << 32) | _vertex_code(end))

    def __getitem__(self, i: int) -> VertexId:
        code = (int(self) >> 32, int(self) & 0xFFFFFFFF)[i]  # IndexError past 1
        return (code >> 8, code & 0xFF)

    def __len__(self) -> int:
        return 2

    def __repr__(self) -> str:
        return repr((self[0], self[1]))


def _vertex_code(v: VertexId) -> int:
    footstep, corner = v
    if not (0 <= footstep < 1 << 23 and 0 <= corner < 1 << 8):
        raise ValueError(f'vertex id {v} out of range for an edge id')
    return footstep << 8 | corner


@dataclass(frozen=True, eq=False)
class Polygon:
    """A convex polygon, vertices counter-clockwise, with inward unit edge normals.

    Edge i goes from vertex i to vertex i+1; ``normals[i] @ z + offsets[i]`` is the signed
    distance of z to that edge's line, positive inside (eq. 5 with unit-norm rows of E_k).
    """

    vertices: Array  # (p, 2)
    vertex_ids: tuple[VertexId, ...]
    normals: Array  # (p, 2)
    offsets: Array  # (p,)

    @classmethod
    def from_vertices(cls, vertices: Array, vertex_ids: tuple[VertexId, ...]) -> Polygon:
        v = np.asarray(vertices, dtype=float)
        d = np.roll(v, -1, axis=0) - v
        n = np.stack([-d[:, 1], d[:, 0]], axis=1)  # left of a CCW edge is inside
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        e = -np.einsum('ij,ij->i', n, v)
        for a in (v, n, e):
            a.setflags(write=False)
        return cls(vertices=v, vertex_ids=tuple(vertex_ids), normals=n, offsets=e)

    @cached_property
    def edge_ids(self) -> tuple[EdgeId, ...]:
        ids = self.vertex_ids
        return tuple(EdgeId(ids[i], ids[(i + 1) % len(ids)]) for i in range(len(ids)))

    @cached_property
    def centroid(self) -> Array:
        return self.vertices.mean(axis=0)

    @cached_property
    def midpoints(self) -> Array:
        """(p, 2): the middle of each edge."""
        return (self.vertices + self.ends) / 2.0

    @cached_property
    def ends(self) -> Array:
        """(p, 2): the end vertex of each edge (edge i runs from vertex i to i + 1)."""
        return np.roll(self.vertices, -1, axis=0)

    def margin(self, z: Array) -> Array | float:
        """Smallest signed distance of point(s) z (..., 2) to the edges; >= 0 inside."""
        return np.minimum.reduce(np.asarray(z) @ self.normals.T + self.offsets, axis=-1)

    def contains(self, z: Array, tol: float = 0.0) -> bool | Array:
        return self.margin(z) >= -tol


def foot_corners(x: float, y: float, yaw: float, foot: FootGeometry,
                 inset: float = 0.0) -> Array:
    """The sole's corners, counter-clockwise: front-right, front-left, back-left, back-right
    (``inset``: of the sole shrunk by that much on every side, the ZMP's of ``zmp_margin``)."""
    hl, hw = foot.foot_length / 2.0 - inset, foot.foot_width / 2.0 - inset
    local = np.array([[hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]])
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    return local @ R.T + np.array([x, y])


# Polygons made, by their footsteps' indices and corners (a Polygon is immutable): a plan
# replanned at every tick (a planner in a loop) keeps most of its footsteps, and each new
# plan's support schedule would otherwise make every phase's polygon again (a convex hull
# about 0.1 ms: about 2 ms a plan on the default walk)
MADE_POLYGONS = 512


def foot_polygon(index: int, corners: Array) -> Polygon:
    """The rotated sole rectangle of footstep ``index`` (4 edges)."""
    return _foot_polygon(index, np.ascontiguousarray(corners, dtype=float).tobytes())


def hull_polygon(feet: dict[int, Array]) -> Polygon:
    """Convex hull of several soles (double support: about 6 edges, up to 8 when rotated)."""
    return _hull_polygon(tuple((i, np.ascontiguousarray(c, dtype=float).tobytes())
                               for i, c in feet.items()))


@lru_cache(maxsize=MADE_POLYGONS)
def _foot_polygon(index: int, corners: bytes) -> Polygon:
    return Polygon.from_vertices(np.frombuffer(corners).reshape(4, 2),
                                 tuple((index, c) for c in range(4)))


@lru_cache(maxsize=MADE_POLYGONS)
def _hull_polygon(feet: tuple[tuple[int, bytes], ...]) -> Polygon:
    soles = [np.frombuffer(corners).reshape(-1, 2) for _, corners in feet]
    ids = [(i, c) for (i, _), sole in zip(feet, soles, strict=True) for c in range(len(sole))]
    points = np.concatenate(soles, axis=0)
    hull = ConvexHull(points)  # 2-D: vertices come counter-clockwise
    order = hull.vertices
    return Polygon.from_vertices(points[order], tuple(ids[k] for k in order))
