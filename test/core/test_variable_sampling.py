"""Variable sampling times (Sec. III-E-2): the circular pattern and its criteria c1-c3."""

import numpy as np
import pytest

from core.problems import schedule_of
from lmpc_walking_ros.core.errors import InputError
from lmpc_walking_ros.core.params import WalkingParams
from lmpc_walking_ros.core.plans import walking_plan
from lmpc_walking_ros.core.sampling import ConstantSampling, VariableSampling


@pytest.fixture(scope='module')
def variable():
    return VariableSampling(WalkingParams().with_values(sampling_scheme='variable'))


def test_papers_numbers_give_40_sequences_of_32_samples(variable):
    """T_p = 1.5 s, T_s = 0.7 s, T_d = 0.1 s, {20, 40, 60} ms: 40 sequences of 32 sampling
    times, 64 variables (Sec. III-E-2)."""
    seqs = variable.sequences
    assert len(seqs) == 40
    assert len({s.intervals for s in seqs}) == 40  # all different
    for s in seqs:
        assert s.N == 32 and s.n == 64  # c3: N constant
        assert sum(s.intervals) == pytest.approx(1.5)  # c3: T_p constant
        assert {round(t, 3) for t in s.intervals} <= {0.02, 0.04, 0.06}  # c1: a finite set
        assert s.intervals[0] == pytest.approx(0.02)  # the window moves by T_1


def test_support_phase_changes_are_never_skipped(variable):
    """c2: with the phase of the window in the step cycle, every change is a sample."""
    for phase in range(40):
        times = np.rint(np.cumsum(variable.units(phase))).astype(int)  # in units of 20 ms
        for k in range(-1, 3):
            touchdown = 40 - phase + 40 * k
            for change in (touchdown, touchdown + 5):
                if 0 < change < 75:
                    assert change in times, (phase, change)


def test_windows_of_a_walk_pick_the_pattern_by_time_since_touchdown(variable):
    params = WalkingParams()
    plan = walking_plan(6)
    sch = schedule_of(plan, params)
    t1 = plan[1].time
    # one step cycle later the same sequence comes back (the circular pattern, c1)
    for k in range(40):
        t0 = t1 + 0.02 * k
        assert variable.sequence_at(t0, sch) is variable.sequence_at(t0 + 0.8, sch)
    # and every window's phase changes are samples
    for k in range(200):
        t0 = 0.02 * k
        seq = variable.sequence_at(t0, sch)
        samples = np.rint((t0 + seq.prediction.times) * 1000).astype(int)
        for p in sch.phases[1:]:
            start = round(p.start * 1000)
            if t0 * 1000 < start < samples[-1]:
                assert start in samples


def test_all_sequence_matrices_are_built_at_configuration(variable):
    for s in variable.sequences:
        assert s.L.shape == (32, 32) and s.G.shape == (32, 32)
        np.testing.assert_allclose(s.L @ s.L.T, s.H_axis, atol=1e-9)


def test_time_weighting_changes_nothing_with_constant_sampling():
    on = ConstantSampling(WalkingParams()).sequences[0]
    off = ConstantSampling(WalkingParams().with_values(time_weighted=False)).sequences[0]
    np.testing.assert_array_equal(on.H, off.H)
    np.testing.assert_array_equal(on.Gs, off.Gs)


def test_sub_intervals_split_the_first_interval():
    p = WalkingParams().with_values(sampling_scheme='variable', sub_intervals=4)
    seq = VariableSampling(p).sequences[7]
    assert seq.intervals[:4] == pytest.approx((0.005,) * 4) and seq.N == 35
    assert sum(seq.intervals) == pytest.approx(1.5)


def test_impossible_pattern_is_refused():
    with pytest.raises(InputError, match='variable_horizon'):
        VariableSampling(WalkingParams().with_values(sampling_scheme='variable',
                                                     variable_horizon=20))
    with pytest.raises(InputError, match='multiple'):
        VariableSampling(WalkingParams().with_values(sampling_scheme='variable',
                                                     double_support_duration=0.11))
