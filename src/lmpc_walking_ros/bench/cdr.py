"""Benchmark of the node's CDR encoders (``ros/conversions.py`` on ``ros/cdr.py``) against the
same messages as rclpy message objects (``ros/messages.py``), both published on a real
publisher (a script, not a test): the figure of each is the median thread CPU time of one
publication.

    lmpc-walking-bench-node --encoders
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..ros import conversions as cv
from ..ros.messages import (
    feet_msg,
    preview_path,
    record_msg,
    support_msg,
    trajectory_msg,
    zmp_msg,
)


def _cpu_us(publish: Callable[[], None], repeat: int) -> float:
    """Median thread CPU time [us] of one call."""
    publish()
    times = []
    for _ in range(repeat):
        t = time.thread_time_ns()
        publish()
        times.append(time.thread_time_ns() - t)
    return float(np.median(times)) * 1e-3


def measure(repeat: int = 2000) -> list[dict]:
    """Each output of the node, encoded as the node does (the 5 ms loop's shapes: 8 preview
    points, 35-sample preview paths) and as a message object, published on a publisher with
    no subscriber (the cost the node pays: encoding, and rclpy's conversion of an object)."""
    import rclpy

    from ..ros import interface as io

    rng = np.random.default_rng(0)
    stamp = 1_700_000_000 * cv.NS + 123
    states = rng.standard_normal((9, 3, 2))
    offsets = np.arange(1, 10, dtype=np.int64) * 5_000_000
    points = list(zip(offsets.tolist(), states, strict=True))
    zmp = rng.standard_normal(2)
    record = rng.standard_normal(len(cv.RECORD_FIELDS)).tolist()
    stamps = [stamp + k * 20_000_000 for k in range(35)]
    xy = rng.standard_normal((35, 2))
    feet = rng.standard_normal((9, 3, 2, 4))
    joints = ('left_foot', 'right_foot')
    cases = (
        ('com_reference', io.COM_REFERENCE,
         lambda: cv.trajectory_cdr_arrays(stamp, 'world', 'com', 0.814, offsets, states),
         lambda: trajectory_msg(stamp, 'world', 'com', 0.814, points)),
        ('zmp_reference', io.ZMP_REFERENCE, lambda: cv.zmp_cdr(zmp, stamp, 'world'),
         lambda: zmp_msg(zmp, stamp, 'world')),
        ('solver_record', io.SOLVER_RECORD, lambda: cv.record_cdr(record),
         lambda: record_msg(record)),
        ('preview/com_path', io.COM_PATH, lambda: cv.path_cdr(stamps, xy, 0.814, 'world'),
         lambda: preview_path(stamps, xy, 0.814, 'world')),
        ('foot_references', io.FOOT_REFERENCES,
         lambda: cv.feet_cdr(stamp, 'world', joints, offsets, feet),
         lambda: feet_msg(stamp, 'world', joints, offsets, feet)),
        ('support_state', io.SUPPORT_STATE, lambda: cv.support_cdr('left', 0.3125),
         lambda: support_msg('left', 0.3125)),
    )
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    rows = []
    try:
        node = rclpy.create_node('bench_encoders', context=ctx)
        for name, topic, as_cdr, as_object in cases:
            pub = node.create_publisher(topic.type, f'bench/{topic.name}', topic.qos)
            cdr = _cpu_us(lambda pub=pub, f=as_cdr: pub.publish(f()), repeat)
            obj = _cpu_us(lambda pub=pub, f=as_object: pub.publish(f()), repeat)
            rows.append({'topic': name, 'cdr_us': cdr, 'object_us': obj})
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ['| topic | CDR bytes [us] | message object [us] | saved per publication [us] |',
             '|---|---|---|---|']
    lines += [f'| `{r["topic"]}` | {r["cdr_us"]:.1f} | {r["object_us"]:.1f} | '
              f'{r["object_us"] - r["cdr_us"]:.1f} |' for r in rows]
    return '\n'.join(lines) + '\n'
