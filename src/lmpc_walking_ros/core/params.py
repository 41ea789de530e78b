"""Parameters of the walking pattern generator, as frozen dataclasses with units, and the
one declaration of each (:class:`ParamSpec`: meaning, range, unit, whether a change rebuilds
the engine) that the range checks here and the loop's parameter table (``loop/settings.py``:
the ROS descriptors and docs/interface.md) are made from.

Defaults are the HRP-2 values of Dimitrov et al. (ICRA 2008), Sec. III-A and III-E.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from .errors import InputError


@dataclass(frozen=True)
class ParamSpec:
    """What users are told of a core parameter (``ros2 param describe``, docs/interface.md)."""

    description: str  # one line; the unit, if any, in brackets where the sentence names it
    low: float | None = None  # the range [low, high] (None: no numeric range)
    high: float | None = None
    unit: str = ''  # of the value and its range ('' for none)
    rebuild: bool = True  # a change alters the QP, rebuilt off the loop (every core one does)
    choices: str = ''  # the allowed strings, in words

    def __post_init__(self) -> None:
        if self.unit and f'[{self.unit}]' not in self.description:
            raise ValueError(f'the description {self.description!r} does not name its unit '
                             f'[{self.unit}]')


def _param(default: Any, description: str, low: float | None = None,
           high: float | None = None, *, unit: str = '', choices: str = '') -> Any:
    """A field with its :class:`ParamSpec` (read back by :data:`PARAM_SPECS`)."""
    spec = ParamSpec(description, low, high, unit, choices=choices)
    return field(default=default, metadata={'spec': spec})


@dataclass(frozen=True)
class LipParams:
    """Linear inverted pendulum (eq. 1)."""

    com_height: float = _param(0.814, 'CoM height h [m] of the LIP (eq. 1)', 0.1, 3.0,
                               unit='m')  # HRP-2
    gravity: float = _param(9.81, 'gravity g [m/s^2] (eq. 1)', 1.0, 30.0, unit='m/s^2')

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

    jerk_weight: float = _param(1.0, 'weight of |U|^2 in the objective (eq. 11)', 1e-6, 1e6)
    alpha: float = _param(10.0, 'alpha: weight of the CoM velocity |S_dot|^2 (eq. 11)', 0.0,
                          1e6)  # paper: 10
    beta: float = _param(2.0, 'beta: weight of the CoM-to-reference distance (eq. 11)', 0.0,
                         1e6)  # paper: 2
    # an extension of eq. 11 (qp.py): xi_N the capture point (divergent component of motion)
    # of the last previewed state, xi_ref that of the reference ZMP path at t_N
    # (viability.CaptureRegion.reference); scaled by 1 / T_1 like the sums of eq. 11 and
    # counted once whatever N, T_p and the sequence (config/hrp2.yaml ships a value)
    capture_weight: float = _param(
        0.0, 'Gamma [s]: weight of the terminal capture-point cost (Gamma / T_1) / 2 |xi_N - '
        'xi_ref|^2 on the capture point xi = c + c_dot / omega of the last previewed state, '
        "added to eq. 11 (docs/safety.md); 0: the paper's QP", 0.0, 100.0, unit='s')
    # the sums of eq. 11 then stand for the same integral whatever the sampling
    time_weighted: bool = _param(True, "weight each sample's terms by T_k / T_1 (the same "
                                 'integral for any sampling; no effect with constant T_k)')


@dataclass(frozen=True)
class FootGeometry:
    """Rectangular sole, centred on the footstep pose.

    HRP-2 sole: 0.2172 m long, 0.138 m wide, the values JRL's MPC walking generators use for
    HRP-2 (mpc-walkgen test set-up: soleWidth 0.2172 along x, soleHeight 0.138 along y).
    """

    foot_length: float = _param(0.2172, 'sole length along the foot x axis [m]', 0.02, 1.0,
                                unit='m')
    foot_width: float = _param(0.138, 'sole width along the foot y axis [m]', 0.02, 1.0,
                               unit='m')
    # the QP's support polygons are the soles shrunk by it (a hull of shrunk soles lies at
    # least this far inside the hull of the soles); viability is judged on the real soles
    zmp_margin: float = _param(
        0.0, 'how far [m] inside every sole and double-support hull the ZMP reference is '
        "kept (room for the robot's stabiliser and estimator); 0: the paper's constraints "
        '(eq. 5)', 0.0, 0.05, unit='m')


@dataclass(frozen=True)
class GaitTiming:
    """Support-phase durations (assumption a4)."""

    single_support_duration: float = _param(
        0.7, 'T_s [s], used by the variable sampling pattern', 0.05, 10.0, unit='s')
    double_support_duration: float = _param(
        0.1, 'T_d [s]: double support from each touchdown t_i to t_i + T_d', 0.005, 10.0,
        unit='s')

    @property
    def step_period(self) -> float:
        """Time between two touchdowns [s]."""
        return self.single_support_duration + self.double_support_duration


@dataclass(frozen=True)
class PreviewParams:
    """Preview window and its sampling (Sec. III-A, III-E)."""

    preview_duration: float = _param(1.5, 'T_p [s], a multiple of sampling_period', 0.2, 5.0,
                                     unit='s')
    sampling_period: float = _param(
        0.02, 'T_1 [s]: the constant T_k, the first interval of every sequence', 0.001, 0.2,
        unit='s')
    sampling_scheme: str = _param(
        'constant', 'sampling of the preview: constant or variable (Sec. III-E-2)',
        choices='one of: constant, variable')
    variable_intervals: tuple[float, ...] = _param(
        (0.02, 0.04, 0.06), 'allowed T_k of the variable scheme [s]; the smallest equals '
        'sampling_period', unit='s')
    variable_horizon: int = _param(32, 'N of the variable scheme (paper: 32 samples)', 2,
                                   400)  # 64 variables
    sub_intervals: int = _param(1, 'the first interval split into this many control periods '
                                '(Sec. III-E-1)', 1, 10)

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
_CLASSES = (LipParams, CostWeights, FootGeometry, GaitTiming, PreviewParams)
_FLAT_INDEX = {f.name: g for g, cls in zip(_GROUPS, _CLASSES, strict=True)
               for f in fields(cls)}

# every core parameter by its flat name (the ROS parameter name), in the order of flat()
PARAM_SPECS: dict[str, ParamSpec] = {f.name: f.metadata['spec'] for cls in _CLASSES
                                     for f in fields(cls)}
# (low, high) for every bounded value (the loop's descriptors take them from PARAM_SPECS too)
RANGES: dict[str, tuple[float, float]] = {
    name: (s.low, s.high) for name, s in PARAM_SPECS.items()
    if s.low is not None and s.high is not None}


def validate(params: WalkingParams) -> None:
    """Check ranges and cross-field consistency; raise InputError naming the value."""
    for name, value in params.flat().items():
        if name in RANGES:
            low, high = RANGES[name]
            if not (isinstance(value, (int, float)) and math.isfinite(value)
                    and low <= value <= high):
                raise InputError(f'{name} = {value!r} is outside [{low}, {high}]')
    foot = params.foot
    if not foot.zmp_margin < 0.5 * min(foot.foot_length, foot.foot_width) - 0.005:
        raise InputError(f'zmp_margin = {foot.zmp_margin!r} m leaves less than 1 cm of the '
                         f'{foot.foot_length:g} x {foot.foot_width:g} m sole to the ZMP')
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
