"""The walking loop's settings: ONE table of parameters (Python type, range, description,
whether a change rebuilds the QP, read-only, choices) and ONE frozen, typed :class:`Settings`
built from a full name -> value mapping and checked as a whole (the role generate_parameter_
library's ``Params`` plays in C++ nodes). ROS-free: ``ros/parameters.py`` turns the table into
``ParameterDescriptor``s.

The table is :data:`SPECS`: the core's walking parameters (made from their one declaration,
``core.params.PARAM_SPECS``), ``control_period`` (derived; kept for parameter files that set
it), then the fields of :class:`Settings` in their order, each declared with :func:`_setting`.

Defaults come from ``config/hrp2.yaml`` (the file ``--params-file`` loads too), so that editing
the YAML changes the node's defaults; a key missing from the file falls back to the core's
dataclass default or to the field default of :class:`Settings`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from ..core.config import default_params_file, read_ros_parameters
from ..core.errors import InputError
from ..core.footsteps import FootstepPlan, validate_plan
from ..core.kinematics import KinematicLimits
from ..core.params import PARAM_SPECS, ParamSpec, WalkingParams
from ..core.sampling import check_scheme
from ..core.solvers import SOLVERS


@dataclass(frozen=True)
class Spec:
    """One parameter: type, range, description, and whether a change rebuilds the QP."""

    type: type  # float, int, str, bool, or list (of floats)
    description: str
    low: float | None = None
    high: float | None = None
    rebuild: bool = False  # a change alters the QP (or the solver): rebuilt off the loop
    read_only: bool = False
    choices: str = ''  # the allowed strings, in words
    unit: str = ''  # of the value and its range ('' for none, or not declared)


def _setting(default: Any, description: str, low: float | None = None,
             high: float | None = None, *, rebuild: bool = False, read_only: bool = False,
             choices: str = '') -> Any:
    """A field of :class:`Settings` with its parameter's spec (the field default is the
    node's built-in default, used when the parameters file lacks the key)."""
    spec = Spec(type(default), description, low, high, rebuild, read_only, choices)
    return field(default=default, metadata={'spec': spec})


def _walking_spec(default: Any, spec: ParamSpec) -> Spec:
    """The table's spec of a core parameter from its declaration (its type the default's; a
    tuple is a list of floats)."""
    kind = list if isinstance(default, tuple) else type(default)
    return Spec(kind, spec.description, spec.low, spec.high, spec.rebuild, choices=spec.choices,
                unit=spec.unit)


# the core's walking parameters (core/params.py), in the order of WalkingParams.flat()
WALKING_SPECS: dict[str, Spec] = {name: _walking_spec(value, PARAM_SPECS[name])
                                  for name, value in WalkingParams().flat().items()}

# derived, sampling_period / sub_intervals; a parameters file may still set it (checked)
CONTROL_PERIOD = Spec(float, 'time between two ticks [s]: derived, sampling_period / '
                      'sub_intervals; 0 leaves it derived, another value must equal it (for '
                      'parameter files that set it)', 0.0, 0.2)


@dataclass(frozen=True)
class Settings:
    """Every parameter of the walking loop, typed and consistent (checked when built).

    ``walking`` holds the core's parameters; the other fields are the loop's own. A change of
    a field whose spec says ``rebuild`` takes effect when the engine built from it is swapped
    in; the others at once.
    """

    walking: WalkingParams = field(default_factory=WalkingParams)
    solver: str = _setting(
        'active-set', "QP backend (core.solvers registry): active-set (the paper's primal "
        'active-set, hot-started) or proxsuite', rebuild=True,
        choices='a name in core.solvers.SOLVERS')
    solver_tolerance: float = _setting(
        1e-9, 'tolerance of the backend (core.solvers.SolverOptions): active-set primal [m] '
        'and dual (relative), proxsuite residuals and duality gap', 1e-12, 1e-3, rebuild=True)
    solver_max_iterations: int = _setting(1000, 'iteration cap of the backend', 1, 100000,
                                          rebuild=True)
    time_budget: float = _setting(
        0.0, 'compute budget of one solve [s]; 0 means control_period. The active-set solver '
        'stops there with a feasible iterate; a solve over budget is counted and reported '
        '(WARN)', 0.0, 1.0, rebuild=True)
    state_feedback: bool = _setting(True, "close the loop on com_state; false: open loop on "
                                    "the node's own model")
    state_timeout: float = _setting(0.05, 'a com_state older than this [s] is stale: open '
                                    'loop with a WARN', 0.001, 10.0)
    measured_acceleration: bool = _setting(
        False, "use com_state's acceleration as it is; false: the model's (the ZMP the robot "
        "was sent, which its stabiliser realises): an estimator's acceleration is its ZMP's "
        "offset times g / h, too noisy for a ZMP reference (0.3 m/s^2 is 25 mm), and many "
        'send none')
    # ---- how much of the measured state is trusted (core/estimation.py, docs/safety.md) ----
    state_filter: bool = _setting(
        True, 'start each window from a Kalman estimate of the CoM position and velocity: '
        'the model (the references the robot was sent) corrected by com_state as far as its '
        'noise warrants, a departure beyond state_gate taken at once; false: com_state as '
        'it is')
    state_noise_position: float = _setting(
        0.003, "the estimator's noise on the CoM position (a standard deviation) [m]", 1e-6,
        1.0)
    state_noise_velocity: float = _setting(
        0.02, "the estimator's noise on the CoM velocity [m/s]", 1e-6, 10.0)
    state_disturbance: float = _setting(
        0.05, "how far the robot's CoM acceleration departs from the model's, a white noise's "
        "standard deviation [m/s^2] (its ZMP tracking error times g / h; larger: com_state "
        'followed faster, less smoothed)', 1e-4, 1e3)
    state_gate: float = _setting(
        5.0, 'a com_state further than this many standard deviations from the model is taken '
        'as it is (a push), not smoothed', 1.0, 1e3)
    world_frame: str = _setting('world', 'frame of the plan, the state and every output; '
                                'inputs in another (non-empty) frame are refused')
    com_joint_name: str = _setting('com', 'joint name of the CoM in com_reference and in '
                                   'com_state (a com_state naming another joint is refused; '
                                   'empty joint_names are taken)')
    reference_preview_points: int = _setting(8, 'previewed points after point 0 in '
                                             'com_reference', 0, 400)
    plan_position_tolerance: float = _setting(
        0.01, 'a new plan must place the footsteps on the ground within this distance [m] of '
        'the current ones', 1e-6, 0.5)
    plan_yaw_tolerance: float = _setting(0.05, 'same, for their yaw [rad]', 1e-6, math.pi)
    visualization_rate: float = _setting(5.0, 'rate [Hz] of preview/* and support_polygons; 0 '
                                         'turns them off', 0.0, 100.0)
    diagnostics_rate: float = _setting(1.0, 'rate [Hz] of /diagnostics', 0.1, 100.0)
    autostart: bool = _setting(True, 'configure and activate at start (no lifecycle manager '
                               'needed)', read_only=True)
    # -- the feet (foot_references, support_state) ------------------------------------------
    publish_feet: bool = _setting(True, 'publish foot_references and support_state every tick')
    step_height: float = _setting(0.05, 'apex of a swing foot above the ground [m]; a change '
                                  'applies from the next swing on, without a jump', 0.0, 0.5)
    left_foot_frame: str = _setting('left_foot', 'joint name of the left foot in '
                                    'foot_references (the frame of its sole centre)')
    right_foot_frame: str = _setting('right_foot', 'the same, of the right foot')

    # ---- safety (issue 7): kinematic limits, input plausibility, viability, joining ----
    max_step_length: float = _setting(
        0.4, "largest |forward offset| of a footstep in the previous one's frame [m]; a plan "
        'beyond it is refused', 0.01, 2.0)
    max_step_width: float = _setting(
        0.4, "largest |lateral offset| of a footstep in the previous one's frame [m]", 0.01,
        2.0)
    max_step_yaw: float = _setting(0.6, 'largest yaw change between consecutive footsteps '
                                   '[rad]', 0.0, math.pi)
    com_height_tolerance: float = _setting(
        0.1, 'a com_state whose CoM height is further than this from com_height [m] is '
        'refused (the LIP holds the CoM at com_height)', 0.001, 10.0)
    max_com_distance: float = _setting(
        0.25, 'largest distance [m] of the CoM from the support polygon: a com_state further '
        'away is refused, a reference further away is not published (hold)', 0.01, 5.0)
    viability_tolerance: float = _setting(
        0.001, 'how far [m] the capture point of a published reference (and of its previewed '
        "points) may lie outside the region the footsteps can still reach (the model's "
        "rounding); negative: a margin required inside (the robot's tracking error)", -0.2,
        0.2)
    resume_margin: float = _setting(
        0.01, 'how far [m] inside that region the capture points of the measured state and of '
        "the window's references must lie for the loop to leave a hold (a hysteresis over "
        'viability_tolerance: a state that only just passes does not resume to hold again a '
        'tick later)', 0.0, 0.2)
    resume_delay: float = _setting(
        0.1, 'how long [s] the measured state must have passed the resume check at every '
        'window start before the loop leaves a hold (no flapping on a noisy state)', 0.0,
        10.0)
    retime_late_plans: bool = _setting(
        False, 'a plan that starts in the past while no plan is walked (the first one, or in '
        'hold) is shifted to start now instead of refused')
    # ---- real-time set-up of the control thread and the process (loop/realtime.py,
    # docs/realtime.md): applied by the control thread at its next tick after activate or a
    # change; a setting the system does not permit is refused with a WARN, never an error ----
    realtime_priority: int = _setting(
        0, 'SCHED_FIFO priority of the control thread (1-99; 0: the default scheduler). Needs '
        'an rtprio limit or CAP_SYS_NICE; refused with a WARN otherwise', 0, 99)
    cpu_affinity: int = _setting(
        -1, 'CPU the control thread is pinned to (-1: any CPU the process may use)', -1, 1023)
    lock_memory: bool = _setting(
        False, 'lock the process memory (mlockall current and future pages: no page faults on '
        'the control path). Needs a memlock limit or CAP_IPC_LOCK; refused with a WARN '
        'otherwise')
    cpu_dma_latency: int = _setting(
        -1, 'idle exit latency bound [us] asked of every CPU while the node is active (PM QoS, '
        '/dev/cpu_dma_latency): 0 keeps idle CPUs polling, so a tick does not start on a CPU '
        "whose halt turned its caches cold (costs a busy CPU when idle); -1: the system's own. "
        'Needs write access to the device; refused with a WARN otherwise', -1, 1_000_000)
    blas_threads: int = _setting(
        1, 'threads of the BLAS and OpenMP pools of the process (threadpoolctl); 0 leaves the '
        "libraries' default (one per core)", 0, 1024)
    gc_control: bool = _setting(
        True, 'freeze what configure allocated (gc.freeze) and run the garbage collector '
        'between ticks, after the references are published, instead of inside them')
    rebuild_switch_interval: float = _setting(
        2e-4, "the interpreter's thread switch interval [s] while a rebuild builds on its "
        "worker thread (the control thread waits up to that long for the GIL); 0: Python's "
        'own (5 ms)', 0.0, 0.1)

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise InputError(f'solver {self.solver!r} is not available; available: '
                             f'{sorted(SOLVERS)}')
        period = self.control_period
        if round(period * 1e9) % 1000:
            raise InputError(f'control_period {period} s (sampling_period / sub_intervals) '
                             'must be a whole number of microseconds')
        if self.time_budget > period:
            raise InputError(f'time_budget {self.time_budget} s exceeds control_period '
                             f'{period} s')
        for name in ('world_frame', 'com_joint_name'):  # (an empty frame_id: no frame)
            if not getattr(self, name).strip():
                raise InputError(f'{name} {getattr(self, name)!r} must be a non-empty name')
        if not (self.left_foot_frame.strip() and self.right_foot_frame.strip()) or (
                self.left_foot_frame == self.right_foot_frame):
            raise InputError(f'left_foot_frame {self.left_foot_frame!r} and right_foot_frame '
                             f'{self.right_foot_frame!r} must be two non-empty, different names')

    # -- derived values ------------------------------------------------------------------------

    @property
    def control_period(self) -> float:
        """Time between two ticks [s]: T_1 / sub_intervals (Sec. III-E-1)."""
        pv = self.walking.preview
        return pv.sampling_period / pv.sub_intervals

    @property
    def control_period_ns(self) -> int:
        return round(self.control_period * 1e9)

    @property
    def kinematic_limits(self) -> KinematicLimits:
        return KinematicLimits(self.max_step_length, self.max_step_width, self.max_step_yaw)

    @property
    def effective_time_budget(self) -> float:
        """Compute budget of one solve [s]: ``time_budget``, or the control period when 0."""
        return self.time_budget or self.control_period

    # -- to and from a name -> value mapping ---------------------------------------------------

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> Settings:
        """Settings from every parameter by name (``control_period`` may be left out).

        Raises
        ------
        InputError
            A value of the wrong type, out of the core's range, or inconsistent with the others
            (the reason names the parameters).
        """
        missing = [n for n in SPECS if n not in values and n != 'control_period']
        if missing:
            raise InputError(f'no value for {", ".join(missing)}')
        typed = {name: _typed(name, SPECS[name], values[name]) for name in SPECS
                 if name in values}
        walking = WalkingParams().with_values(**{
            k: (tuple(v) if isinstance(v, list) else v) for k, v in typed.items()
            if k in WALKING_SPECS})
        out = cls(walking=walking, **{f.name: typed[f.name] for f in fields(cls)
                                      if f.name != 'walking'})
        given = typed.get('control_period', 0.0)
        if given and abs(given - out.control_period) > 1e-9:
            pv = walking.preview
            raise InputError(f'control_period {given} s must equal sampling_period / '
                             f'sub_intervals = {pv.sampling_period} / {pv.sub_intervals} = '
                             f'{out.control_period:g} s (or be 0: derived)')
        return out

    def values(self) -> dict[str, Any]:
        """Every parameter by name (``control_period`` 0: derived), as ROS declares them."""
        out: dict[str, Any] = {k: (list(v) if isinstance(v, tuple) else v)
                               for k, v in self.walking.flat().items()}
        out['control_period'] = 0.0
        out.update({f.name: getattr(self, f.name) for f in fields(self) if f.name != 'walking'})
        return out

    def replace(self, **changes: Any) -> Settings:
        """A copy with some parameters changed by name, checked as a whole."""
        return Settings.from_values(self.values() | changes)


SPECS: dict[str, Spec] = {**WALKING_SPECS, 'control_period': CONTROL_PERIOD} | {
    f.name: f.metadata['spec'] for f in fields(Settings) if 'spec' in f.metadata}


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def coerce(name: str, value: Any) -> Any:
    """``value`` as users type it, made the spec's type where that is lossless: an integer for
    a double (``alpha: 10``, ``ros2 param set ... alpha 3``), integers in a list of doubles,
    any sequence of numbers (rclpy hands double arrays over as ``array('d')``) as a list.
    Anything else is returned as it is (the type check then names it)."""
    spec = SPECS.get(name)
    if spec is None:
        return value
    if spec.type is float and _number(value):
        return float(value)
    if spec.type is list and isinstance(value, Sequence) and not isinstance(value, str) and all(
            _number(v) for v in value):
        return [float(v) for v in value]
    return value


def _typed(name: str, spec: Spec, value: Any) -> Any:
    """``value`` as the spec's type (:func:`coerce`), or InputError."""
    value = coerce(name, value)
    if spec.type is list:
        if isinstance(value, list) and all(_number(v) for v in value):
            return value
    elif isinstance(value, spec.type) and not (spec.type is int and isinstance(value, bool)):
        return value
    raise InputError(f'{name} expects {_a(spec.type)}, got {value!r}')


def _a(kind: type) -> str:
    return f'an {kind.__name__}' if kind is int else f'a {kind.__name__}'


def cross_check(values: Mapping[str, Any], plans: Iterable[FootstepPlan] = ()) -> str | None:
    """The reason a full set of values is inconsistent or cannot be built, or None (the
    on-set callback's test: a change is refused when it is set, not when its rebuild fails).

    Checks the core's own validation (ranges, preview a multiple of the sampling period, the
    variable intervals), a given ``control_period`` against sampling_period / sub_intervals,
    the solver's availability, ``time_budget <= control_period``, two different foot frames,
    that the sampling scheme can be built (the variable pattern, integer work only) and that
    ``plans`` (the plan in use, the one offered next) stay valid with the new double-support
    duration.
    """
    try:
        settings = Settings.from_values(values)
        check_scheme(settings.walking)
        T_d = settings.walking.timing.double_support_duration
    except InputError as exc:
        return str(exc)
    for plan in plans:
        if T_d > plan.double_support:
            try:
                validate_plan(plan.footsteps, T_d, plan.array)
            except InputError as exc:
                return f'double_support_duration = {T_d} s does not fit the plan in use: {exc}'
    return None


def range_error(name: str, value: Any, read_only: bool = True) -> str | None:
    """Why ``value`` (after :func:`coerce`) breaks the spec of ``name`` by type, range or
    (``read_only``) read-only, or None: what ROS's own descriptor check refuses (the node logs
    and counts it with this reason)."""
    spec = SPECS.get(name)
    if spec is None:
        return None
    try:
        value = _typed(name, spec, value)
    except InputError as exc:
        return str(exc)
    if read_only and spec.read_only:
        return f'{name} is read-only'
    if spec.low is not None and not (spec.low <= value <= spec.high):
        return f'{name} = {value!r} is outside its range [{spec.low:g}, {spec.high:g}]'
    return None


def default_values(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """Name -> default: the parameters file's value (``path``, default the shipped
    ``config/hrp2.yaml``), else the core's or the :class:`Settings` field default."""
    values = Settings().values()
    try:
        from_file = read_ros_parameters(path or default_params_file())
    except (FileNotFoundError, InputError):
        from_file = {}
    values.update({k: v for k, v in from_file.items() if k in SPECS})
    return {k: _typed(k, SPECS[k], v) for k, v in values.items()}


_TYPE_NAMES = {float: 'double', int: 'int', str: 'string', bool: 'bool', list: 'double[]'}


def range_text(spec: Spec) -> str:
    """The range of a bounded spec as the docs write it, with its unit: ``[0.1, 3] m``."""
    return f'[{spec.low:g}, {spec.high:g}]' + (f' {spec.unit}' if spec.unit else '')


def markdown_table(path: str | os.PathLike | None = None) -> str:
    """The parameter table of the docs: name, type, default (the parameters file's), range,
    whether a change rebuilds the QP, meaning."""
    defaults = default_values(path)
    lines = ['| name | type | default | range | rebuilds the QP | meaning |',
             '|---|---|---|---|---|---|']
    for name, spec in SPECS.items():
        span = range_text(spec) if spec.low is not None else spec.choices or '-'
        meaning = spec.description.replace('|', '\\|') + (' (read-only)' * spec.read_only)
        lines.append(f'| `{name}` | {_TYPE_NAMES[spec.type]} | `{defaults[name]}` | {span} '
                     f'| {"yes" if spec.rebuild else "no"} | {meaning} |')
    return '\n'.join(lines) + '\n'
