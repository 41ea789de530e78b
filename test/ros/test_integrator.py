"""What a robot team's integrator does to the node around its topics: the ROS clock going back
(a simulator reset), parameters as the ``ros2 param`` command line sends them (a dump loaded
back), start-up under a log directory it cannot write."""

from __future__ import annotations

import signal
import subprocess
import sys
from array import array

import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import SetParameters
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter, get_parameter_value, parameter_dict_from_yaml_file

from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.core.solvers import SOLVERS
from ros.harness import ENV, EPOCH, FAST, SCRIPT, Harness, finite_reference, logged_at, wait_for


def test_ros_time_going_back_drops_the_walk(monkeypatch):
    """A simulator reset sets /clock back: the loop skipped every tick until the clock passed
    its last instant again (silent, diagnostics OK), then walked the old plan from there. Now
    more than a second back (loop.walking_loop.CLOCK_RESET) the walk is dropped with an
    ERROR, and a plan stamped on the new time line walks; less far back (a step of the system
    clock) the loop waits, told by a WARN, and goes on when the clock is past its last
    instant."""
    h = Harness()
    try:
        node = h.node
        warned = logged_at(node, monkeypatch, 'warning')
        h.send_plan(default_plan())
        for k in range(60):
            h.tick(k)
        n = len(h.got['com_reference'])
        assert not node.tick(EPOCH + 30 * h.period_ns)  # 0.58 s back: waits
        assert not node.tick(EPOCH + 31 * h.period_ns)
        assert [w for w, _ in warned if 'went back' in w] == [
            'ROS time went back by 0.580 s: no reference until it passes the last control '
            'instant again']
        assert finite_reference(h.tick(60))  # past the last instant: the walk goes on
        assert node.controller is not None
        engine = node.engine
        assert not node.tick(EPOCH + 5 * h.period_ns)  # 1.1 s back: the walk is dropped
        assert node.epoch_ns is None and node.controller is None and node.engine is engine
        h.spin()
        assert len(h.got['com_reference']) == n + 1
        status = h.diagnostics()
        assert status.level == DiagnosticStatus.ERROR
        assert 'ROS time went back by 1.100 s' in status.message, status.message
        h.send_plan(default_plan(), start_ns=EPOCH + 5 * h.period_ns)
        for k in range(5, 15):
            assert finite_reference(h.tick(k))
        assert node.controller is not None and node.stats.callback_errors == 0
    finally:
        h.close()


def test_a_parameter_dump_loaded_back_sets_every_parameter_and_changes_nothing(tmp_path):
    """``ros2 param dump`` then ``ros2 param load`` (rclpy reads the file and sends each value
    as ``str(value)`` parsed again as YAML 1.1: the dump's ``solver_tolerance: 1.0e-09`` goes
    as the string '1e-09'). It was refused ("expects a float, got '1e-09'"), and every
    parameter set to its own value rebuilt the QP; now every one but the read-only is taken
    and nothing is rebuilt. ``ros2 param set ... solver_tolerance 1e-10`` is taken too."""
    h = Harness()
    try:
        node = h.node
        h.send_plan(default_plan())
        for k in range(5):
            h.tick(k)
        engine = node.engine
        names = sorted(node._parameters)
        before = {n: node.get_parameter(n).value for n in names}
        dump = tmp_path / 'dump.yaml'
        dump.write_text(yaml.safe_dump({node.get_fully_qualified_name(): {'ros__parameters': {
            n: (list(v) if isinstance(v, array) else v) for n, v in before.items()}}}))
        msgs = list(parameter_dict_from_yaml_file(str(dump)).values())
        assert any(m.name == 'solver_tolerance' and m.value.type == ParameterType.PARAMETER_STRING
                   for m in msgs)  # what the command line sends
        client = h.probe.create_client(SetParameters,
                                       f'{node.get_fully_qualified_name()}/set_parameters')
        assert client.wait_for_service(timeout_sec=5.0)
        fut = client.call_async(SetParameters.Request(parameters=msgs))
        assert h.spin_until(fut.done)
        refused = {m.name: r.reason for m, r in zip(msgs, fut.result().results,
                                                                strict=True)
                   if not r.successful}
        assert set(refused) == {'autostart', 'start_type_description_service'}, refused
        assert {n: node.get_parameter(n).value for n in names} == before
        assert not node.rebuild_pending()
        for k in range(5, 10):
            h.tick(k)
        assert node.engine is engine and node.stats.refused == 1  # autostart: read-only

        request = SetParameters.Request(parameters=[ParameterMsg(
            name='solver_tolerance', value=get_parameter_value('1e-10'))])
        fut = client.call_async(request)
        assert h.spin_until(fut.done) and fut.result().results[0].successful
        assert node.get_parameter('solver_tolerance').value == 1e-10
        assert node.rebuild_pending()
    finally:
        h.close()


def test_a_log_directory_it_cannot_write_leaves_out_the_log_file(tmp_path):
    """``ROS_LOG_DIR`` a file, or a directory that cannot be made: rclpy.init raised ("failed
    to initialize logging: Failed to create log directory") and the process ended with a
    traceback, code 1. It now starts without the log file, says so (WARN), and ends with 0."""
    blocked = tmp_path / 'a_file'
    blocked.write_text('')
    proc = subprocess.Popen([str(SCRIPT), '--ros-args', *FAST], stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True,
                            env=dict(ENV, ROS_LOG_DIR=str(blocked)))
    lines: list[str] = []
    try:
        assert wait_for(proc, ': active', lines), ''.join(lines)
        assert any(f'no log file: cannot write the log directory {blocked}: not a directory'
                   in x for x in lines), ''.join(lines)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
        assert 'Traceback' not in ''.join(lines) + proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_an_exception_in_a_transition_is_reported(monkeypatch):
    """rclpy 7.1.6 turns an exception out of on_configure into ERROR without a word: the log
    said only "error in a transition" with no reason. It is now logged with its traceback and
    counted like any callback's; the node ends unconfigured and configures once it can."""
    from lmpc_walking_ros.ros import node as node_module

    h = Harness(start=False)
    try:
        build = node_module.build_engine

        def broken(*args, **kwargs):
            raise TypeError('a backend that cannot be set up')

        monkeypatch.setattr(node_module, 'build_engine', broken)
        assert h.node.trigger_configure() == TransitionCallbackReturn.ERROR
        assert h.node.lifecycle_state == 'unconfigured'
        assert h.node.stats.callback_errors == 1
        assert 'TypeError: a backend that cannot be set up' in h.node.stats.last_callback_error
        monkeypatch.setattr(node_module, 'build_engine', build)
        assert h.node.start()
    finally:
        h.close()


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # (a job started with & ignores it)


def test_a_signal_while_a_node_loads_ends_with_code_0(tmp_path):
    """SIGTERM or SIGINT while the console script loads its modules (about a second: a launch
    stopped right after it started) ended the process as killed (code 143) or with a
    KeyboardInterrupt traceback; the entry points (ros/entry.py) end it with code 0."""
    (tmp_path / 'slow_node.py').write_text(
        'import os, signal, sys, time\n'
        'os.kill(os.getpid(), getattr(signal, sys.argv[1]))\n'
        'time.sleep(30)  # the rest of the imports\n'
        'def main():\n'
        '    return 3\n')
    code = ('import sys; sys.path.insert(0, sys.argv[2]); '
            'from lmpc_walking_ros.ros.entry import load; sys.exit(load("slow_node")())')
    for name in ('SIGTERM', 'SIGINT'):
        proc = subprocess.run([sys.executable, '-c', code, name, str(tmp_path)],
                              capture_output=True, text=True, timeout=20, env=ENV,
                              preexec_fn=_sigint_default)  # (as in a terminal)
        assert proc.returncode == 0 and 'Traceback' not in proc.stderr, (name, proc.stderr)


def test_names_and_choices_as_ros2_param_shows_them():
    """``ros2 param describe`` of ``solver`` said "a name in core.solvers.SOLVERS" (a user
    cannot see which); it lists them. An empty or blank ``world_frame`` or ``com_joint_name``
    (every output's frame_id, the CoM's joint name) was taken; it is refused with the
    reason, and the node walks on."""
    h = Harness()
    try:
        node = h.node
        allowed = node.describe_parameter('solver').additional_constraints
        assert allowed == f'one of: {", ".join(sorted(SOLVERS))}' and 'proxsuite' in allowed
        h.send_plan(default_plan())
        h.tick(0)
        for name, value in (('world_frame', ''), ('world_frame', ' '), ('com_joint_name', ''),
                            ('left_foot_frame', ' ')):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and 'non-empty' in result.reason, (name, result)
        assert node.get_parameter('world_frame').value == 'world'
        assert finite_reference(h.tick(1))
    finally:
        h.close()


def test_sim_time_without_a_clock_is_told(monkeypatch, capfd):
    """``use_sim_time`` true and nothing on /clock: the control loop and /diagnostics (ROS
    time timers) never ran and nothing said why; a WARN now says so once."""
    from lmpc_walking_ros.ros import node as node_module

    monkeypatch.setattr(node_module, 'CLOCK_WAIT', 0.05)
    h = Harness()
    try:
        said = []

        def told() -> bool:
            said.append(capfd.readouterr().err)
            return 'use_sim_time is true and no /clock came in 0.05 s' in ''.join(said)

        assert h.spin_until(told)
    finally:
        h.close()


HANGING_TEARDOWN = """
import time
import rclpy
from rclpy.node import Node
from lmpc_walking_ros.ros import main

main.EXIT_GRACE = 0.2


class Hangs(Node):
    def destroy_node(self):  # as Fast DDS deadlocked destroying a writer (issue 6502)
        time.sleep(600)


raise SystemExit(main.run(lambda: Hangs('hangs'), [], start=lambda node: rclpy.shutdown()))
"""


def test_a_teardown_that_hangs_ends_the_process_anyway():
    """A node's teardown that never returns (Fast DDS deadlocked in a SIGTERM's teardown,
    eProsima/Fast-DDS issue 6502, seen from outside): the process still ends, with the code
    it had and one line on stderr, ``main.EXIT_GRACE`` after the teardown began."""
    done = subprocess.run([sys.executable, '-c', HANGING_TEARDOWN], capture_output=True,
                          text=True, env=ENV, timeout=120)
    assert done.returncode == 0, done.stderr
    assert 'the teardown did not end in 0.2 s' in done.stderr
