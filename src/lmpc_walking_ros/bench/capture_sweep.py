"""The figures behind the choice of the terminal capture-point weight
(``lmpc-walking-bench --capture-sweep W,W,...``; docs/safety.md): per ``capture_weight`` (0:
the paper's QP), the walk the property tests found creeping out of reach (``plans.CREEPING``)
kept or lost, the default walk's worst capture-point margin unpushed, the guess's exact share
on both schemes (the default walk, ``test_guess``'s measure), and the settling times of
``--settle``.

    lmpc-walking-bench --capture-sweep 0,3,10,30,100 [--json PATH]
"""

from __future__ import annotations

from ..core.config import load_walking_params
from ..core.controller import RecedingHorizonController
from ..core.params import WalkingParams
from ..core.plans import CREEPING, default_plan
from ..core.sampling import make_scheme
from ..core.simulation import simulate
from ..core.solvers import make_solver
from .push_trials import push_trial
from .settle import settle_figures


def figures(weights: tuple[float, ...]) -> list[dict]:
    """Per terminal capture-point weight: see the module's docstring."""
    out = []
    for w in weights:
        params = load_walking_params().with_values(capture_weight=w)
        scheme = make_scheme(params)
        row: dict = {'capture_weight': w}
        for name, plan in (('creeping', CREEPING), ('default', default_plan(params.timing))):
            c = RecedingHorizonController(params, plan, make_solver('active-set'),
                                          scheme=scheme)
            o = push_trial(c, None)
            row[name] = {'lost': o.lost, 'reason': o.reason,
                         'worst_capture_margin_mm': o.worst_capture_margin * 1e3,
                         'worst_zmp_margin_mm': o.worst_zmp_margin * 1e3,
                         'final_speed_mm_s': o.final_speed * 1e3}
        for sch in ('constant', 'variable'):  # test_guess's walk: the dataclass defaults
            p = WalkingParams().with_values(sampling_scheme=sch, capture_weight=w)
            plan = default_plan()
            c = RecedingHorizonController(p, plan, make_solver('active-set'))
            simulate(c, plan.last_touchdown + 1.0, keep_steps=False)
            row[f'guess_exact_{sch}'] = c.guess_stats.exact_share
        row['settle'] = settle_figures((('capture_weight', w),))
        out.append(row)
        print(line(row), flush=True)
    return out


def line(r: dict) -> str:
    cr, d, st = r['creeping'], r['default'], r['settle']
    return (f'| {r["capture_weight"]:g} | {"lost" if cr["lost"] else "kept"} '
            f'({cr["worst_capture_margin_mm"]:+.2f} mm; {cr["final_speed_mm_s"]:.1f} mm/s) | '
            f'{d["worst_capture_margin_mm"]:.1f} | '
            f'{100 * r["guess_exact_constant"]:.1f}% / {100 * r["guess_exact_variable"]:.1f}% | '
            f'{st["unpushed"]["settle_s"]:.2f} / {st["demo push"]["settle_s"]:.2f} |')


HEADER = ('| capture_weight | CREEPING walk (worst capture-point margin; CoM speed 2 s '
                'after the last touchdown, at most 50 mm/s) | default walk: '
                'worst capture-point margin [mm] | guess exact, constant / variable | at rest '
                'after the last touchdown [s], unpushed / demo push |\n|---|---|---|---|---|')
