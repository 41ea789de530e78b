"""Viability of a walk on fixed footsteps: the capture point and the region it must stay in.

The capture point (divergent component of motion) of a LIP state is xi = c + c_dot / omega,
omega = sqrt(g / h); it obeys xi_dot = omega (xi - z) whatever the ZMP z does, so the CoM
stays bounded exactly when

    xi(t) = integral_t^inf omega e^(-omega (s - t)) z(s) ds

for the ZMP path z(s) the robot will follow. With the footsteps and timings fixed (a1, a4)
and the ZMP inside the support polygon P(s) at every instant (eq. 5), the capture points
from which the robot can still be brought to rest are therefore the weighted Minkowski sum

    V(t) = sum_i w_i(t) P_i,   w_i(t) = e^(-omega (a_i - t)^+) - e^(-omega (b_i - t))

over the phases [a_i, b_i) still to come (the last one, at rest on the final stance, lasts
for ever; the weights sum to 1): the current polygon with the weight of the time left in it,
then each next support with the weight of its own interval. It is the viability kernel of the
LIP with the ZMP as input (Wieber, "Viability and predictive control for safe locomotion",
IROS 2008), exact, not a hull with a hand-tuned margin: a capture point outside V(t) cannot
be brought back by any ZMP the plan's feet allow (N-step capturability with the N steps
given, Koolen et al., IJRR 2012); one inside can. The only approximations are the model's:
the LIP, and a ZMP that can move as fast as needed (with a jerk input it is continuous, which
any ZMP path can be approached by). So no margin is added to V for approximations; the check
allows ``TOLERANCE`` = 1 mm outside it (the QP keeps the ZMP inside at its samples only, and
the walks the solvers absorb come within 1-3 mm of the boundary), and a node may require a
margin inside instead (a negative tolerance) for the tracking errors of a real robot.

A convex polygon's support function adds up under Minkowski sums, and the facets of V(t) have
the outward normals of the facets of its terms, so a capture point's margin (its distance to
the boundary of V when inside, minus its largest facet violation when outside) is

    min_u  sum_i w_i(t) h_{P_i}(u) - u . xi,    u over the edge normals of the P_i,

one small matrix product for all the states of a preview.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .footsteps import SupportSchedule
from .lip import Array
from .polygons import Polygon

HORIZON = 0.12  # [s] previewed states checked by default (see ``check_step``)
TOLERANCE = 1e-3  # [m] a capture point may be this far outside V(t) (the model's rounding)

# phases starting later than this many time constants 1/omega after the last instant checked
# weigh less than e^-25 ~ 1.4e-11 in total: their weight is given to the last phase kept
_TAIL = 25.0


def capture_point(state: Array, omega: float) -> Array:
    """xi = c + c_dot / omega of states (..., 3, 2) [position, velocity, acceleration] x
    [x, y]: (..., 2)."""
    s = np.asarray(state, dtype=float)
    return s[..., 0, :] + s[..., 1, :] / omega


def distance_to_polygon(polygon: Polygon, z: Array) -> Array | float:
    """Euclidean distance of point(s) z (..., 2) to the polygon (0 inside)."""
    z = np.asarray(z, dtype=float)
    inside = polygon.margin(z) >= 0.0
    a, b = polygon.vertices, polygon.ends  # edges a -> b
    d = b - a
    p = z[..., None, :] - a  # (..., p, 2)
    s = np.clip(np.einsum('...ij,ij->...i', p, d) / np.einsum('ij,ij->i', d, d), 0.0, 1.0)
    dist = np.linalg.norm(p - s[..., None] * d, axis=-1).min(axis=-1)
    return np.where(inside, 0.0, dist) if dist.ndim else (0.0 if inside else float(dist))


class CaptureRegion:
    """V(t) of a support schedule (see the module's docstring), evaluated for many (t, xi)
    at once. Cheap to make: the phases' support values are computed for the phases a check
    reaches, and cached."""

    def __init__(self, schedule: SupportSchedule, omega: float) -> None:
        self.schedule = schedule
        self.omega = float(omega)
        # the phases' bounds as arrays: building every phase (its polygon) would cost a long
        # plan 0.2 ms per phase (2 s for 5000 footsteps); the checks build those they reach
        self._a = schedule.starts
        self._b = schedule.ends
        self._memo: tuple | None = None  # the last span (see ``_span``)
        self._ab = np.stack((self._a, self._b))  # (2, phases), for ``reference``

    def _span(self, t_min: float, t_max: float) -> tuple[int, int]:
        """Phases [i0, i1) that weigh on V(t) for t in [t_min, t_max]. The last answer is
        kept with the intervals of t_min and of the cut it holds for: a control loop's next
        check is almost always in them (float comparisons instead of two searches)."""
        cut = t_max + _TAIL / self.omega
        memo = self._memo
        if memo is not None and memo[0] <= t_min < memo[1] and memo[2] <= cut < memo[3]:
            return memo[4]
        a = self._a
        n = len(a)
        j = int(np.searchsorted(a, t_min, side='right'))  # a[j - 1] <= t_min < a[j]
        c = int(np.searchsorted(a, cut, side='right'))  # a[c - 1] <= cut < a[c]
        i0 = max(j - 1, 0)
        span = (i0, min(max(i0 + 1, c), n))
        self._memo = (a[j - 1] if j > 1 else -math.inf, a[j] if j < n else math.inf,
                      a[c - 1] if c > 0 else -math.inf, a[c] if c < n else math.inf, span)
        return span

    @lru_cache(maxsize=8)  # noqa: B019 (a few spans per plan, lives with the region)
    def _supports(self, i0: int, i1: int) -> tuple[Array, Array]:
        """Outward unit normals u (q, 2) of every edge of phases i0..i1-1 (duplicates merged)
        and the support values h_{P_i}(u) (i1 - i0, q)."""
        phases = self.schedule.phases[i0:i1]
        u = -np.concatenate([p.polygon.normals for p in phases])
        u = np.unique(np.round(u, 12), axis=0)
        h = np.array([np.max(p.polygon.vertices @ u.T, axis=0) for p in phases])
        u.setflags(write=False)
        h.setflags(write=False)
        return u, h

    def prepare(self, t_min: float, t_max: float) -> None:
        """Make the support values a check over [t_min, t_max] reads (cached): a span of
        phases not met before costs about 0.1 ms of numpy, which a caller can spend off its
        control path."""
        self._supports(*self._span(t_min, t_max))

    def weights(self, t: Array, i0: int, i1: int) -> Array:
        """w_i(t) (k, i1 - i0) of phases i0..i1-1; the weight of the phases after i1 - 1 is
        added to the last one, so each row sums to 1."""
        t = np.asarray(t, dtype=float)
        # upper, lower (2, k, n) = e^(-omega (a - t)^+), e^(-omega (b - t)^+), in one array
        # (exponents <= 0, omega > 0: no overflow, whatever t)
        x = self._ab[:, None, i0:i1] - t[:, None]
        np.maximum(x, 0.0, out=x)
        x *= -self.omega
        np.exp(x, out=x)
        w = x[0] - x[1]  # 0 where b <= t (a <= b: both are 1)
        w[:, -1] = np.where(self._b[i1 - 1] > t, x[0, :, -1], 0.0)  # and all phases after it
        return w

    def reference(self, t: float) -> Array:
        """xi_ref(t) (2,): the capture point of the reference ZMP path, the ZMP at each
        phase's S_ref from t on, xi_ref(t) = integral_t^inf omega e^(-omega (s - t))
        z_ref(s) ds = sum_i w_i(t) S_ref,i (the DCM reference of DCM-based walking with the
        ZMP at the support centres). Each S_ref,i lies in P_i, so xi_ref(t) lies in V(t),
        and it moves continuously with t (the weights do): the terminal target of the QP's
        capture-point cost (qp.SequenceQP)."""
        # ``weights`` for one instant, its two exponentials in one call (every window's
        # target: half its cost; the same floats): the phase holding t starts at or before
        # it (weight 1 - e^-omega (b - t)), the later ones after it, and all end after it
        i0, i1 = self._span(t, t)
        x = self._ab[:, i0:i1] - t
        x[0, 0] = 0.0
        x *= -self.omega
        np.exp(x, out=x)  # upper, lower (k,): never above 1
        w = x[0] - x[1]
        w[-1] = x[0, -1]  # and all phases after it
        return w @ self.schedule.references[i0:i1]

    def margins(self, t: Array, xi: Array, span: tuple[float, float] | None = None) -> Array:
        """Signed margins [m] of capture points xi (k, 2) in V(t) (k,): the distance to the
        boundary when inside (>= 0), minus the largest facet violation when outside.
        ``span``: the phases read are those of [span[0], span[1]] (it must hold every t),
        by default of [min t, max t]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        xi = np.asarray(xi, dtype=float).reshape(-1, 2)
        if not (np.isfinite(t).all() and np.isfinite(xi).all()):
            return np.full(len(t), -math.inf)
        u, hv = self.support_values(t, span)
        return np.min(hv - xi @ u.T, axis=1)

    def support_values(self, t: Array, span: tuple[float, float] | None = None
                       ) -> tuple[Array, Array]:
        """(u, hv): the facet normals u (q, 2) and h_V(t_k)(u) (k, q) at finite times t (k,)
        (``span`` as in :meth:`margins`); margins are then min_u hv - xi . u."""
        if span is None:
            span = (float(t.min()), float(t.max()))
        i0, i1 = self._span(*span)
        u, h = self._supports(i0, i1)
        return u, self.weights(t, i0, i1) @ h

    def facets(self, t: float) -> tuple[Array, Array]:
        """V(t) as half-planes u . xi <= h: outward unit normals u (q, 2) and offsets (q,)
        (every edge direction of the phases that weigh on it: each is a facet of the sum)."""
        i0, i1 = self._span(t, t)
        u, h = self._supports(i0, i1)
        return u, self.weights(np.array([t]), i0, i1)[0] @ h

    def polygon(self, t: float) -> Array:
        """Vertices (counter-clockwise) of V(t), for plots and tests."""
        i0, i1 = self._span(t, t)
        w = self.weights(np.array([t]), i0, i1)[0]
        vertices = np.zeros((1, 2))
        for wi, p in zip(w, self.schedule.phases[i0:i1], strict=True):
            if wi > 0.0:  # Minkowski sum of convex polygons: sums of vertices, then the hull
                pts = (vertices[:, None, :] + wi * p.polygon.vertices[None]).reshape(-1, 2)
                vertices = pts[_hull(pts)]
        return vertices


def _hull(points: Array) -> Array:
    from scipy.spatial import ConvexHull

    return ConvexHull(points).vertices


@dataclass(frozen=True)
class ViabilityReport:
    """The check of one published reference (``check_step``)."""

    viable: bool
    margin: float  # [m] the worst capture-point margin in V(t) (>= 0: inside)
    time: float  # [s] absolute time of the worst one
    com_distance: float  # [m] the CoM's distance to the support polygon at the tick
    reason: str  # '' when viable, else what failed, where and when

    def __bool__(self) -> bool:
        return self.viable


def check_step(step, region: CaptureRegion, horizon: float = HORIZON,
               tolerance: float = TOLERANCE, com_limit: float = math.inf) -> ViabilityReport:
    """Is the reference of a ``ControlStep`` still followable on the plan's footsteps?

    The capture points of the state at the tick and of the previewed states up to
    ``horizon`` [s] ahead must lie in V(t), at most ``tolerance`` [m] outside (negative:
    a margin required inside), and the CoM at the tick at most ``com_limit`` [m] from the
    support polygon. Any non-finite value is not viable.

    The state's test is exact: outside V(t), no ZMP the feet allow brings the robot to rest.
    The previews are plans, made again at every tick; the paper's QP has no terminal
    constraint, so the end of its preview is not viable even on an unperturbed walk (from
    about 0.9 s ahead on the shipped configuration, ``test_viability``). Check what is
    published: the default ``HORIZON`` covers the node's preview points on the shipped
    configuration (8 samples, 0.12 s).

    Parameters
    ----------
    step : ControlStep
        The tick's outcome (state at ``step.t``, previews at ``step.times``).
    region : CaptureRegion
        Of the schedule ``step`` was computed on.
    """
    times = step.times
    later = np.flatnonzero((times > step.t + 1e-12) & (times <= step.t + horizon + 1e-12))
    t = np.concatenate(([step.t], times[later]))
    states = np.concatenate((step.state[None], step.states_at(later)))
    xi = capture_point(states, region.omega)
    m = region.margins(t, xi)
    k = int(np.argmin(m))
    worst, when = float(m[k]), float(t[k])
    com = step.state[0]
    support = region.schedule.phase_at(step.t)
    d = float(distance_to_polygon(support.polygon, com)) if np.all(np.isfinite(com)) else math.inf
    reasons = []
    if not worst >= -tolerance:
        what = 'the state at the tick' if k == 0 else f'the previewed state at t = {when:.3f} s'
        reasons.append(f'capture point of {what} is {-worst * 1e3:.1f} mm outside the region '
                       'the footsteps can still reach' if worst < 0 else
                       f'capture point of {what} is only {worst * 1e3:.1f} mm inside the region '
                       f'the footsteps can still reach (required {-tolerance * 1e3:.1f} mm)')
    if not d <= com_limit:
        reasons.append(f'CoM {d:.3f} m from the support polygon {support.label} (limit '
                       f'{com_limit:.3f} m)')
    return ViabilityReport(viable=not reasons, margin=worst, time=when, com_distance=d,
                           reason='; '.join(reasons))
