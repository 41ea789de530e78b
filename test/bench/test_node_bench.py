"""The rate benchmark's measurement runs (short runs; their figures are not checked), with its
options: parameter variants, rebuilds during the run, replanning, per-tick records."""

from __future__ import annotations

import numpy as np
import pytest

from lmpc_walking_ros.bench import node as bench_node
from lmpc_walking_ros.loop.record import NAMES


def test_rate_benchmark_measures_a_short_run():
    row = bench_node.measure('single', 50.0, 1.0, None)
    assert row['ticks'] >= 2  # no rate is asserted: it depends on the machine
    for key in ('period_ms', 'compute_ms', 'solve_ms', 'tick_cpu_ms', 'core_window_ms',
                'node_share_ms'):
        assert row[key]['p50'] > 0.0
    assert set(row['parts_ms']) == set(bench_node.PARTS)
    assert row['fallback_ticks'] == 0 and row['missed_instants'] >= 0
    assert row['longest_degraded_run'] >= 0
    assert bench_node.longest_run(np.array([1, 1, 0, 1, 1, 1, 0], dtype=bool)) == 3
    assert '| single |' in bench_node.markdown([row | {'load': 'idle', 'idle_before': 1.0}])
    assert '| idle |' in bench_node.parts_markdown([row | {'load': 'idle'}])
    assert len(row['gc']['collections']) == 3
    assert '| idle |' in bench_node.gc_markdown([row | {'load': 'idle'}])


def test_variants_rebuilds_and_records(tmp_path):
    assert bench_node.parse_overrides('shipped') == {}
    assert bench_node.parse_overrides('rebuild_switch_interval=0') == {
        'rebuild_switch_interval': 0.0}
    assert bench_node.parse_overrides('blas_threads=0,gc_control=false, solver=proxsuite') == {
        'blas_threads': 0, 'gc_control': False, 'solver': 'proxsuite'}
    csv = tmp_path / 'run.csv'
    row = bench_node.measure('single', 50.0, 1.6, None, {'gc_control': False}, 0.5, csv)
    assert row['overrides']['gc_control'] is False
    assert any('gc_control: automatic' in text for text in row['realtime'])
    rebuild = row['rebuild']
    assert rebuild['requests'] >= 2 and rebuild['ticks_during'] > 0
    assert '| 50' not in bench_node.rebuild_markdown([row | {'load': 'idle'}])
    lines = csv.read_text().splitlines()
    assert lines[0].split(',') == [*NAMES, 'started', 'cpu_total', 'rebuild_pending']
    assert len(lines) == row['ticks'] + 1


@pytest.mark.parametrize('mode', ['driven', 'paced'])
def test_driven_ticks_back_to_back_or_paced(mode):
    """The driven mode: ticks back to back on simulated time, every instant ticked; paced:
    the same ticks one period apart on the wall clock."""
    row = bench_node.measure(mode, 200.0, 0.5, None)
    assert row['ticks'] == 100 and row['missed_instants'] == 0
    assert row['tick_cpu_ms']['p50'] > 0.0 and row['fallback_ticks'] == 0
    if mode == 'paced':  # a period between tick starts, not back to back
        assert row['period_ms']['p50'] > 2.5



def test_replanning_during_a_run():
    """``--replan-rate``: the plan sent again at that rate, each one received by the node (its
    last footstep moved and back: no copy of the plan in use), and the walk goes on."""
    row = bench_node.measure('single', 50.0, 1.0, None, replan_rate=20.0)
    assert row['replans']['sent'] >= 5
    assert row['replans']['received'] >= row['replans']['sent']  # (and the first plan)
    assert row['fallback_ticks'] == 0 and row['ticks'] >= 2
