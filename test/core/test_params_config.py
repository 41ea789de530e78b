"""Parameters: defaults from the paper, the default YAML agrees with them, bad values refused."""

import math

import pytest

from lmpc_walking_ros.core.config import default_params_file, load_walking_params
from lmpc_walking_ros.core.errors import InputError
from lmpc_walking_ros.core.params import PARAM_SPECS, RANGES, ParamSpec, WalkingParams


def test_defaults_are_the_papers_hrp2_values():
    p = WalkingParams()
    assert (p.lip.com_height, p.lip.gravity) == (0.814, 9.81)
    assert (p.weights.alpha, p.weights.beta) == (10.0, 2.0)
    assert (p.timing.single_support_duration, p.timing.double_support_duration) == (0.7, 0.1)
    assert p.preview.preview_duration == 1.5 and p.preview.constant_horizon == 75
    assert p.lip.omega == pytest.approx(math.sqrt(9.81 / 0.814))


def test_default_yaml_is_the_papers_fast_configuration():
    """The YAML has the dataclass defaults (the paper's HRP-2 values), with the speed-ups of
    Sec. III on: variable sampling and the 5 ms loop; the terminal capture-point cost
    (docs/safety.md#terminal-capture-point-cost) and a 1 cm ZMP margin (docs/safety.md)."""
    path = default_params_file()
    assert path.name == 'hrp2.yaml'
    loaded = load_walking_params(path).flat()
    expected = WalkingParams().with_values(sampling_scheme='variable', sub_intervals=4,
                                           capture_weight=2.0, zmp_margin=0.01).flat()
    assert loaded == expected


def test_with_values_changes_one_value_and_validates():
    p = WalkingParams().with_values(alpha=5.0, foot_width=0.12)
    assert p.weights.alpha == 5.0 and p.foot.foot_width == 0.12
    with pytest.raises(InputError, match='unknown'):
        WalkingParams().with_values(alfa=5.0)


def test_a_zmp_margin_must_leave_room_on_the_sole():
    assert WalkingParams().with_values(zmp_margin=0.05).foot.zmp_margin == 0.05
    with pytest.raises(InputError, match='zmp_margin = 0.04 m leaves less than 1 cm of the '
                       r'0.2172 x 0.09 m sole'):
        WalkingParams().with_values(foot_width=0.09, zmp_margin=0.04)


@pytest.mark.parametrize('name, value, message', [
    ('com_height', -1.0, 'outside'),
    ('alpha', float('nan'), 'outside'),
    ('sampling_scheme', 'fancy', 'sampling_scheme'),
    ('preview_duration', 1.51, 'multiple'),
])
def test_bad_values_are_refused_with_their_name(name, value, message):
    with pytest.raises(InputError, match=message):
        WalkingParams().with_values(**{name: value})


def test_plain_configuration_is_the_papers_lmpc():
    """config/hrp2_plain.yaml: the LMPC of Sec. II as printed (constant 20 ms, one QP every
    20 ms), i.e. the dataclass defaults."""
    path = default_params_file('hrp2_plain.yaml')
    assert load_walking_params(path).flat() == WalkingParams().flat()


def test_every_parameter_is_declared_once_and_its_range_checked():
    """Each core parameter has one declaration (its field's ParamSpec), in the order of
    ``flat()``; the range checks are its bounds, at both ends."""
    p = WalkingParams()
    assert list(PARAM_SPECS) == list(p.flat())
    assert RANGES == {n: (s.low, s.high) for n, s in PARAM_SPECS.items() if s.low is not None}
    assert all(s.rebuild for s in PARAM_SPECS.values())
    for name, (low, high) in RANGES.items():
        assert p.with_values(**{name: high if name != 'sampling_period' else 0.02})
        with pytest.raises(InputError, match=f'{name} = .* is outside'):
            p.with_values(**{name: low - 1})
    with pytest.raises(ValueError, match=r'does not name its unit \[m\]'):
        ParamSpec('a length', 0.0, 1.0, unit='m')
