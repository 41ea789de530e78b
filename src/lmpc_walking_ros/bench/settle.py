"""How long the demo's walk takes to come to rest (``lmpc-walking-bench --settle``): the
default plan on the shipped parameters, unpushed and with the demo's push, the time after the
last touchdown from which the CoM stays within 2 cm of the final stance's reference and
slower than 1 cm/s.

    lmpc-walking-bench --settle [--set NAME=VALUE ...] [--json PATH]
"""

from __future__ import annotations

import math

import numpy as np

from ..core.config import load_walking_params
from ..core.controller import RecedingHorizonController
from ..core.plans import default_plan
from ..core.simulation import REST_DISTANCE, REST_SPEED, lateral_push, simulate
from ..core.solvers import make_solver


def settling_time(log, schedule, after: float, distance: float = REST_DISTANCE,
                  speed: float = REST_SPEED) -> float:
    """Time [s] after ``after`` from which the CoM stays within ``distance`` [m] of the final
    stance's reference and slower than ``speed`` [m/s] (nan if it never does): the demos'
    ``core.simulation.at_rest``, from then on."""
    a = log.arrays()
    t, com = a['t'], a['com']
    v = np.gradient(com, t, axis=0)
    ok = ((np.linalg.norm(com - schedule.final.reference, axis=1) <= distance)
          & (np.linalg.norm(v, axis=1) <= speed) & (t >= after))
    bad = np.flatnonzero(~ok)
    if not len(bad):
        return 0.0
    if bad[-1] + 1 >= len(t):
        return math.nan
    return float(t[bad[-1] + 1] - after)


def settle_figures(overrides: tuple = (), horizon: float = 30.0) -> dict:
    """The default walk on the shipped parameters (active-set, the 5 ms loop), unpushed and
    with the demo's push (0.1 m/s at 4.7 s, ``lmpc-walking-demo``), ``horizon`` [s] past the
    last touchdown: the settling time and the worst ZMP margin."""
    params = load_walking_params().with_values(**dict(overrides))
    plan = default_plan(params.timing)
    out = {}
    for name in ('unpushed', 'demo push'):
        controller = RecedingHorizonController(params, plan, make_solver('active-set'))
        pushes = [lateral_push(controller.schedule, 4.7, 0.1)] if name != 'unpushed' else []
        log = simulate(controller, plan.last_touchdown + horizon, pushes=pushes,
                       keep_steps=False)
        out[name] = {'settle_s': settling_time(log, controller.schedule, plan.last_touchdown),
                     'worst_zmp_margin_mm': log.worst_margin * 1e3}
    return out
