"""The rate benchmark's measurement runs (a short run; its figures are not checked)."""

from __future__ import annotations

from lmpc_walking_ros import bench_node


def test_rate_benchmark_measures_a_short_run():
    row = bench_node.measure('single', 50.0, 1.0, None)
    assert row['ticks'] >= 2  # no rate is asserted: it depends on the machine
    for key in ('period_ms', 'compute_ms', 'solve_ms', 'tick_cpu_ms', 'core_window_ms',
                'node_share_ms'):
        assert row[key]['p50'] > 0.0
    assert row['fallback_ticks'] == 0
    assert '| single |' in bench_node.markdown([row | {'load': 'idle', 'idle_before': 1.0}])
