"""The robot's state as the walking loop knows it: the measured CoM state (checked when
offered, judged fresh or stale at each control instant), the loop's own open-loop model, and
the jerks applied, through which a state stamped earlier is brought to the control instant.

Its checks return the reason a state is refused, or the text of what is due (a WARN, a hold),
and never report or hold themselves: the walking loop (``walking_loop.py``) reports them and
holds on them.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..core.controller import ControlStep, check_state
from ..core.errors import InputError
from ..core.estimation import StateFilter, StateNoise
from ..core.footsteps import SupportSchedule, initial_state
from ..core.lip import Array, integrate
from .record import LoopMode
from .settings import Settings

MAX_MODEL_GAP = 50  # [control periods] the open-loop model is not extrapolated further
JERK_HISTORY = 400  # [control periods] of applied jerks kept (2 s at 5 ms: any state_timeout)
STALE_WARN_EVERY = 1_000_000_000  # [ns] at most one stale-state WARN in this long


@dataclass(frozen=True, eq=False)
class Measured:
    """The measured CoM state in force."""

    stamp_ns: int  # ROS time it was estimated at
    state: Array  # (3, 2)
    acceleration: bool = True  # it has one (row 2); else row 2 is zeros, not to be used


@dataclass(frozen=True, eq=False)
class StateRead:
    """The state a control instant starts from, and what the loop must say about it (in this
    order: ``refused`` or ``stale``, then ``jumped`` or ``hold``)."""

    state: Array  # (3, 2) at the instant
    age: float | None  # [s] of the measured state judged (None: none)
    mode: LoopMode
    refused: str | None = None  # the measured state, stamped in the future, is dropped
    stale: str | None = None  # a stale-state WARN is due
    jumped: str | None = None  # a WARN: the model did not extrapolate over a gap
    hold: str | None = None  # nothing says where the robot is: the loop holds, for this


class RobotState:
    """The measured state, the model (the state at ``model_t``), the jerks applied."""

    def __init__(self) -> None:
        self.measured: Measured | None = None
        self.model: Array | None = None  # the loop's own model: the state at model_t
        self.model_t: int | None = None  # [ns] on the axis
        self.jerk = np.zeros(2)  # the jerk applied since the last control instant
        # the jerks applied from each recent control instant [ns on the axis], newest last: a
        # state older than a period is brought to the instant through them
        self.jerks: deque[tuple[int, Array]] = deque(maxlen=JERK_HISTORY)
        self._stale_reported = False
        self._stale_warned: int | None = None  # [ns on the axis] of the last stale WARN
        self._filter: StateFilter | None = None
        self._fused_ns: int | None = None  # the stamp of the last measured state filtered
        self.innovation = 0.0  # [sigmas] of the last measured state filtered (the record's)

    # -- the measured state --------------------------------------------------------------------

    def offer(self, state: Array, stamp_ns: int, height: float | None, now_ns: int | None,
              last_tick_ns: int | None, settings: Settings, com_height: float, period_ns: int,
              schedule: SupportSchedule | None = None, epoch_ns: int | None = None,
              acceleration: bool = True) -> str | None:
        """Take the CoM state (3, 2) estimated at ``stamp_ns`` unless refused; returns why.
        Refused: not a state, not stamped, from the future (stamped more than two control
        periods after both ``last_tick_ns`` and ``now_ns``, the caller's clock), older than
        the one in force, with the CoM at another ``height`` than ``com_height``, or (with
        the ``schedule`` walked and its ``epoch_ns``) further than ``max_com_distance`` from
        its support polygon at the stamp."""
        try:
            state = check_state(np.array(state, dtype=float))
        except InputError as exc:
            return str(exc)
        stamp = int(stamp_ns)
        if not stamp:  # (its age would be the ROS time itself: stale, or judged far away)
            return 'not stamped (header.stamp 0): stamp it with the estimation time'
        cfg = settings
        last = max(last_tick_ns or 0, now_ns or 0) or None  # (0: no clock yet)
        if last is not None and stamp > last + 2 * period_ns:
            what = 'the last control instant' if last == last_tick_ns else "the node's clock"
            return f'stamped {(stamp - last) * 1e-9:.4f} s after {what}: in the future'
        if self.measured is not None and stamp < self.measured.stamp_ns:
            return (f'out of order: stamped {(self.measured.stamp_ns - stamp) * 1e-9:.4f} s '
                    'before the state in force')
        h = com_height
        if height is not None and not abs(height - h) <= cfg.com_height_tolerance:
            return (f'CoM height {height:.3f} m is not com_height {h:g} m '
                    f'(com_height_tolerance {cfg.com_height_tolerance:g} m)')
        if schedule is not None and epoch_ns is not None:
            support = schedule.phase_at((stamp - epoch_ns) * 1e-9)
            far = -float(support.polygon.margin(state[0]))
            if not far <= cfg.max_com_distance:
                return (f'CoM ({state[0, 0]:.3f}, {state[0, 1]:.3f}) m is {far:.3f} m from '
                        f'the support {support.label} (max_com_distance '
                        f'{cfg.max_com_distance:g} m)')
        self.measured = Measured(stamp, state, acceleration)
        return None

    def fresh(self, t_ns: int, epoch_ns: int, settings: Settings,
              period_ns: int) -> Array | None:
        """The measured state brought to the control instant t_ns (on the axis of
        ``epoch_ns``), if state feedback is on and it is fresh (neither stale nor from the
        future), else None."""
        if not settings.state_feedback or self.measured is None:
            return None
        stamp, state = self.measured.stamp_ns, self.measured.state
        age_ns = epoch_ns + t_ns - stamp
        if age_ns < -period_ns or age_ns > settings.state_timeout * 1e9:
            return None
        return self.bring(state, stamp - epoch_ns, t_ns)

    def read(self, t_ns: int, epoch_ns: int, settings: Settings, period_ns: int,
             schedule: SupportSchedule, holding: bool,
             last_step: ControlStep | None) -> StateRead:
        """The state at the control instant t_ns: the measured one brought to it when fresh,
        else the model (``model_at``), with its age and the loop's mode."""
        cfg = settings
        if cfg.state_feedback and self.measured is not None:
            stamp, state = self.measured.stamp_ns, self.measured.state
            age_ns = epoch_ns + t_ns - stamp
            if age_ns < -period_ns:
                self.measured = None
                mode = LoopMode.NO_STATE
                return self.model_at(t_ns, schedule, holding, last_step, period_ns, None, mode,
                                     refused=f'stamped {-age_ns * 1e-9:.4f} s in the future')
            if age_ns <= cfg.state_timeout * 1e9:
                self._stale_reported = False
                # the estimate is of time stamp: bring it to the control instant with the jerks
                # commanded in between
                state = self.bring(state, stamp - epoch_ns, t_ns)
                if self.model is not None and not holding:
                    state = self._trusted(state, stamp, t_ns, schedule, cfg, period_ns)
                return StateRead(state, age_ns * 1e-9, LoopMode.CLOSED_LOOP)
            stale = None
            if not self._stale_reported:  # once a stale spell, at most once a second
                self._stale_reported = True  # (a 10 Hz estimator: one spell per state)
                if self._stale_warned is None or not (
                        0 <= t_ns - self._stale_warned < STALE_WARN_EVERY):
                    self._stale_warned = t_ns
                    stale = (f'com_state is {age_ns * 1e-9:.3f} s old (state_timeout '
                             f'{cfg.state_timeout} s): open loop')
            return self.model_at(t_ns, schedule, holding, last_step, period_ns, age_ns * 1e-9,
                                 LoopMode.STATE_STALE, stale=stale)
        mode = LoopMode.NO_STATE if cfg.state_feedback else LoopMode.FEEDBACK_OFF
        return self.model_at(t_ns, schedule, holding, last_step, period_ns, None, mode)

    def _trusted(self, measured: Array, stamp: int, t_ns: int, schedule: SupportSchedule,
                 cfg: Settings, period_ns: int) -> Array:
        """What the window starts from, given the measured state brought to t_ns: its
        acceleration the model's (unless ``measured_acceleration`` and it has one), its
        position and velocity with ``state_filter`` the model's corrected by it as far as its
        noise warrants (once per measured state: one already filtered leaves the model as
        it is), else the measured ones."""
        predicted = self.model_state(t_ns, schedule)
        if not (cfg.measured_acceleration and self.measured.acceleration):
            measured[2] = predicted[2]  # the references' own
        if not cfg.state_filter:
            return measured
        if self._fused_ns == stamp:
            predicted[2] = measured[2]
            return predicted
        self._fused_ns = stamp
        out, self.innovation = self.filter(cfg, period_ns).update(predicted, measured)
        out[2] = measured[2]
        return out

    def filter(self, cfg: Settings, period_ns: int) -> StateFilter:
        """The state filter of these settings and control period (made when they change)."""
        noise = StateNoise(cfg.state_noise_position, cfg.state_noise_velocity,
                           cfg.state_disturbance, cfg.state_gate)
        f = self._filter
        if f is None or f.noise != noise or f.period != period_ns * 1e-9:
            f = self._filter = StateFilter(period_ns * 1e-9, noise)
        return f

    def bring(self, state: Array, since_ns: int, t_ns: int) -> Array:
        """``state`` at ``since_ns`` brought to ``t_ns`` (both on the axis) through the jerks
        applied in between (the newest one before the oldest kept, if older)."""
        if since_ns >= t_ns:
            return state.copy()
        out, t = state, since_ns
        jerks = self.jerks
        i = len(jerks)
        while i > 0 and jerks[i - 1][0] > t:  # the first jerk in force at t
            i -= 1
        jerk = jerks[i - 1][1] if i > 0 else (jerks[0][1] if jerks else self.jerk)
        for j in range(i, len(jerks)):  # (indexed from the near end, not copied)
            start, nxt = jerks[j]
            if start >= t_ns:
                break
            out = integrate(out, jerk, (start - t) * 1e-9)
            t, jerk = start, nxt
        return integrate(out, jerk, (t_ns - t) * 1e-9) if t_ns > t else out.copy()

    # -- the model -----------------------------------------------------------------------------

    def model_state(self, t_ns: int, schedule: SupportSchedule) -> Array:
        """The loop's model at t_ns (without moving it; at rest on ``schedule``'s initial
        stance before it has one)."""
        if self.model is None:
            return initial_state(schedule)
        gap = t_ns - (self.model_t if self.model_t is not None else t_ns)
        return integrate(self.model, self.jerk, gap * 1e-9) if gap > 0 else self.model.copy()

    def model_at(self, t_ns: int, schedule: SupportSchedule, holding: bool,
                 last_step: ControlStep | None, period_ns: int, age: float | None,
                 mode: LoopMode, refused: str | None = None,
                 stale: str | None = None) -> StateRead:
        """The model moved to t_ns (it starts at rest on ``schedule``'s initial stance; in
        hold nothing is applied and it stays as it was), read in ``mode``. After a long stall
        it follows the last good window's plan (``last_step``) to t_ns, or past that window's
        preview asks for a hold; over a clock jump it is held at rest where it was."""
        if self.model is None:
            self.model = initial_state(schedule)
            self.model_t = t_ns
        if self.model_t is None or holding:
            self.model_t = t_ns  # (holding: nothing is applied, the model stays as it was)
        gap = t_ns - self.model_t
        jumped = None
        if gap > MAX_MODEL_GAP * period_ns and last_step is not None:
            # a long stall (the process was not run): the robot went on with the last
            # references' preview, so the model follows the last good window's plan to t
            # (stopping it instead leaves it behind the footsteps, for many windows)
            t, end = t_ns * 1e-9, float(last_step.times[-1])
            if t > end:  # past its preview (a clock jumping forward): its extrapolation would
                # be no robot's state (from outside, 563 mm of capture point outside)
                self.model_t = t_ns
                return StateRead(self.model.copy(), age, mode, refused, stale, hold=(
                    f'no tick for {gap * 1e-9:.3f} s, past the last preview (it ended at '
                    f't = {end:.3f} s): nothing says where the robot is'))
            states, jerks = last_step.state_at([t_ns * 1e-9])
            self.model, self.model_t = states[0].copy(), t_ns
            self.jerk = jerks[0].copy()
            return StateRead(self.model.copy(), age, mode, refused, stale, jumped=(
                f'no tick for {gap * 1e-9:.3f} s: the model follows the last plan'))
        if gap > MAX_MODEL_GAP * period_ns or gap < 0:
            # a clock jump: do not extrapolate the jerk over it
            jumped = f'time jumped by {gap * 1e-9:.3f} s: holding the model'
            self.model_t = t_ns
            self.model[1:] = 0.0
            gap = 0
        state = integrate(self.model, self.jerk, gap * 1e-9) if gap else self.model.copy()
        return StateRead(state, age, mode, refused, stale, jumped)

    # -- what is applied -----------------------------------------------------------------------

    def applied(self, t_ns: int, jerk: Array, state: Array, at_ns: int) -> None:
        """References went out at the instant t_ns: ``jerk`` is applied from it and the model
        is ``state`` at ``at_ns`` (their point 0)."""
        self.jerk = np.array(jerk, dtype=float)  # (a copy)
        self.jerks.append((t_ns, self.jerk))
        self.model = state.copy()
        self.model_t = at_ns

    def stop(self, t_ns: int) -> None:
        """Nothing is applied from t_ns on (a hold)."""
        self.jerk = np.zeros(2)
        self.jerks.append((t_ns, self.jerk))

    def warm_start(self) -> tuple[float, Array] | None:
        """(time [s on the axis], state) of the model, for a rebuild's warm-up solve."""
        if self.model is None or self.model_t is None:
            return None
        return self.model_t * 1e-9, self.model.copy()
