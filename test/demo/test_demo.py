"""The ROS main job, shortened: node + simulated robot + plan publisher on simulated time,
pictures and an MCAP bag that reads back."""

from __future__ import annotations

import numpy as np
import yaml
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from lmpc_walking_ros.demo import main as demo
from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros.bag import bag_counts, bag_qos_profiles, read_bag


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
    # every topic's offered QoS in the metadata: a replay keeps the plan latched
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    offered = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
               for t in meta['topics_with_message_count']}
    plan, = offered['/footstep_plan']
    assert (plan['durability'], plan['reliability'], plan['depth']) == (
        'transient_local', 'reliable', 1)
    assert offered['/com_state'][0]['reliability'] == 'best_effort'
    assert offered['/com_reference'][0]['durability'] == 'volatile'
    assert plan['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    read = bag_qos_profiles(bag)  # and rosbags reads them back
    assert read['/footstep_plan'][0].durability.name == 'TRANSIENT_LOCAL'
    assert set(read) == set(offered) and all(len(q) == 1 for q in read.values())


def test_cmd_vel_demo_walks_the_planner_and_stops_in_double_support(tmp_path):
    """The real velocity_footstep_planner and generator on simulated time: forward (one step
    over the stride limit, clamped), then stop: every plan taken, the ZMP inside, the walk
    ends in double support on a closing stance."""
    from lmpc_walking_ros.core.velocity_planner import Command
    from lmpc_walking_ros.demo import cmd_vel as demo_cmd_vel

    script = ((0.0, Command()), (0.1, Command(0.2)), (0.9, Command(0.4)), (1.7, Command()))
    assert demo_cmd_vel.main(tmp_path, None, duration=3.6, script=script) == 0
    counts = bag_counts(tmp_path / 'bag')
    assert counts['/footstep_plan'] >= 3 and counts['/cmd_vel'] >= 30
    assert counts['/foot_references'] == counts['/support_state'] == counts['/com_reference']
    text = (tmp_path / 'summary.md').read_text()
    assert 'refused by the generator 0' in text and 'support at the end: double' in text
    assert 'command clamped: 0' not in text  # vx 0.4 was clamped
    for name in ('top_view.png', 'cmd_vel.png', 'solve_time.png'):
        assert (tmp_path / name).stat().st_size > 1000


def test_core_demo_still_works(tmp_path):
    assert demo.main(['--core', '--out', str(tmp_path), '--push-time', '-1',
                      '--duration', '2.0']) == 0
    assert (tmp_path / 'top_view.png').is_file() and (tmp_path / 'zmp.png').is_file()
