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
