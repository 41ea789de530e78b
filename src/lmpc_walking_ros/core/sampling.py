"""Sampling schemes: which sequence of intervals T_1..T_N a window starting at t0 uses.

Every scheme builds its sequences' QP matrices (H, its factor, the prediction matrices) when
it is made, so that a tick only looks them up (Sec. III-E).
"""

from __future__ import annotations

from typing import Protocol

from .footsteps import SupportSchedule
from .params import WalkingParams
from .prediction import Prediction
from .qp import SequenceQP


class SamplingScheme(Protocol):
    period: float  # T_1 [s]: windows start on multiples of it

    def sequence_at(self, t0: float, schedule: SupportSchedule) -> SequenceQP: ...

    @property
    def sequences(self) -> tuple[SequenceQP, ...]: ...


class ConstantSampling:
    """T_k = T for all k (Sec. III-A): one sequence, one H, for the whole walk."""

    def __init__(self, params: WalkingParams) -> None:
        pv = params.preview
        self.period = pv.sampling_period
        N = pv.constant_horizon
        self._seq = SequenceQP(Prediction.build([self.period] * N, params.lip), params.weights,
                               label=f'constant {self.period * 1e3:g} ms x {N}')

    def sequence_at(self, t0: float, schedule: SupportSchedule) -> SequenceQP:
        return self._seq

    @property
    def sequences(self) -> tuple[SequenceQP, ...]:
        return (self._seq,)


def make_scheme(params: WalkingParams) -> SamplingScheme:
    """The scheme named by ``params.preview.sampling_scheme``."""
    if params.preview.sampling_scheme == 'constant':
        return ConstantSampling(params)
    raise NotImplementedError(f'sampling scheme {params.preview.sampling_scheme!r}')
