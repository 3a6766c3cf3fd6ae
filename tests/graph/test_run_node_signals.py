"""``run_node`` stops a node between callbacks, never inside one.

A stop signal that raised in the middle of a callback cut what it was doing;
in a recorder that was an mcap record left with its placeholder length of 0
(``unpack requires a buffer of 22 bytes`` when the bag was read).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.ros

#: A node whose timer callback signals its own process, then goes on with a
#: long piece of work: the work must be done whole before the node stops.
_PROBE = textwrap.dedent("""
    import os, signal, sys
    from rclpy.node import Node
    from hyst_common.ros_edge import run_node

    WORK = 200_000

    class Probe(Node):
        def __init__(self):
            super().__init__("run_node_signal_probe")
            self.done_steps = 0
            self.create_timer(0.01, self.tick)

        def tick(self):
            os.kill(os.getpid(), signal.{signame})
            for _ in range(WORK):
                self.done_steps += 1

        def on_shutdown(self):
            print(self.done_steps, self.done_steps % WORK == 0)

    sys.exit(run_node(Probe, []))
""")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_ends_the_node_after_the_callback_it_arrived_in(signum):
    probe = _PROBE.format(signame=signal.Signals(signum).name)
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 128 + signum, done.stderr
    steps, whole = done.stdout.split()
    assert whole == "True" and int(steps) > 0, (done.stdout, done.stderr)
    assert "Traceback" not in done.stderr, done.stderr
