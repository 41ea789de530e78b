"""The console script as a user runs it, in a subprocess: autostart, parameters as users type
them (an integer for a double in a file and on the command line), an invalid start-up value
(one line, code 2), and SIGINT / SIGTERM at random moments of the loop (code 0, no traceback,
every time)."""

from __future__ import annotations

import random
import signal
import subprocess
import time

from lmpc_walking_ros.core.config import default_params_file
from ros.harness import ENV, FAST, SCRIPT, start, wait_for


def test_invalid_startup_value_is_one_line_and_code_2():
    proc = subprocess.run([str(SCRIPT), '--ros-args', '-p', 'com_height:=5.0'],
                          capture_output=True, text=True, env=ENV, timeout=60)
    assert proc.returncode == 2
    errors = [x for x in proc.stderr.splitlines() if 'ERROR' in x]
    assert len(errors) == 1 and 'com_height = 5.0 is outside its range [0.1, 3]' in errors[0]
    assert 'Traceback' not in proc.stderr


def test_signals_end_the_process_cleanly_every_time(tmp_path):
    """Nine runs, SIGINT, SIGTERM and SIGHUP in turn, at random moments after the loop
    started; the
    first on the shipped 5 ms configuration from a parameters file with ``alpha: 10`` (an
    integer) and ``-p beta:=3``, under a namespace."""
    params = tmp_path / 'robot.yaml'
    params.write_text(default_params_file().read_text().replace('alpha: 10.0', 'alpha: 10'))
    rng = random.Random(7)
    for trial in range(9):
        args = ['--params-file', str(params), '-p', 'beta:=3']
        args += ['-r', '__ns:=/robot'] if trial == 0 else FAST
        proc = start(args)
        lines: list[str] = []
        try:
            assert wait_for(proc, ': active', lines), ''.join(lines)
            if trial == 0:
                assert any('configured: variable sampling, 40 sequences of 35 intervals (70 '
                           'variables), first interval split in 4, solver active-set, control '
                           'period 0.005 s' in x for x in lines), ''.join(lines)
                assert any('[robot.walking_pattern_generator]: active' in x for x in lines)
            time.sleep(rng.uniform(0.0, 0.5))
            proc.send_signal((signal.SIGINT, signal.SIGTERM, signal.SIGHUP)[trial % 3])
            rc = proc.wait(timeout=30)
            rest = proc.stderr.read()
            assert rc == 0, f'trial {trial}: rc {rc}\n{"".join(lines)}{rest}'
            assert 'Traceback' not in rest and 'ERROR' not in rest, rest
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def test_a_signal_during_start_up_ends_with_code_0():
    """The context shut down (what rclpy's SIGTERM handler does) while autostart configures:
    rclpy's lifecycle then fails to publish the transition ("publisher's context is
    invalid"), which ended the process with a traceback and code 1 in 3 of 8 trials."""
    import rclpy

    from lmpc_walking_ros.ros.main import run
    from lmpc_walking_ros.ros.node import WalkingPatternGenerator

    def start(node):
        rclpy.shutdown()  # the signal, between two steps of the start-up
        node.start()

    assert run(lambda: WalkingPatternGenerator(cli_args=['--ros-args', *FAST]), [],
               start=start) == 0
    assert not rclpy.ok()
