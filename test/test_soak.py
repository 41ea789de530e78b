"""Smoke test of the soak benchmark (``lmpc-walking-soak``): a few seconds, the node in the
same process (the tests' discovery range is OFF); the benchmark itself runs the node as a
process for minutes."""

from __future__ import annotations

import math

from lmpc_walking_ros import soak


def test_soak_runs_and_reports(tmp_path):
    code = soak.main(['--duration', '6', '--warmup', '2', '--renew', '1.5', '--in-process',
                      '--bad-share', '0.1', '--out', str(tmp_path),
                      '--json', str(tmp_path / 'soak.json')])
    import json
    r = json.loads((tmp_path / 'soak.json').read_text())
    assert code == 0, r
    assert r['ticks'] > 300 and r['references'] > 300
    assert r['non_finite_outputs'] == 0 and r['viability_violations_published'] == 0
    assert r['bad_states_sent'] > 0 and r['plans_sent'] >= 3
    assert r['rss_end_mib'] > 0 and math.isfinite(r['worst_zmp_margin_mm'])
    assert r['rss_samples_mib'] and r['rss_half_mib'] > 0
