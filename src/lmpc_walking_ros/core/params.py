"""Parameters of the walking pattern generator, as frozen dataclasses with units.

Defaults are the HRP-2 values of Dimitrov et al. (ICRA 2008), Sec. III-A and III-E.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from .errors import InputError


@dataclass(frozen=True)
class LipParams:
    """Linear inverted pendulum (eq. 1)."""

    com_height: float = 0.814  # h [m], HRP-2
    gravity: float = 9.81  # g [m/s^2]

    @property
    def zeta(self) -> float:
        """h / g [s^2], the factor of the CoM acceleration in the ZMP (eq. 1)."""
        return self.com_height / self.gravity

    @property
    def omega(self) -> float:
        """Natural frequency sqrt(g / h) [1/s]."""
        return math.sqrt(self.gravity / self.com_height)


@dataclass(frozen=True)
class CostWeights:
    """Weights of the objective (eq. 11)."""

    jerk_weight: float = 1.0  # weight of |U|^2
    alpha: float = 10.0  # weight of |S_dot|^2 (CoM velocity), paper: 10
    beta: float = 2.0  # weight of |S - S_ref|^2 (CoM to reference), paper: 2
    # each sample's terms weighted by its interval / T_1, so that the sums of eq. 11 stand
    # for the same integral whatever the sampling (no effect with constant T_k)
    time_weighted: bool = True
    # Gamma [s]: weight of the terminal capture-point cost (an extension of eq. 11, qp.py),
    # (Gamma / T_1) / 2 |xi_N - xi_ref|^2 per axis: xi_N = c_N + c_dot_N / omega the capture
    # point (divergent component of motion) of the last previewed state, xi_ref the capture
    # point of the reference ZMP path at t_N (viability.CaptureRegion.reference); scaled by
    # 1 / T_1 like the sums of eq. 11 and counted once whatever N, T_p and the sequence;
    # 0: the paper's QP exactly (config/hrp2.yaml ships a value, docs/safety.md)
    capture_weight: float = 0.0


@dataclass(frozen=True)
class FootGeometry:
    """Rectangular sole, centred on the footstep pose.

    HRP-2 sole: 0.2172 m long, 0.138 m wide, the values JRL's MPC walking generators use for
    HRP-2 (mpc-walkgen test set-up: soleWidth 0.2172 along x, soleHeight 0.138 along y).
    """

    foot_length: float = 0.2172  # along the sole's x axis [m]
    foot_width: float = 0.138  # along the sole's y axis [m]


@dataclass(frozen=True)
class GaitTiming:
    """Support-phase durations (assumption a4)."""

    single_support_duration: float = 0.7  # T_s [s]
    double_support_duration: float = 0.1  # T_d [s]

    @property
    def step_period(self) -> float:
        """Time between two touchdowns [s]."""
        return self.single_support_duration + self.double_support_duration


@dataclass(frozen=True)
class PreviewParams:
    """Preview window and its sampling (Sec. III-A, III-E)."""

    preview_duration: float = 1.5  # T_p [s]
    sampling_period: float = 0.02  # T_k of the constant scheme, and T_1 of every scheme [s]
    sampling_scheme: str = 'constant'  # 'constant' or 'variable' (Sec. III-E-2)
    variable_intervals: tuple[float, ...] = (0.02, 0.04, 0.06)  # set of T_k [s]
    variable_horizon: int = 32  # N of the variable scheme (paper: 32, 64 variables)
    sub_intervals: int = 1  # the first interval split into this many (Sec. III-E-1)

    @property
    def constant_horizon(self) -> int:
        """N of the constant scheme."""
        return round(self.preview_duration / self.sampling_period)


@dataclass(frozen=True)
class WalkingParams:
    """Everything the numerical core needs, passed explicitly."""

    lip: LipParams = field(default_factory=LipParams)
    weights: CostWeights = field(default_factory=CostWeights)
    foot: FootGeometry = field(default_factory=FootGeometry)
    timing: GaitTiming = field(default_factory=GaitTiming)
    preview: PreviewParams = field(default_factory=PreviewParams)

    def __post_init__(self) -> None:
        validate(self)

    def with_values(self, **flat: Any) -> WalkingParams:
        """A copy with some flat values changed, e.g. ``with_values(alpha=5.0)``."""
        groups: dict[str, dict[str, Any]] = {}
        for name, value in flat.items():
            group = _FLAT_INDEX.get(name)
            if group is None:
                raise InputError(f'unknown walking parameter {name!r}')
            groups.setdefault(group, {})[name] = value
        changed = {g: replace(getattr(self, g), **v) for g, v in groups.items()}
        return replace(self, **changed)

    def flat(self) -> dict[str, Any]:
        """All values by their flat name (the ROS parameter names)."""
        return {f.name: getattr(getattr(self, g), f.name)
                for g in _GROUPS for f in fields(getattr(self, g))}


_GROUPS = ('lip', 'weights', 'foot', 'timing', 'preview')
_FLAT_INDEX = {f.name: g for g, cls in zip(_GROUPS, (LipParams, CostWeights, FootGeometry,
                                                     GaitTiming, PreviewParams), strict=True)
               for f in fields(cls)}

# (low, high) for every bounded value; the ROS node puts the same ranges in its descriptors.
RANGES: dict[str, tuple[float, float]] = {
    'com_height': (0.1, 3.0),
    'gravity': (1.0, 30.0),
    'jerk_weight': (1e-6, 1e6),
    'alpha': (0.0, 1e6),
    'beta': (0.0, 1e6),
    'capture_weight': (0.0, 100.0),
    'foot_length': (0.02, 1.0),
    'foot_width': (0.02, 1.0),
    'single_support_duration': (0.05, 10.0),
    'double_support_duration': (0.005, 10.0),
    'preview_duration': (0.2, 5.0),
    'sampling_period': (0.001, 0.2),
    'sub_intervals': (1, 10),
    'variable_horizon': (2, 400),
}


def validate(params: WalkingParams) -> None:
    """Check ranges and cross-field consistency; raise InputError naming the value."""
    for name, value in params.flat().items():
        if name in RANGES:
            low, high = RANGES[name]
            if not (isinstance(value, (int, float)) and math.isfinite(value)
                    and low <= value <= high):
                raise InputError(f'{name} = {value!r} is outside [{low}, {high}]')
    pv = params.preview
    if pv.sampling_scheme not in ('constant', 'variable'):
        raise InputError(f'sampling_scheme = {pv.sampling_scheme!r}, expected "constant" or '
                         '"variable"')
    n = pv.preview_duration / pv.sampling_period
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise InputError(f'preview_duration {pv.preview_duration} s is not a multiple of '
                         f'sampling_period {pv.sampling_period} s')
    if round(n) > 400:
        raise InputError(f'preview of {round(n)} samples is too large (at most 400)')
    if not pv.variable_intervals or any(not (0.0 < t <= 1.0) for t in pv.variable_intervals):
        raise InputError(f'variable_intervals = {pv.variable_intervals!r} must be in (0, 1] s')
    if min(pv.variable_intervals) != pv.sampling_period:
        raise InputError('the smallest of variable_intervals must equal sampling_period '
                         f'({min(pv.variable_intervals)} != {pv.sampling_period})')
