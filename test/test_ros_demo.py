"""The ROS main job, shortened: node + simulated robot + plan publisher on simulated time,
pictures and an MCAP bag that reads back."""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from lmpc_walking_ros import demo
from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros.bag import bag_counts, read_bag


def test_ros_demo_writes_pictures_and_a_bag(tmp_path):
    assert demo.main(['--out', str(tmp_path), '--duration', '1.2', '--push-time', '1.0']) == 0
    for name in ('top_view.png', 'zmp.png', 'solve_time.png', 'active_set.png', 'summary.md'):
        assert (tmp_path / name).stat().st_size > 1000 or name == 'summary.md'
    bag = tmp_path / 'bag'
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.mcap'))
    counts = bag_counts(bag)
    assert counts['/com_reference'] == counts['/solver_record'] == 240  # 1.2 s at 5 ms
    assert counts['/footstep_plan'] == 1 and counts['/diagnostics'] >= 1
    assert counts['/support_polygons'] >= 5 and counts['/com_state'] == 240
    msgs = list(read_bag(bag, {'/com_reference': MultiDOFJointTrajectory,
                               '/solver_record': Float64MultiArray}))
    refs = [m for topic, _, m in msgs if topic == '/com_reference']
    stamps = [cv.stamp_ns(m.header.stamp) for m in refs]
    assert np.all(np.diff(stamps) == 5_000_000)
    recs = [cv.record_from_msg(m) for topic, _, m in msgs if topic == '/solver_record']
    assert all(r['open_loop'] == 0.0 and r['fallback'] == 0.0 for r in recs)
    assert min(r['zmp_margin'] for r in recs) >= -1e-4
    text = (tmp_path / 'summary.md').read_text()
    assert 'deadline misses' in text and 'real time' in text


def test_core_demo_still_works(tmp_path):
    assert demo.main(['--core', '--out', str(tmp_path), '--push-time', '-1']) == 0
    assert (tmp_path / 'top_view.png').is_file() and (tmp_path / 'zmp.png').is_file()
