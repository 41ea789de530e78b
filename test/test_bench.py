"""The solver benchmark's machinery on a short walk (figures are the benchmark's business;
this checks that every mode runs on the same windows and the summary has its fields)."""

from lmpc_walking_ros import bench

FIELDS = {'scheme', 'scenario', 'solver', 'default', 'windows', 'solve_us', 'iterations_p50',
          'active_set_changes_p50', 'active_constraints_p50', 'active_constraints_max',
          'guess_exact_share', 'max_abs_dU'}


def test_every_mode_solves_every_window_of_a_quick_walk():
    run = bench.run('variable', 'push', quick=True)
    assert run.n == 64 and run.push_window is not None
    rows = [bench.summarise(run, name, rec) for name, rec in run.records.items()]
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
    assert max(r['active_constraints_max'] for r in rows) > 15  # the push made its mark
    nominal = bench.run('variable', 'nominal', quick=True)
    rec = nominal.records['active-set-guess']
    assert nominal.push_window is None
    assert bench.summarise(nominal, 'active-set-guess', rec)['guess_exact_share'] > 0.97


def test_window_and_intake_options_report_their_figures(tmp_path):
    import json

    out = tmp_path / 'window.json'
    assert bench.main(['--window', '--quick', '--json', str(out)]) == 0
    fig = json.loads(out.read_text())['window']
    assert fig['n'] == 70 and fig['control_period_ms'] == 5.0
    for key in ('construction_per_window_us', 'prepare_next_us', 'tick_window_first_us',
                'tick_window_later_us', 'solve_us'):
        assert fig[key]['count'] > 100 and 0.0 < fig[key]['p50'] <= fig[key]['max']
    rows = bench.intake_figures((15, 40), repeats=2)
    assert [r['footsteps'] for r in rows] == [15, 40]
    assert all(r[k] > 0.0 for r in rows for k in ('plan', 'schedule', 'prepare_plan',
                                                  'take_plan', 'take_schedule'))
