"""The package's own exceptions.

Infeasibility and early stops are solver *statuses*, not exceptions; these are for input that
cannot be used at all (wrong shapes, NaN, non-increasing times, out-of-range parameters).
"""


class LmpcError(Exception):
    """Base class of every error raised by lmpc_walking_ros."""


class InputError(LmpcError, ValueError):
    """An input has the wrong shape, a non-finite value or an out-of-range value."""


class PlanError(InputError):
    """A footstep plan cannot be used (too short, non-increasing or too close touchdown times)."""


class SolverError(LmpcError):
    """A QP backend failed in a way that is not a status (wrapped backend exception)."""
