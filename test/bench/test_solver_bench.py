"""The solver benchmark's machinery on a short walk (figures are the benchmark's business;
this checks that every mode runs on the same windows and the summary has its fields)."""

from lmpc_walking_ros.bench import intake, solvers
from lmpc_walking_ros.bench.main import main as bench_main

FIELDS = {'scheme', 'scenario', 'solver', 'default', 'windows', 'solve_us', 'iterations_p50',
          'active_set_changes_p50', 'active_constraints_p50', 'active_constraints_max',
          'guess_exact_share', 'max_abs_dU'}


def test_every_mode_solves_every_window_of_a_quick_walk():
    run = solvers.run('variable', 'push', quick=True)
    assert run.n == 64 and run.push_window is not None
    rows = [solvers.summarise(run, name, rec) for name, rec in run.records.items()]
    assert {r['solver'] for r in rows} >= {'proxsuite-cold', 'proxsuite-shifted',
                                          'active-set-guess', 'active-set-cold', 'daqp'}
    windows = {r['windows'] for r in rows}
    assert windows == {len(run.active_rows)} and windows.pop() > 250
    for r in rows:
        assert FIELDS <= set(r) and set(r['solve_us']) == {'p50', 'p95', 'p99', 'max'}
        if r['solver'] != 'proxsuite-no-gap':
            assert r['max_abs_dU'] < 1e-6
    default = [r for r in rows if r['default']]
    assert [r['solver'] for r in default] == ['active-set-guess']
    # the node's path: a hot start made ahead for every window after the first, timed apart,
    # and the same windows solved as the default mode's, to the same optima
    node = next(r for r in rows if r['solver'] == solvers.NODE_MODE)
    assert node['hot_start_us']['count'] == node['windows'] - 1
    assert 0.0 < node['hot_start_us']['p50'] <= node['hot_start_us']['p99']
    assert node['guess_exact_share'] == default[0]['guess_exact_share']
    assert 'hot_start_us' not in default[0]
    assert max(r['active_constraints_max'] for r in rows) > 15  # the push made its mark
    nominal = solvers.run('variable', 'nominal', quick=True, cpu_time=True)  # --cpu-time
    assert all(min(r.solve_us) > 0.0 for r in nominal.records.values())
    assert min(nominal.oracle.solve_us) > 0.0
    rec = nominal.records['active-set-guess']
    assert nominal.push_window is None
    # (97.4% on the full walk with the shipped zmp_margin, 98.4% without; the paper: ~95%)
    assert solvers.summarise(nominal, 'active-set-guess', rec)['guess_exact_share'] > 0.95


def test_window_and_intake_options_report_their_figures(tmp_path):
    import json

    out = tmp_path / 'window.json'
    assert bench_main(['--window', '--quick', '--json', str(out)]) == 0
    fig = json.loads(out.read_text())['window']
    assert fig['n'] == 70 and fig['control_period_ms'] == 5.0
    for key in ('construction_per_window_us', 'construction_less_hot_starts_us',
                'prepare_next_us', 'prepare_before_last_us', 'prepare_after_last_us',
                'tick_window_first_us', 'tick_window_later_us', 'solve_us'):
        assert fig[key]['count'] > 100 and 0.0 < fig[key]['p50'] <= fig[key]['max']
    whole, bare = fig['construction_per_window_us'], fig['construction_less_hot_starts_us']
    assert bare['count'] == whole['count'] and bare['p50'] < whole['p50']
    rows = intake.intake_figures((15, 40), repeats=2)
    assert [r['footsteps'] for r in rows] == [15, 40]
    assert all(r[k] > 0.0 for r in rows for k in ('plan', 'schedule', 'prepare_plan',
                                                  'take_plan', 'take_schedule'))


def test_the_push_benchmark_on_a_tiny_grid(tmp_path):
    """``lmpc-walking-bench --pushes``: a short walk, one push size, one phase, one side, a
    coarse bisection; every table is written and the figures are consistent."""
    import json

    rc = bench_main(['--pushes', '--steps', '5', '--sizes', '0.1', '--phases', '0.4',
                     '--sides', 'right', '--limit-phases', '0.4', '--resolution', '0.2',
                     '--time-cap', '1e-3',
                     '--out', str(tmp_path), '--json', str(tmp_path / 'pushes.json')])
    assert rc == 0
    text = (tmp_path / 'pushes.md').read_text()
    for part in ('Walk-loss rate', 'Largest lateral push', 'Viability check', '| 0.10 |'):
        assert part in text
    data = json.loads((tmp_path / 'pushes.json').read_text())
    assert len(data['grid']) == 5 and all(v == [] for v in data['grid'].values())
    (row,) = data['limits'].values()
    assert 0.2 < row['physical'] < 0.6  # single support, outwards
    assert all(0.1 < v <= row['physical'] + 0.2 for v in row.values())
    assert data['viability_check']['share_of_tick_p50'] < 0.1
